"""Relights a G-buffer rendered by Blender with lights placed in numpy.

    python examples/python/relight.py [GBUFFER.exr [OUT.png]]

It reads the ViewLayer passes of examples/blender/gbuffer.exr (or the file
named) into numpy arrays, builds a G-buffer from them, puts a ring of 24
coloured point lights and a dim sky light around it, shades it on the
default Vulkan device (VKSHADE_DEVICE picks another, VKSHADE_VALIDATION=1
turns the validation layer on), checks the image against the CPU oracle,
and writes relight.png (tone-mapped) and relight.exr beside it. It is
examples/relight.rs in Python.
"""

import pathlib
import sys

import numpy as np

import vkshade

EXAMPLES = pathlib.Path(__file__).resolve().parents[1]


def hue(a):
    """Saturated linear RGB colours at hue angles `a` (radians), one a row."""
    offsets = np.array([0.0, 2.0 * np.pi / 3.0, 4.0 * np.pi / 3.0])
    return (0.5 + 0.5 * np.cos(a[:, None] - offsets)) ** 3


def ring_of_lights(material_count, gbuffer_path):
    """The Blender example's camera and materials, lit by a ring of lights
    whose hue goes once around the colour wheel."""
    ring = 24
    a = 2.0 * np.pi * np.arange(ring) / ring
    positions = np.stack([3.5 * np.cos(a), np.full(ring, 0.35), 3.5 * np.sin(a)], axis=1)
    colors = 0.25 * hue(a)
    lights = [
        {"type": "point", "position": p, "color": c, "range": 2.5, "falloff": "inverse_square"}
        for p, c in zip(positions, colors)
    ]
    sky = np.array([0.3, -1.0, -0.2])
    lights.append({"type": "directional", "direction": sky / np.linalg.norm(sky),
                   "color": [0.08, 0.09, 0.12]})
    return {
        "camera": {"position": [-6.0, 3.5, 5.5]},
        "ambient": [0.01, 0.01, 0.01],
        "background": [0.01, 0.01, 0.015],
        "specular_model": "blinn",
        "materials": [
            {"diffuse": [0.75, 0.75, 0.75], "exponent": 24.0 + 40.0 * m, "ks": 0.4}
            for m in range(material_count)
        ],
        "lights": lights,
        # Where the G-buffer came from, for the EXR's header; the render
        # below shades the arrays.
        "gbuffer": {"exr": str(gbuffer_path), "layer": "ViewLayer"},
    }


def main(argv):
    source = pathlib.Path(argv[1]) if len(argv) > 1 else EXAMPLES / "blender" / "gbuffer.exr"
    png = pathlib.Path(argv[2]) if len(argv) > 2 else pathlib.Path("relight.png")

    # The passes as numpy arrays: (H, W, 3) float32 and (H, W) uint32.
    passes = vkshade.GBuffer.read_exr(source, layer="ViewLayer")
    position, normal, material = passes.position, passes.normal, passes.material
    covered = np.linalg.norm(normal, axis=2) > 1e-6
    gbuffer = vkshade.GBuffer(position, normal, material, albedo=passes.albedo, gloss=passes.gloss)

    material_count = int(material[covered].max(initial=0)) + 1
    scene = vkshade.Scene.from_dict(ring_of_lights(material_count, source.resolve()),
                                    label="examples/python/relight.py")

    context = vkshade.Context()
    image, stats = context.render(scene, gbuffer)
    oracle, _ = vkshade.render_oracle(scene, gbuffer)
    report = vkshade.compare(image, oracle, scene)

    vkshade.write_png(png, image, tonemap="aces")
    exr = vkshade.write_exr(png.with_suffix(".exr"), image, scene, device=context.device_name)
    context.check_validation()

    h, w = image.shape[:2]
    print(f"{w}x{h} lit by {scene.light_count} lights on {context.device_name}: "
          f"{stats['device_time_ns'] / 1e6:.1f} ms on the device, "
          f"{stats['light_evaluations']} light evaluations")
    print(f"against the oracle: max error {report['max_abs_error']:.2e}, "
          f"{report['failing_pixels']} of {report['covered_pixels']} pixels outside the "
          f"tolerance: {'match' if report['matches'] else 'DIFFERENT'}")
    print(f"wrote {png} and {exr}")
    return 0 if report["matches"] else 2


if __name__ == "__main__":
    try:
        sys.exit(main(sys.argv))
    except vkshade.Error as e:
        print(f"relight: {e}", file=sys.stderr)
        sys.exit(1)
