"""Limit-equilibrium references (rockdem.analysis) against the published numbers: V2–V5.

    python validation/limit_equilibrium.py [--quick]

Prints one table per case and exits 1 if a gating row is outside its tolerance. Everything is
closed-form or semi-analytical and takes well under a second, so ``--quick`` is the same run
(accepted for a uniform ``rockdem validate`` interface).

Tolerances
----------
* V2 Hoek & Bray plane failure: FS to 4 significant figures, |FS − published| ≤ 0.0005 (the
  issue's "LE utility matching Hoek & Bray to 4 significant figures"); the published geometry
  (z, A, W) to half a unit of its last printed digit.
* V3 Newmark: ± 0.1 % on displacements and stop times (VALIDATION.md allows ± 2 % for the
  DEM runs; the LE utility must be much tighter than the solvers it checks). The sampled-record
  rows run the general integrator on the sinusoid sampled every 1 ms.
* V5 Hoek & Bray wedge (3D, vector method): FS to the published four decimals (± 0.0005;
  VALIDATION.md allows ± 1 %), the wedge's vertices to their printed four decimals and its
  volume to ± 0.01 % (the published 6698.165 m³ comes from the rounded vertices).
* V4 toppling: T1–T3 modes exact; Goodman–Bray mode pattern exact at limit equilibrium;
  φ_crit within ± 0.02° of the published 38.15°. The published equations evaluated exactly
  with the published inputs (a1 = 5.0, a2 = 5.2, b = 1.0 m, the 16 heights) give
  φ_crit = 38.134°: 0.016° below the book. At the book's 38.15° the toe force is −15.8 kN/m,
  0.33 % of the largest interblock force (4804 kN/m), which is the size of the rounding of a
  hand calculation; a gating row checks that |P_0(38.15°)| / max P ≤ 0.5 %. The ± 0.01° asked
  for in the work brief cannot be met without changing the published equations or inputs
  (info rows show what rounding a1, a2, b does to φ_crit).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from common import Check, print_table, print_verdict  # noqa: E402

from rockdem.analysis import (  # noqa: E402
    HOEK_BRAY_BOLT,
    HOEK_BRAY_PLANE,
    ToppleGeometry,
    classify_block,
    critical_friction_angle,
    goodman_bray,
    goodman_bray_example,
    incline_yield,
    newmark_pulse,
    newmark_record,
    newmark_sinusoid,
    plane_failure,
    plane_geometry,
    step_constants,
    stepped_heights,
    wedge_factor_of_safety,
    wedge_geometry,
)

G = 9.81
FS_TOL = 5e-4  # 4 significant figures
NEWMARK_REL = 1e-3
PHI_PUBLISHED = 38.15
PHI_TOL = 0.02  # degrees (see the module doc)
P0_REL_LIMIT = 0.005
V4_PATTERN = ["slide"] * 3 + ["topple"] * 10 + ["stable"] * 3


def v2_rows(quick: bool = False) -> list[Check]:
    ex = dict(HOEK_BRAY_PLANE)
    g = plane_geometry(30.0, 60.0, 30.0, 9.0)
    z = g.crack_depth
    rows = [
        Check("crack depth z", 14.8038, z, 5e-5, "abs", "m"),
        Check("plane length A", 30.3923, g.plane_length, 5e-5, "abs", "m"),
        Check("weight W", 8410.47, g.weight(25.5e3) / 1e3, 5e-3, "abs", "kN/m"),
    ]
    for case, kw, expected in (
        ("FS dry", {}, 1.347),
        ("FS crack full of water", dict(water_depth=z), 0.794),
        ("FS dry + bolt 1000 kN/m at 36°", dict(HOEK_BRAY_BOLT), 1.695),
        ("FS full crack + bolt", dict(water_depth=z, **HOEK_BRAY_BOLT), 1.000),
    ):
        r = plane_failure(**ex, **kw)
        rows.append(
            Check(
                case,
                expected,
                r.fs,
                FS_TOL,
                "abs",
                extra={"U kN/m": r.uplift / 1e3, "V kN/m": r.crack_force / 1e3},
            )
        )
    return rows


def v3_rows(quick: bool = False) -> list[Check]:
    n_inc = incline_yield(20.0, 30.0)
    rows = [Check("yield N = cos20 tan30 - sin20", 0.20051, n_inc, 5e-6, "abs", "g")]
    for label, n, d, t_stop in (
        ("N1 flat mu 0.2", 0.2, 0.14715, 0.50),
        ("N2 incline", n_inc, 0.14652, 0.4987),
    ):
        r = newmark_pulse(0.5, 0.2, n)
        rec = newmark_record([0.0, 0.2, 0.2, 1.0], [0.5 * G, 0.5 * G, 0.0, 0.0], n)
        rows += [
            Check(f"{label} pulse d (closed form)", d, r.displacement, NEWMARK_REL, unit="m"),
            Check(f"{label} pulse stop time", t_stop, r.stop_time, NEWMARK_REL, unit="s"),
            Check(f"{label} pulse d (record)", d, rec.displacement, NEWMARK_REL, unit="m"),
            Check(f"{label} pulse stop (record)", t_stop, rec.stop_time, NEWMARK_REL, unit="s"),
        ]
    s = newmark_sinusoid(0.4, 1.0, 5, n_inc)
    per_cycle = [e.displacement for e in s.episodes]
    t = np.linspace(0.0, 5.0, 5001)
    rec = newmark_record(t, 0.4 * G * np.sin(2 * np.pi * t), n_inc)
    rows += [
        Check("N4 0.4g sin 1 Hz: d per cycle (1st)", 0.12512, per_cycle[0], NEWMARK_REL, unit="m"),
        Check("N4 d per cycle (5th)", 0.12512, per_cycle[-1], NEWMARK_REL, unit="m"),
        Check("N4 total, 5 cycles", 0.62562, s.displacement, NEWMARK_REL, unit="m"),
        Check(
            "N4 total, record sampled at 1 ms",
            0.62562,
            rec.displacement,
            NEWMARK_REL,
            unit="m",
            extra={"episodes": len(rec.episodes)},
        ),
    ]
    return rows


def _mismatches(got, expected) -> float:
    return float(sum(a != b for a, b in zip(got, expected, strict=True)))


def v4_rows(quick: bool = False) -> list[Check]:
    rows = []
    for label, args, mode in (
        ("T1 psi 20 phi 30 1x2", (20, 30, 1, 2), "stable"),
        ("T2 psi 20 phi 30 1x4", (20, 30, 1, 4), "topple"),
        ("T3 psi 35 phi 30 2x2", (35, 30, 2, 2), "slide"),
    ):
        got = classify_block(*args)
        rows.append(
            Check(f"{label}: {mode} (got {got})", 0.0, float(got != mode), 0.5, "max", "miss")
        )
    geo = goodman_bray_example()
    crit = critical_friction_angle(geo)
    at_book = goodman_bray(geo, PHI_PUBLISHED)
    p_max = max(r.p_below for r in at_book.rows)
    pattern = "".join(m[0] for m in crit.modes)
    rows += [
        Check(
            "Goodman-Bray phi_crit (P_0 = 0)",
            PHI_PUBLISHED,
            crit.friction_angle,
            PHI_TOL,
            "abs",
            "deg",
            note="published equations and inputs evaluated exactly give 38.134 deg; the "
            "brief's +-0.01 deg is not reachable (see the script's doc)",
            extra={"bisections": crit.brackets},
        ),
        Check(
            f"mode pattern at phi_crit: {pattern}",
            0.0,
            _mismatches(crit.modes, V4_PATTERN),
            0.5,
            "max",
            "blocks",
            note="expected 1-3 slide, 4-13 topple, 14-16 stable (s/t/s per block, toe first)",
        ),
        Check(
            "|P_0(38.15 deg)| / max interblock force",
            0.0,
            abs(at_book.toe_force) / p_max,
            P0_REL_LIMIT,
            "max",
            extra={"P_0 kN/m": at_book.toe_force / 1e3, "max P kN/m": p_max / 1e3},
        ),
        Check(
            "toppling blocks hold on their bases",
            0.0,
            float(not crit.mechanism.base_holds),
            0.5,
            "max",
            "miss",
        ),
    ]
    # what the rounding of the published a1, a2, b does (diagnostic, not gating)
    a1, a2, b = step_constants(10.0, 56.6, 4.0, 30.0, 35.8)
    for label, (x1, x2, xb) in (
        ("phi_crit, a1 b from 56.6/35.8 deg, a2 5.2", (a1, 5.2, b)),
        ("phi_crit, a1 a2 b from 56.6/4/35.8 deg", (a1, a2, b)),
    ):
        g2 = ToppleGeometry(stepped_heights(16, 10, x1, x2, xb), 10.0, 30.0, xb)
        rows.append(
            Check(
                label,
                PHI_PUBLISHED,
                critical_friction_angle(g2).friction_angle,
                None,
                "info",
                "deg",
                gate=False,
            )
        )
    return rows


def v5_rows(quick: bool = False) -> list[Check]:
    g = wedge_geometry((45.0, 105.0), (70.0, 235.0), (65.0, 185.0), (12.0, 195.0), 40.0)
    published = np.array(
        [[-25.0311, 61.1307, 40.0], [-27.3546, 16.7962, 30.7697], [3.9803, 14.6559, 32.0541]]
    )
    worst = float(np.abs(g.vertices[1:] - published).max())
    rows = [
        Check("vertices A, B, C (largest error)", 0.0, worst, 5e-5, "max", "m"),
        Check("volume", 6698.165, g.volume, 1e-4, "rel", "m³"),
    ]
    for case, kw, expected in (
        ("FS dry, φ1 = φ2 = 35°", dict(friction1=35.0, friction2=35.0), 1.7407),
        (
            "FS c1 24 kPa φ1 20°, c2 48 kPa φ2 30°",
            dict(friction1=20.0, friction2=30.0, cohesion1=24e3, cohesion2=48e3),
            1.8452,
        ),
        ("FS φ 35° with water", dict(friction1=35.0, friction2=35.0, water=True), 0.8025),
    ):
        r = wedge_factor_of_safety(g, 25e3, **kw)
        rows.append(
            Check(
                case,
                expected,
                r.fs,
                FS_TOL,
                "abs",
                extra={"N1 MN": r.normal1 / 1e6, "N2 MN": r.normal2 / 1e6, "mode": r.mode},
            )
        )
    return rows


SECTIONS = (
    ("V2 Hoek & Bray plane failure (LE utility)", v2_rows),
    ("V3 Newmark sliding block (LE utility)", v3_rows),
    ("V4 toppling: single-block chart and Goodman-Bray (LE utility)", v4_rows),
    ("V5 Hoek & Bray wedge (LE utility, 3D)", v5_rows),
)

LEGEND = (
    "legend: abs error in the row's unit; rel error in %; 'max' rows bound the obtained value "
    "(mismatch counts, ratios); info rows report a number without a tolerance"
)


def collect(quick: bool = False, echo: bool = False) -> dict[str, list[Check]]:
    """Every section's checks {title: rows}; ``echo`` prints each table."""
    tables = {}
    for title, fn in SECTIONS:
        t0 = time.perf_counter()
        tables[title] = fn(quick)
        if echo:
            print_table(f"{title} [{time.perf_counter() - t0:.2f} s]", tables[title], LEGEND)
    return tables


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="same as the full run (it is fast)")
    args = p.parse_args(argv)
    tables = collect(args.quick, echo=True)
    rows = [c for v in tables.values() for c in v]
    return print_verdict(rows, "limit equilibrium (V2, V3, V4, V5)")


if __name__ == "__main__":
    sys.exit(main())
