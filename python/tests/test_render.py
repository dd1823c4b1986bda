"""Renders on the device against the oracle, from each way of making a
scene and a G-buffer, and the files they write."""

import json
import subprocess
import sys

import numpy as np
import pytest

import vkshade
from conftest import EXAMPLES, REPO, SMALL


def test_render_matches_the_oracle(context, scene, gbuffer):
    image, stats = context.render(scene, gbuffer)
    assert image.shape == (90, 160, 4) and image.dtype == np.float32
    assert image.flags["C_CONTIGUOUS"]
    oracle, _ = vkshade.render_oracle(scene, gbuffer)
    report = vkshade.compare(image, oracle, scene)
    assert report["matches"], report
    assert report["max_exponent"] == scene.max_exponent == 200.0
    covered = int((image[..., 3] > 0).sum())
    assert report["covered_pixels"] == covered > 0
    assert stats["light_evaluations"] > 0 and stats["bands"] >= 1
    assert stats["cull_method"] in ("host", "device")


def test_the_aovs_add_up_to_the_colour(context, scene, gbuffer):
    frame, _ = context.render(scene, gbuffer, aovs=True)
    assert set(frame) == {"rgba", "ambient", "diffuse", "specular", "light_count"}
    assert frame["light_count"].dtype == np.uint32
    assert frame["light_count"].shape == (90, 160)
    covered = frame["rgba"][..., 3] > 0
    total = frame["ambient"] + frame["diffuse"] + frame["specular"]
    np.testing.assert_allclose(total[covered], frame["rgba"][..., :3][covered], rtol=1e-5, atol=1e-6)
    oracle, _ = vkshade.render_oracle(scene, gbuffer, aovs=True)
    assert vkshade.compare(frame, oracle, scene)["matches"]


@pytest.mark.parametrize("culling", ["auto", "host", "device", "off"])
def test_every_culling_matches_the_oracle(context, scene, gbuffer, culling):
    image, stats = context.render(scene, gbuffer, culling=culling)
    oracle, _ = vkshade.render_oracle(scene, gbuffer)
    assert vkshade.compare(image, oracle, scene)["matches"]
    if culling == "off":
        assert stats["cull_method"] == "none"


def test_host_and_device_lists_give_the_same_image(context, scene, gbuffer):
    host, _ = context.render(scene, gbuffer, culling="host")
    device, _ = context.render(scene, gbuffer, culling="device")
    np.testing.assert_array_equal(host, device)


def test_a_gbuffer_from_numpy_renders_as_the_scenes_own(context, scene, gbuffer):
    copy = vkshade.GBuffer(
        position=gbuffer.position,
        normal=gbuffer.normal,
        material=gbuffer.material,
        albedo=gbuffer.albedo,
        gloss=gbuffer.gloss,
    )
    assert copy.shape == (90, 160) and (copy.width, copy.height) == (160, 90)
    a, _ = context.render(scene, gbuffer)
    b, _ = context.render(scene, copy)
    np.testing.assert_array_equal(a, b)


def test_per_pixel_colours_replace_the_materials(context, scene, gbuffer):
    h, w = gbuffer.shape
    red = np.zeros((h, w, 3), np.float32)
    red[..., 0] = 1.0
    g = vkshade.GBuffer(gbuffer.position, gbuffer.normal, gbuffer.material, albedo=red)
    frame, _ = context.render(scene, g, aovs=True)
    lit = frame["diffuse"][frame["rgba"][..., 3] > 0]
    assert lit[:, 0].max() > 0 and np.all(lit[:, 1:] == 0)
    oracle, _ = vkshade.render_oracle(scene, g)
    assert vkshade.compare(frame, oracle, scene)["matches"]


def test_a_scene_from_a_file_text_or_dict_is_the_same(tmp_path):
    path = tmp_path / "small.json"
    path.write_text(json.dumps(SMALL))
    loaded = vkshade.Scene.load(path)
    assert loaded.label == str(path)
    parsed = vkshade.Scene.from_json(json.dumps(SMALL))
    given = vkshade.Scene.from_dict(SMALL)
    assert loaded.to_dict() == parsed.to_dict() == given.to_dict()
    assert given.light_count == 42 and given.material_count == 6 and not given.spectral
    again = vkshade.Scene.from_json(given.to_json())
    assert again.light_count == given.light_count
    assert again.to_dict()["materials"] == given.to_dict()["materials"]


def test_numpy_values_in_a_scene_dict():
    d = dict(SMALL, ambient=np.array([0.02, 0.02, 0.03], np.float32))
    assert vkshade.Scene.from_dict(d).to_dict()["ambient"] == pytest.approx([0.02, 0.02, 0.03])


def test_the_blender_example_reads_with_its_layer(context):
    scene = vkshade.Scene.load(EXAMPLES / "blender" / "scene.json")
    g = vkshade.GBuffer.for_scene(scene)
    same = vkshade.GBuffer.read_exr(EXAMPLES / "blender" / "gbuffer.exr", layer="ViewLayer")
    np.testing.assert_array_equal(g.position, same.position)
    image, _ = context.render(scene, g)
    oracle, _ = vkshade.render_oracle(scene, g)
    assert vkshade.compare(image, oracle, scene)["matches"]


def test_write_and_read_an_exr(tmp_path, context, scene, gbuffer):
    frame, _ = context.render(scene, gbuffer, aovs=True)
    path = vkshade.write_exr(tmp_path / "f.exr", frame, scene, device=context.device_name)
    assert path.exists()
    np.testing.assert_array_equal(vkshade.read_exr(path), frame["rgba"])
    half = vkshade.write_exr(tmp_path / "h.exr", frame["rgba"], half=True, compression="piz")
    report = vkshade.compare(vkshade.read_exr(half), frame["rgba"], fail_percent=100, rtol=1e-3)
    assert report["matches"], report


def test_write_a_png(tmp_path, context, scene, gbuffer):
    image, _ = context.render(scene, gbuffer)
    path = vkshade.write_png(tmp_path / "p.png", image, exposure=1.0, tonemap="reinhard")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_an_image_compared_with_itself(context, scene, gbuffer):
    image, _ = context.render(scene, gbuffer)
    report = vkshade.compare(image, image, scene)
    assert report["matches"] and report["failing_pixels"] == 0
    assert report["psnr_db"] == float("inf")
    worse = image.copy()
    worse[..., :3] *= 1.5
    assert not vkshade.compare(worse, image, scene)["matches"]


def test_devices_list_the_default():
    devices = vkshade.devices()
    assert sum(d["default"] for d in devices) == 1
    for d in devices:
        assert {"index", "name", "device_type", "auto_culling"} <= set(d)


def test_the_context_says_its_device(context):
    assert context.device["name"] == context.device_name
    assert context.device["default"] is True
    assert "llvmpipe" in repr(context) or context.device_name in repr(context)


def test_build_info():
    info = vkshade.build_info()
    assert info["version"] == vkshade.__version__


def test_the_relight_example_runs(tmp_path):
    script = REPO / "examples" / "python" / "relight.py"
    out = subprocess.run(
        [sys.executable, str(script), str(EXAMPLES / "blender" / "gbuffer.exr"), str(tmp_path / "r.png")],
        capture_output=True, text=True, timeout=300, cwd=tmp_path,
    )
    assert out.returncode == 0, out.stdout + out.stderr
    assert "match" in out.stdout and (tmp_path / "r.png").exists() and (tmp_path / "r.exr").exists()
