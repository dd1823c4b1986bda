"""Shared scenes and the device: every test's context has the validation
layer on, and a test fails if the layer said anything."""

import copy
import pathlib

import pytest

import vkshade

REPO = pathlib.Path(__file__).resolve().parents[2]
EXAMPLES = REPO / "examples"

# A small procedural frame with every kind of light: ranged points (so
# "auto" culls), a spot, a directional light.
SMALL = {
    "camera": {"position": [0.0, 2.6, 7.8]},
    "ambient": [0.02, 0.02, 0.03],
    "specular_model": "phong",
    "materials": [
        {"diffuse": [0.55, 0.55, 0.58], "exponent": 16, "ks": 0.5},
        {"diffuse": [0.85, 0.2, 0.15], "exponent": 64, "ks": 0.6},
        {"diffuse": [0.15, 0.6, 0.85], "exponent": 200, "ks": 1.0},
        {"diffuse": [0.9, 0.75, 0.3], "exponent": 32, "ks": 0.8},
        {"diffuse": [0.3, 0.8, 0.35], "exponent": 1, "ks": 0.2},
        {"diffuse": [0.8, 0.8, 0.8], "exponent": 8, "ks": 0.3},
    ],
    "lights": [
        {"type": "directional", "direction": [-0.4, -1.0, -0.3], "color": [0.3, 0.3, 0.3]},
        {"type": "spot", "position": [0.0, 5.0, 0.5], "direction": [0.0, -1.0, -0.1],
         "cone_angle": 50, "exponent": 4, "color": [0.6, 0.55, 0.45], "range": 9},
    ],
    "light_sets": [
        {"kind": "point", "count": 40, "seed": 7,
         "bounds": {"min": [-5.5, 0.15, -5.5], "max": [5.5, 1.6, 5.5]},
         "range": [0.6, 1.6], "luminance": [0.1, 0.35]},
    ],
    "gbuffer": {"procedural": {"preset": "demo", "width": 160, "height": 90, "fov_deg": 42}},
}


def scene_dict(width=160, height=90, points=40, **overrides):
    """SMALL at another size or light count."""
    d = copy.deepcopy(SMALL)
    d["gbuffer"]["procedural"].update(width=width, height=height)
    d["light_sets"][0]["count"] = points
    d.update(overrides)
    return d


@pytest.fixture(scope="session")
def scene():
    return vkshade.Scene.from_dict(SMALL)


@pytest.fixture(scope="session")
def gbuffer(scene):
    return vkshade.GBuffer.for_scene(scene)


@pytest.fixture(scope="session")
def context():
    ctx = vkshade.Context(validation=True)
    yield ctx
    assert ctx.validation_messages == 0, ctx.validation_log


@pytest.fixture(autouse=True)
def no_validation_messages(request):
    yield
    if "context" in request.fixturenames:
        request.getfixturevalue("context").check_validation()
