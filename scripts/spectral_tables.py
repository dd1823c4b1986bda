#!/usr/bin/env python3
"""Generate ``src/spectral/tables.rs``: the standard spectral data tables used
by vkshade's spectral mode.

Usage (from the repository root)::

    pip install colour-science          # once; provides the CIE datasets
    python3 scripts/spectral_tables.py  # rewrites src/spectral/tables.rs
    python3 scripts/spectral_tables.py --check   # prints reference XYZ values

The tables and where each one comes from:

``CMF_1931`` (CIE 1931 2 degree standard observer, 1 nm, 360-830 nm)
    CIE 018:2019 / CIE 15:2004 1 nm table, taken verbatim from colour-science's
    ``colour.colorimetry.datasets.cmfs.DATA_CMFS_STANDARD_OBSERVER
    ["CIE 1931 2 Degree Standard Observer"]`` (the data behind
    ``colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"]``; the script
    checks that the two agree).

``D65_5NM`` (CIE standard illuminant D65, 5 nm, 300-830 nm, 107 values)
    CIE 15:2004 Table T.1 / ISO 11664-2.  colour-science (0.4.x) tabulates
    D65 only from 300 to 780 nm
    (``colour.colorimetry.datasets.illuminants.sds.DATA_ILLUMINANTS_CIE["D65"]``,
    the data behind ``colour.SDS_ILLUMINANTS["D65"]``); those 97 points are
    taken verbatim from there.  The remaining 10 points, 785-830 nm, are
    embedded below (``D65_TAIL``) from the CIE table; the script verifies them
    against colour-science's own CIE D-series reconstruction
    (``colour.sd_CIE_illuminant_D_series`` at CCT 6500 K * 1.4388/1.4380, M1/M2
    rounded to 3 decimals, the CIE 15:2004 recipe), which must agree to the
    table's rounding (5e-5), and the same reconstruction is checked against
    the 97 tabulated points to one unit in the table's 6th significant
    figure.  The same
    tail values appear in mitsuba-renderer/rgb2spec, rgb2spec_opt.cpp
    (``cie_d65``).

``SMITS_BASIS`` (Smits 1999 reflectance basis, 7 spectra x 10 bins)
    B. Smits, "An RGB-to-Spectrum Conversion for Reflectances", Journal of
    Graphics Tools 4(4):11-22, 1999, doi:10.1080/10867651.1999.10487511,
    the paper's table: 10 equal-width bins spanning 380-720 nm.  Embedded
    below as data (``SMITS``) and cross-checked against colour-science's
    ``colour.recovery.datasets.smits1999.DATA_SMITS1999`` (which places the ten
    samples at 380 + k * 340/9 nm).

All values are written with Python ``repr`` (shortest round-trip), so the
f64 in Rust is bit-identical to the source's float.
"""

from __future__ import annotations

import argparse
import math
import os
import re
import sys
import warnings

warnings.filterwarnings("ignore", message=r'"\w+" related API features')

try:
    import numpy as np
    import colour
    from colour.colorimetry.datasets.cmfs import DATA_CMFS_STANDARD_OBSERVER
    from colour.colorimetry.datasets.illuminants.sds import DATA_ILLUMINANTS_CIE
    from colour.recovery.datasets.smits1999 import DATA_SMITS1999
except ImportError as e:  # pragma: no cover
    sys.exit(f"spectral_tables.py: needs colour-science (pip install colour-science): {e}")

CMF_NAME = "CIE 1931 2 Degree Standard Observer"
CMF_START, CMF_END = 360, 830
D65_START, D65_END, D65_STEP = 300, 830, 5

# CIE 15:2004 Table T.1, D65 relative spectral power, 785-830 nm (the part
# colour-science does not tabulate).
D65_TAIL = {
    785: 63.8434, 790: 64.304, 795: 61.8779, 800: 59.4519, 805: 55.7054,
    810: 51.959, 815: 54.6998, 820: 57.4406, 825: 58.8765, 830: 60.3125,
}

# Smits (1999), the paper's table.  Rows: bins 1..10 (380-720 nm, equal
# widths); columns: white cyan magenta yellow red green blue.
#
# Note: green, bin 10, is 0.0025 here.  A transcription of the table in the task
# brief had 0.0036; every public implementation checked (colour-science
# DATA_SMITS1999, hanatos/vkdt src/pipe/modules/rt/smits.glsl, and several
# other C/GLSL/JS/Rust ports) has 0.0025, so that value is used, and the
# script insists that the table equals colour-science's.
SMITS_ORDER = ("white", "cyan", "magenta", "yellow", "red", "green", "blue")
SMITS_TEXT = """
1.0000 0.9710 1.0000 0.0001 0.1012 0.0000 1.0000
1.0000 0.9426 1.0000 0.0000 0.0515 0.0000 1.0000
0.9999 1.0007 0.9685 0.1088 0.0000 0.0273 0.8916
0.9993 1.0007 0.2229 0.6651 0.0000 0.7937 0.3323
0.9992 1.0007 0.0000 1.0000 0.0000 1.0000 0.0000
0.9998 1.0007 0.0458 1.0000 0.0000 0.9418 0.0000
1.0000 0.1564 0.8369 0.9996 0.8325 0.1719 0.0003
1.0000 0.0000 1.0000 0.9586 1.0149 0.0000 0.0369
1.0000 0.0000 1.0000 0.9685 1.0149 0.0000 0.0483
1.0000 0.0000 0.9959 0.9840 1.0149 0.0025 0.0496
"""

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
OUT = os.path.join(ROOT, "src", "spectral", "tables.rs")


def fail(msg: str) -> None:
    sys.exit(f"spectral_tables.py: CHECK FAILED: {msg}")


def expect(cond: bool, msg: str) -> None:
    if not cond:
        fail(msg)


# --------------------------------------------------------------------------
# Data extraction and validation


def cmf_1931() -> list[tuple[float, float, float]]:
    data = DATA_CMFS_STANDARD_OBSERVER[CMF_NAME]
    wl = sorted(data)
    expect(len(wl) == 471, f"CMF has {len(wl)} rows, expected 471")
    expect(wl[0] == CMF_START and wl[-1] == CMF_END, f"CMF spans {wl[0]}..{wl[-1]}")
    expect(
        all(b - a == 1 for a, b in zip(wl, wl[1:])), "CMF rows are not at 1 nm spacing"
    )
    rows = [tuple(float(v) for v in data[w]) for w in wl]
    expect(all(len(r) == 3 for r in rows), "CMF rows are not triples")
    # The public API holds the same numbers.
    msds = colour.MSDS_CMFS[CMF_NAME]
    expect(
        list(msds.wavelengths) == [float(w) for w in wl]
        and np.array_equal(msds.values, np.array(rows)),
        "colour.MSDS_CMFS differs from the raw dataset",
    )
    at = dict(zip(wl, rows))
    expect(at[555][1] == 1.0, f"ybar(555) = {at[555][1]!r}, expected 1.0")
    for w, ref in ((600, (1.0622, 0.631, 0.0008)), (360, (0.0001299, 3.917e-6, 6.061e-4))):
        for got, want, n in zip(at[w], ref, "xyz"):
            expect(
                math.isclose(got, want, rel_tol=1e-9),
                f"{n}bar({w}) = {got!r}, expected {want!r}",
            )
    expect(max(r[1] for r in rows) == 1.0, "max ybar is not 1.0")
    return rows


def d65_5nm() -> list[float]:
    tab = DATA_ILLUMINANTS_CIE["D65"]
    wl = sorted(tab)
    expect(
        wl == list(range(300, 785, 5)),
        f"colour-science D65 table spans {wl[0]}..{wl[-1]} (expected 300..780 at 5 nm); "
        "revisit D65_TAIL",
    )
    # Public API holds the same 97 points.
    sd = colour.SDS_ILLUMINANTS["D65"]
    expect(
        list(sd.wavelengths) == [float(w) for w in wl]
        and np.array_equal(sd.values, np.array([tab[w] for w in wl], dtype=float)),
        "colour.SDS_ILLUMINANTS['D65'] differs from the raw dataset",
    )
    full = {w: float(tab[w]) for w in wl}
    full.update(D65_TAIL)
    grid = list(range(D65_START, D65_END + 1, D65_STEP))
    expect(sorted(full) == grid and len(grid) == 107, "D65 grid is not 300..830 / 5 nm")

    # Cross-check against the CIE D-series reconstruction.
    xy = colour.temperature.CCT_to_xy_CIE_D(6500 * 1.4388 / 1.4380)
    rec = colour.sd_CIE_illuminant_D_series(xy)
    expect(
        rec.shape.start == 300 and rec.shape.end == 830 and rec.shape.interval == 5,
        f"D-series basis shape is {rec.shape}",
    )
    for w in grid:
        r = float(rec[w])
        v = full[w]
        if w in D65_TAIL:
            tol = 5e-5 + 1e-9  # 4 decimals, half-way cases truncated in the table
        else:
            tol = 10 ** (math.floor(math.log10(abs(v))) - 5) + 1e-9  # 1 unit, 6th s.f.
        expect(abs(r - v) <= tol, f"D65({w}) = {v!r} but D-series gives {r!r}")

    for w, want in ((300, 0.0341), (560, 100.0), (830, 60.3125)):
        expect(full[w] == want, f"D65({w}) = {full[w]!r}, expected {want!r}")
    return [full[w] for w in grid]


def smits() -> list[list[float]]:
    rows = [[float(t) for t in line.split()] for line in SMITS_TEXT.strip().splitlines()]
    expect(len(rows) == 10 and all(len(r) == 7 for r in rows), "Smits table is not 10x7")
    basis = [[rows[k][j] for k in range(10)] for j in range(7)]  # [spectrum][bin]
    for j, name in enumerate(SMITS_ORDER):
        ref = [float(DATA_SMITS1999[name][w]) for w in sorted(DATA_SMITS1999[name])]
        expect(
            ref == basis[j],
            f"Smits '{name}' differs from colour-science: {basis[j]} vs {ref}",
        )
    return basis


# --------------------------------------------------------------------------
# Rust emission


def lit(x: float) -> str:
    """Shortest round-trip literal, valid as a Rust f64 literal."""
    s = repr(float(x))
    expect(float(s) == x and ("." in s or "e" in s), f"bad literal {s}")
    m = re.fullmatch(r"(-?[0-9.]+)e([+-])0*([0-9]+)", s)
    if m:  # 3.917e-06 -> 3.917e-6
        s = f"{m.group(1)}e{'-' if m.group(2) == '-' else ''}{m.group(3)}"
    expect(float(s) == x, f"literal {s} does not round-trip")
    return s


# clippy::approx_constant (deny by default) rejects literals that look like
# std constants; detect that so we can add an allow if it ever happens.
_CONSTS = [
    (math.e, 4), (1 / math.pi, 4), (1 / math.sqrt(2), 5), (2 / math.pi, 5),
    (2 / math.sqrt(math.pi), 5), (math.pi / 2, 5), (math.pi / 3, 5),
    (math.pi / 4, 5), (math.pi / 6, 5), (math.pi / 8, 5), (math.log(10), 5),
    (math.log(2), 5), (math.log10(math.e), 5), (math.log2(math.e), 5),
    (math.log2(10), 5), (math.log10(2), 5), (math.pi, 3), (math.sqrt(2), 5),
    (math.tau, 3),
]


def looks_like_constant(s: str) -> bool:
    for c, min_digits in _CONSTS:
        if len(s) < min_digits:
            continue
        if float(s) == c:
            return True
        if s == f"{c:.{max(len(s) - 2, 0)}f}":
            return True
    return False


def rows_text(items: list[str], per_line: int, indent: str = "    ") -> str:
    lines = []
    for i in range(0, len(items), per_line):
        lines.append(indent + ", ".join(items[i : i + per_line]) + ",")
    return "\n".join(lines)


def render(cmf, d65, basis) -> str:
    cmf_items = ["[" + ", ".join(lit(v) for v in row) + "]" for row in cmf]
    d65_items = [lit(v) for v in d65]
    smits_rows = [
        "    [" + ", ".join(lit(v) for v in row) + f"], // {name}"
        for row, name in zip(basis, SMITS_ORDER)
    ]
    all_lits = [lit(v) for row in cmf for v in row] + d65_items + [
        lit(v) for row in basis for v in row
    ]
    allow = ""
    if any(looks_like_constant(s) for s in all_lits):
        allow = "#[allow(clippy::approx_constant)]\n"

    return f"""\
//! Standard spectral data tables for the spectral mode.
//!
//! GENERATED by `scripts/spectral_tables.py` -- do not edit by hand.
//! Regenerate with `pip install colour-science` then
//! `python3 scripts/spectral_tables.py` from the repository root
//! (generated with colour-science {colour.__version__}).
//!
//! Sources:
//! - [`CMF_1931`]: CIE 1931 2° standard observer, CIE 018:2019 /
//!   CIE 15:2004 1 nm table, as carried by colour-science
//!   (`colour.MSDS_CMFS["{CMF_NAME}"]`).
//! - [`D65_5NM`]: CIE standard illuminant D65, CIE 15:2004 Table T.1 /
//!   ISO 11664-2, 5 nm. 300–780 nm from colour-science
//!   (`colour.SDS_ILLUMINANTS["D65"]`); 785–830 nm from the CIE table,
//!   embedded in the script and checked against colour-science's CIE
//!   D-series reconstruction (`colour.sd_CIE_illuminant_D_series`).
//! - [`SMITS_BASIS`]: B. Smits, "An RGB-to-Spectrum Conversion for
//!   Reflectances", Journal of Graphics Tools 4(4):11–22, 1999
//!   (doi:10.1080/10867651.1999.10487511), the paper's table; checked
//!   against colour-science (`colour.recovery.SDS_SMITS1999`).

/// Wavelength in nm of the first row of [`CMF_1931`].
pub const CMF_START_NM: u32 = {CMF_START};

/// CIE 1931 2° standard observer colour-matching functions `[x̄, ȳ, z̄]`
/// (dimensionless, ȳ(555 nm) = 1), one row per 1 nm from
/// [`CMF_START_NM`] = 360 nm to 830 nm inclusive (row `i` is
/// `360 + i` nm). Source: CIE 018:2019 / CIE 15:2004 1 nm table
/// (via colour-science `MSDS_CMFS["{CMF_NAME}"]`).
#[rustfmt::skip]
{allow}pub static CMF_1931: [[f64; 3]; {len(cmf)}] = [
{rows_text(cmf_items, 2)}
];

/// Wavelength in nm of the first entry of [`D65_5NM`].
pub const D65_START_NM: u32 = {D65_START};

/// Spacing in nm between entries of [`D65_5NM`].
pub const D65_STEP_NM: u32 = {D65_STEP};

/// CIE standard illuminant D65 relative spectral power distribution
/// (relative units, normalised to 100 at 560 nm), at every 5 nm from
/// [`D65_START_NM`] = 300 nm to 830 nm inclusive (entry `i` is
/// `300 + 5 i` nm). Only the tabulated CIE points; no interpolation.
/// Source: CIE 15:2004 Table T.1 / ISO 11664-2.
#[rustfmt::skip]
{allow}pub static D65_5NM: [f64; {len(d65)}] = [
{rows_text(d65_items, 8)}
];

/// Smits (1999) reflectance basis spectra (reflectance, dimensionless), in
/// the order white, cyan, magenta, yellow, red, green, blue; each row holds
/// the 10 values for bins `k = 0..9`, equal-width bins spanning
/// 380–720 nm. Source: B. Smits, "An RGB-to-Spectrum Conversion for
/// Reflectances", Journal of Graphics Tools 4(4), 1999, the paper's table.
#[rustfmt::skip]
{allow}pub static SMITS_BASIS: [[f64; 10]; 7] = [
{chr(10).join(smits_rows)}
];
"""


# --------------------------------------------------------------------------
# --check: reference XYZ values for Rust tests


def check(cmf, d65) -> None:
    cmf_at = {CMF_START + i: row for i, row in enumerate(cmf)}
    d65_wl = np.arange(D65_START, D65_END + 1, D65_STEP, dtype=float)
    d65_v = np.array(d65)

    def d65_lerp(w):
        return np.interp(w, d65_wl, d65_v)

    def xyz_manual(wl, s):
        xb = np.array([cmf_at[int(w)] for w in wl])
        return (s[:, None] * xb).sum(axis=0) / xb[:, 1].sum()

    def xyz_colour(wl, s):
        shape = colour.SpectralShape(wl[0], wl[-1], wl[1] - wl[0])
        cmfs = colour.MultiSpectralDistributions(
            np.array([cmf_at[int(w)] for w in wl]), wl, name="CMF@bands"
        )
        ill = colour.sd_ones(shape)
        return (
            colour.sd_to_XYZ(
                colour.SpectralDistribution(s, wl),
                cmfs=cmfs,
                illuminant=ill,
                method="Integration",
            )
            / 100.0
        )

    print(f"colour-science {colour.__version__}")
    print("XYZ = sum S(l) xyzbar(l) dl / sum ybar(l) dl  (flat spectrum 1 -> Y = 1)")
    print("colour equivalent: colour.sd_to_XYZ(sd, cmfs, illuminant=colour.sd_ones(shape),")
    print("    method='Integration') / 100  (k = 100 / sum(ybar * 1 * dl); cmfs and sd on")
    print("    the same wavelengths so nothing is re-interpolated)")
    cases = []
    bands = np.arange(380, 731, 10, dtype=float)
    assert len(bands) == 36
    cases.append(("D65, 36 band centres 380..730 nm / 10 nm (5 nm table, lerp)", bands, d65_lerp(bands)))
    cases.append(("flat 1, same 36 bands", bands, np.ones_like(bands)))
    nm1 = np.arange(CMF_START, CMF_END + 1, dtype=float)
    cases.append(("D65, 1 nm 360..830 (5 nm table, lerp)", nm1, d65_lerp(nm1)))
    for label, wl, s in cases:
        a = xyz_manual(wl, s)
        b = xyz_colour(wl, s)
        expect(np.allclose(a, b, rtol=1e-12, atol=0), f"{label}: manual {a} != colour {b}")
        print(f"  {label}:")
        print(f"    X = {a[0]!r}\n    Y = {a[1]!r}\n    Z = {a[2]!r}")
        print(f"    (x, y) = ({a[0] / a.sum():.6f}, {a[1] / a.sum():.6f})")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="print reference XYZ values; write nothing")
    ap.add_argument("-o", "--output", default=OUT, help=f"output path (default {OUT})")
    args = ap.parse_args()

    cmf = cmf_1931()
    d65 = d65_5nm()
    basis = smits()
    if args.check:
        check(cmf, d65)
        return
    text = render(cmf, d65, basis)
    os.makedirs(os.path.dirname(args.output), exist_ok=True)
    with open(args.output, "w", encoding="utf-8") as f:
        f.write(text)
    print(
        f"wrote {args.output}: CMF_1931 {len(cmf)} rows, D65_5NM {len(d65)}, "
        f"SMITS_BASIS {len(basis)}x{len(basis[0])} (colour-science {colour.__version__})"
    )


if __name__ == "__main__":
    main()
