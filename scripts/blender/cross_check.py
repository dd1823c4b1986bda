"""Scenes for checking vkshade_export.py against Cycles, built in code.

tests/blender.rs runs this in Blender to make the .blend files it exports,
and the Cycles renders it compares vkshade with:

    blender -b --factory-startup -P scripts/blender/cross_check.py -- \\
            OUT_DIR SCENE [--references] [--seed N] [--resolution WxH]

SCENE is one of:

  lights       a floor, two spheres and a box (Diffuse BSDF materials)
               under three point lights, a sun and two spot lights (blend
               0 and 0.5), all of radius 0 and without shadows
  animated     the same objects; the camera and one point light keyed
               over frames 1-24 (the camera through a Track To constraint)
  unsupported  a point light, plus an area light, a light with a node
               tree and an emissive material: one warning each
  orthographic the geometry seen by an orthographic camera
  panoramic    a panoramic camera, which the exporter refuses
  materials    the lights of `lights` (a wide spot for the soft one) on Principled
               BSDFs (dielectric, tinted, metallic), Glossy BSDFs (alone
               and mixed with a Diffuse BSDF) and the Diffuse box, all GGX,
               roughness 0.25 to 0.6; OUT_DIR/materials.json gives each
               material's kind
  lobes        a point light on what the model approximates: Multiscatter
               GGX, sheen, clearcoat, textured roughness and base colour
               (of a metal), a Beckmann Glossy BSDF: one warning each
  addon        the `lights` scene exported by the add-on's operator, which
               writes OUT_DIR/addon.json: its menu entry, its result, and
               the settings it failed to restore

It saves OUT_DIR/SCENE.blend (and, for `animated`, OUT_DIR/animation.json:
the camera's and the keyed light's place and power at each frame, as
Blender evaluates them). With --references it also renders, for each
light alone (the others hidden), Cycles' DiffDir, DiffCol, GlossDir and
GlossCol passes with the exporter's exact-pass settings (and Light
Threshold 0), into OUT_DIR/reference_<light>.exr, and lists them in
OUT_DIR/references.json with each light's place. One light at a time,
because Cycles picks one light per path vertex: with one light and no
shadows, radius 0 and one sample, Cycles' direct diffuse and glossy light
are deterministic for Diffuse and GGX lobes (--seed shows how little they
move; Multiscatter GGX is a random walk, which is why no scene uses it).
"""

import json
import math
import os
import sys

import bpy
from mathutils import Vector

sys.dont_write_bytecode = True  # no __pycache__ in the repository
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import vkshade_export  # noqa: E402  (beside this file)


def clear():
    """An empty scene: no objects, materials, lights or world."""
    for collection in (bpy.data.objects, bpy.data.meshes, bpy.data.materials,
                       bpy.data.lights, bpy.data.cameras, bpy.data.worlds):
        for block in list(collection):
            collection.remove(block)
    scene = bpy.context.scene
    scene.world = None
    return scene


def diffuse_material(name, colour):
    """A Diffuse BSDF of roughness 0: exactly the model's Lambert term."""
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    nodes = mat.node_tree.nodes
    nodes.clear()
    bsdf = nodes.new("ShaderNodeBsdfDiffuse")
    bsdf.inputs["Color"].default_value = (*colour, 1.0)
    bsdf.inputs["Roughness"].default_value = 0.0
    out = nodes.new("ShaderNodeOutputMaterial")
    mat.node_tree.links.new(bsdf.outputs["BSDF"], out.inputs["Surface"])
    return mat


def principled_material(name, colour, roughness, metallic=0.0, specular=0.5, tint=0.0,
                        distribution="GGX"):
    """A Principled BSDF of Blender 3.4's defaults but for these (GGX, the
    3.4 default: single scattering, deterministic per sample)."""
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    bsdf = mat.node_tree.nodes["Principled BSDF"]
    bsdf.distribution = distribution
    bsdf.inputs["Base Color"].default_value = (*colour, 1.0)
    bsdf.inputs["Roughness"].default_value = roughness
    bsdf.inputs["Metallic"].default_value = metallic
    bsdf.inputs["Specular"].default_value = specular
    bsdf.inputs["Specular Tint"].default_value = tint
    return mat


def glossy_material(name, colour, roughness, mix=0.5, diffuse=(0.5, 0.5, 0.5)):
    """A Glossy BSDF (GGX) of `colour`, mixed `mix` to 1 - `mix` with a
    Diffuse BSDF of `diffuse` (mix 1: the Glossy BSDF alone)."""
    mat = diffuse_material(name, diffuse)
    nodes, links = mat.node_tree.nodes, mat.node_tree.links
    diffuse = next(n for n in nodes if n.bl_idname == "ShaderNodeBsdfDiffuse")
    out = next(n for n in nodes if n.bl_idname == "ShaderNodeOutputMaterial")
    glossy = nodes.new("ShaderNodeBsdfGlossy")
    glossy.distribution = "GGX"
    glossy.inputs["Color"].default_value = (*colour, 1.0)
    glossy.inputs["Roughness"].default_value = roughness
    if mix >= 1.0:
        nodes.remove(diffuse)
        links.new(glossy.outputs["BSDF"], out.inputs["Surface"])
        return mat
    node = nodes.new("ShaderNodeMixShader")
    node.inputs["Fac"].default_value = mix
    links.new(diffuse.outputs["BSDF"], node.inputs[1])
    links.new(glossy.outputs["BSDF"], node.inputs[2])
    links.new(node.outputs["Shader"], out.inputs["Surface"])
    return mat


# The `materials` scene: each object's material, and its kind in the
# test's table (tests/blender.rs reads MATERIALS.json that lists them).
MATERIALS = {
    "Floor": ("dielectric", lambda n, c: principled_material(n, c, 0.5)),
    "BigSphere": ("tinted", lambda n, c: principled_material(n, c, 0.3, specular=0.8, tint=0.7)),
    "SmallSphere": ("metallic", lambda n, c: principled_material(n, (0.95, 0.7, 0.3), 0.35, metallic=1.0)),
    "HalfMetal": ("metallic", lambda n, c: principled_material(
        n, c, 0.6, metallic=0.5, specular=0.3, tint=0.3)),
    "Chrome": ("glossy", lambda n, c: glossy_material(n, (0.9, 0.85, 0.8), 0.25, mix=1.0)),
    "Satin": ("glossy", lambda n, c: glossy_material(n, (0.8, 0.9, 1.0), 0.45, mix=0.4, diffuse=c)),
    "Box": ("diffuse", diffuse_material),
}


def add(obj, material):
    obj.data.materials.append(material)
    return obj


def geometry(material=diffuse_material, more=()):
    """The floor, two spheres and a box, each with its own material:
    `material(name, colour)`, a Diffuse BSDF unless told otherwise; and
    the spheres `more` lists, (name, location, radius, colour)."""
    bpy.ops.mesh.primitive_plane_add(size=8.0, location=(0.0, 0.0, 0.0))
    add(bpy.context.object, material("Floor", (0.75, 0.75, 0.72))).name = "Floor"
    for name, location, radius, colour in (
        ("BigSphere", (-1.1, 0.3, 1.0), 1.0, (0.85, 0.25, 0.15)),
        ("SmallSphere", (1.4, 1.3, 0.6), 0.6, (0.2, 0.45, 0.85)),
        *more,
    ):
        bpy.ops.mesh.primitive_uv_sphere_add(segments=96, ring_count=48, radius=radius, location=location)
        sphere = bpy.context.object
        sphere.name = name
        sphere.data.polygons.foreach_set("use_smooth", [True] * len(sphere.data.polygons))
        add(sphere, material(name, colour))
    bpy.ops.mesh.primitive_cube_add(size=1.2, location=(1.3, -1.4, 0.6), rotation=(0.0, 0.0, 0.5))
    add(bpy.context.object, material("Box", (0.35, 0.7, 0.3))).name = "Box"


def look_at(obj, target):
    direction = Vector(target) - obj.location
    obj.rotation_euler = direction.to_track_quat("-Z", "Y").to_euler()


def camera(scene, location=(6.5, -6.0, 4.6), target=(0.0, 0.0, 0.7), kind="PERSP"):
    data = bpy.data.cameras.new("Camera")
    data.type = kind
    data.lens = 40.0
    obj = bpy.data.objects.new("Camera", data)
    scene.collection.objects.link(obj)
    obj.location = location
    look_at(obj, target)
    scene.camera = obj
    return obj


def light(scene, name, kind, location, energy, colour, target=(0.0, 0.0, 0.0), **settings):
    """A light without shadows and of radius 0, aimed at `target`."""
    data = bpy.data.lights.new(name, kind)
    data.energy = energy
    data.color = colour
    data.cycles.cast_shadow = False  # what Cycles 3.4 reads
    data.use_shadow = False  # and EEVEE
    if kind in ("POINT", "SPOT"):
        data.shadow_soft_size = 0.0
    if kind == "SUN":
        data.angle = 0.0
    for key, value in settings.items():
        setattr(data, key, value)
    obj = bpy.data.objects.new(name, data)
    scene.collection.objects.link(obj)
    obj.location = location
    look_at(obj, target)
    return obj


def render_settings(scene, resolution):
    scene.render.engine = "CYCLES"
    scene.render.resolution_x, scene.render.resolution_y = resolution
    scene.render.resolution_percentage = 100
    scene.frame_start, scene.frame_end = 1, 24
    scene.frame_set(1)


def lights_of_the_cross_check(scene):
    light(scene, "Key", "POINT", (-3.0, -2.5, 4.0), 900.0, (1.0, 0.9, 0.8))
    light(scene, "Fill", "POINT", (3.5, 1.5, 2.5), 350.0, (0.6, 0.75, 1.0))
    light(scene, "Low", "POINT", (0.4, -3.2, 1.2), 120.0, (1.0, 1.0, 1.0))
    light(scene, "Sun", "SUN", (0.0, 0.0, 10.0), 2.5, (1.0, 0.97, 0.9), target=(-2.0, 3.0, 0.0))
    light(scene, "SpotHard", "SPOT", (-2.5, 2.0, 4.5), 1500.0, (1.0, 0.85, 0.6),
          target=(-1.0, 0.5, 0.0), spot_size=math.radians(50.0), spot_blend=0.0)
    light(scene, "SpotSoft", "SPOT", (2.5, -1.0, 4.0), 1500.0, (0.7, 0.9, 1.0),
          target=(1.2, -0.5, 0.0), spot_size=math.radians(60.0), spot_blend=0.5)


def build_lights(scene):
    geometry()
    camera(scene)
    lights_of_the_cross_check(scene)


def build_materials(scene, out_dir):
    """The lights of `lights`, a wide spot for the soft one, on Principled BSDFs (a
    dielectric, a tinted one, a metal and a half metal), a Glossy BSDF
    alone and one mixed with a Diffuse BSDF, and the Diffuse box, all GGX
    (roughness 0.25 to 0.6); OUT_DIR/materials.json gives each one's kind."""
    more = (
        ("HalfMetal", (2.3, -0.3, 0.5), 0.5, (0.3, 0.6, 0.9)),
        ("Chrome", (-0.4, -2.5, 0.45), 0.45, (0.9, 0.85, 0.8)),
        ("Satin", (-2.0, -1.8, 0.55), 0.55, (0.7, 0.3, 0.55)),
    )
    geometry(lambda name, colour: MATERIALS[name][1](name, colour), more)
    camera(scene)
    lights_of_the_cross_check(scene)
    # The soft spot is an approximation (docs/blender.md#spot-lights): a
    # wide hard one instead, on every object.
    bpy.data.objects.remove(scene.objects["SpotSoft"])
    light(scene, "SpotWide", "SPOT", (0.8, -0.8, 6.0), 2500.0, (1.0, 0.95, 0.9),
          target=(0.2, -0.2, 0.0), spot_size=math.radians(80.0), spot_blend=0.0)
    with open(os.path.join(out_dir, "materials.json"), "w", encoding="utf-8") as f:
        json.dump({name: kind for name, (kind, _) in MATERIALS.items()}, f, indent=1)


def build_lobes(scene):
    """What the model leaves out or approximates, one material each: a
    Principled BSDF with Multiscatter GGX, one with sheen, one with
    clearcoat, one whose Roughness a texture feeds, one whose Base Color
    a texture feeds (metallic, so its specular colour needs it), a Glossy
    BSDF of Beckmann's distribution; and a point light."""
    geometry()
    camera(scene)
    light(scene, "Plain", "POINT", (-3.0, -2.5, 4.0), 900.0, (1.0, 0.9, 0.8))
    for name, setup in (
        ("Multiscatter", lambda b, t: setattr(b, "distribution", "MULTI_GGX")),
        ("Sheen", lambda b, t: b.inputs["Sheen"].__setattr__("default_value", 0.5)),
        ("Clearcoat", lambda b, t: b.inputs["Clearcoat"].__setattr__("default_value", 0.4)),
        ("RoughTexture", lambda b, t: t.links.new(t.nodes.new("ShaderNodeTexNoise").outputs["Fac"],
                                                 b.inputs["Roughness"])),
        ("MetalTexture", lambda b, t: (b.inputs["Metallic"].__setattr__("default_value", 0.8),
                                       t.links.new(t.nodes.new("ShaderNodeTexChecker").outputs["Color"],
                                                   b.inputs["Base Color"]))),
    ):
        mat = principled_material(name, (0.6, 0.5, 0.4), 0.4)
        setup(mat.node_tree.nodes["Principled BSDF"], mat.node_tree)
        bpy.ops.mesh.primitive_uv_sphere_add(radius=0.3, location=(len(bpy.data.materials) * 0.7 - 4.0, -2.5, 0.3))
        add(bpy.context.object, mat).name = name
    beckmann = glossy_material("Beckmann", (0.9, 0.9, 0.9), 0.3)
    next(n for n in beckmann.node_tree.nodes if n.bl_idname == "ShaderNodeBsdfGlossy").distribution = "BECKMANN"
    bpy.ops.mesh.primitive_uv_sphere_add(radius=0.3, location=(3.2, -2.5, 0.3))
    add(bpy.context.object, beckmann).name = "Beckmann"


def build_animated(scene):
    geometry()
    cam = camera(scene)
    # The camera moves on keys and aims through a constraint at an empty,
    # so the export must evaluate both per frame.
    target = bpy.data.objects.new("Target", None)
    scene.collection.objects.link(target)
    target.location = (0.0, 0.0, 0.7)
    track = cam.constraints.new("TRACK_TO")
    track.target = target
    track.track_axis, track.up_axis = "TRACK_NEGATIVE_Z", "UP_Y"
    cam.location = (6.5, -6.0, 4.6)
    cam.keyframe_insert("location", frame=1)
    cam.location = (-5.0, -7.0, 3.0)
    cam.keyframe_insert("location", frame=24)
    moving = light(scene, "Moving", "POINT", (-3.0, -2.5, 4.0), 900.0, (1.0, 0.9, 0.8))
    moving.keyframe_insert("location", frame=1)
    moving.data.keyframe_insert("energy", frame=1)
    moving.location = (3.0, 2.0, 1.5)
    moving.data.energy = 300.0
    moving.keyframe_insert("location", frame=24)
    moving.data.keyframe_insert("energy", frame=24)
    light(scene, "Sun", "SUN", (0.0, 0.0, 10.0), 2.5, (1.0, 0.97, 0.9), target=(-2.0, 3.0, 0.0))


def build_unsupported(scene):
    geometry()
    camera(scene)
    light(scene, "Plain", "POINT", (-3.0, -2.5, 4.0), 900.0, (1.0, 0.9, 0.8))
    light(scene, "Panel", "AREA", (2.0, 2.0, 3.0), 400.0, (1.0, 1.0, 1.0), size=1.5)
    noded = light(scene, "Noded", "POINT", (3.5, -1.5, 2.5), 350.0, (1.0, 1.0, 1.0))
    noded.data.use_nodes = True
    tree = noded.data.node_tree
    emission = next(n for n in tree.nodes if n.bl_idname == "ShaderNodeEmission")
    blackbody = tree.nodes.new("ShaderNodeBlackbody")
    tree.links.new(blackbody.outputs["Color"], emission.inputs["Color"])
    glow = bpy.data.materials["SmallSphere"]
    nodes = glow.node_tree.nodes
    emit = nodes.new("ShaderNodeEmission")
    emit.inputs["Strength"].default_value = 3.0
    add_shader = nodes.new("ShaderNodeAddShader")
    out = next(n for n in nodes if n.bl_idname == "ShaderNodeOutputMaterial")
    diffuse = next(n for n in nodes if n.bl_idname == "ShaderNodeBsdfDiffuse")
    glow.node_tree.links.new(diffuse.outputs["BSDF"], add_shader.inputs[0])
    glow.node_tree.links.new(emit.outputs["Emission"], add_shader.inputs[1])
    glow.node_tree.links.new(add_shader.outputs["Shader"], out.inputs["Surface"])


def build_orthographic(scene):
    geometry()
    camera(scene, kind="ORTHO")
    light(scene, "Plain", "POINT", (-3.0, -2.5, 4.0), 900.0, (1.0, 0.9, 0.8))


def build_panoramic(scene):
    geometry()
    cam = camera(scene, kind="PANO")
    cam.data.cycles.panorama_type = "EQUIRECTANGULAR"
    light(scene, "Plain", "POINT", (-3.0, -2.5, 4.0), 900.0, (1.0, 0.9, 0.8))


def check_addon(scene, out_dir):
    """Registers the exporter as an add-on, runs its operator as the
    Render menu entry would, and records in OUT_DIR/addon.json whether the
    menu has the entry, what the operator returned, and which of the
    settings the export changes for its passes it left changed."""
    vkshade_export.register()
    try:
        entries = bpy.types.TOPBAR_MT_render._dyn_ui_initialize()
        watched = [
            (scene.render, "engine"), (scene.cycles, "samples"), (scene.cycles, "filter_width"),
            (scene.cycles, "pixel_filter_type"), (scene.render, "filepath"), (scene, "world"),
            (scene.render.image_settings, "file_format"), (scene.view_layers[0], "use_pass_position"),
        ] + [(o, "visible_diffuse") for o in scene.objects if o.type == "LIGHT"]
        before = [repr(getattr(owner, attr)) for owner, attr in watched]
        result = bpy.ops.render.vkshade_export(directory=os.path.join(out_dir, "addon"), frames="CURRENT")
        after = [repr(getattr(owner, attr)) for owner, attr in watched]
        changed = [f"{owner!r}.{attr}" for (owner, attr), b, a in zip(watched, before, after) if b != a]
        record = {
            "menu_entry": vkshade_export.menu_entry in entries,
            "result": sorted(result),
            "changed": changed,
        }
    finally:
        vkshade_export.unregister()
    with open(os.path.join(out_dir, "addon.json"), "w", encoding="utf-8") as f:
        json.dump(record, f, indent=1)


def build_addon(scene):
    build_lights(scene)
    # A world and settings of the user's own, which the export must keep.
    scene.world = bpy.data.worlds.new("World")
    scene.world.use_nodes = False
    scene.world.color = (0.02, 0.03, 0.05)
    scene.cycles.samples = 64


BUILDERS = {
    "lights": build_lights,
    "materials": build_materials,
    "lobes": build_lobes,
    "animated": build_animated,
    "unsupported": build_unsupported,
    "orthographic": build_orthographic,
    "panoramic": build_panoramic,
    "addon": build_addon,
}


def light_place(obj):
    """Where a light is, and a spot's cone, as the test matches them."""
    if obj.data.type == "SUN":
        return {"direction": list(vkshade_export.axis(obj.matrix_world))}
    place = {"position": list(obj.matrix_world.translation)}
    if obj.data.type == "SPOT":
        place.update(spot_size=math.degrees(obj.data.spot_size), spot_blend=obj.data.spot_blend)
    return place


def record_animation(scene, out_dir):
    """The camera's and the moving light's place and power at every frame,
    as Blender evaluates them, for the test to check each exported frame."""
    frames = []
    for frame in range(scene.frame_start, scene.frame_end + 1):
        scene.frame_set(frame)
        moving = scene.objects["Moving"]
        frames.append({
            "frame": frame,
            "camera": list(scene.camera.matrix_world.translation),
            "light": list(moving.matrix_world.translation),
            "energy": moving.data.energy,
        })
    scene.frame_set(scene.frame_start)
    with open(os.path.join(out_dir, "animation.json"), "w", encoding="utf-8") as f:
        json.dump(frames, f, indent=1)


def render_references(scene, out_dir, seed):
    """One Cycles render of DiffDir, DiffCol, GlossDir and GlossCol per
    light, the others hidden."""
    view_layer = scene.view_layers[0]
    overrides = vkshade_export.Overrides()
    report = vkshade_export.Report(emit=lambda kind, text: None)
    vkshade_export.exact_pass_settings(scene, view_layer, overrides, report)
    view_layer.use_pass_diffuse_direct = True
    view_layer.use_pass_glossy_direct = True
    # Cycles otherwise drops light samples below 1% at random (and scales
    # the kept ones up): noise, where the rest is deterministic.
    scene.cycles.light_sampling_threshold = 0.0
    scene.cycles.seed = seed
    lights = sorted((o for o in scene.objects if o.type == "LIGHT"), key=lambda o: o.name)
    listed = []
    for chosen in lights:
        for obj in lights:
            obj.hide_render = obj is not chosen
        path = os.path.join(out_dir, f"reference_{chosen.name}.exr")
        vkshade_export.render_passes(scene, view_layer, path)
        listed.append({"name": chosen.name, "type": chosen.data.type.lower(),
                       "exr": os.path.basename(path), **light_place(chosen)})
    for obj in lights:
        obj.hide_render = False
    overrides.restore()
    with open(os.path.join(out_dir, "references.json"), "w", encoding="utf-8") as f:
        json.dump({"seed": seed, "layer": view_layer.name, "lights": listed}, f, indent=1)


def main(argv):
    if len(argv) < 2 or argv[1] not in BUILDERS:
        print(f"usage: ... -- OUT_DIR {{{','.join(BUILDERS)}}} [--references] [--seed N] [--resolution WxH]",
              file=sys.stderr)
        return 2
    out_dir, name = argv[0], argv[1]
    rest = argv[2:]
    seed = int(rest[rest.index("--seed") + 1]) if "--seed" in rest else 0
    resolution = (160, 120)
    if "--resolution" in rest:
        w, h = rest[rest.index("--resolution") + 1].split("x")
        resolution = (int(w), int(h))
    os.makedirs(out_dir, exist_ok=True)
    scene = clear()
    render_settings(scene, resolution)
    if name == "materials":
        build_materials(scene, out_dir)
    else:
        BUILDERS[name](scene)
    bpy.ops.wm.save_as_mainfile(filepath=os.path.join(os.path.abspath(out_dir), f"{name}.blend"))
    if name == "animated":
        record_animation(scene, out_dir)
    if name == "addon":
        check_addon(scene, out_dir)
    if "--references" in rest:
        render_references(scene, out_dir, seed)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []))
