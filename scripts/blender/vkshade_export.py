"""Export a Blender scene for relighting with vkshade.

vkshade shades G-buffers, and Blender can render one exactly. This script
writes what `vkshade render` (one frame) or `vkshade batch` (an animation)
needs to relight a .blend: its camera, lights and materials in vkshade's
scene format, and the G-buffer passes (Position, Normal, IndexMA, DiffCol,
GlossCol) rendered by Cycles with one sample at each pixel's centre, so
that every pixel holds exactly one surface point.

Blender's light units are converted so that vkshade's diffuse term equals
Cycles' direct diffuse light (DiffDir x DiffCol) for unshadowed lights of
radius 0: a point or spot light of power P watts relights with intensity
P / (4 pi^2) and inverse-square falloff, a sun of strength S W/m^2 with
intensity S / pi; the scene's GGX specular term then equals Cycles'
direct glossy light (GlossDir x GlossCol) too. Materials become the
model's Lambert or Principled diffuse and GGX specular lobes with Cycles
3.4's parameters. docs/blender.md derives each factor from Cycles' source
(Blender 3.0 to 3.4), states what is approximated (spot blend, area
lights, light node trees, Multiscatter GGX, sheen, clearcoat, the world)
and how far, and gives the cross-check against Cycles (tests/blender.rs).

From the command line:

    blender -b SCENE.blend -P scripts/blender/vkshade_export.py -- OUT_DIR
            [--frames A-B | --frame N] [--no-render] [--spot-steps K]

    vkshade render OUT_DIR/scene.json -o relit.exr     # one frame
    vkshade batch OUT_DIR/frames.json                  # with --frames A-B

As an add-on: Edit > Preferences > Add-ons > Install... this file, enable
"vkshade exporter", then Render > Export for vkshade.

Bad input (no OUT_DIR, a bad frame range, a panoramic camera) is one
`error:` line on stderr and exit status 2, never a traceback; whatever
the export approximates is one `warning:` line per item on stdout.
"""

import json
import math
import os
import re
import struct
import sys
import time

import bpy

bl_info = {
    "name": "vkshade exporter",
    "author": "vkshade contributors",
    "version": (1, 0, 0),
    "blender": (3, 0, 0),
    "location": "Render > Export for vkshade",
    "description": "Write a vkshade scene, its G-buffer passes and a batch manifest",
    "doc_url": "https://github.com/vkshade/vkshade/blob/main/docs/blender.md",
    "category": "Render",
}

PROG = "vkshade_export"
USAGE = (
    "blender -b SCENE.blend -P vkshade_export.py -- OUT_DIR "
    "[--frames A-B | --frame N] [--no-render] [--spot-steps K]"
)

# Cycles 3.4 (kernel/light/light.h) gives a point or spot light of power P
# (radius 0) the radiant intensity P / (4 pi) W/sr, and a Diffuse BSDF
# reflects albedo x cos / pi of the irradiance (closure/bsdf_diffuse.h).
# vkshade's diffuse term is ndotl x colour x albedo / d^2 (inverse-square
# falloff), so the colour is P / (4 pi^2) per watt:
POINT_FACTOR = 1.0 / (4.0 * math.pi * math.pi)
# A sun of strength S gives the irradiance S W/m^2 (its eval_fac / pdf is 1):
SUN_FACTOR = 1.0 / math.pi
# An area light of power P has the radiance P / (4 A), so far from it its
# intensity is P cos(theta) / 4 W/sr: a half-space spot of exponent 1.
AREA_FACTOR = 1.0 / (4.0 * math.pi)

# Cycles' surface for objects without a material: a Diffuse BSDF of 0.8.
DEFAULT_DIFFUSE = (0.8, 0.8, 0.8)

# The view layer passes vkshade reads (docs/scene-format.md, Blender layout).
PASSES = ("position", "normal", "material_index", "diffuse_color", "glossy_color")

# The Blender versions whose Cycles the light units are derived from
# (3.5 changed the spot light's profile, 4.0 point lights and the BSDFs).
VERIFIED = ((3, 0, 0), (3, 5, 0))


class ExportError(Exception):
    """A problem with the input, reported as one line, without a traceback."""


# --------------------------------------------------------------------------
# Command line


def parse_frames(text):
    """`A-B` or `A` (frames may be negative: `-5--1`) -> (A, B), A <= B."""
    m = re.fullmatch(r"\s*(-?\d+)\s*(?:-\s*(-?\d+)\s*)?", text or "")
    if not m:
        raise ExportError(f"--frames: expected A-B or A (whole frame numbers), got {text!r}")
    first = int(m.group(1))
    last = int(m.group(2)) if m.group(2) is not None else first
    if last < first:
        raise ExportError(f"--frames: the range {text!r} ends before it starts")
    return first, last


def parse_whole(name, text, low, high):
    if not re.fullmatch(r"\s*-?\d+\s*", text) or not low <= int(text) <= high:
        raise ExportError(f"{name}: expected a whole number from {low} to {high}, got {text!r}")
    return int(text)


def parse_args(argv):
    """The arguments after Blender's `--`, as a dict; ExportError if wrong."""
    options = {"out_dir": None, "frames": None, "frame": None, "render": True, "spot_steps": 8}
    valued = ("--frames", "--frame", "--spot-steps")
    args = list(argv)
    while args:
        arg = args.pop(0)
        name, eq, value = arg.partition("=")
        if arg in ("-h", "--help"):
            options["help"] = True
            return options
        if arg == "--no-render":
            options["render"] = False
        elif name in valued:
            if not eq:
                if not args:
                    raise ExportError(f"{name} needs a value")
                value = args.pop(0)
            if name == "--frames":
                options["frames"] = parse_frames(value)
            elif name == "--frame":
                options["frame"] = parse_whole("--frame", value, -(2**20), 2**20)
            else:
                options["spot_steps"] = parse_whole("--spot-steps", value, 1, 64)
        elif arg.startswith("-") and arg != "-":
            raise ExportError(f"unknown option {arg!r}; usage: {USAGE}")
        elif options["out_dir"] is None:
            options["out_dir"] = arg
        else:
            raise ExportError(f"one OUT_DIR only, got {options['out_dir']!r} and {arg!r}")
    if options["out_dir"] is None:
        raise ExportError(f"missing OUT_DIR; usage: {USAGE}")
    if options["frames"] is not None and options["frame"] is not None:
        raise ExportError("--frames and --frame exclude each other")
    return options


def script_args():
    """What follows `--` on Blender's command line."""
    return sys.argv[sys.argv.index("--") + 1 :] if "--" in sys.argv else []


# --------------------------------------------------------------------------
# Messages


class Report:
    """Collects what the export approximated, each message once however
    many frames repeat it: an animation warns once per item."""

    def __init__(self, emit=None):
        self.warnings = []
        self.notes = []
        self._seen = set()
        self._emit = emit or (lambda kind, text: print(f"{PROG}: {kind}: {text}", flush=True))

    def warn(self, text):
        """Something relit differently from Cycles, or not at all."""
        if text not in self._seen:
            self._seen.add(text)
            self.warnings.append(text)
            self._emit("warning", text)

    def note(self, text):
        """An approximation docs/blender.md bounds (a radius, a spot blend)."""
        if text not in self._seen:
            self._seen.add(text)
            self.notes.append(text)
            self._emit("note", text)


# --------------------------------------------------------------------------
# Numbers and files


def num(x):
    """A number as Blender holds it (f32): the shortest decimal that reads
    back as the same f32 (0.85, not 0.850000024), so the files stay
    readable and the GPU, which shades in f32, sees Blender's value."""
    x = float(x)
    if x == 0.0 or not math.isfinite(x):
        return 0.0  # no -0.0 in the files (and Blender holds no inf/NaN here)
    target = struct.pack("<f", x)
    for digits in range(1, 10):
        y = float(f"{x:.{digits}g}")
        if struct.pack("<f", y) == target:
            return y
    return float(f"{x:.9g}")


def vec(v):
    return [num(c) for c in v]


def fmt(v):
    """A value for a message: 3 significant digits."""
    if isinstance(v, (tuple, list)):
        return "(" + ", ".join(f"{x:.3g}" for x in v) + ")"
    return f"{v:.3g}"


def dumps_scene(scene):
    """The scene as JSON: a key a line, each material and light on its own."""
    lines = ["{"]
    items = list(scene.items())
    for i, (key, value) in enumerate(items):
        comma = "," if i + 1 < len(items) else ""
        if isinstance(value, list) and value and isinstance(value[0], dict):
            lines.append(f'  "{key}": [')
            for j, entry in enumerate(value):
                tail = "," if j + 1 < len(value) else ""
                lines.append(f"    {json.dumps(entry)}{tail}")
            lines.append(f"  ]{comma}")
        else:
            lines.append(f'  "{key}": {json.dumps(value)}{comma}')
    lines.append("}")
    return "\n".join(lines) + "\n"


def write_text(path, text):
    """Writes `text` to `path` atomically (a temporary name, then a rename),
    as vkshade writes its own outputs."""
    tmp = f"{path}.tmp{os.getpid()}"
    with open(tmp, "w", encoding="utf-8") as f:
        f.write(text)
    os.replace(tmp, path)


# --------------------------------------------------------------------------
# Node trees


def active_output(tree, node_type):
    """The tree's active output node of `node_type` for Cycles, if any."""
    outputs = [n for n in tree.nodes if n.bl_idname == node_type]
    for n in outputs:
        if getattr(n, "is_active_output", False) and getattr(n, "target", "ALL") in ("ALL", "CYCLES"):
            return n
    return outputs[0] if outputs else None


def follow(socket, groups=()):
    """Follows the links into `socket` through reroutes and node groups, to
    (the output socket that feeds it or None, the last input socket on the
    way, the stack of group nodes it lies in). A link from a group's input
    node continues from the group node's input; a muted link feeds nothing."""
    while socket.is_linked:
        link = socket.links[0]
        if link.is_muted or not link.is_valid:
            return None, socket, groups
        node, out = link.from_node, link.from_socket
        if node.bl_idname == "NodeReroute":
            socket = node.inputs[0]
        elif node.bl_idname == "NodeGroupInput" and groups:
            index = list(node.outputs).index(out)
            socket, groups = groups[-1].inputs[index], groups[:-1]
        elif node.bl_idname == "ShaderNodeGroup" and node.node_tree:
            inner = active_output(node.node_tree, "NodeGroupOutput")
            if inner is None:
                return None, socket, groups
            socket, groups = inner.inputs[list(node.outputs).index(out)], groups + (node,)
        else:
            return out, socket, groups
    return None, socket, groups


def plain(value):
    try:
        return tuple(float(v) for v in value)
    except TypeError:
        return float(value)


def input_value(node, name, groups=()):
    """An input's value, and whether it is exact: its own (or, through a
    group, its group node's) unlinked value; where another node feeds it
    (a texture, a math node), the value the socket shows, and False."""
    socket = node.inputs[name]
    out, end, _ = follow(socket, groups)
    value, own = plain(end.default_value), plain(socket.default_value)
    if isinstance(own, tuple) != isinstance(value, tuple):
        value = own  # through a group socket of another type
    return value, out is None


# --------------------------------------------------------------------------
# Materials


class Lobes:
    """A material reduced to the model's terms, each weighted by the mixes
    above it: the diffuse colour (what Cycles' DiffCol pass sums) and the
    diffuse lobes it comes from, the glossy lobes (what GlossCol sums, and
    each one's Fresnel and roughness), glossy closures the model has no
    lobe for but GlossCol counts (clearcoat), and messages."""

    def __init__(self):
        self.diffuse = [0.0, 0.0, 0.0]
        self.diffuse_parts = []  # (model, strength, roughness): "lambert" or "principled"
        self.gloss = []  # dicts: weight, colour (GlossCol), fresnel, f0, ior, roughness, strength
        self.unshaded_gloss = 0.0  # GlossCol of closures not relit (clearcoat)
        self.unshaded_diffuse = [0.0, 0.0, 0.0]  # DiffCol of closures not relit (sheen)
        self.principled = []  # (weight, the Principled BSDF's parameters), for the `principled` form
        self.others = 0  # shaders other than one Principled BSDF
        self.dropped = []  # phrases for the warnings
        self.inexact = []  # inputs fed by other nodes, not carried by the passes
        self.notes = []  # inputs fed by other nodes that the passes carry per pixel


def clamp01(x):
    return min(max(x, 0.0), 1.0)


# Cycles 3.4's GGX gives no light for alpha_x alpha_y <= 1e-7
# (bsdf_microfacet_ggx_eval): roughness below 0.0178, with alpha = r^2.
GGX_CUTOFF = 1e-7

# Principled BSDF's Multiscatter GGX falls back to single scatter at or
# below this roughness (svm/closure.h, Blender 3.4).
MULTISCATTER_FROM = 0.075


def principled_cspec0(base, metallic, specular, tint):
    """Cycles 3.4's specular colour at normal incidence of a Principled
    BSDF (svm/closure.h, bsdf_microfacet_ggx_fresnel_setup)."""
    lum = 0.3 * base[0] + 0.6 * base[1] + 0.1 * base[2]
    ctint = [x / lum for x in base] if lum > 0.0 else [1.0, 1.0, 1.0]
    return [
        clamp01(specular * 0.08 * ((1.0 - tint) + t * tint) * (1.0 - metallic) + b * metallic)
        for t, b in zip(ctint, base)
    ]


def principled_ior(specular):
    """The IOR Cycles 3.4 gives a Principled BSDF's specular lobe: its
    dielectric Fresnel at normal incidence is 0.08 x Specular."""
    return 2.0 / (1.0 - math.sqrt(0.08 * specular)) - 1.0


def walk_shader(socket, weight, lobes, groups=()):
    """Adds what the shader feeding `socket` contributes, times `weight`."""
    out, _, groups = follow(socket, groups)
    if out is None or weight <= 0.0:
        return
    node = out.node
    kind = node.bl_idname

    def linked(name):
        return node.inputs.get(name) is not None and not input_value(node, name, groups)[1]

    def value(name, why=None):
        """An input's value. Fed by other nodes, its own value is used:
        `why` says what that affects (by default, everything it does)."""
        if node.inputs.get(name) is None:  # another Blender's node (docs/blender.md#blender-versions)
            lobes.inexact.append(f"{node.name} has no input {name!r}; taken as 0")
            return 0.0
        v, exact = input_value(node, name, groups)
        if not exact:
            tail = f", {why}" if why else ""
            lobes.inexact.append(
                f"{node.name}'s {name} is fed by other nodes; its own value {fmt(v)} is used{tail}"
            )
        return v

    def colour(name, carried=None):
        """A colour input. Fed by a texture, the pass that carries it per
        pixel (`carried`: DiffCol, GlossCol) relights it exactly; the
        material's own value is only the fallback (`"colors": "ignore"`)."""
        if node.inputs.get(name) is None:
            lobes.inexact.append(f"{node.name} has no input {name!r}; taken as black")
            return (0.0, 0.0, 0.0)
        v, exact = input_value(node, name, groups)
        if not exact and carried:
            lobes.notes.append(
                f"{node.name}'s {name} is fed by other nodes: the {carried} pass carries it per "
                f"pixel (its own value {fmt(plain(v)[:3])} is the material's colour)"
            )
        return plain(v)[:3]

    def add_diffuse(c, w, model="lambert", roughness=0.0):
        lobes.diffuse = [d + w * x for d, x in zip(lobes.diffuse, c)]
        lobes.diffuse_parts.append((model, w * max(c), roughness))

    def add_gloss(w, c, roughness, fresnel="none", f0=(1.0, 1.0, 1.0), ior=1.5):
        strength = w * max(c) * (sum(f0) / 3.0 if fresnel == "principled" else 1.0)
        lobes.gloss.append({
            "weight": w, "colour": tuple(c), "fresnel": fresnel, "f0": tuple(f0), "ior": ior,
            "roughness": roughness, "strength": strength,
        })
        if w > 0.0 and (roughness * roughness) ** 2 <= GGX_CUTOFF:
            lobes.notes.append(
                f"its {node.bl_label} of roughness {roughness:.3g} reflects no light from lights "
                "of radius 0, in Cycles 3.4 (alpha^2 <= 1e-7, or Sharp) as in vkshade"
            )

    if kind != "ShaderNodeBsdfPrincipled" and kind not in ("ShaderNodeMixShader", "ShaderNodeAddShader"):
        lobes.others += 1
    if kind == "ShaderNodeMixShader":
        # The passes hold the mix per pixel (DiffCol and GlossCol sum the
        # closures' weights), so a Fac fed by a texture relights exactly.
        fac_value, fac_exact = input_value(node, "Fac", groups)
        fac = clamp01(fac_value)
        if not fac_exact:
            lobes.notes.append(
                f"{node.name}'s Fac is fed by other nodes: the DiffCol and GlossCol passes carry "
                f"the mix per pixel (its own value {fmt(fac)} weighs the material's colours)"
            )
        lobes.others += 1  # a mix is not the lone Principled BSDF the `principled` form is
        walk_shader(node.inputs[1], weight * (1.0 - fac), lobes, groups)
        walk_shader(node.inputs[2], weight * fac, lobes, groups)
    elif kind == "ShaderNodeAddShader":
        lobes.others += 1
        walk_shader(node.inputs[0], weight, lobes, groups)
        walk_shader(node.inputs[1], weight, lobes, groups)
    elif kind == "ShaderNodeBsdfDiffuse":
        add_diffuse(colour("Color", "DiffCol"), weight)
        if value("Roughness") > 0.0:
            lobes.dropped.append("its Diffuse BSDF's roughness (Oren-Nayar) is relit as Lambert")
    elif kind == "ShaderNodeBsdfPrincipled":
        spec_note = "for its specular colour (no pass holds it: Cycles 3.4's GlossCol is the closure's weight)"
        base = colour("Base Color", None)
        metallic = clamp01(value("Metallic", None if not linked("Metallic") else
                                 "for its specular colour (the DiffCol pass carries its diffuse "
                                 "weight per pixel)"))
        transmission = clamp01(value("Transmission"))
        specular = clamp01(value("Specular", spec_note))
        tint = clamp01(value("Specular Tint", spec_note))
        roughness = clamp01(value("Roughness"))
        if linked("Base Color"):
            if metallic > 0.0 or tint > 0.0:
                lobes.inexact.append(
                    f"{node.name}'s Base Color is fed by other nodes: the DiffCol pass carries it "
                    f"per pixel into the diffuse light, but the specular colour (metallic "
                    f"{metallic:.3g}, specular tint {tint:.3g}) uses its own value {fmt(base)}: "
                    "Cycles 3.4's GlossCol holds no colour of a Principled BSDF"
                )
            else:
                lobes.notes.append(
                    f"{node.name}'s Base Color is fed by other nodes: the DiffCol pass carries it "
                    f"per pixel (its own value {fmt(base)} is the material's colour)"
                )
        # Cycles 3.4 (svm/closure.h): the diffuse closure's weight (what
        # DiffCol sums), and the specular one's (what GlossCol sums), whose
        # Fresnel colour cspec0 lives inside the BSDF rather than in its weight.
        diffuse_weight = (1.0 - metallic) * (1.0 - transmission)
        if diffuse_weight > 1e-5:
            add_diffuse(base, weight * diffuse_weight, "principled", roughness)
        spec_weight = 1.0 - transmission * (1.0 - metallic)
        cspec0 = principled_cspec0(base, metallic, specular, tint)
        if spec_weight > 1e-5 and (specular > 1e-5 or metallic > 1e-5):
            add_gloss(weight * spec_weight, (1.0, 1.0, 1.0), roughness, "principled", cspec0,
                      principled_ior(specular))
        lobes.principled.append((weight, {
            "base_color": vec(base), "metallic": num(metallic), "specular": num(specular),
            "specular_tint": num(tint), "roughness": num(roughness),
        }))
        if node.distribution == "MULTI_GGX" and roughness > MULTISCATTER_FROM:
            lobes.dropped.append(multiscatter(roughness))
        if value("Anisotropic") > 0.0:
            lobes.dropped.append("its anisotropy is relit as isotropic")
        if value("Subsurface") > 0.0:
            lobes.dropped.append("its subsurface scattering is relit as diffuse light")
        sheen = max(value("Sheen"), 0.0)
        if sheen > 0.0 and diffuse_weight > 1e-5:
            # Cycles 3.4 adds a sheen closure of weight sheen x its tinted
            # colour x the diffuse weight to DiffCol; kd takes it out again
            # (exactly for a grey one, on average for a tinted one).
            sheen_tint = clamp01(value("Sheen Tint"))
            lum = 0.3 * base[0] + 0.6 * base[1] + 0.1 * base[2]
            ctint = [x / lum for x in base] if lum > 0.0 else [1.0, 1.0, 1.0]
            lobes.unshaded_diffuse = [
                u + weight * diffuse_weight * sheen * ((1.0 - sheen_tint) + sheen_tint * t)
                for u, t in zip(lobes.unshaded_diffuse, ctint)
            ]
            lobes.dropped.append(
                "its sheen is not shaded (the DiffCol pass includes its colour, which kd takes "
                "out again, on average over R, G and B)"
            )
        if value("Clearcoat") > 0.0:
            # Cycles 3.4 adds a clearcoat closure of weight 1 x the mix
            # weight to GlossCol; ks takes it out again (convert_material).
            lobes.unshaded_gloss += weight
            lobes.dropped.append(
                "its clearcoat (a second, GTR1 lobe in Cycles 3.4) is not shaded (the GlossCol "
                "pass includes its weight, which ks takes out again)"
            )
        if transmission * (1.0 - metallic) > 0.0:
            lobes.dropped.append("its transmission is not relit")
        if max(colour("Emission")) > 0.0 and value("Emission Strength") > 0.0:
            lobes.dropped.append("emission")
    elif kind in ("ShaderNodeBsdfGlossy", "ShaderNodeBsdfAnisotropic"):
        roughness = clamp01(value("Roughness"))
        distribution = node.distribution
        if distribution == "SHARP":
            roughness = 0.0  # a mirror: no light from lights of radius 0
        elif distribution == "MULTI_GGX" and roughness > 1e-4:
            lobes.dropped.append(multiscatter(roughness))
        elif distribution in ("BECKMANN", "ASHIKHMIN_SHIRLEY"):
            lobes.dropped.append(
                f"its {node.bl_label}'s {distribution.replace('_', '-').title()} distribution is "
                "relit as GGX of the same roughness"
            )
        add_gloss(weight, colour("Color", "GlossCol"), roughness)
        if kind == "ShaderNodeBsdfAnisotropic" and value("Anisotropy") != 0.0:
            lobes.dropped.append("its anisotropy is relit as isotropic")
    elif kind == "ShaderNodeEmission":
        if max(colour("Color")) > 0.0 and value("Strength") > 0.0:
            lobes.dropped.append("emission")
    else:
        # Glass, Refraction, Translucent, Transparent, Toon, Velvet, Hair,
        # Holdout, Subsurface Scattering, Specular, Background: no term of
        # the model. A colour shader stands in as a diffuse surface.
        label = node.bl_label or kind
        c = node.inputs.get("Color")
        if c is not None and c.type == "RGBA" and kind != "ShaderNodeBsdfTransparent":
            add_diffuse(colour("Color"), weight)
            lobes.dropped.append(f"its {label} is relit as a diffuse surface of its Color")
        else:
            lobes.dropped.append(f"its {label} is not relit")


def multiscatter(roughness):
    """The warning for a Multiscatter GGX lobe, relit as single-scatter GGX."""
    return (
        f"its Multiscatter GGX (roughness {roughness:.3g}) is relit as single-scatter GGX: in "
        "Cycles 3.4 it is a random walk on the microsurface, a new random value at every sample "
        "that no relight can reproduce, whose first bounce is single-scatter GGX; the relit "
        "highlight lacks the light of the later bounces, so it is darker, the more so the rougher "
        "(use GGX for a match)"
    )


def convert_material(mat, report):
    """A Blender material as a vkshade material (docs/blender.md#materials).
    None stands for objects without a material: Cycles' default surface."""
    lobes = Lobes()
    if mat is None:
        lobes.diffuse = list(DEFAULT_DIFFUSE)
    elif not mat.use_nodes or mat.node_tree is None:
        lobes.diffuse = list(mat.diffuse_color[:3])  # Cycles' Diffuse BSDF for it
    else:
        output = active_output(mat.node_tree, "ShaderNodeOutputMaterial")
        if output is None:
            lobes.dropped.append("it has no Material Output (Cycles renders it black)")
        else:
            walk_shader(output.inputs["Surface"], 1.0, lobes)

    if (len(lobes.principled) == 1 and lobes.others == 0 and lobes.principled[0][0] == 1.0
            and lobes.unshaded_gloss == 0.0 and max(lobes.unshaded_diffuse) == 0.0):
        # One Principled BSDF of weight 1: the scene format's own form of it,
        # which vkshade expands as Cycles 3.4 does (docs/scene-format.md).
        material = {"principled": lobes.principled[0][1]}
    else:
        material = combined(lobes)
    # A Lambert surface's response to a uniform world (convert_world).
    material["ambient"] = vec(lobes.diffuse)
    if mat is not None:
        for phrase in dict.fromkeys(lobes.dropped + lobes.inexact):
            if phrase == "emission":
                phrase = "emission ignored (vkshade relights no emitters; emit from a light instead)"
            report.warn(f"material {mat.name!r}: {phrase}")
        for phrase in dict.fromkeys(lobes.notes):
            report.note(f"material {mat.name!r}: {phrase}")
    return material


def combined(lobes):
    """The model's one diffuse and one GGX lobe for whatever `lobes` holds:
    exact for one lobe of each kind (any mix weights: the passes carry
    them), the strongest's model, roughness and Fresnel where there are
    several (with a warning)."""
    material = {"diffuse": vec(lobes.diffuse)}
    if max(lobes.unshaded_diffuse) > 0.0:
        # DiffCol also counts the closures not shaded (sheen): kd takes
        # them out of its per-pixel colour, on average.
        shaded, unshaded = sum(lobes.diffuse), sum(lobes.unshaded_diffuse)
        material["diffuse"] = vec([d + u for d, u in zip(lobes.diffuse, lobes.unshaded_diffuse)])
        material["kd"] = num(shaded / (shaded + unshaded))
    parts = lobes.diffuse_parts
    principled_diffuse = [p for p in parts if p[0] == "principled"]
    strongest_diffuse = max(parts, key=lambda p: p[1]) if parts else None
    if strongest_diffuse is not None and strongest_diffuse[0] == "principled":
        material["diffuse_model"] = "principled"
        if len(principled_diffuse) < len(parts):
            lobes.dropped.append(
                "its Principled and other diffuse lobes are relit as one, the Principled BSDF's"
            )
    elif principled_diffuse:
        lobes.dropped.append(
            "its Principled and other diffuse lobes are relit as one, Lambert's"
        )
    roughness = None
    if lobes.gloss:
        gloss = lobes.gloss
        strongest = max(gloss, key=lambda g: g["strength"])
        roughness = strongest["roughness"]
        if len({round(g["roughness"], 4) for g in gloss}) > 1:
            lobes.dropped.append(
                f"its {len(gloss)} glossy lobes are relit as one, of roughness {roughness:.3g}"
            )
        kinds = {g["fresnel"] for g in gloss}
        if len(kinds) > 1:
            lobes.dropped.append(
                "its Principled and Glossy lobes are relit as one, with the "
                f"{'Principled' if strongest['fresnel'] == 'principled' else 'Glossy'} BSDF's Fresnel"
            )
        # The specular colour is what GlossCol sums: each lobe's weight x colour.
        specular = [sum(g["weight"] * g["colour"][i] for g in gloss) for i in range(3)]
        material["specular"] = vec(specular)
        material["roughness"] = num(roughness)
        if strongest["fresnel"] == "principled":
            fresnel = [g for g in gloss if g["fresnel"] == "principled"]
            total = sum(g["weight"] for g in fresnel)
            f0 = [sum(g["weight"] * g["f0"][i] for g in fresnel) / total for i in range(3)]
            ior = sum(g["weight"] * g["ior"] for g in fresnel) / total
            if len({(tuple(round(x, 5) for x in g["f0"]), round(g["ior"], 5)) for g in fresnel}) > 1:
                lobes.dropped.append("its Principled BSDFs' specular colours are relit as their mean")
            material.update(fresnel="principled", f0=vec(f0), ior=num(ior))
        if lobes.unshaded_gloss > 0.0:
            # GlossCol also counts the closures not shaded (clearcoat):
            # ks takes them out of its per-pixel colour.
            shaded = sum(specular) / 3.0
            material["specular"] = vec([s + lobes.unshaded_gloss for s in specular])
            material["ks"] = num(shaded / (shaded + lobes.unshaded_gloss))
    else:
        material["specular"] = [0.0, 0.0, 0.0]
        if lobes.unshaded_gloss > 0.0:
            material["ks"] = 0.0  # GlossCol holds only a clearcoat's weight
    if material.get("diffuse_model") == "principled":
        r = strongest_diffuse[2]
        if roughness is None:
            material["roughness"] = num(r)
        elif abs(r - roughness) > 1e-4:
            lobes.dropped.append(
                f"its diffuse lobe's roughness {r:.3g} is relit as its glossy lobe's, {roughness:.3g}"
            )
    return material


def scene_materials(scene):
    """The materials the scene renders with, in name order: those in the
    slots of its objects, and those its evaluated scene uses (instances,
    materials set by geometry nodes)."""
    found = {}
    for obj in scene.objects:
        for slot in obj.material_slots:
            if slot.material is not None:
                found[slot.material.name] = slot.material
    # (Not through depsgraph.object_instances: reading an evaluated
    # object's material slots there crashes Blender 3.4 at times.)
    for block in bpy.context.evaluated_depsgraph_get().ids:
        if isinstance(block, bpy.types.Material):
            found[block.original.name] = block.original
    return [found[name] for name in sorted(found)]


def assign_pass_indices(materials, report):
    """Gives every material a pass index: Cycles writes it to the IndexMA
    pass, and vkshade shades IndexMA k with material k. 0 is the default
    surface (objects without a material), so a material's own index is
    kept where it is not 0 and no material before it (by name) has it; the
    others get the lowest free indices, in name order. The same .blend so
    always gets the same indices, and --no-render matches earlier passes.
    Returns {index: material}."""
    taken = {}
    unassigned = []
    for mat in materials:
        if mat.pass_index == 0:
            unassigned.append(mat)
        elif mat.pass_index in taken:
            report.warn(
                f"materials {taken[mat.pass_index].name!r} and {mat.name!r} both have pass index "
                f"{mat.pass_index}: {mat.name!r} is given a free one, so that IndexMA tells them apart"
            )
            unassigned.append(mat)
        else:
            taken[mat.pass_index] = mat
    free = 1
    for mat in unassigned:
        while free in taken:
            free += 1
        mat.pass_index = free
        taken[free] = mat
    return taken


def material_table(by_index, report):
    """vkshade's `materials`: entry k is what IndexMA k shades with (the
    default surface where no material has index k)."""
    return [convert_material(by_index.get(k), report) for k in range(max(by_index, default=0) + 1)]


# --------------------------------------------------------------------------
# World


def convert_world(world, report):
    """(ambient, background). A uniform world of radiance W lights an
    unoccluded Lambert surface of albedo a with a x W: vkshade's ambient
    term, each material's `ambient` being its diffuse colour. It is also
    what the camera sees where there is no surface."""
    black = [0.0, 0.0, 0.0]
    if world is None:
        return black, black
    if not world.use_nodes or world.node_tree is None:
        colour = list(world.color[:3])
    else:
        output = active_output(world.node_tree, "ShaderNodeOutputWorld")
        out, _, groups = follow(output.inputs["Surface"]) if output else (None, None, ())
        if out is None:
            return black, black
        node = out.node
        if node.bl_idname != "ShaderNodeBackground":
            report.warn(f"world {world.name!r}: its {node.bl_label} is not relit (no ambient term)")
            return black, black
        c, c_exact = input_value(node, "Color", groups)
        s, s_exact = input_value(node, "Strength", groups)
        if not (c_exact and s_exact):
            report.warn(
                f"world {world.name!r}: its Background is fed by other nodes (an environment "
                "texture?), which vkshade cannot relight (no ambient term)"
            )
            return black, black
        colour = [x * s for x in c[:3]]
    if max(colour) <= 0.0:
        return black, black
    report.warn(
        f"world {world.name!r}: its uniform light {fmt(colour)} is relit as vkshade's ambient "
        "term, without occlusion"
    )
    return vec(colour), vec(colour)


# --------------------------------------------------------------------------
# Lights


def renders(obj, view_layer):
    """Whether `obj` is in `view_layer`'s render: not hidden for render, and
    in a collection neither excluded from the view layer nor hidden for
    render. Viewport visibility does not count, as it does not for Cycles."""
    if obj.hide_render:
        return False

    def walk(layer_collection):
        if layer_collection.exclude or layer_collection.collection.hide_render:
            return False
        if obj.name in layer_collection.collection.objects:
            return True
        return any(walk(child) for child in layer_collection.children)

    return walk(view_layer.layer_collection)


def scene_lights(scene, view_layer):
    """(name, light, world matrix) of every light in the render: the
    scene's lights in name order, then lights instanced by other objects."""
    lights = sorted(
        (
            (obj.name, obj.data, obj.matrix_world.copy())
            for obj in scene.objects
            if obj.type == "LIGHT" and renders(obj, view_layer)
        ),
        key=lambda entry: entry[0],
    )
    instanced = []
    depsgraph = bpy.context.evaluated_depsgraph_get()
    # An instance is valid only while the iterator is on it: copy it there.
    for k, inst in enumerate(depsgraph.object_instances):
        if inst.is_instance and inst.object.type == "LIGHT" and renders(inst.parent.original, view_layer):
            name = f"{inst.parent.original.name}/{inst.object.original.name}#{k}"
            instanced.append((name, inst.object.data.original, inst.matrix_world.copy()))
    return lights + sorted(instanced, key=lambda entry: entry[0])


def light_shader_factor(name, light, report):
    """The light's node tree as a colour factor. Cycles multiplies the
    light's strength by its shader's emission, so an Emission node of
    constant colour and strength is exact (the default tree is white and
    1); anything else is ignored, with a warning naming the light."""
    if not light.use_nodes or light.node_tree is None:
        return (1.0, 1.0, 1.0)
    output = active_output(light.node_tree, "ShaderNodeOutputLight")
    out, _, groups = follow(output.inputs["Surface"]) if output else (None, None, ())
    if out is None:
        report.warn(f"light {name!r}: its node tree has nothing on its output; exported without it")
        return (1.0, 1.0, 1.0)
    node = out.node
    if node.bl_idname != "ShaderNodeEmission":
        report.warn(
            f"light {name!r}: its node tree ends in a {node.bl_label}, not an Emission; "
            "exported without it"
        )
        return (1.0, 1.0, 1.0)
    c, c_exact = input_value(node, "Color", groups)
    s, s_exact = input_value(node, "Strength", groups)
    if not (c_exact and s_exact):
        report.warn(
            f"light {name!r}: its node tree feeds the Emission from other nodes, which vkshade "
            f"cannot evaluate; exported with the Emission's own colour {fmt(c[:3])} and strength {s:.3g}"
        )
    return tuple(x * s for x in c[:3])


def axis(matrix):
    """The world direction of an object's -Z axis, where lights and cameras
    point."""
    d = matrix.to_3x3().col[2] * -1.0
    if d.length == 0.0:
        raise ExportError("an object with a zero scale has no direction")
    return d.normalized()


def smoothstep(t):
    t = clamp01(t)
    return t * t * (3.0 - 2.0 * t)


def spot_steps(spot_size, spot_blend, steps):
    """Cycles' spot (3.4, kernel/light/common.h) is cos(phi) x smoothstep(t)
    with t = (cos(phi) - c0) / s, c0 = cos(size / 2), s = (1 - c0) x blend.
    The model's spot is cos(phi)^n inside a hard edge, so blend 0 is one
    model spot of exponent 1, exactly. A blend becomes `steps` nested model
    spots of exponent 1 and weight 1 / steps: a staircase of the
    smoothstep whose k-th edge lies where it crosses (k - 1/2) / steps, so
    that every level is the staircase's nearest. Its error is at most
    1 / (2 steps) of the unblended spot's light, and none where the beam
    is full (inside the blend's inner edge).
    Returns [(cone_angle in degrees, weight)], the outermost first."""
    c0 = math.cos(spot_size / 2.0)
    smooth = (1.0 - c0) * spot_blend
    if smooth <= 0.0:
        return [(math.degrees(spot_size), 1.0)]
    cones = []
    for k in range(1, steps + 1):
        level = (k - 0.5) / steps
        lo, hi = 0.0, 1.0
        for _ in range(60):  # the smoothstep's inverse, by bisection
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if smoothstep(mid) < level else (lo, mid)
        edge = min(c0 + smooth * 0.5 * (lo + hi), 1.0)
        cones.append((2.0 * math.degrees(math.acos(edge)), 1.0 / steps))
    return cones


def convert_light(name, light, matrix, report, steps=8):
    """One Blender light as vkshade lights: one, `steps` for a spot with a
    blend, or none where vkshade has no such light (docs/blender.md#lights).
    Shadows do not matter: a G-buffer relight has none."""
    position = vec(matrix.translation)
    factor = light_shader_factor(name, light, report)
    colour = vec([c * f for c, f in zip(light.color[:3], factor)])
    kind = light.type
    if kind in ("POINT", "SPOT") and light.shadow_soft_size > 0.0:
        report.note(
            f"light {name!r}: radius {light.shadow_soft_size:.3g} m relit as 0 (Cycles' light is "
            "dimmer by about r^2 / d^2 at a distance d; docs/blender.md#radius)"
        )
    if kind == "POINT":
        return [{
            "type": "point",
            "position": position,
            "color": colour,
            "intensity": num(light.energy * POINT_FACTOR),
            "falloff": "inverse_square",
        }]
    if kind == "SUN":
        return [{
            "type": "directional",
            "direction": vec(axis(matrix)),
            "color": colour,
            "intensity": num(light.energy * SUN_FACTOR),
        }]
    if kind == "SPOT":
        cones = spot_steps(light.spot_size, light.spot_blend, steps)
        if len(cones) > 1:
            report.note(
                f"light {name!r}: spot blend {light.spot_blend:.3g} relit as {len(cones)} nested spots "
                f"(cones of {cones[0][0]:.4g} to {cones[-1][0]:.4g} deg; at most "
                f"{1.0 / (2 * len(cones)):.1%} of the unblended spot's light from Cycles')"
            )
        direction = vec(axis(matrix))
        return [
            {
                "type": "spot",
                "position": position,
                "direction": direction,
                "cone_angle": num(min(max(cone, 1e-3), 180.0)),
                "exponent": 1.0,
                "color": colour,
                "intensity": num(light.energy * POINT_FACTOR * weight),
                "falloff": "inverse_square",
            }
            for cone, weight in cones
        ]
    if kind == "AREA":
        height = light.size_y if light.shape in ("RECTANGLE", "ELLIPSE") else light.size
        spread = getattr(light, "spread", math.pi)
        ignored = ""
        if spread < math.pi - 1e-6:
            ignored = f"; its spread of {math.degrees(spread):.3g} deg is ignored"
        report.warn(
            f"light {name!r}: area light ({light.shape.lower()}, {light.size:.3g} x {height:.3g} m) "
            "approximated as a point at its centre lighting its front half-space with "
            f"P cos(theta) / 4 W/sr, which is exact only far from it{ignored}"
        )
        return [{
            "type": "spot",
            "position": position,
            "direction": vec(axis(matrix)),
            "cone_angle": 180.0,
            "exponent": 1.0,
            "color": colour,
            "intensity": num(light.energy * AREA_FACTOR),
            "falloff": "inverse_square",
        }]
    report.warn(f"light {name!r}: a {kind.lower()} light has no vkshade equivalent; left out")
    return []


# --------------------------------------------------------------------------
# Camera


def convert_camera(scene):
    """vkshade's camera: the eye of a perspective camera, the view direction
    of an orthographic one (all the model's view vector needs; the pixels'
    rays are in the passes). Anything else is refused."""
    cam = scene.camera
    if cam is None:
        raise ExportError(f"scene {scene.name!r} has no camera (Scene properties > Camera)")
    if cam.type != "CAMERA":
        raise ExportError(f"the scene's camera {cam.name!r} is a {cam.type.lower()} object, not a camera")
    if cam.data.type == "PERSP":
        return {"position": vec(cam.matrix_world.translation)}
    if cam.data.type == "ORTHO":
        return {"direction": vec(axis(cam.matrix_world))}
    panorama = getattr(cam.data.cycles, "panorama_type", "panoramic").lower().replace("_", " ")
    raise ExportError(
        f"camera {cam.name!r} is a panoramic camera ({panorama}): vkshade relights perspective "
        "and orthographic views only"
    )


# --------------------------------------------------------------------------
# Rendering the passes


class Overrides:
    """Sets attributes for the export and puts them back afterwards, so the
    add-on leaves the user's settings as they were."""

    def __init__(self):
        self._saved = []

    def save(self, owner, attr):
        """Remembers `owner.attr`, to be put back by restore()."""
        self._saved.append((owner, attr, getattr(owner, attr)))

    def set(self, owner, attr, value):
        self.save(owner, attr)
        setattr(owner, attr, value)

    def restore(self):
        while self._saved:
            owner, attr, old = self._saved.pop()
            try:
                setattr(owner, attr, old)
            except (AttributeError, ReferenceError, TypeError):
                pass  # the data-block went away: nothing to restore


def exact_pass_settings(scene, view_layer, overrides, report):
    """What makes Cycles' passes exact per pixel: one sample at the pixel's
    centre (a 0.01-pixel box filter), nothing that moves or blurs the
    primary ray (depth of field, motion blur), no denoiser or adaptive
    sampling, one view layer; the passes, in a 32-bit float multilayer EXR.
    Light passes would also need light_sampling_threshold 0 (the cross-check
    sets it); the G-buffer's passes hold no light."""
    s = overrides.set
    s(scene.render, "engine", "CYCLES")
    cycles = scene.cycles
    s(cycles, "samples", 1)
    s(cycles, "use_adaptive_sampling", False)
    s(cycles, "use_denoising", False)
    s(cycles, "pixel_filter_type", "BOX")
    s(cycles, "filter_width", 0.01)
    s(cycles, "seed", 0)
    s(cycles, "use_animated_seed", False)
    s(cycles, "max_bounces", 0)  # direct light only: all a first hit needs
    s(scene.render, "use_motion_blur", False)
    s(scene.render, "use_single_layer", True)
    s(scene.render, "use_compositing", False)
    s(scene.render, "use_sequencer", False)
    s(view_layer.cycles, "use_denoising", False)
    for p in PASSES:
        s(view_layer, "use_pass_" + p, True)
    s(view_layer, "use_pass_z", False)
    for cam in bpy.data.cameras:
        if cam.dof.use_dof:
            report.note(f"camera {cam.name!r}: depth of field is off for the passes (it would blur them)")
            s(cam.dof, "use_dof", False)
    image = scene.render.image_settings
    s(image, "file_format", "OPEN_EXR_MULTILAYER")
    s(image, "color_depth", "32")
    s(image, "exr_codec", "ZIP")
    s(scene.render, "use_file_extension", True)


def unlit_combined(scene, overrides):
    """Cycles writes its Combined pass whatever the view layer asks. With
    the lights invisible to every ray and no world it is empty: it costs no
    light sampling and halves the file. The G-buffer's passes are the same."""
    for obj in scene.objects:
        if obj.type == "LIGHT":
            for ray in ("diffuse", "glossy", "transmission", "volume_scatter"):
                overrides.set(obj, "visible_" + ray, False)
    overrides.set(scene, "world", None)


def render_passes(scene, view_layer, path):
    """Renders the current frame's passes to `path` (which ends in .exr)."""
    scene.render.filepath = path[: -len(".exr")]
    result = bpy.ops.render.render(write_still=True, scene=scene.name, layer=view_layer.name)
    if "FINISHED" not in result or not os.path.isfile(path):
        raise ExportError(f"Cycles did not write {path}")


# --------------------------------------------------------------------------
# The export


def frame_scene(scene, world, view_layer, by_index, gbuffer_name, report, steps):
    """vkshade's scene for the current frame, and how many Blender lights
    its lights stand for."""
    ambient, background = convert_world(world, report)
    sources = scene_lights(scene, view_layer)
    lights = []
    for name, light, matrix in sources:
        lights.extend(convert_light(name, light, matrix, report, steps))
    converted = {
        "camera": convert_camera(scene),
        "ambient": ambient,
        "background": background,
        "specular_model": "ggx",  # Cycles 3.4's glossy lobes (docs/blender.md#materials)
        "materials": material_table(by_index, report),
        "lights": lights,
        "gbuffer": {"exr": gbuffer_name, "layer": view_layer.name},
    }
    return converted, len(sources)


def export(scene, out_dir, frames=None, frame=None, render=True, report=None, view_layer=None,
           spot_steps=8):
    """Writes OUT_DIR/scene.json and gbuffer.exr for one frame (`frame`, by
    default the current one), or, with `frames` = (first, last), a vkshade
    batch manifest OUT_DIR/frames.json of scene_####.json, gbuffer_####.exr
    and relit_####.exr per frame. Without `render` the passes must exist.
    Returns a summary; raises ExportError, before writing, on bad input."""
    report = report or Report()
    started = time.monotonic()
    if not out_dir:
        raise ExportError(f"missing OUT_DIR; usage: {USAGE}")
    out_dir = bpy.path.abspath(out_dir)
    if os.path.exists(out_dir) and not os.path.isdir(out_dir):
        raise ExportError(f"OUT_DIR {out_dir!r} exists and is not a folder")
    view_layer = view_layer or bpy.context.view_layer or scene.view_layers[0]
    convert_camera(scene)  # refuses a missing or panoramic camera before any work
    if not VERIFIED[0] <= tuple(bpy.app.version) < VERIFIED[1]:
        report.warn(
            f"Blender {bpy.app.version_string}: the light units are derived from Cycles 3.0-3.4, "
            "and later versions changed spot and point lights (docs/blender.md#blender-versions)"
        )
    numbered = frames is not None
    if numbered:
        frame_list = list(range(frames[0], frames[1] + 1))
    else:
        frame_list = [scene.frame_current if frame is None else frame]
    names = []
    for f in frame_list:
        tag = f"_{f:04d}" if numbered else ""
        names.append((f, f"scene{tag}.json", f"gbuffer{tag}.exr", f"relit{tag}.exr"))
    if not render:
        missing = [g for _, _, g, _ in names if not os.path.isfile(os.path.join(out_dir, g))]
        if missing:
            raise ExportError(
                f"--no-render: {len(missing)} of the G-buffer files are not in {out_dir!r} "
                f"(first: {missing[0]}); export once without --no-render to render them"
            )
    os.makedirs(out_dir, exist_ok=True)
    by_index = assign_pass_indices(scene_materials(scene), report)

    original_frame = scene.frame_current
    world = scene.world  # unlit_combined takes it away for the passes
    overrides = Overrides()
    written = []
    lights = blender_lights = 0
    try:
        if render:
            exact_pass_settings(scene, view_layer, overrides, report)
            unlit_combined(scene, overrides)
            overrides.save(scene.render, "filepath")
        for f, scene_name, gbuffer_name, _ in names:
            scene.frame_set(f)
            converted, sources = frame_scene(
                scene, world, view_layer, by_index, gbuffer_name, report, spot_steps
            )
            lights = max(lights, len(converted["lights"]))
            blender_lights = max(blender_lights, sources)
            if render:
                render_passes(scene, view_layer, os.path.join(out_dir, gbuffer_name))
                written.append(gbuffer_name)
            write_text(os.path.join(out_dir, scene_name), dumps_scene(converted))
            written.append(scene_name)
    finally:
        overrides.restore()
        scene.frame_set(original_frame)

    if numbered:
        manifest = [{"scene": s, "output": o} for _, s, _, o in names]
        write_text(
            os.path.join(out_dir, "frames.json"),
            "[\n" + ",\n".join("  " + json.dumps(m) for m in manifest) + "\n]\n",
        )
        written.append("frames.json")
    pct = scene.render.resolution_percentage
    return {
        "out_dir": out_dir,
        "entry": "frames.json" if numbered else "scene.json",
        "frames": len(frame_list),
        "resolution": (scene.render.resolution_x * pct // 100, scene.render.resolution_y * pct // 100),
        "lights": lights,
        "blender_lights": blender_lights,
        "materials": {mat.name: index for index, mat in sorted(by_index.items())},
        "files": written,
        "warnings": list(report.warnings),
        "seconds": time.monotonic() - started,
    }


def print_summary(summary):
    out = summary["out_dir"]
    ids = ", ".join(f"{i} {name!r}" for name, i in summary["materials"].items()) or "none"
    print(f"{PROG}: materials by pass index (0: objects without one): {ids}")
    print(
        f"{PROG}: wrote {len(summary['files'])} files to {out} ({summary['frames']} frame(s), "
        f"{summary['resolution'][0]}x{summary['resolution'][1]}, {summary['blender_lights']} Blender "
        f"lights as {summary['lights']} vkshade lights, {len(summary['warnings'])} warnings) "
        f"in {summary['seconds']:.1f} s"
    )
    entry = os.path.join(out, summary["entry"])
    if summary["entry"] == "scene.json":
        print(f"{PROG}: relight it with: vkshade render {entry} -o relit.exr")
    else:
        print(f"{PROG}: relight it with: vkshade batch {entry}")


def main(argv):
    try:
        options = parse_args(argv)
        if options.get("help"):
            print(__doc__)
            return 0
        summary = export(
            bpy.context.scene,
            options["out_dir"],
            frames=options["frames"],
            frame=options["frame"],
            render=options["render"],
            spot_steps=options["spot_steps"],
        )
    except ExportError as e:
        print(f"{PROG}: error: {e}", file=sys.stderr, flush=True)
        return 2
    print_summary(summary)
    return 0


# --------------------------------------------------------------------------
# The add-on: Render > Export for vkshade


class VKSHADE_OT_export(bpy.types.Operator):
    """Write a vkshade scene (or a batch of frames) and the G-buffer passes it relights"""

    bl_idname = "render.vkshade_export"
    bl_label = "Export for vkshade"
    bl_options = {"REGISTER"}

    directory: bpy.props.StringProperty(name="Folder", subtype="DIR_PATH")
    frames: bpy.props.EnumProperty(
        name="Frames",
        items=[
            ("CURRENT", "Current frame", "scene.json and gbuffer.exr of the current frame"),
            ("RANGE", "Frame range", "frames.json, a vkshade batch of the scene's frame range"),
        ],
        default="CURRENT",
    )
    render_passes: bpy.props.BoolProperty(
        name="Render passes", default=True, description="Render the G-buffer passes with Cycles"
    )
    spot_steps: bpy.props.IntProperty(
        name="Spot steps", default=8, min=1, max=64,
        description="vkshade spots that stand for one Blender spot with a blend",
    )

    def invoke(self, context, event):
        context.window_manager.fileselect_add(self)
        return {"RUNNING_MODAL"}

    def execute(self, context):
        scene = context.scene
        frames = (scene.frame_start, scene.frame_end) if self.frames == "RANGE" else None
        report = Report(
            emit=lambda kind, text: self.report({"WARNING" if kind == "warning" else "INFO"}, text)
        )
        try:
            summary = export(scene, self.directory, frames=frames, render=self.render_passes,
                             report=report, view_layer=context.view_layer, spot_steps=self.spot_steps)
        except ExportError as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        self.report({"INFO"}, f"vkshade: wrote {len(summary['files'])} files to {summary['out_dir']}")
        return {"FINISHED"}


def menu_entry(self, context):
    self.layout.separator()
    self.layout.operator(VKSHADE_OT_export.bl_idname, icon="EXPORT")


def register():
    bpy.utils.register_class(VKSHADE_OT_export)
    bpy.types.TOPBAR_MT_render.append(menu_entry)


def unregister():
    bpy.types.TOPBAR_MT_render.remove(menu_entry)
    bpy.utils.unregister_class(VKSHADE_OT_export)


if __name__ == "__main__":
    sys.exit(main(script_args()))
