"""Explicit step cost with bonds (dynamic RBSM) relative to contacts only, same block set.

    python benchmarks/rbsm_dem_cost.py                  # N = 1e3, 1e4 cells, 200 steps
    python benchmarks/rbsm_dem_cost.py --sizes 1000 --steps 400
    python benchmarks/rbsm_dem_cost.py --cells voronoi

Model: a square region meshed into N cells (quad by default; 0.1 m, E = 1 GPa, ν = 0.2,
density 2500 kg/m³) on a fixed rigid base, gravity, one Coulomb joint (kn = ks = 1e9 Pa/m,
30°), Cundall local damping 0.8, method = "dem". Two runs of the same blocks:

* contacts only — no [[bond]]: the cells rest on each other through ordinary contacts;
* bonded — [[bond]] rock–rock and rock–base (infinite strength): every shared face is a bond,
  its contacts are still detected but skipped (the bond carries the face).

Both runs use the same Δt (the smaller of the two critical steps), so the per-step figures
compare like with like. Printed per N: blocks, contacts, bond points, ns per step per block for
both runs, the ratio, and the bond kernel alone (rbsm.kernels.bond_step, same state) in ns per
bond point. The script only measures and prints.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

import rockdem
from rockdem.model.model import build_model
from rockdem.scene import Bond, Mesh
from rockdem.solvers.dem.driver import DemSolver
from rockdem.solvers.rbsm import kernels as RK


def scene(n: int, cells: str, bonded: bool, dt=None) -> rockdem.Scene:
    side = math.sqrt(n) * 0.1
    return rockdem.Scene(
        scene=rockdem.SceneInfo(name=f"rbsm dem {n}", gravity=[0.0, -9.81]),
        materials=[
            rockdem.Material(name="rock", density=2500.0, young=1e9, poisson=0.2),
            rockdem.Material(name="base", density=2500.0),
        ],
        joints=[
            rockdem.Joint(name="j", law="coulomb", params={"kn": 1e9, "ks": 1e9, "friction": 30.0})
        ],
        blocks=[
            rockdem.Block(
                name="base",
                material="base",
                fixed=True,
                vertices=[[-0.2, -0.2], [side + 0.2, -0.2], [side + 0.2, 0.0], [-0.2, 0.0]],
            )
        ],
        meshes=[
            Mesh(
                material="rock",
                region=[[0, 0], [side, 0], [side, side], [0, side]],
                cells=cells,
                size=0.1,
                seed=1,
            )
        ],
        bonds=(
            [
                Bond(name="rock", between=["rock", "rock"], plane="stress"),
                Bond(name="base", between=["rock", "base"], plane="stress"),
            ]
            if bonded
            else []
        ),
        solver=rockdem.Solver(
            method="dem", duration=1.0, dt=dt, damping={"kind": "local", "factor": 0.8}
        ),
        output=rockdem.Output(figure=False, contacts=False, checkpoint="none"),
    )


def timed(solver: DemSolver, steps: int) -> float:
    """Seconds per step over ``steps`` steps (after 20 warm-up steps)."""
    dt = solver.dt
    solver.advance(solver.time + 20 * dt)
    t0 = time.perf_counter()
    status = solver.advance(solver.time + steps * dt)
    elapsed = time.perf_counter() - t0
    assert status == 0, solver.failure_message(status)
    return elapsed / steps


def run(n: int, cells: str, steps: int) -> dict:
    t0 = time.perf_counter()
    m_bond = build_model(scene(n, cells, True))
    m_free = build_model(scene(n, cells, False))
    t_build = time.perf_counter() - t0
    s_bond = DemSolver(m_bond)
    s_free = DemSolver(m_free)
    dt = min(s_bond.dt, s_free.dt)
    s_bond = DemSolver(build_model(scene(n, cells, True, dt)))
    s_free = DemSolver(build_model(scene(n, cells, False, dt)))
    per_bond = timed(s_bond, steps)
    per_free = timed(s_free, steps)
    # The bond kernel alone on the bonded run's state (its own buffers: a copy of the tuple).
    arrays = tuple(a.copy() for a in s_bond.bonds.arrays)
    frc = np.zeros_like(s_bond.frc)
    RK.bond_step(arrays, s_bond.pos, frc, 0.0, 0)
    reps = 50
    t0 = time.perf_counter()
    for k in range(reps):
        RK.bond_step(arrays, s_bond.pos, frc, 0.0, k + 1)
    per_kernel = (time.perf_counter() - t0) / reps
    nb = m_bond.blocks.n_blocks
    npt = m_bond.bonds.n_points
    return {
        "N": nb,
        "build s": t_build,
        "contacts": int(s_free.isim[1]),
        "bond points": npt,
        "free ns/step/block": 1e9 * per_free / nb,
        "bonded ns/step/block": 1e9 * per_bond / nb,
        "ratio": per_bond / per_free,
        "bond_step ns/point": 1e9 * per_kernel / npt,
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[1000, 10000])
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--cells", default="quad", choices=["quad", "voronoi", "triangle"])
    args = ap.parse_args(argv)
    rows = [run(n, args.cells, args.steps) for n in args.sizes]
    keys = list(rows[0])
    print(f"explicit step cost, bonded vs contacts only ({args.cells} cells, {args.steps} steps)")
    print(" | ".join(f"{k:>20}" for k in keys))
    for r in rows:
        print(
            " | ".join(f"{r[k]:>20.4g}" if isinstance(r[k], float) else f"{r[k]:>20}" for k in keys)
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
