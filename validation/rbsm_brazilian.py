"""Brazilian disc (RBSM, static, event by event): splitting crack and failure load.

    python validation/rbsm_brazilian.py [--quick]

A disc of diameter D = 1 m (unit thickness, plane stress, E = 10 GPa, ν = 0.2) meshed in
Voronoi cells, loaded between two rigid platens on flats of half-angle 6° (the bottom platen
fixed, the top one driven down by 3 mm over the run, 60 load steps); bonds: tensile strength
ft = 5 MPa, cohesion 10 MPa, friction 30° (residual friction 30°, residual cohesion 0). The
cells within 0.1 D of the platens are elastic (unbreakable bonds): without them the first
failures are local crushing at the edges of the flats, not the splitting crack.

Reported: the peak platen force P (N/m) and 2P/(πD t) against ft (the indirect tensile
strength is exact for an elastic disc under point loads; RBSM networks fail earlier because
the face stresses of a random network scatter around the continuum stress), where the first
break is and in which mode, and whether the tension cracks within |x| < 0.1 D span the disc
(each band of 0.1 D between y = −0.3 D and 0.3 D holds a broken point).
Gating: the first break is in tension near the axis, the crack spans the centre, and
2P/(πD)/ft lies within [0.6, 1.2] (a plausibility band, not a validation of the strength).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from common import Check, print_table  # noqa: E402
from rbsm_common import brazilian_scene  # noqa: E402

from rockdem.model.model import build_model  # noqa: E402
from rockdem.solvers.rbsm.driver import RbsmSolver  # noqa: E402

FT = 5e6
D = 1.0


def brazilian(n_per_d: int, seed: int = 1) -> dict:
    t0 = time.perf_counter()
    model = build_model(brazilian_scene(D / n_per_d, D=D, ft=FT, seed=seed))
    s = RbsmSolver(model)
    status = s.advance(1.0)
    wall = time.perf_counter() - t0
    nonfree = list(np.flatnonzero(model.blocks.kind != 0))
    k = nonfree.index(model.blocks.index("platen"))
    P = -np.array([r[1][k, 1] for r in s.path])
    p_max = float(P.max())
    ev = s.events
    xs = np.array([e["x"] for e in ev])
    ys = np.array([e["y"] for e in ev])
    tension = np.array([e["mode"] == "tension" for e in ev])
    axis = tension & (np.abs(xs) < 0.1 * D)
    bands = np.arange(-0.3, 0.3, 0.1) * D
    spans = bool(np.all([np.any(axis & (ys >= y) & (ys < y + 0.1 * D)) for y in bands]))
    return {
        "status": status,
        "cells": model.blocks.n_blocks,
        "p_max": p_max,
        "ratio": 2.0 * p_max / (math.pi * D) / FT,
        "first_mode": ev[0]["mode"] if ev else "",
        "first_x": ev[0]["x"] if ev else math.nan,
        "first_y": ev[0]["y"] if ev else math.nan,
        "crack_spans": spans,
        "broken": len(ev),
        "tension": int(tension.sum()),
        "solves": s.ledger()["solves"],
        "wall": wall,
    }


def rows(quick: bool) -> list[Check]:
    out = []
    for n in (14,) if quick else (14, 20, 30):
        r = brazilian(n)
        extra = {
            "cells": r["cells"],
            "P_max N/m": r["p_max"],
            "first break": f"{r['first_mode']} at ({r['first_x']:.3f}, {r['first_y']:.3f})",
            "crack spans": r["crack_spans"],
            "broken pts": r["broken"],
            "tension pts": r["tension"],
            "solves": r["solves"],
            "wall s": r["wall"],
        }
        ok = r["first_mode"] == "tension" and abs(r["first_x"]) < 0.1 * D and r["crack_spans"]
        out.append(Check(f"D/h = {n}: 2P/(πD)/ft", 1.0, r["ratio"], 0.4, extra=extra))
        out.append(Check(f"D/h = {n}: splitting crack (1 = yes)", 1.0, float(ok), 0.01,
                         kind="abs"))  # fmt: skip
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args(argv)
    table = rows(args.quick)
    print_table("Brazilian disc, RBSM static (ft = 5 MPa, D = 1 m)", table)
    bad = [c for c in table if c.gate and not c.passed]
    print("Brazilian:", "FAIL" if bad else "pass")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
