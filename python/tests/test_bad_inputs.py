"""Every bad input raises a Python exception with the library's message:
vkshade.InputError (a vkshade.Error and a ValueError) for bad values,
TypeError for a wrong type or dtype, ValueError for a wrong shape, never
a crash."""

import os
import subprocess
import sys

import numpy as np
import pytest

import vkshade
from conftest import SMALL, scene_dict


def arrays(h=4, w=5):
    position = np.zeros((h, w, 3), np.float32)
    normal = np.zeros((h, w, 3), np.float32)
    normal[..., 2] = 1.0
    material = np.zeros((h, w), np.uint32)
    return position, normal, material


def test_the_exception_classes():
    assert issubclass(vkshade.InputError, vkshade.Error)
    assert issubclass(vkshade.InputError, ValueError)
    assert issubclass(vkshade.FileError, OSError)
    for cls in (vkshade.NoDeviceError, vkshade.DeviceError, vkshade.ValidationError):
        assert issubclass(cls, vkshade.Error)


@pytest.mark.parametrize("which", ["position", "normal", "material"])
def test_a_wrong_dtype_is_a_type_error(which):
    p, n, m = arrays()
    given = {"position": p, "normal": n, "material": m}
    given[which] = given[which].astype(np.float64 if which != "material" else np.int64)
    with pytest.raises(TypeError, match=rf"^{which}: dtype .*(float32|uint32) is needed"):
        vkshade.GBuffer(**given)


def test_something_other_than_an_array_is_a_type_error():
    p, n, m = arrays()
    with pytest.raises(TypeError, match="position: expected a numpy array of shape"):
        vkshade.GBuffer(p.tolist(), n, m)


@pytest.mark.parametrize(
    "position, normal, material, message",
    [
        ((4, 5, 4), (4, 5, 3), (4, 5), r"position: shape \(4, 5, 4\), where \(H, W, 3\)"),
        ((4, 5, 3), (4, 5, 3), (4, 5, 1), r"material: shape \(4, 5, 1\), where \(H, W\)"),
        ((4, 5, 3), (5, 4, 3), (4, 5), r"normal: 5x4 pixels .* position has 4x5"),
        ((20, 3), (4, 5, 3), (4, 5), r"position: shape \(20, 3\)"),
    ],
)
def test_a_wrong_shape_is_a_value_error(position, normal, material, message):
    with pytest.raises(ValueError, match=message):
        vkshade.GBuffer(
            np.zeros(position, np.float32),
            np.zeros(normal, np.float32),
            np.zeros(material, np.uint32),
        )


def test_a_non_contiguous_array_is_a_value_error():
    p, n, m = arrays(4, 10)
    with pytest.raises(ValueError, match=r"position: the array is not C-contiguous.*ascontiguousarray"):
        vkshade.GBuffer(p[:, ::2], n[:, ::2], np.ascontiguousarray(m[:, ::2]))
    with pytest.raises(ValueError, match="material: the array is not C-contiguous"):
        vkshade.GBuffer(p, n, np.asfortranarray(m))


def test_a_zero_sized_array_is_an_input_error():
    p, n, m = arrays(0, 5)
    with pytest.raises(vkshade.InputError, match="0x0|has no pixels") as e:
        vkshade.GBuffer(p, n, m)
    assert e.value.file == "the G-buffer" and e.value.place == "size"


def test_a_material_out_of_range_names_the_pixel(context, scene):
    p, n, m = arrays()
    m[2, 3] = 6
    g = vkshade.GBuffer(p, n, m)
    message = r"the G-buffer: pixel \(3, 2\): material ID 6 has no material \(the scene has 6\)"
    with pytest.raises(vkshade.InputError, match=message) as e:
        context.render(scene, g)
    assert (e.value.place, e.value.reason) == ("pixel (3, 2)", "material ID 6 has no material (the scene has 6)")
    with pytest.raises(vkshade.InputError, match=message):
        vkshade.render_oracle(scene, g)
    with pytest.raises(vkshade.InputError, match=message):
        g.check(scene)


@pytest.mark.parametrize("value", [np.nan, np.inf])
def test_a_non_finite_position_names_the_pixel(context, scene, value):
    p, n, m = arrays()
    p[1, 4, 0] = value
    g = vkshade.GBuffer(p, n, m)
    with pytest.raises(vkshade.InputError, match=r"pixel \(4, 1\): position .* is not finite"):
        context.render(scene, g)


def test_a_negative_albedo_is_an_input_error(context, scene):
    p, n, m = arrays()
    albedo = np.full(p.shape, -1.0, np.float32)
    g = vkshade.GBuffer(p, n, m, albedo=albedo)
    with pytest.raises(vkshade.InputError, match="diffuse colour .* must be finite and at least 0"):
        context.render(scene, g)


def test_a_scene_that_fails_validation_names_the_place():
    bad = scene_dict()
    bad["lights"][1]["cone_angle"] = 200
    with pytest.raises(vkshade.InputError, match=r"<dict>: lights\[1\]") as e:
        vkshade.Scene.from_dict(bad)
    assert e.value.file == "<dict>" and e.value.place.startswith("lights[1]")
    with pytest.raises(vkshade.InputError, match=r"missing field `gbuffer`"):
        vkshade.Scene.from_dict({k: v for k, v in SMALL.items() if k != "gbuffer"})
    with pytest.raises(vkshade.InputError, match=r"unknown field `colour`"):
        vkshade.Scene.from_dict(dict(SMALL, colour=[1, 1, 1]))
    with pytest.raises(vkshade.InputError, match=r"scene.json: line 1 column"):
        vkshade.Scene.from_json("{ not json", label="scene.json")
    with pytest.raises(TypeError, match="expected a dict"):
        vkshade.Scene.from_dict([1, 2])
    with pytest.raises(TypeError, match="not JSON serializable"):
        vkshade.Scene.from_dict(dict(SMALL, ambient=object()))


def test_a_missing_file_is_a_file_error(tmp_path):
    missing = tmp_path / "missing.json"
    with pytest.raises(vkshade.FileError, match="missing.json: No such file") as e:
        vkshade.Scene.load(missing)
    assert e.value.errno == 2 and e.value.filename == str(missing)
    with pytest.raises(vkshade.Error):
        vkshade.GBuffer.read_exr(tmp_path / "missing.exr")


def test_a_file_that_is_not_an_exr(tmp_path):
    path = tmp_path / "not.exr"
    path.write_text("hello")
    with pytest.raises(vkshade.Error, match="not.exr"):
        vkshade.GBuffer.read_exr(path)
    with pytest.raises(vkshade.Error, match="not.exr"):
        vkshade.read_exr(path)


def test_a_scene_whose_gbuffer_file_is_missing(tmp_path):
    d = dict(SMALL, gbuffer={"exr": "nowhere.exr"})
    scene = vkshade.Scene.from_dict(d, base_dir=tmp_path)
    with pytest.raises(vkshade.Error, match="nowhere.exr"):
        vkshade.GBuffer.for_scene(scene)


def test_bad_options_are_value_errors(context, scene, gbuffer, tmp_path):
    with pytest.raises(ValueError, match='culling="everywhere": expected "auto"'):
        context.render(scene, gbuffer, culling="everywhere")
    image, _ = context.render(scene, gbuffer)
    with pytest.raises(ValueError, match="compression"):
        vkshade.write_exr(tmp_path / "x.exr", image, compression="lzma")
    with pytest.raises(ValueError, match="tonemap"):
        vkshade.write_png(tmp_path / "x.png", image, tonemap="filmic")
    with pytest.raises(ValueError, match="rtol"):
        vkshade.compare(image, image, rtol=-1)
    with pytest.raises(TypeError, match="device: an index"):
        vkshade.Context(device=1.5)


def test_images_of_different_sizes_do_not_compare(context, scene, gbuffer):
    image, _ = context.render(scene, gbuffer)
    with pytest.raises(vkshade.InputError, match="160x90, where the reference is 80x90"):
        vkshade.compare(image, np.ascontiguousarray(image[:, :80]))
    with pytest.raises(ValueError, match=r'reference: a dict of a frame needs "rgba"'):
        vkshade.compare(image, {"diffuse": image})
    with pytest.raises(ValueError, match="all four"):
        vkshade.compare(image, {"rgba": image, "diffuse": image[..., :3]})
    with pytest.raises(TypeError, match="test: dtype"):
        vkshade.compare(image.astype(np.float16), image)


def test_no_device_that_matches_is_a_no_device_error():
    with pytest.raises(vkshade.NoDeviceError, match="no-such-gpu"):
        vkshade.Context(device="no-such-gpu")
    with pytest.raises(vkshade.NoDeviceError):
        vkshade.Context(device=99)


def test_no_vulkan_driver_is_a_no_device_error():
    # A process whose Vulkan loader finds no driver at all.
    code = (
        "import vkshade\n"
        "try:\n"
        "    vkshade.Context()\n"
        "except vkshade.NoDeviceError as e:\n"
        "    print('NoDeviceError:', e)\n"
    )
    env = dict(os.environ, VK_DRIVER_FILES="/nonexistent/icd.json", VK_ICD_FILENAMES="/nonexistent/icd.json")
    env.pop("VKSHADE_VALIDATION", None)
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.startswith("NoDeviceError: "), (out.stdout, out.stderr)
