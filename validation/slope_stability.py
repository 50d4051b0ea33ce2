"""Slope stability by the solvers: V2 and V4 by strength reduction, T1–T3 modes, V3 by DEM.

    python validation/slope_stability.py [--quick]

Tables (VALIDATION.md tolerances):

1. V2 Hoek & Bray plane failure by strength reduction of the sliding plane
   (cases/v2_planar_slide.toml), DEM and DDA: dry 1.347 ± 2 %. The water and bolt rows (0.794,
   1.695, 1.000) need the ``[water]`` and ``[[bolt]]`` scene tables of the slope-physics
   branch; until they exist the rows are reported as skipped (info rows, never passing).
2. V4 Goodman–Bray (cases/v4_goodman_bray.toml, φ = 45°): φ_crit = atan(tan 45° / F) within
   ± 1.5° of 38.15°, DEM and DDA.
3. V4 single blocks T1–T3 by DEM and DDA (dynamic, zero damping, 1 s): the mode of the chart
   (stable / topple / slide) from the block's rotation (> 2°: topples) and the slip of its
   down-slope bottom corner (> 1 cm: slides). A diagnostic row compares the T3 slip with
   a t²/2, a = g (sin ψ − cos ψ tan φ).
4. V3 Newmark by DEM (zero damping): N1, N2, N4 permanent displacement ± 2 % of
   rockdem.analysis.newmark.
5. The seismic case (cases/seismic_newmark.toml) through `rockdem run` (± 2 % of Newmark) and its
   static factor by `rockdem fos` (tan 30° / tan 20° = 1.5863 ± 2 %).
6. The slope cut by two joint sets (cases/jointed_slope_fos.toml): factor by strength reduction
   (no analytic value); gating: the bracket is consistent (lowest unstable trial above the
   highest stable one, width ≤ tolerance) and the factor does not exceed the planar
   limit-equilibrium factor tan φ_J1 / tan 35° of the admissible slab slide by more than 2 %.

``--quick`` uses a bracket tolerance of 0.02 instead of 0.01 on the two-set slope (the other
rows are the same: each takes seconds).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(ROOT))

from common import Check, print_table, print_verdict  # noqa: E402
from dda_common import newmark_scene, relative_slide  # noqa: E402
from v4_cases import PHI_CRIT, single_block_scene  # noqa: E402

import rockdem  # noqa: E402
from rockdem.analysis import (  # noqa: E402
    HOEK_BRAY_BOLT,
    HOEK_BRAY_PLANE,
    incline_yield,
    newmark_pulse,
    newmark_sinusoid,
    plane_failure,
)
from rockdem.fos import factor_of_safety  # noqa: E402

CASES = ROOT / "cases"
FOS_REL = 0.02  # V2 strength reduction ± 2 %
PHI_ABS = 1.5  # V4 φ_crit ± 1.5°
NEWMARK_REL = 0.02  # V3 ± 2 %
V2_PUBLISHED = {"dry": 1.347, "water": 0.794, "bolt": 1.695, "water+bolt": 1.000}
V2_CRACK_DEPTH = 14.803847577293368  # m, z of the worked example (rockdem.analysis.planar)
T_MODES = (
    ("T1 psi 20 phi 30 1x2", (20.0, 30.0, 1.0, 2.0), "stable"),
    ("T2 psi 20 phi 30 1x4", (20.0, 30.0, 1.0, 4.0), "topple"),
    ("T3 psi 35 phi 30 2x2", (35.0, 30.0, 2.0, 2.0), "slide"),
)
#: Mode thresholds after 1 s: rotation (deg) and slip of the down-slope bottom corner (m).
TOPPLE_DEG = 2.0
SLIDE_M = 0.01
G = 9.81


def _fos_extra(r) -> dict:
    lo, hi = r.bracket
    return {"lo": lo, "hi": hi, "trials": len(r.trials), "wall s": round(r.wall_s, 2)}


def v2_scene(variant: str):
    """cases/v2_planar_slide.toml with water in the crack and/or the 1000 kN/m bolt at 36°.

    Water: a phreatic surface from the toe to the crack top (z_w = 30 m at the crack) gives
    p = γw (z_w − z) on the block faces: hydrostatic in the crack, falling linearly to zero at
    the toe along the plane, as Hoek & Bray assume (zero on the dry face above it). Bolt: from a
    point in the block to a point in the base, at 36° to the plane normal, leaning up-slope,
    pretensioned to its yield force 1000 kN/m (a soft bolt: the force stays ~constant).
    """
    sc = rockdem.load_scene(CASES / "v2_planar_slide.toml")
    if "water" in variant:
        from rockdem.scene import Water

        x_crack = 30.0 / math.tan(math.radians(60.0)) + 9.0
        sc.water = Water(surface=[[0.0, 0.0], [x_crack, 30.0]], unit_weight=9810.0)
    if "bolt" in variant:
        from rockdem.scene import Bolt

        a30, a36 = math.radians(30.0), math.radians(36.0)
        n = np.array([-math.sin(a30), math.cos(a30)])  # plane normal, into the block
        u = np.array([math.cos(a30), math.sin(a30)])  # up the plane
        f = -math.cos(a36) * n + math.sin(a36) * u  # force on the block, towards the base
        q = 15.0 * u
        sc.bolts = [
            Bolt(
                name="bolt",
                a=(q - 5.0 * f).tolist(),
                b=(q + 5.0 * f).tolist(),
                blocks=["wedge", "base"],
                stiffness=1e7,
                yield_force=1e6,
                pretension=1e6,
            )
        ]
    return sc


def v2_expected(variant: str) -> float:
    kw = {}
    if "water" in variant:
        kw["water_depth"] = V2_CRACK_DEPTH
    if "bolt" in variant:
        kw.update(HOEK_BRAY_BOLT)
    return plane_failure(**dict(HOEK_BRAY_PLANE), **kw).fs


def v2_rows(quick: bool = False) -> list[Check]:
    rows = []
    for method in ("dem", "dda"):
        r = factor_of_safety(CASES / "v2_planar_slide.toml", joints=["plane"], solver=method)
        rows.append(
            Check(
                f"V2 dry, SRF of the plane [{method.upper()}]",
                V2_PUBLISHED["dry"],
                r.factor if r.factor is not None else math.nan,
                FOS_REL,
                extra=_fos_extra(r),
            )
        )
    for variant in ("water", "bolt", "water+bolt"):
        label = f"V2 {variant}, SRF of the plane [DEM]"
        r = factor_of_safety(v2_scene(variant), joints=["plane"], solver="dem")
        rows.append(
            Check(
                label,
                V2_PUBLISHED[variant],
                r.factor if r.factor is not None else math.nan,
                FOS_REL,
                extra=_fos_extra(r),
                note=f"LE utility: {v2_expected(variant):.4f}",
            )
        )
    return rows


def v4_rows(quick: bool = False) -> list[Check]:
    rows = []
    phi0 = 45.0
    for method in ("dem", "dda"):
        r = factor_of_safety(CASES / "v4_goodman_bray.toml", solver=method)
        phi = (
            math.degrees(math.atan(math.tan(math.radians(phi0)) / r.factor))
            if r.factor is not None
            else math.nan
        )
        extra = _fos_extra(r)
        extra["F"] = r.factor
        rows.append(
            Check(
                f"V4 Goodman-Bray phi_crit = atan(tan45/F) [{method.upper()}]",
                PHI_CRIT,
                phi,
                PHI_ABS,
                "abs",
                "deg",
                extra=extra,
            )
        )
    return rows


def block_mode(result, psi: float, b: float) -> tuple[str, float, float]:
    """(mode, rotation deg, slip m) of the single block after the run."""
    h = result.history["block"]
    a = math.radians(psi)
    e1 = np.array([math.cos(a), -math.sin(a)])
    th = float(h["rotation"][-1])
    c0 = np.array([h["x"][0], h["y"][0]])
    c1 = np.array([h["x"][-1], h["y"][-1]])
    corner0 = 2.0 * e1 + b * e1  # down-slope bottom corner (v4_cases.single_block_scene)
    rel = corner0 - c0
    rot = np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]])
    corner1 = c1 + rot @ rel
    slip = float(np.dot(corner1 - corner0, e1))
    deg = abs(math.degrees(th))
    topples, slides = deg > TOPPLE_DEG, slip > SLIDE_M
    mode = {
        (False, False): "stable",
        (True, False): "topple",
        (False, True): "slide",
        (True, True): "slide_and_topple",
    }[(topples, slides)]
    return mode, deg, slip


def t_rows(quick: bool = False) -> list[Check]:
    rows = []
    for method in ("dem", "dda"):
        for label, (psi, phi, b, h), mode in T_MODES:
            t0 = time.perf_counter()
            res = rockdem.run(single_block_scene(psi, phi, b, h, method), progress=False)
            got, deg, slip = block_mode(res, psi, b)
            rows.append(
                Check(
                    f"{label}: {mode} [{method.upper()}] (got {got})",
                    0.0,
                    float(got != mode),
                    0.5,
                    "max",
                    "miss",
                    extra={
                        "rot deg": deg,
                        "slip m": slip,
                        "wall s": round(time.perf_counter() - t0, 2),
                    },
                )
            )
            if mode == "slide":
                a = G * (
                    math.sin(math.radians(psi))
                    - math.cos(math.radians(psi)) * math.tan(math.radians(phi))
                )
                rows.append(
                    Check(
                        f"{label}: slip(1 s) = a/2 [{method.upper()}] (diagnostic)",
                        0.5 * a,
                        slip,
                        0.02,
                        unit="m",
                        gate=False,
                        note="undamped DEM: the square block rocks while it slides and runs "
                        "ahead (with [contact] normal_damping = 0.05: +3 %)"
                        if method == "dem"
                        else "",
                    )
                )
    return rows


def newmark_expected(case: str) -> float:
    if case == "N1":
        return newmark_pulse(0.5, 0.2, 0.2).displacement
    n = incline_yield(20.0, 30.0)
    if case == "N2":
        return newmark_pulse(0.5, 0.2, n).displacement
    return newmark_sinusoid(0.4, 1.0, 5, n).displacement


def v3_rows(quick: bool = False) -> list[Check]:
    rows = []
    for case in ("N1", "N2", "N4"):
        sc, along = newmark_scene(case, method="dem")
        t0 = time.perf_counter()
        res = rockdem.run(sc, progress=False)
        d = float(relative_slide(res, along)[-1])
        rows.append(
            Check(
                f"V3 {case} permanent d [DEM]",
                newmark_expected(case),
                d,
                NEWMARK_REL,
                unit="m",
                extra={
                    "steps": res.summary["steps"],
                    "wall s": round(time.perf_counter() - t0, 2),
                    "E resid": res.summary["energy"]["relative_residual"],
                },
            )
        )
    return rows


def seismic_rows(quick: bool = False) -> list[Check]:
    path = CASES / "seismic_newmark.toml"
    res = rockdem.run(rockdem.load_scene(path), progress=False)
    th = math.radians(20.0)
    d = float(relative_slide(res, -np.array([math.cos(th), math.sin(th)]))[-1])
    r = factor_of_safety(path, solver="dem")
    static = math.tan(math.radians(30.0)) / math.tan(th)
    return [
        Check("seismic case: permanent d (run)", newmark_expected("N2"), d, NEWMARK_REL, unit="m"),
        Check(
            "seismic case: static F (fos) = tan30/tan20",
            static,
            r.factor if r.factor is not None else math.nan,
            FOS_REL,
            extra=_fos_extra(r),
        ),
    ]


def two_set_rows(quick: bool = False) -> list[Check]:
    tol = 0.02 if quick else 0.01
    planar = math.tan(math.radians(42.0)) / math.tan(math.radians(35.0))
    rows = []
    for method in ("dem", "dda"):
        r = factor_of_safety(CASES / "jointed_slope_fos.toml", solver=method, tolerance=tol)
        lo, hi = r.bracket
        stable = [t.factor for t in r.trials if t.stable]
        unstable = [t.factor for t in r.trials if not t.stable]
        consistent = bool(stable and unstable and max(stable) < min(unstable))
        f = r.factor if r.factor is not None else math.nan
        m = method.upper()
        rows += [
            Check(f"two-set slope: F (SRF, all joints) [{m}]", planar, f, None, "info",
                  extra=_fos_extra(r)),
            Check(
                f"two-set slope: bracket width <= tolerance [{m}]",
                0.0,
                (hi - lo) if r.factor is not None else math.nan,
                tol * (1 + 1e-9),
                "max",
            ),
            Check(f"two-set slope: stable trials below unstable [{m}]", 0.0,
                  float(not consistent), 0.5, "max"),
            Check(
                f"two-set slope: F / F_planar(J1) (upper bound) [{m}]",
                1.0,
                f / planar,
                1.0 + FOS_REL,
                "max",
                note=f"F_planar = tan 42 / tan 35 = {planar:.4f} (slab sliding on J1 is "
                "admissible)",
            ),
        ]  # fmt: skip
    return rows


SECTIONS = (
    ("1. V2 plane failure by strength reduction", v2_rows),
    ("2. V4 Goodman-Bray critical friction by strength reduction", v4_rows),
    ("3. V4 single blocks T1-T3 by DEM and DDA", t_rows),
    ("4. V3 Newmark by DEM", v3_rows),
    ("5. seismic Newmark case (run and static fos)", seismic_rows),
    ("6. slope cut by two joint sets", two_set_rows),
)


def collect(quick: bool = False, echo: bool = False) -> dict[str, list[Check]]:
    """Every section's rows {title: rows}; ``echo`` prints each table as it is done."""
    import warnings

    tables = {}
    for title, fn in SECTIONS:
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            tables[title] = fn(quick)
        if echo:
            print_table(f"{title} [{time.perf_counter() - t0:.1f} s]", tables[title])
    return tables


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="coarser bracket on the two-set slope")
    args = p.parse_args(argv)
    tables = collect(args.quick, echo=True)
    rows = [c for v in tables.values() for c in v]
    return print_verdict(rows, "slope stability (V2, V3, V4 by the solvers)")


if __name__ == "__main__":
    sys.exit(main())
