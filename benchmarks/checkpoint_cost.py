"""Cost of a checkpoint for ~1e4 blocks, against the wall time between checkpoints.

Run::

    python benchmarks/checkpoint_cost.py               # ~1e4 bricks
    python benchmarks/checkpoint_cost.py --blocks 100000 --steps 100

A running-bond brick wall (0.4 m x 0.2 m bricks, zero gaps, on a fixed base, gravity, local
damping 0.8, Coulomb joints kn = ks = 1e10 Pa/m) is built in Python and advanced a few hundred
steps so that the contact list is the settled one. Then, best and median of several repeats:

* ``checkpoint_state()`` (copies of the state arrays),
* ``write_checkpoint`` (one atomic ``.npz``: temporary file, write, fsync, rename, fsync of
  the folder) — what the runner does at each checkpoint, with the history file's fsync,
* the same with the history appender's sync after appending one record,
* ``read_checkpoint`` + ``restore_state`` (the cost of ``--resume``),

and the figures they are compared with: the default interval between checkpoints (60 s of
wall time, ``[output] checkpoint``), so the overhead is write time / 60 s; the step rate, so
the same in steps; and the per-step cost of the copy the kernel keeps to undo a failing step.
Nothing is asserted: this script only measures and prints (target: ≤ 5 %).
"""

from __future__ import annotations

import os

for _v in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import math  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

import rockdem  # noqa: E402
from rockdem.core import codes  # noqa: E402
from rockdem.io.checkpoint import (  # noqa: E402
    CHECKPOINT_FILE,
    HistoryAppender,
    read_checkpoint,
    scene_fingerprint,
    write_checkpoint,
)
from rockdem.model.model import build_model  # noqa: E402
from rockdem.scene import DEFAULT_CHECKPOINT_SECONDS  # noqa: E402
from rockdem.solvers.dem import state as S  # noqa: E402
from rockdem.solvers.dem.driver import DemSolver  # noqa: E402

UNIT = 0.2  # m: brick height and half length; every coordinate is an integer multiple


def wall_scene(n_target: int) -> rockdem.Scene:
    """Running-bond wall of about ``n_target`` bricks, twice as wide as high."""
    n_rows = max(1, round(math.sqrt(n_target)))  # 0.4 m bricks, 0.2 m courses: W = 2 H
    n_cols = max(2, round(n_target / n_rows))
    blocks = [
        rockdem.Block(
            name="base",
            material="rock",
            fixed=True,
            vertices=[[-UNIT, -UNIT], [(2 * n_cols + 1) * UNIT, -UNIT],
                      [(2 * n_cols + 1) * UNIT, 0.0], [-UNIT, 0.0]],
        )
    ]  # fmt: skip
    for r in range(n_rows):
        y0, y1 = r * UNIT, (r + 1) * UNIT
        # Odd courses start and end with a half brick: straight wall ends.
        edges = (
            list(range(0, 2 * n_cols + 1, 2))
            if r % 2 == 0
            else [0, *range(1, 2 * n_cols, 2), 2 * n_cols]
        )
        for k, (a, b) in enumerate(zip(edges[:-1], edges[1:], strict=True)):
            blocks.append(
                rockdem.Block(
                    name=f"r{r}c{k}",
                    material="rock",
                    vertices=[[a * UNIT, y0], [b * UNIT, y0], [b * UNIT, y1], [a * UNIT, y1]],
                )
            )  # fmt: skip
    return rockdem.Scene(
        scene=rockdem.SceneInfo(name="brick_wall", gravity=(0.0, -9.81)),
        materials=[rockdem.Material(name="rock", density=2500.0)],
        joints=[
            rockdem.Joint(name="j", law="coulomb", params=dict(kn=1e10, ks=1e10, friction=30.0))
        ],
        blocks=blocks,
        solver=rockdem.Solver(
            method="dem", duration=10.0, damping={"kind": "local", "factor": 0.8}
        ),
        output=rockdem.Output(figure=False, contacts=False),
    )


def timed(fn, repeats: int) -> tuple[float, float]:
    """Best and median seconds of ``fn()`` over ``repeats`` calls."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times), statistics.median(times)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--blocks", type=int, default=10_000, help="target brick count")
    p.add_argument("--steps", type=int, default=300, help="steps before and for the step rate")
    p.add_argument("--repeats", type=int, default=7)
    p.add_argument("--dir", help="folder to write checkpoints in (default: a temporary one)")
    args = p.parse_args(argv)

    t0 = time.perf_counter()
    sc = wall_scene(args.blocks)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model = build_model(sc)
    solver = DemSolver(model)
    tiny = DemSolver(build_model(wall_scene(20)))
    tiny.advance(3 * tiny.dt)  # load/compile the kernels outside the timings
    build_s = time.perf_counter() - t0
    solver.advance(solver.time + args.steps * solver.dt)  # settle the contact list
    step_s = math.inf
    for _ in range(3):  # best of three blocks of steps (the machine may be shared)
        t0 = time.perf_counter()
        steps0 = solver.steps
        status = solver.advance(solver.time + max(1, args.steps // 3) * solver.dt)
        step_s = min(step_s, (time.perf_counter() - t0) / max(1, solver.steps - steps0))
        if status != codes.OK:
            print(f"run stopped: {solver.failure_message(status)}")
            break
    nc = int(solver.isim[S.I_NCONT])

    tmp = tempfile.TemporaryDirectory(dir=args.dir)
    folder = Path(tmp.name)
    t0 = time.perf_counter()
    fingerprint = scene_fingerprint(sc)
    fingerprint_s = time.perf_counter() - t0
    names = list(model.blocks.names)
    columns = list(solver.state_columns())
    appender = HistoryAppender(folder, names, columns)
    appender.start()
    appender.append(0.0, solver.state_columns())

    def write(sync_history: bool, append: bool):
        if append:
            appender.append(solver.time, solver.state_columns())
        n_bytes, sha = appender.sync() if sync_history else (0, "")
        write_checkpoint(
            folder / CHECKPOINT_FILE,
            fingerprint=fingerprint,
            method=solver.method,
            run={
                "next_event": 1,
                "n_records": 1,
                "history_bytes": n_bytes,
                "history_sha256": sha,
                "frame_times": np.zeros(1),
                "finished": False,
                "status": 0,
                "message": "",
                "checkpoints": 1,
            },
            solver=solver.checkpoint_state(),
        )

    state_s = timed(solver.checkpoint_state, args.repeats)
    write_s = timed(lambda: write(True, False), args.repeats)
    with_rows_s = timed(lambda: write(True, True), args.repeats)
    size = (folder / CHECKPOINT_FILE).stat().st_size

    def resume():
        c = read_checkpoint(folder / CHECKPOINT_FILE)
        solver.restore_state(c.solver)

    resume_s = timed(resume, max(3, args.repeats // 2))
    appender.close()

    n = model.blocks.n_blocks
    bak = np.zeros((3, n, 3))

    def undo_copy():
        for _ in range(100):
            bak[0] = solver.pos
            bak[1] = solver.vel
            bak[2] = solver.vmid

    copy_s = timed(undo_copy, args.repeats)[0] / 100

    interval = DEFAULT_CHECKPOINT_SECONDS
    print(f"rockdem {rockdem.__version__}, Python {sys.version.split()[0]}, numpy {np.__version__}")
    print(f"checkpoint folder: {folder} (file system of {args.dir or tempfile.gettempdir()})")
    print(
        f"model: {n} blocks, {nc} contacts, {int(solver.isim[S.I_NPAIRS])} pairs "
        f"(built in {build_s:.2f} s)"
    )
    print(f"step: {step_s * 1e3:.3f} ms ({1.0 / step_s:,.0f} steps/s)")
    print(f"checkpoint file: {size / 1e6:.2f} MB (scene text {len(fingerprint[1]) / 1e6:.2f} MB)")
    print(f"scene fingerprint (once per run): {fingerprint_s * 1e3:.1f} ms")
    print("                                         best      median")
    print(
        f"  checkpoint_state() copies       {state_s[0] * 1e3:9.2f} ms {state_s[1] * 1e3:9.2f} ms"
    )
    print(
        f"  write checkpoint (+history sync){write_s[0] * 1e3:9.2f} ms {write_s[1] * 1e3:9.2f} ms"
    )
    print(
        f"  ... with one history record     {with_rows_s[0] * 1e3:9.2f} ms "
        f"{with_rows_s[1] * 1e3:9.2f} ms"
    )
    print(
        f"  read + restore_state (--resume) {resume_s[0] * 1e3:9.2f} ms {resume_s[1] * 1e3:9.2f} ms"
    )
    cost = with_rows_s[1]
    print(
        f"default interval: {interval:g} s of wall time = {interval / step_s:,.0f} steps; "
        f"one checkpoint (median, with a history record) = {cost * 1e3:.1f} ms = "
        f"{100.0 * cost / interval:.3f} % of it (target <= 5 %)"
    )
    print(
        f"break-even: checkpoints cost 5 % at an interval of {cost / 0.05:.2f} s "
        f"({cost / 0.05 / step_s:,.0f} steps)"
    )
    print(
        f"undo copy kept by the kernel per step: {copy_s * 1e6:.1f} us = "
        f"{100.0 * copy_s / step_s:.2f} % of a step"
    )
    tmp.cleanup()
    return 0


if __name__ == "__main__":
    sys.exit(main())
