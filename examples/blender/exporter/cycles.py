"""Renders what vkshade's relight of the example approximates, in Cycles.

    blender -b example.blend -P examples/blender/exporter/cycles.py -- cycles.png

Cycles' direct light only (no bounces; the lights cast no shadows, as in a
G-buffer relight), 256 samples at the pixel centres (the exporter's
0.01-pixel box filter, so edges alias as vkshade's do), written with the
Standard view transform: clipped to [0, 1] and sRGB-encoded, as
`vkshade render ... --tonemap clamp` writes its preview.
"""

import sys

import bpy

out = sys.argv[sys.argv.index("--") + 1] if "--" in sys.argv else "cycles.png"
scene = bpy.context.scene
scene.render.engine = "CYCLES"
cycles = scene.cycles
cycles.samples = 256
cycles.use_adaptive_sampling = False
cycles.use_denoising = False
cycles.pixel_filter_type = "BOX"
cycles.filter_width = 0.01
cycles.max_bounces = 0
cycles.light_sampling_threshold = 0.0
scene.view_settings.view_transform = "Standard"
scene.view_settings.look = "None"
scene.view_settings.exposure = 0.0
scene.view_settings.gamma = 1.0
scene.render.image_settings.file_format = "PNG"
scene.render.image_settings.color_mode = "RGB"
scene.render.filepath = bpy.path.abspath(out)
bpy.ops.render.render(write_still=True)
