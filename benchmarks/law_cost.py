"""Cost of each joint law inside the DEM kernel, and of a Coulomb-only scene before/after the
laws of issue 4 were added.

Run::

    python benchmarks/law_cost.py                 # both parts
    python benchmarks/law_cost.py --no-compare    # per-law part only
    python benchmarks/law_cost.py --bricks 2000 --steps 600 --rounds 5

Scene: a running-bond wall of ~``--bricks`` 0.4 m × 0.2 m bricks on a fixed base (gravity,
local damping 0.8), every contact governed by one joint of the law under test, parameters
chosen so that columns 0 and 1 (the Δt bound) are 1e10 Pa/m for every law: the same time step
and the same contacts for all laws.

Figures (ns per contact-update, best of ``--rounds``):

1. **step**: a whole explicit step (detection, history, contact forces, integration) per
   contact-update — ``compute_seconds / contact_updates`` of ``DemSolver.advance`` over
   ``--steps`` steps of the settling wall (mostly sticking contacts);
2. **forces/stick** and **forces/slip**: ``contact_forces`` alone (the contact loop that calls
   the law), repeated from a compiled loop on the settled wall's contacts, once at rest and
   once with every course moving 1 mm/s faster than the one below (bed joints slide);

each relative to Coulomb (target ≤ 2×). About a third of the settled wall's contacts are open
contacts within the detection tolerance (2925 of 7852 at the default size): the law's opening
branch is part of what is measured, not only its stick and slip branches.

Then the Coulomb wall's same figures in
this working tree (after) and in a temporary git worktree of ``--before REF`` (before; default
HEAD, i.e. the uncommitted change; e.g. ``--before 88302bb`` for the issue-11 layout), each tree
measured by its own copy of this script in fresh processes, alternating (target: within 5 %). The
temporary worktree is removed at the end. Nothing is asserted: the script measures and prints.

On a shared machine the per-process figures fall into bands (on the 2-core machine of issue 11:
about 75, 150, 220 and 340 ns per update for the same code, by how busy the other tenants are);
compare minima of the same band over several rounds, and for a difference of a few percent
compare the two kernels in one process on the same arrays, interleaved.
"""

from __future__ import annotations

import os

for _v in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import shutil  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

BRICK_L, BRICK_H, UNIT = 0.4, 0.2, 0.2
TARGET_LAW_RATIO = 2.0
TARGET_BEFORE_AFTER = 0.05

#: Law parameters for the wall (σn in the wall ≲ 1e5 Pa); columns 0, 1 = 1e10 Pa/m for all.
LAW_PARAMS = {
    "coulomb": dict(kn=1e10, ks=1e10, friction=30.0),
    "bilinear-coulomb": dict(
        kn=1e10, ks=1e10, friction=40.0, friction_high=28.0, transition_stress=3e4
    ),
    "barton-bandis": dict(
        jrc=10.0, jcs=50e6, residual_friction=28.0, kni=1e9, vm=1e-4, kn_max=1e10, ks=1e10
    ),
    "continuously-yielding": dict(
        kn=1e10, ks=1e10, friction=30.0, initial_friction=40.0, roughness=1e-3
    ),
    "rate-state": dict(kn=1e10, ks=1e10, mu0=0.6, a=0.01, b=0.015, dc=1e-5),
}


# --------------------------------------------------------------------------- the wall
def wall_scene(n_target: int, law: str, params: dict, steps_duration: float = 10.0):
    import rockdem

    n_rows = max(1, round(math.sqrt(n_target * BRICK_L / (2.0 * BRICK_H))))
    n_cols = max(2, round(n_target / n_rows))
    w_units = 2 * n_cols
    blocks = []

    def rect(name, i0, i1, j0, j1, fixed=False):
        x0, x1, y0, y1 = i0 * UNIT, i1 * UNIT, j0 * UNIT, j1 * UNIT
        blocks.append(
            rockdem.Block(
                name=name,
                material="brick",
                vertices=[[x0, y0], [x1, y0], [x1, y1], [x0, y1]],
                fixed=fixed,
            )
        )

    rect("base", -2, w_units + 2, -3, 0, fixed=True)
    for r in range(n_rows):
        edges = (
            list(range(0, w_units + 1, 2))
            if r % 2 == 0
            else [0] + list(range(1, w_units, 2)) + [w_units]
        )
        for k in range(len(edges) - 1):
            rect(f"b{r}_{k}", edges[k], edges[k + 1], r, r + 1)
    return rockdem.Scene(
        scene=rockdem.SceneInfo(name=f"wall_{law}", gravity=[0.0, -9.81]),
        materials=[rockdem.Material(name="brick", density=2500.0)],
        joints=[rockdem.Joint(name="j", law=law, params=dict(params))],
        blocks=blocks,
        solver=rockdem.Solver(
            method="dem",
            duration=steps_duration,
            damping=rockdem.Damping(kind="local", factor=0.8),
        ),
        output=rockdem.Output(figure=False, contacts=False),
    )


def _forces_loop():
    from numba import njit

    from rockdem.solvers.dem.forces import contact_forces
    from rockdem.solvers.rbsm.cells import no_bonds

    bonds = no_bonds()

    @njit
    def loop(reps, n, contacts, state, blocks, laws, cfg, bd):
        for _ in range(reps):
            contact_forces(n, contacts, state, blocks, laws, cfg, bd)

    return lambda *args: loop(*args, bonds)


def measure(law: str, bricks: int, steps: int, reps: int, inner: int = 5) -> dict:
    """ns per contact-update for one law: whole steps, contact_forces at rest and sliding.

    Each figure is the best of ``inner`` timed repetitions in this process (the machine may be
    shared: the minimum is the least disturbed measurement).
    """
    import rockdem  # noqa: F401  (configures the numba cache)
    from rockdem.model.model import build_model
    from rockdem.solvers.dem import state as S
    from rockdem.solvers.dem.driver import DemSolver

    model = build_model(wall_scene(bricks, law, LAW_PARAMS[law]))
    solver = DemSolver(model)
    solver.advance(150 * solver.dt)  # first touch, compile (cached), initial pairs, settling
    step_ns = math.inf
    for _ in range(inner):
        c0, u0 = solver.compute_seconds, solver.ledger()["contact_updates"]
        solver.advance(solver.time + steps * solver.dt)
        du = solver.ledger()["contact_updates"] - u0
        step_ns = min(step_ns, 1e9 * (solver.compute_seconds - c0) / du)
    n = int(solver.isim[1])  # I_NCONT
    loop = _forces_loop()
    b = model.blocks
    buf = solver.buf
    frc = np.zeros_like(solver.frc)
    acc = solver.acc.copy()

    def timed(vel):
        chist, cflag = buf.chist.copy(), buf.cflag.copy()
        cfg = solver.cfg.copy()
        cfg[S.C_NORMAL_DAMPING] = 0.0  # no contact damping
        sim = solver.sim.copy()
        sim[S.S_DT] = solver.dt
        state = S.pack_state(
            sim, solver.isim, acc, solver.pos, vel, solver.vmid, frc, solver.ref_pos,
            solver.pos0, solver.core_world, solver.chat.copy(),
        )  # fmt: skip
        contacts = (buf.cint, buf.cgeo.copy(), chist, cflag)
        args = (n, contacts, state, solver.pack_blocks(b.kind), solver._laws, cfg)
        loop(2, *args)
        best = math.inf
        for _ in range(inner):
            t0 = time.perf_counter()
            loop(reps, *args)
            best = min(best, 1e9 * (time.perf_counter() - t0) / (reps * n))
        return best

    stick = timed(np.zeros_like(solver.vel))
    vel = np.zeros_like(solver.vel)
    vel[:, 0] = 1e-3 * np.round((solver.pos[:, 1] - BRICK_H / 2) / BRICK_H + 1)  # 1 mm/s per course
    vel[b.kind != 0] = 0.0
    slip = timed(vel)
    return {"law": law, "contacts": n, "step_ns": step_ns, "stick_ns": stick, "slip_ns": slip}


# --------------------------------------------------------------------------- worktrees
def _worker(args) -> None:
    out = [measure(law, args.bricks, args.steps, args.reps) for law in args.worker]
    import rockdem

    print(json.dumps({"rockdem": rockdem.__file__, "rows": out}))


def _run_in(tree: Path, laws: list[str], args) -> dict:
    env = dict(os.environ, PYTHONPATH=str(tree))
    cmd = [
        sys.executable,
        str(tree / "benchmarks" / "law_cost.py"),
        "--worker",
        *laws,
        "--bricks",
        str(args.bricks),
        "--steps",
        str(args.steps),
        "--reps",
        str(args.reps),
    ]
    res = subprocess.run(cmd, cwd=tree, env=env, capture_output=True, text=True, check=False)
    if res.returncode != 0:
        raise RuntimeError(f"worker in {tree} failed:\n{res.stderr[-3000:]}")
    data = json.loads(res.stdout.strip().splitlines()[-1])
    if not data["rockdem"].startswith(str(tree)):
        raise RuntimeError(f"worker in {tree} imported rockdem from {data['rockdem']}")
    return data["rows"][0]


def compare_head(args, repo: Path) -> dict:
    """The Coulomb wall's figures in this working tree (after) and in a temporary git worktree
    of ``--before`` (default HEAD: the uncommitted change), each tree measured by its own copy
    of this script in fresh processes, alternating."""
    base = Path(tempfile.mkdtemp(prefix="rockdem-bench-"))
    before = base / "before"
    ref = args.before or "HEAD"
    sha = subprocess.run(
        ["git", "-C", str(repo), "rev-parse", "--short", ref],
        check=True,
        capture_output=True,
        text=True,
    ).stdout.strip()
    print(f"   before = {ref} ({sha}); after = this working tree")
    try:
        subprocess.run(
            ["git", "-C", str(repo), "worktree", "add", "--detach", str(before), sha],
            check=True,
            capture_output=True,
        )
        # warm the numba caches of both trees (compilation is not measured)
        for t in (before, repo):
            _run_in(t, ["coulomb"], argparse.Namespace(bricks=50, steps=20, reps=2))
        rows = {"before": [], "after": []}
        for _ in range(args.rounds):
            for name, t in (("before", before), ("after", repo)):
                rows[name].append(_run_in(t, ["coulomb"], args))
        return rows
    finally:
        subprocess.run(
            ["git", "-C", str(repo), "worktree", "remove", "--force", str(before)],
            check=False,
            capture_output=True,
        )
        shutil.rmtree(base, ignore_errors=True)


# --------------------------------------------------------------------------- report
def _table(headers, rows):
    widths = [max(len(h), *(len(r[k]) for r in rows)) for k, h in enumerate(headers)]
    line = "  ".join(h.rjust(w) for h, w in zip(headers, widths, strict=True))
    print(line)
    print("  ".join("-" * w for w in widths))
    for r in rows:
        print("  ".join(c.rjust(w) for c, w in zip(r, widths, strict=True)))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bricks", type=int, default=1000)
    ap.add_argument("--steps", type=int, default=400)
    ap.add_argument("--reps", type=int, default=200, help="contact_forces repetitions")
    ap.add_argument("--rounds", type=int, default=3, help="repetitions (best is reported)")
    ap.add_argument("--no-compare", action="store_true", help="skip the before/after part")
    ap.add_argument("--compare-only", action="store_true", help="only the before/after part")
    ap.add_argument(
        "--before",
        help="git ref of the 'before' tree (default: HEAD)",
    )
    ap.add_argument("--worker", nargs="+", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker:
        _worker(args)
        return 0
    repo = Path(__file__).resolve().parents[1]
    print(
        f"law cost benchmark: ~{args.bricks} bricks, {args.steps} timed steps, "
        f"{args.reps} contact_forces repetitions, best of {args.rounds}"
    )
    print()
    if not args.compare_only:
        best: dict[str, dict] = {}
        for _ in range(args.rounds):
            for law in LAW_PARAMS:
                m = measure(law, args.bricks, args.steps, args.reps)
                if law not in best:
                    best[law] = m
                else:
                    for k in ("step_ns", "stick_ns", "slip_ns"):
                        best[law][k] = min(best[law][k], m[k])
        ref = best["coulomb"]
        rows = []
        for law, m in best.items():
            rows.append(
                [law, str(m["contacts"])]
                + [
                    f"{m[k]:.1f}" if i == 0 else f"{m[k] / ref[k]:.2f}"
                    for k in ("step_ns", "stick_ns", "slip_ns")
                    for i in (0, 1)
                ]
            )
        print(f"1. ns per contact-update, relative to Coulomb (target <= {TARGET_LAW_RATIO:g}x)")
        _table(
            ["law", "contacts", "step ns", "x", "forces/stick ns", "x", "forces/slip ns", "x"], rows
        )
        print()
    if args.no_compare:
        return 0
    print("2. Coulomb-only wall, before vs after these laws, fresh processes, alternating")
    data = compare_head(args, repo)
    rows = []
    for k, label in (("step_ns", "step"), ("stick_ns", "forces/stick"), ("slip_ns", "forces/slip")):
        b = [r[k] for r in data["before"]]
        a = [r[k] for r in data["after"]]
        mb, ma = statistics.median(b), statistics.median(a)
        rows.append(
            [
                label,
                f"{min(b):.1f}",
                f"{min(a):.1f}",
                f"{100 * (min(a) / min(b) - 1):+.1f} %",
                f"{mb:.1f}",
                f"{ma:.1f}",
                f"{100 * (ma / mb - 1):+.1f} %",
            ]
        )
    _table(
        ["ns/update", "before min", "after min", "change", "before med", "after med", "change"],
        rows,
    )
    print(f"(target: within {100 * TARGET_BEFORE_AFTER:g} %; {args.rounds} rounds)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
