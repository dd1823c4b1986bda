"""vkshade: many-light G-buffer shading on Vulkan compute, from numpy.

Scenes are vkshade's JSON scene files (docs/scene-format.md), as a file, a
string or a dict; G-buffers are numpy arrays, EXR files or a scene's
procedural preset; a render returns numpy arrays. Every render on a device
can be checked against the CPU oracle under the precision rule that
relates them (docs/model.md)::

    import vkshade

    scene = vkshade.Scene.load("examples/demo.json")
    gbuffer = vkshade.GBuffer.for_scene(scene)
    context = vkshade.Context()
    image, stats = context.render(scene, gbuffer)        # (H, W, 4) float32
    oracle, _ = vkshade.render_oracle(scene, gbuffer)
    assert vkshade.compare(image, oracle, scene)["matches"]

The GIL is released while a device or the oracle works, and Ctrl-C stops
a render (KeyboardInterrupt). Bad input raises vkshade.InputError (a
ValueError) with the library's message, a wrong dtype TypeError, a wrong
shape ValueError. docs/python.md has the whole API.
"""

from ._errors import (
    CancelledError,
    DeviceError,
    Error,
    FileError,
    InputError,
    NoDeviceError,
    ValidationError,
)
from ._vkshade import (
    Context,
    GBuffer,
    Scene,
    __version__,
    build_info,
    compare,
    devices,
    read_exr,
    render_oracle,
    write_exr,
    write_png,
)

__all__ = [
    "CancelledError",
    "Context",
    "DeviceError",
    "Error",
    "FileError",
    "GBuffer",
    "InputError",
    "NoDeviceError",
    "Scene",
    "ValidationError",
    "__version__",
    "build_info",
    "compare",
    "devices",
    "read_exr",
    "render_oracle",
    "write_exr",
    "write_png",
]
