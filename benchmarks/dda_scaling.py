"""DDA cost: time per step and per open–close iteration for N = 2, 1e2, 1e3, 1e4 blocks.

    python benchmarks/dda_scaling.py [--quick] [--sizes 2,100,1000,10000]
    python benchmarks/dda_scaling.py --checkpoint 10000   # cost of one checkpoint (issue 7)

Models: N = 2 is the V1 incline (fixed base + a 2 m × 1 m block sliding, validation/
dda_common.py); N ≥ 100 is a running-bond wall of 2 m × 1 m bricks, √N × √N, on a fixed base
(N counts every block, the base included),
released under gravity (dynamic, k01 = 1, Δt ≤ 5 ms) — every contact is loaded from zero at
t = 0, so the first steps are the open–close iteration's hard case. Kernels are compiled before
timing. Per row: steps timed, seconds per step and per open–close iteration (solve + assembly
+ evaluation; wall clock and this process's CPU time — the CPU time is the robust figure on a
shared machine), iterations per step, CG iterations per solve, contacts.

Targets (issue 3): ≤ 100 µs per step for the 2-block incline; ≤ 1 s per open–close iteration
at 1e4 blocks. Both are printed with "met" / "NOT met".
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "validation"))

from dda_common import incline_blocks, scene, wall_blocks  # noqa: E402

from rockdem.model.model import build_model  # noqa: E402
from rockdem.solvers.dda.driver import DdaSolver  # noqa: E402

TARGET_STEP_2 = 100e-6  # s per step, 2-block incline
TARGET_OCI_1E4 = 1.0  # s per open–close iteration, 1e4 blocks


def model_for(n: int, solver: str, **kw):
    if n <= 2:
        return scene(list(incline_blocks(30)), friction=20.0, duration=100.0,
                     linear_solver=solver, **kw)  # fmt: skip
    side = int(round(math.sqrt(n)))
    return scene(wall_blocks(side, side), friction=35.0, duration=100.0, dt=0.005,
                 linear_solver=solver, **kw)  # fmt: skip


def measure(n: int, solver: str, steps: int, warm: int = 1, **kw) -> dict:
    t0 = time.perf_counter()
    s = DdaSolver(build_model(model_for(n, solver, **kw)))
    setup = time.perf_counter() - t0
    s.advance(100.0, pause_step=warm)
    led0 = s.ledger()
    solves0 = led0["solves"]
    it0 = led0["oci_iterations_mean"] * s.steps
    cg0 = led0["cg_iterations_mean"] * solves0
    w0, c0 = time.perf_counter(), time.process_time()
    s.advance(100.0, pause_step=warm + steps)
    wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    led = s.ledger()
    n_steps = s.steps - warm
    solves = led["solves"] - solves0
    its = led["oci_iterations_mean"] * s.steps - it0
    cg = (led["cg_iterations_mean"] * led["solves"] - cg0) / max(solves, 1)
    return {
        "N": s.model.blocks.n_blocks,
        "solver": solver + (f" ({kw['cg_preconditioner']})" if "cg_preconditioner" in kw else ""),
        "setup s": setup,
        "steps": n_steps,
        "wall/step": wall / n_steps,
        "cpu/step": cpu / n_steps,
        "OCI it/step": its / n_steps,
        "solves/step": solves / n_steps,
        "wall/OCI it": wall / max(solves, 1),
        "cpu/OCI it": cpu / max(solves, 1),
        "CG it/solve": cg,
        "contacts": led["max_contacts"],
        "dt cuts": led["dt_cuts"],
    }


def _fmt_t(sec: float) -> str:
    if sec < 1e-3:
        return f"{sec * 1e6:.1f} us"
    if sec < 1.0:
        return f"{sec * 1e3:.2f} ms"
    return f"{sec:.2f} s"


def print_table(rows: list[dict]) -> None:
    cols = ["N", "solver", "steps", "wall/step", "cpu/step", "OCI it/step", "solves/step"]
    cols += ["wall/OCI it", "cpu/OCI it", "CG it/solve", "contacts", "dt cuts", "setup s"]
    cells = []
    for r in rows:
        row = []
        for c in cols:
            v = r[c]
            if c in ("wall/step", "cpu/step", "wall/OCI it", "cpu/OCI it"):
                row.append(_fmt_t(v))
            elif isinstance(v, float):
                row.append(f"{v:.2f}")
            else:
                row.append(str(v))
        cells.append(row)
    widths = [max(len(c), *(len(r[k]) for r in cells)) for k, c in enumerate(cols)]
    print("  ".join(c.rjust(w) for c, w in zip(cols, widths, strict=True)))
    print("  ".join("-" * w for w in widths))
    for r in cells:
        print("  ".join(v.rjust(w) for v, w in zip(r, widths, strict=True)))


def checkpoint_cost(n: int, repeats: int = 3) -> int:
    """Time ``checkpoint_state()`` + the atomic ``write_checkpoint`` of the N-block wall after
    its first step, against the default interval between checkpoints (60 s of wall time)."""
    import statistics
    import tempfile

    from rockdem.io.checkpoint import write_checkpoint

    s = DdaSolver(build_model(model_for(n, "cg")))
    w0 = time.perf_counter()
    s.advance(100.0, pause_step=1)
    step_s = time.perf_counter() - w0
    fingerprint = ("0" * 64, "{}")
    times, size = [], 0
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "checkpoint.npz"
        for _ in range(repeats):
            t0 = time.perf_counter()
            state = s.checkpoint_state()
            write_checkpoint(path, fingerprint=fingerprint, method="dda", run={}, solver=state)
            times.append(time.perf_counter() - t0)
        size = path.stat().st_size
    med = statistics.median(times)
    print(f"DDA checkpoint, {s.model.blocks.n_blocks} blocks, "
          f"{int(s.isim[0])} step(s), {len(s.contacts()['gap'])} contacts")  # fmt: skip
    print(f"  file {size / 1e6:.2f} MB; checkpoint_state + write: best {min(times) * 1e3:.1f} ms, "
          f"median {med * 1e3:.1f} ms; first step {step_s:.2f} s wall")  # fmt: skip
    verdict = "met" if med / 60.0 <= 0.05 else "NOT met"
    print(f"  at the default interval (60 s): {100 * med / 60.0:.3f} % of the wall time "
          f"(target <= 5 %) -> {verdict}")  # fmt: skip
    return 0


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="N = 2 and 100 only, fewer steps")
    p.add_argument("--sizes", default=None, help="comma-separated N (default 2,100,1000,10000)")
    p.add_argument(
        "--checkpoint",
        type=int,
        default=None,
        metavar="N",
        help="only measure the cost of one checkpoint of the N-block wall (issue 7)",
    )
    args = p.parse_args(argv)
    if args.checkpoint:
        return checkpoint_cost(args.checkpoint)
    sizes = [int(x) for x in args.sizes.split(",")] if args.sizes else (
        [2, 100] if args.quick else [2, 100, 1000, 10000]
    )  # fmt: skip
    # Compile every kernel (all three solvers) before timing.
    for solver in ("direct", "cg", "splu"):
        measure(2, solver, 2)
    plan = []
    for n in sizes:
        if n <= 2:
            plan += [(n, "direct", 2000 if not args.quick else 500, {}),
                     (n, "cg", 2000 if not args.quick else 500, {})]  # fmt: skip
        elif n <= 100:
            plan += [(n, "direct", 40, {}), (n, "cg", 40, {}), (n, "splu", 10, {})]
        elif n <= 1000:
            plan += [(n, "direct", 5, {}), (n, "cg", 5, {}),
                     (n, "cg", 5, {"cg_preconditioner": "sgs"}), (n, "splu", 3, {})]  # fmt: skip
        else:
            plan += [(n, "cg", 3, {}), (n, "cg", 3, {"cg_preconditioner": "sgs"})]
    rows = []
    for n, solver, steps, kw in plan:
        rows.append(measure(n, solver, steps, **kw))
        print(f"  measured N={rows[-1]['N']} {rows[-1]['solver']}", file=sys.stderr, flush=True)
    print("DDA cost per step and per open-close (OCI) iteration")
    print("====================================================")
    print_table(rows)
    print()
    two = [r for r in rows if r["N"] <= 2]
    if two:
        best = min(r["cpu/step"] for r in two)
        verdict = "met" if best <= TARGET_STEP_2 else "NOT met"
        print(f"target <= 100 us per step, 2-block incline: {_fmt_t(best)} (CPU, best solver) "
              f"-> {verdict}")  # fmt: skip
    big = [r for r in rows if r["N"] >= 9000]
    if big:
        best = min(r["cpu/OCI it"] for r in big)
        verdict = "met" if best <= TARGET_OCI_1E4 else "NOT met"
        print(f"target <= 1 s per OCI iteration, 1e4 blocks: {_fmt_t(best)} (CPU, best solver) "
              f"-> {verdict}")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
