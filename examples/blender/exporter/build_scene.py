"""Builds the exporter's example .blend: a small still life for relighting.

    blender -b --factory-startup -P examples/blender/exporter/build_scene.py -- example.blend
    blender -b example.blend -P scripts/blender/vkshade_export.py -- examples/blender/exporter
    vkshade render examples/blender/exporter/scene.json -o relit.exr --preview relit.png

A checkered floor (a Principled BSDF whose Base Color is a Checker
texture, so the DiffCol pass carries the pattern), Suzanne on a
Principled BSDF, a sphere that mixes a Diffuse and a Glossy BSDF, and a
box with a Diffuse BSDF, under two point lights, a sun and a spot with a
blend. Lights have radius 0 and no shadows, so Cycles' own render of them
(docs/blender.md) is what vkshade's relight approximates. The world is
left out: vkshade would relight it as an ambient term, with a warning.
"""

import math
import sys

import bpy
from mathutils import Vector

out = sys.argv[sys.argv.index("--") + 1] if "--" in sys.argv else "example.blend"

for collection in (bpy.data.objects, bpy.data.meshes, bpy.data.materials,
                   bpy.data.lights, bpy.data.cameras, bpy.data.worlds):
    for block in list(collection):
        collection.remove(block)
scene = bpy.context.scene
scene.world = None
scene.render.engine = "CYCLES"
scene.render.resolution_x, scene.render.resolution_y = 320, 180
scene.render.resolution_percentage = 100


def principled(name, colour, roughness):
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    bsdf = mat.node_tree.nodes["Principled BSDF"]
    bsdf.inputs["Base Color"].default_value = (*colour, 1.0)
    bsdf.inputs["Roughness"].default_value = roughness
    return mat, bsdf


def diffuse(name, colour):
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    nodes = mat.node_tree.nodes
    nodes.remove(nodes["Principled BSDF"])
    bsdf = nodes.new("ShaderNodeBsdfDiffuse")
    bsdf.inputs["Color"].default_value = (*colour, 1.0)
    mat.node_tree.links.new(bsdf.outputs["BSDF"], nodes["Material Output"].inputs["Surface"])
    return mat, bsdf


def look_at(obj, target):
    obj.rotation_euler = (Vector(target) - obj.location).to_track_quat("-Z", "Y").to_euler()


# A checkered floor: the texture reaches vkshade through the DiffCol pass.
bpy.ops.mesh.primitive_plane_add(size=12.0)
floor = bpy.context.object
floor.name = "Floor"
mat, bsdf = principled("Floor", (0.6, 0.6, 0.6), 0.6)
checker = mat.node_tree.nodes.new("ShaderNodeTexChecker")
checker.inputs["Color1"].default_value = (0.75, 0.72, 0.66, 1.0)
checker.inputs["Color2"].default_value = (0.22, 0.22, 0.24, 1.0)
checker.inputs["Scale"].default_value = 12.0
mat.node_tree.links.new(checker.outputs["Color"], bsdf.inputs["Base Color"])
floor.data.materials.append(mat)

bpy.ops.mesh.primitive_monkey_add(
    size=1.6, location=(0.0, 0.0, 0.95), rotation=(math.radians(-20), 0.0, math.radians(-25))
)
monkey = bpy.context.object
monkey.name = "Suzanne"
monkey.modifiers.new("Subdivision", "SUBSURF").levels = 2
monkey.data.polygons.foreach_set("use_smooth", [True] * len(monkey.data.polygons))
monkey.data.materials.append(principled("Suzanne", (0.8, 0.32, 0.12), 0.35)[0])

bpy.ops.mesh.primitive_uv_sphere_add(segments=64, ring_count=32, radius=0.7, location=(-2.1, 0.9, 0.7))
sphere = bpy.context.object
sphere.name = "Sphere"
sphere.data.polygons.foreach_set("use_smooth", [True] * len(sphere.data.polygons))
mat, base = diffuse("Sphere", (0.12, 0.3, 0.75))
glossy = mat.node_tree.nodes.new("ShaderNodeBsdfGlossy")
glossy.inputs["Roughness"].default_value = 0.25
mix = mat.node_tree.nodes.new("ShaderNodeMixShader")
mix.inputs["Fac"].default_value = 0.3
links = mat.node_tree.links
links.new(base.outputs["BSDF"], mix.inputs[1])
links.new(glossy.outputs["BSDF"], mix.inputs[2])
links.new(mix.outputs["Shader"], mat.node_tree.nodes["Material Output"].inputs["Surface"])
sphere.data.materials.append(mat)

bpy.ops.mesh.primitive_cube_add(size=1.0, location=(2.0, 1.2, 0.5), rotation=(0.0, 0.0, 0.6))
box = bpy.context.object
box.name = "Box"
box.data.materials.append(diffuse("Box", (0.3, 0.62, 0.28))[0])

camera = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
scene.collection.objects.link(camera)
camera.data.lens = 38.0
camera.location = (0.6, -7.2, 3.1)
look_at(camera, (0.0, 0.3, 0.7))
scene.camera = camera


def light(name, kind, location, energy, colour, target=(0.0, 0.0, 0.0), **settings):
    data = bpy.data.lights.new(name, kind)
    data.energy, data.color = energy, colour
    data.cycles.cast_shadow = False  # what Cycles 3.4 reads
    data.use_shadow = False  # and EEVEE
    if kind == "SUN":
        data.angle = 0.0
    else:
        data.shadow_soft_size = 0.0
    for key, value in settings.items():
        setattr(data, key, value)
    obj = bpy.data.objects.new(name, data)
    scene.collection.objects.link(obj)
    obj.location = location
    look_at(obj, target)


light("Key", "POINT", (-3.0, -3.5, 3.5), 700.0, (1.0, 0.86, 0.7))
light("Rim", "POINT", (2.8, 2.5, 2.2), 300.0, (0.55, 0.7, 1.0))
light("Sun", "SUN", (0.0, 0.0, 10.0), 0.6, (0.9, 0.95, 1.0), target=(1.0, 3.0, 0.0))
light("Spot", "SPOT", (0.5, -1.5, 5.0), 1200.0, (1.0, 0.95, 0.85), target=(0.0, 0.2, 0.0),
      spot_size=math.radians(55.0), spot_blend=0.3)

bpy.ops.wm.save_as_mainfile(filepath=bpy.path.abspath(out))
