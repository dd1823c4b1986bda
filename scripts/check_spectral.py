#!/usr/bin/env python3
"""Check vkshade's band-to-colour conversion against colour-science.

Usage (from the repository root)::

    python3 scripts/check_spectral.py CASES.json
    python3 scripts/check_spectral.py --self-test

``CASES.json`` is written by vkshade's test suite::

    {"bands_nm": [380, 390, ...], "step_nm": 10,
     "cases": [{"name": "flat 1", "values": [...one per band...],
                "xyz": [X, Y, Z], "rgb": [R, G, B]}, ...]}

with vkshade's own CIE XYZ and linear sRGB of each band spectrum. This
script recomputes both independently (docs/spectral.md, "From bands to
RGB"):

* the CIE 1931 2 degree observer from ``colour.MSDS_CMFS`` (the CIE 018:2019
  1 nm table), linearly interpolated at the band centres, 0 outside it;
* ``K = sum(ybar * step)``, ``X = sum(S * xbar * step) / K`` and so on, so a
  flat spectrum of 1 has ``Y = 1``;
* linear sRGB with ``colour.XYZ_to_RGB``: no chromatic adaptation (the XYZ
  is already relative to D65), no transfer function.

It prints one line per case and exits 0 when every component agrees, or
exits 1 naming each case and component that does not, with both values.
Bad input (unreadable file, wrong lengths) exits 2.

Tolerance
---------

A component passes when ``|vkshade - here| <= 1e-6 * scale``, with
``scale = max(1, |here|)`` for X, Y, Z and
``scale = max(1, |here|, max(|X|, |Y|, |Z|))`` for R, G, B.

Both sides compute in f64, so the sums agree to ~1e-15; the tolerance is
there for the XYZ-to-sRGB matrix. vkshade uses the 7-digit matrix of
docs/spectral.md (3.2404542, ...). colour-science's built-in ``"sRGB"``
colourspace carries IEC 61966-2-1's 4-digit matrix (3.2406, ...), 2.4e-4
away in relative terms, far too coarse to check against. Its matrix
derived from the sRGB primaries and the white point (0.3127, 0.3290) is
no better (the 7-digit matrix was derived with the D65 white
``XYZ = (0.95047, 1, 1.08883)``, whose chromaticity is
(0.312727, 0.329023)). So this script builds an RGB colourspace from the
sRGB primaries and that white and lets colour-science derive its matrix:
it differs from the 7-digit one by at most 4.6e-8 per entry (the 7-digit
rounding; measured, and checked by ``--self-test``), which moves R, G or
B by at most ``3 * 4.6e-8 * max|XYZ| = 1.4e-7 * max|XYZ|``. That error
scales with the XYZ, not with the RGB component (a saturated colour may
have a small R and a large X), hence the RGB scale above; 1e-6 is seven
times the worst case, and still a thousand times tighter than any real
mistake (a wrong table, a wrong K, a wrong matrix row).
"""

from __future__ import annotations

import io
import json
import math
import sys
import warnings

warnings.filterwarnings("ignore")  # colour-science's notes on missing SciPy etc.

try:
    import numpy as np
    import colour
except ImportError as e:  # pragma: no cover
    sys.exit(f"check_spectral.py: needs numpy and colour-science (pip install colour-science): {e}")

TOLERANCE = 1e-6
# The matrix of docs/spectral.md, for --self-test only: the check itself
# never uses it.
SPEC_XYZ_TO_SRGB = np.array(
    [
        [3.2404542, -1.5371385, -0.4985314],
        [-0.9692660, 1.8760108, 0.0415560],
        [0.0556434, -0.2040259, 1.0572252],
    ]
)
# The D65 white the 7-digit sRGB matrix was derived with.
D65_WHITE_XYZ = np.array([0.95047, 1.0, 1.08883])


class BadInput(Exception):
    pass


def cmfs_at(bands_nm: np.ndarray) -> np.ndarray:
    """The CIE 1931 2 degree observer at ``bands_nm``: (N, 3), linear in the
    1 nm table, 0 outside it."""
    cmfs = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"].copy()
    cmfs.interpolator = colour.LinearInterpolator
    cmfs.extrapolator_kwargs = {"method": "Constant", "left": 0, "right": 0}
    return np.asarray(cmfs[bands_nm], dtype=np.float64).reshape(len(bands_nm), 3)


def srgb_colourspace() -> colour.RGB_Colourspace:
    """sRGB primaries with the white of the 7-digit matrix, matrices derived."""
    srgb = colour.RGB_COLOURSPACES["sRGB"]
    return colour.RGB_Colourspace(
        "sRGB (primaries, white XYZ 0.95047 1 1.08883)",
        srgb.primaries,
        colour.XYZ_to_xy(D65_WHITE_XYZ),
        use_derived_matrix_RGB_to_XYZ=True,
        use_derived_matrix_XYZ_to_RGB=True,
    )


def convert(bands_nm, step_nm, values):
    """(XYZ, RGB) of the band spectrum ``values``."""
    bar = cmfs_at(np.asarray(bands_nm, dtype=np.float64))
    s = np.asarray(values, dtype=np.float64)
    k = float(np.sum(bar[:, 1] * step_nm))
    if k <= 0:
        raise BadInput(f"the bands {bands_nm[0]}-{bands_nm[-1]} nm have no ybar: K = {k}")
    xyz = (s[:, None] * bar).sum(axis=0) * step_nm / k
    rgb = colour.XYZ_to_RGB(
        xyz,
        srgb_colourspace(),
        illuminant=None,
        chromatic_adaptation_transform=None,
        apply_cctf_encoding=False,
    )
    return xyz, np.asarray(rgb, dtype=np.float64)


def triple(case, key):
    v = case.get(key)
    if not (isinstance(v, list) and len(v) == 3 and all(isinstance(x, (int, float)) for x in v)):
        raise BadInput(f"case {case.get('name')!r}: `{key}` must be three numbers, got {v!r}")
    return [float(x) for x in v]


def load(doc):
    """Checks the structure of a cases document; returns (bands, step, cases)."""
    if not isinstance(doc, dict):
        raise BadInput("expected an object with `bands_nm`, `step_nm` and `cases`")
    bands = doc.get("bands_nm")
    step = doc.get("step_nm")
    cases = doc.get("cases")
    if not (isinstance(bands, list) and bands and all(isinstance(x, (int, float)) for x in bands)):
        raise BadInput("`bands_nm` must be a non-empty array of numbers")
    if not (isinstance(step, (int, float)) and step > 0):
        raise BadInput(f"`step_nm` must be a number > 0, got {step!r}")
    if not isinstance(cases, list) or not cases:
        raise BadInput("`cases` must be a non-empty array")
    for i in range(1, len(bands)):
        if abs(bands[i] - bands[i - 1] - step) > 1e-9 * max(1.0, step):
            raise BadInput(
                f"`bands_nm` must be spaced by step_nm = {step}: "
                f"{bands[i - 1]} then {bands[i]}"
            )
    for c in cases:
        if not isinstance(c, dict) or not isinstance(c.get("name"), str):
            raise BadInput(f"every case needs a `name` string, got {c!r:.80}")
        v = c.get("values")
        if not (isinstance(v, list) and all(isinstance(x, (int, float)) for x in v)):
            raise BadInput(f"case {c['name']!r}: `values` must be an array of numbers")
        if len(v) != len(bands):
            raise BadInput(
                f"case {c['name']!r}: {len(v)} values for {len(bands)} bands"
            )
        if not all(math.isfinite(x) for x in v):
            raise BadInput(f"case {c['name']!r}: `values` must be finite")
        triple(c, "xyz")
        triple(c, "rgb")
    return [float(x) for x in bands], float(step), cases


def check(doc, out=sys.stdout):
    """Compares every case; returns the list of failure messages."""
    bands, step, cases = load(doc)
    failures = []
    for c in cases:
        xyz, rgb = convert(bands, step, c["values"])
        got_xyz, got_rgb = triple(c, "xyz"), triple(c, "rgb")
        xyz_scale = max(np.abs(xyz).max(), 1.0)
        worst = 0.0
        bad = []
        for names, got, want, extra in (("XYZ", got_xyz, xyz, 0.0), ("RGB", got_rgb, rgb, xyz_scale)):
            for j, name in enumerate(names):
                scale = max(1.0, abs(want[j]), extra)
                err = abs(got[j] - want[j]) / scale if math.isfinite(got[j]) else math.inf
                worst = max(worst, err)
                if not err <= TOLERANCE:
                    bad.append(
                        f"{c['name']}: {name} = {got[j]!r} from vkshade, {want[j]!r} from "
                        f"colour-science (difference {abs(got[j] - want[j]):.3g}, "
                        f"{err:.3g} of the scale {scale:.6g}; tolerance {TOLERANCE:g})"
                    )
        status = "FAIL" if bad else "ok  "
        print(
            f"{status} {c['name']}: XYZ ({xyz[0]:.9f}, {xyz[1]:.9f}, {xyz[2]:.9f}) "
            f"RGB ({rgb[0]:.9f}, {rgb[1]:.9f}, {rgb[2]:.9f}) worst {worst:.2e}",
            file=out,
        )
        failures.extend(bad)
    return failures


def self_test():
    """Builds cases with a separate numpy path (raw CMF table, the 7-digit
    matrix of docs/spectral.md), checks them, and checks that a wrong value
    is caught."""
    errors = []

    def expect(cond, what):
        print(("ok   " if cond else "FAIL ") + what)
        if not cond:
            errors.append(what)

    derived = srgb_colourspace().matrix_XYZ_to_RGB
    diff = float(np.abs(derived - SPEC_XYZ_TO_SRGB).max())
    expect(diff <= 5e-8, f"derived sRGB matrix within the 7-digit rounding of docs/spectral.md's: {diff:.2e}")
    builtin = float(np.abs(colour.RGB_COLOURSPACES["sRGB"].matrix_XYZ_to_RGB - SPEC_XYZ_TO_SRGB).max())
    print(f"     (colour-science's built-in sRGB matrix is {builtin:.2e} away: not used)")

    cmfs = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"]
    table_nm = np.asarray(cmfs.wavelengths, dtype=np.float64)
    table = np.asarray(cmfs.values, dtype=np.float64)
    d65 = colour.SDS_ILLUMINANTS["D65"]
    d65_nm = np.asarray(d65.wavelengths, dtype=np.float64)
    d65_v = np.asarray(d65.values, dtype=np.float64)

    def reference(bands, step, s):
        bar = np.stack([np.interp(bands, table_nm, table[:, j], left=0, right=0) for j in range(3)], 1)
        k = np.sum(bar[:, 1]) * step
        xyz = (s[:, None] * bar).sum(0) * step / k
        return xyz, SPEC_XYZ_TO_SRGB @ xyz

    for start, end, step in ((380.0, 730.0, 10.0), (400.5, 700.5, 5.0), (360.0, 830.0, 10.0)):
        bands = np.arange(int(round((end - start) / step)) + 1) * step + start
        d65_s = np.interp(bands, d65_nm, d65_v) / np.interp(560.0, d65_nm, d65_v)
        spike = np.zeros(len(bands))
        spike[len(bands) // 2] = 40.0
        spectra = {
            "flat 1": np.ones(len(bands)),
            "D65": d65_s,
            "ramp": np.linspace(0.0, 3.0, len(bands)),
            "spike x40": spike,
        }
        cases = []
        for name, s in spectra.items():
            xyz, rgb = reference(bands, step, s)
            cases.append({"name": f"{name} @ {start:g}-{end:g}/{step:g} nm", "values": s.tolist(),
                          "xyz": xyz.tolist(), "rgb": rgb.tolist()})
        doc = {"bands_nm": bands.tolist(), "step_nm": step, "cases": cases}
        doc = json.loads(json.dumps(doc))  # the round trip the real file takes
        failures = check(doc)
        expect(not failures, f"{len(cases)} reference cases at {start:g}-{end:g}/{step:g} nm agree")
        for f in failures:
            print("     " + f)
        flat_y = cases[0]["xyz"][1]
        expect(abs(convert(bands, step, np.ones(len(bands)))[0][1] - 1.0) < 1e-12,
               f"flat 1 has Y = 1 ({flat_y!r})")
        xyz_d65, rgb_d65 = convert(bands, step, d65_s)
        xy = xyz_d65[:2] / xyz_d65.sum()
        expect(np.abs(xy - [0.3127, 0.3290]).max() < 2e-3,
               f"D65 chromaticity ({xy[0]:.5f}, {xy[1]:.5f}) near (0.3127, 0.3290)")
        expect(np.ptp(rgb_d65 / rgb_d65.mean()) < 1e-2,
               f"D65 comes out near-neutral in sRGB: {np.round(rgb_d65, 6).tolist()}")
        wrong = json.loads(json.dumps(doc))
        wrong["cases"][1]["rgb"][2] += 1e-5
        caught = check(wrong, out=io.StringIO())
        expect(len(caught) == 1 and "D65" in caught[0] and "B = " in caught[0],
               "an RGB off by 1e-5 is caught and named")
    try:
        load({"bands_nm": [380, 390], "step_nm": 10, "cases": [{"name": "x", "values": [1], "xyz": [0, 0, 0], "rgb": [0, 0, 0]}]})
        expect(False, "a wrong number of values is refused")
    except BadInput:
        expect(True, "a wrong number of values is refused")
    if errors:
        print(f"check_spectral.py --self-test: {len(errors)} check(s) failed", file=sys.stderr)
        return 1
    print("check_spectral.py --self-test: all checks passed")
    return 0


def main(argv):
    if len(argv) != 2 or argv[1] in ("-h", "--help"):
        print(__doc__.split("\n\n")[1], file=sys.stderr)
        return 2
    if argv[1] == "--self-test":
        return self_test()
    try:
        with open(argv[1], encoding="utf-8") as f:
            doc = json.load(f)
        failures = check(doc)
    except (OSError, ValueError, BadInput) as e:
        print(f"check_spectral.py: {argv[1]}: {e}", file=sys.stderr)
        return 2
    if failures:
        print(f"check_spectral.py: {argv[1]}: {len(failures)} component(s) differ from colour-science:",
              file=sys.stderr)
        for f in failures:
            print("  " + f, file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
