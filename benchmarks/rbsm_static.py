"""Static RBSM cost from 10³ to 10⁵ cells, and the explicit bond kernel cost per step.

    python benchmarks/rbsm_static.py                  # N = 1e3, 1e4, 1e5
    python benchmarks/rbsm_static.py --sizes 1000 10000

Model: a square Voronoi specimen (N cells, side √N × 0.1 m, E = 1 GPa, ν = 0.2, plane stress)
between a fixed rigid base and a rigid platen pushed down (the uniaxial scene of the V7
validation). Phases: mesh + model build (cells → blocks, shared faces, bond table), solver setup
(sparsity pattern and the equilibrium at t = 0), one assembly + sparse LU factorisation alone
(the matrix is symmetric positive definite: SuperLU, minimum degree on Aᵀ + A, diagonal
pivots), and two load steps (the factorisation is reused while no bond state changes: a
triangular solve and the failure checks only).
The explicit bond kernel (rbsm.kernels.bond_forces) is timed over 200 calls on the same bonds.
The script only measures and prints.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "validation"))

from rbsm_common import uniaxial_scene  # noqa: E402

from rockdem.model.model import build_model  # noqa: E402
from rockdem.solvers.rbsm import kernels as RK  # noqa: E402
from rockdem.solvers.rbsm.driver import RbsmSolver  # noqa: E402


def run(n: int) -> dict:
    side = math.sqrt(n) * 0.1
    scene = uniaxial_scene("voronoi", 0.1, W=side, H=side, nu=0.2, d=1e-5 * side)
    t0 = time.perf_counter()
    model = build_model(scene)
    t_build = time.perf_counter() - t0
    t0 = time.perf_counter()
    s = RbsmSolver(model)  # includes the equilibrium at t = 0 (no load: one factorisation)
    t_setup = time.perf_counter() - t0
    t0 = time.perf_counter()
    s.advance(0.5)
    t_first = time.perf_counter() - t0
    t0 = time.perf_counter()
    s.advance(1.0)
    t_next = time.perf_counter() - t0
    s._lu_key = None
    t0 = time.perf_counter()
    lu = s._factor(s.pstate, s.sdir)  # assembly + factorisation alone
    t_factor = time.perf_counter() - t0
    p = model.bonds.point_arrays(model.blocks.centroid)
    npt = model.bonds.n_points
    pos = np.zeros((model.blocks.n_blocks, 3))
    pos[:, :2] = model.blocks.centroid + s.u[:, :2]
    pos[:, 2] = s.u[:, 2]
    pstate = np.zeros(npt, np.int8)
    phist = np.zeros((npt, RK.N_PHIST))
    frc = np.zeros_like(pos)
    retire = np.array([np.inf, np.inf])
    args = (p["a"], p["b"], p["ra"], p["rb"], p["normal"], p["w"], p["kn"], p["ks"], p["strength"])
    RK.bond_forces(npt, pos, *args, pstate, phist, retire, frc)  # compile
    reps = 200
    t0 = time.perf_counter()
    for _ in range(reps):
        frc[:] = 0.0
        RK.bond_forces(npt, pos, *args, pstate, phist, retire, frc)
    t_kernel = (time.perf_counter() - t0) / reps
    return {
        "cells": model.blocks.n_blocks - 2,
        "bonds": model.bonds.n_bonds,
        "dof": s.n_free,
        "nnz(K)": s._nnz,
        "nnz(L+U)": lu.L.nnz + lu.U.nnz if lu is not None else 0,
        "build s": t_build,
        "setup+t0 s": t_setup,
        "factorise s": t_factor,
        "1st step s": t_first,
        "next step s": t_next,
        "kernel ms/step": 1e3 * t_kernel,
        "ns/point/step": 1e9 * t_kernel / npt,
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[1000, 10000, 100000])
    args = ap.parse_args(argv)
    rows = []
    for n in args.sizes:
        r = run(n)
        rows.append(r)
        print(", ".join(f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}"
                        for k, v in r.items()), flush=True)  # fmt: skip
    keys = list(rows[0])
    width = {k: max(len(k), *(len(f"{r[k]:.4g}" if isinstance(r[k], float) else str(r[k]))
                              for r in rows)) for k in keys}  # fmt: skip
    print()
    print("  ".join(k.rjust(width[k]) for k in keys))
    for r in rows:
        print("  ".join((f"{r[k]:.4g}" if isinstance(r[k], float) else str(r[k])).rjust(width[k])
                        for k in keys))  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
