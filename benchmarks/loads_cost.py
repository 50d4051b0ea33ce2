"""Cost of the slope loads in a DEM step: water pressure on every block, and bolts.

    python benchmarks/loads_cost.py [--side 30] [--steps 400]

Model: a square domain cut by two persistent joint sets into side × side blocks (1 m), the
lowest row fixed, settling under gravity; variants: dry; a water table at mid height (about
half the blocks wet, every block's outline integrated every step); the same dry model with one
bolt per block column. Kernels are compiled before timing. Printed: µs per step, µs per step
and block (CPU time of this process), and the loads kernel timed alone (µs per call and its
share of a step) — the share is the robust figure on a shared machine, where whole-step times
of two runs differ by 10–20 %. Timed from Python, each call also pays numba's dispatch
(a few µs: all of the "dry" figure); inside the compiled step the dry model's loads call is one
branch.
"""

from __future__ import annotations

import argparse
import time

import rockdem
from rockdem.interactions import loads as L
from rockdem.model.model import build_model
from rockdem.solvers.dem.driver import DemSolver


def make_scene(side: int, water: bool, bolts: bool) -> rockdem.Scene:
    n = side
    s = rockdem.Scene(
        scene=rockdem.SceneInfo(name="loads", gravity=(0.0, -9.81)),
        materials=[rockdem.Material(name="rock", density=2600.0)],
        joints=[
            rockdem.Joint(name=name, law="coulomb", params=dict(kn=1e9, ks=1e9, friction=35.0))
            for name in ("j", "default")
        ],
        domain=rockdem.Domain(
            material="rock",
            vertices=[[0.0, 0.0], [float(n), 0.0], [float(n), float(n)], [0.0, float(n)]],
            fixed_blocks=tuple(f"block{k}" for k in range(1, n + 1)),
        ),
        jointsets=[
            rockdem.JointSet(joint="j", angle=0.0, spacing=1.0),
            rockdem.JointSet(joint="j", angle=90.0, spacing=1.0),
        ],
        solver=rockdem.Solver(method="dem", duration=1.0),
        output=rockdem.Output(figure=False, contacts=False, checkpoint="none"),
        water=rockdem.Water(surface=[[0.0, n / 2.0], [float(n), n / 2.0]]) if water else None,
        bolts=[
            rockdem.Bolt(
                name=f"B{k}", a=(k + 0.5, 1.5), b=(k + 0.5, 0.5), stiffness=1e8, pretension=1e4
            )
            for k in range(n)
        ]
        if bolts
        else [],
    )
    return s


def cpu_per_step(side: int, steps: int, **kw) -> tuple[float, float, int]:
    """CPU seconds per whole step, and per call of the loads kernel alone; block count."""
    solver = DemSolver(build_model(make_scene(side, **kw)))
    solver.advance(1.0, pause_step=5)  # compile and settle the buffers
    t0 = time.process_time()
    solver.advance(1.0, pause_step=5 + steps)
    per_step = (time.process_time() - t0) / steps
    b = solver.model.blocks
    frc = solver.frc.copy()
    lacc = solver.lacc.copy()
    la = solver.loads
    state = la.bolt_state.copy()
    args = (b.kind, b.radius, frc, la.lcfg, lacc, la.outline_offsets, la.outline_body, la.surface,
            la.bolt_blocks, la.bolt_par, state)  # fmt: skip
    t0 = time.process_time()
    for k in range(steps):
        L.apply_loads(k + 10, solver.pos, *args)
    per_call = (time.process_time() - t0) / steps
    return per_step, per_call, b.n_blocks


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--side", type=int, default=30)
    p.add_argument("--steps", type=int, default=400)
    args = p.parse_args()
    rows = []
    for label, kw in (
        ("dry", dict(water=False, bolts=False)),
        ("water table", dict(water=True, bolts=False)),
        (f"{args.side} bolts", dict(water=False, bolts=True)),
    ):
        rows.append((label, *cpu_per_step(args.side, args.steps, **kw)))
    print(
        f"{'variant':<14} {'blocks':>7} {'µs/step':>10} {'µs/step/block':>14} "
        f"{'loads µs/call':>14} {'loads share':>12}"
    )
    for label, t, t_loads, nb in rows:
        print(
            f"{label:<14} {nb:>7} {t * 1e6:>10.1f} {t * 1e6 / nb:>14.3f} {t_loads * 1e6:>14.2f} "
            f"{t_loads / t:>11.1%}"
        )


if __name__ == "__main__":
    main()
