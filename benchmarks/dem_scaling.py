"""Scaling benchmark of the explicit DEM solver on a settling running-bond brick wall.

Run::

    python benchmarks/dem_scaling.py                  # N = 1e3, 1e4, 1e5
    python benchmarks/dem_scaling.py --sizes 1000 10000 --steps 400
    python benchmarks/dem_scaling.py --quick          # fewer steps and reps

For each target brick count N a wall roughly twice as wide as high is built in Python (no scene
file): 0.4 m x 0.2 m bricks in running bond (odd courses start and end with a half brick, so the
wall has straight ends), standing on one fixed base block, density 2500 kg/m³, one default
Coulomb joint (kn = ks = 1e10 Pa/m, φ = 30°), gravity (0, -9.81) and local damping 0.8. All
vertex coordinates are integer multiples of 0.2 m (computed as k * 0.2 from the same integer on
both sides of a joint) so neighbouring bricks touch with exactly zero gap and no overlap.

Figures printed per N (see benchmarks/README.md for their meaning):

* build time split: Scene dataclasses → build_model → DemSolver(model);
* first advance (numba kernels are loaded beforehand on a tiny wall, so this is the initial
  pair build and first touch of the buffers) and a steady timed run of a fixed number of steps:
  steps/s, contacts (mean / peak), contact-updates/s, ns per contact-update, pair rebuilds;
* a phase split: each njit kernel of one step of run_chunk, called in run_chunk's order on copies
  of the solver's own arrays from a compiled repetition loop (no Python dispatch in the timing),
  in µs per call and % of the step, plus the same kernels back to back in one loop.

Then one summary table across N, with the performance targets printed next to the figures.
Nothing is asserted: this script only measures and prints.
"""

from __future__ import annotations

import os

# Single thread everywhere (the kernels are serial anyway; keep numpy/BLAS from spawning threads).
for _v in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import datetime  # noqa: E402
import inspect  # noqa: E402
import math  # noqa: E402
import platform  # noqa: E402
import resource  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402

import numba  # noqa: E402
import numpy as np  # noqa: E402
from numba import njit  # noqa: E402

import rockdem  # noqa: E402
from rockdem.contact.broadphase import find_pairs, piece_boxes  # noqa: E402
from rockdem.contact.history import carry_history  # noqa: E402
from rockdem.contact.narrowphase2d import detect_contacts_2d  # noqa: E402
from rockdem.core import codes  # noqa: E402
from rockdem.model.model import build_model  # noqa: E402
from rockdem.solvers.dem import state as S  # noqa: E402
from rockdem.solvers.dem.driver import DemSolver  # noqa: E402
from rockdem.solvers.dem.forces import contact_forces  # noqa: E402
from rockdem.solvers.dem.integrate import integrate, needs_rebuild, world_vertices  # noqa: E402
from rockdem.solvers.dem.step import run_chunk  # noqa: E402

BRICK_L = 0.4  # m
BRICK_H = 0.2  # m
UNIT = 0.2  # m: every coordinate is an integer multiple of this (= BRICK_L / 2 = BRICK_H)

TARGET_UPDATES = 3e6  # contact-updates/s on one core at 1e4 blocks
TARGET_RATIO = 1.5  # per-contact cost 1e4 vs 1e3


# --------------------------------------------------------------------------- the wall
def wall_layout(n_target: int) -> tuple[int, int]:
    """Courses and bricks per course for ~n_target bricks, wall width ≈ 2 × height.

    W = n_cols L, H = n_rows h, W = 2H and N ≈ n_rows n_cols give n_rows = √(N L / 2h).
    """
    n_rows = max(1, round(math.sqrt(n_target * BRICK_L / (2.0 * BRICK_H))))
    n_cols = max(2, round(n_target / n_rows))
    return n_rows, n_cols


def wall_scene(n_target: int, duration: float = 10.0) -> rockdem.Scene:
    """Running-bond wall of ~n_target bricks on a fixed base (exact, zero-gap geometry)."""
    n_rows, n_cols = wall_layout(n_target)
    # Integer grid: x in units of UNIT (a full brick is 2 units long), y in units of UNIT.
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

    # Base: 2 units (0.4 m) wider than the wall on each side, 0.6 m deep, top at y = 0.
    rect("base", -2, w_units + 2, -3, 0, fixed=True)
    for r in range(n_rows):
        if r % 2 == 0:
            edges = list(range(0, w_units + 1, 2))
        else:
            edges = [0] + list(range(1, w_units, 2)) + [w_units]
        for k in range(len(edges) - 1):
            rect(f"b{r}_{k}", edges[k], edges[k + 1], r, r + 1)
    return rockdem.Scene(
        scene=rockdem.SceneInfo(name=f"wall_{n_target}", dim=2, gravity=[0.0, -9.81]),
        materials=[rockdem.Material(name="brick", density=2500.0)],
        joints=[
            rockdem.Joint(
                name="mortar",
                law="coulomb",
                params={"kn": 1e10, "ks": 1e10, "friction": 30.0},
            )
        ],
        blocks=blocks,
        solver=rockdem.Solver(
            method="dem", duration=duration, damping=rockdem.Damping(kind="local", factor=0.8)
        ),
        output=rockdem.Output(figure=False, contacts=False),
    )


# --------------------------------------------------------------------------- phase split
# Each kernel of one run_chunk step is called `reps` times from a compiled loop (the kernel is
# passed as a first-class function), so the figure is the kernel's own cost without numba's
# per-call dispatch and argument unboxing. Arguments are bound by the kernels' parameter names
# (inspect.signature of the Python function), so the benchmark follows signature changes as long
# as the new parameters are known below.


@njit
def _rep(reps, fn, args):
    r = fn(*args)
    for _ in range(reps - 1):
        r = fn(*args)
    return r


@njit
def _rep_step(reps, f0, a0, f1, a1, f2, a2, f3, a3, f4, a4, f5, a5):
    """All per-step kernels back to back, in run_chunk's order (no rebuild)."""
    for _ in range(reps):
        f0(*a0)
        f1(*a1)
        f2(*a2)
        f3(*a3)
        f4(*a4)
        f5(*a5)


def _bind(fn, env: dict) -> tuple:
    """Positional arguments of njit kernel ``fn`` looked up by parameter name in ``env``."""
    args = []
    for name, prm in inspect.signature(fn.py_func).parameters.items():
        if name in env:
            args.append(env[name])
        elif prm.default is not inspect.Parameter.empty:
            break
        else:
            raise SystemExit(
                f"benchmarks/dem_scaling.py: kernel {fn.py_func.__name__} has a parameter "
                f"{name!r} unknown to the benchmark (signature changed); add it to phase_split"
            )
    return tuple(args)


def _time_reps(fn, args: tuple, target_s: float, max_reps: int = 1_000_000) -> float:
    """Seconds per call of ``fn(*args)``: warm call, enough reps for ``target_s``, best of 3."""
    _rep(1, fn, args)  # compile the loop for this kernel
    t0 = time.perf_counter()
    _rep(1, fn, args)
    one = time.perf_counter() - t0
    reps = int(min(max_reps, max(3, math.ceil(target_s / max(one, 1e-9)))))
    best = math.inf
    for _ in range(3):  # best of 3 batches (the machine may be shared)
        t0 = time.perf_counter()
        _rep(reps, fn, args)
        best = min(best, (time.perf_counter() - t0) / reps)
    return best


def _cfg(s: DemSolver, name: str, default: float = 0.0) -> float:
    return float(s.cfg[getattr(S, name)]) if hasattr(S, name) else default


def phase_split(s: DemSolver, target_s: float) -> tuple[dict[str, float], float]:
    """µs per call of each run_chunk kernel on copies of the solver's current arrays, and µs of
    one step of the per-step kernels run back to back."""
    b = s.model.blocks
    m = s.model
    mo = m.motion
    pos = s.pos.copy()
    n_pairs = int(s.isim[S.I_NPAIRS])
    n_old = int(s.isim[S.I_NCONT])
    cint, cgeo, chist, cflag = (a.copy() for a in s.buf.arrays())
    nint, ngeo, nhist, nflag = (a.copy() for a in s.new.arrays())
    dt = float(s.sim[S.S_DT])
    # Names as the kernels spell their parameters; contact arrays: the new detection (n*).
    env = {
        "core_world": s.core_world.copy(), "core": None, "world": None, "body": b.core_vertices,
        "vertex_offsets": b.vertex_offsets, "pad": s.pad, "boxes": s.boxes.copy(),
        "piece_block": b.piece_block, "piece_free": s.piece_free, "is_large": s.is_large,
        "cell": s.cell, "pairs": s.pairs.copy(), "scratch": s.scratch.copy(),
        "n_pairs": n_pairs, "rounding": b.rounding, "edge_joint": b.edge_joint,
        "block_material": b.material, "pair_joint": m.pair_joint,
        "tolerance": m.contact.tolerance, "tol": m.contact.tolerance,
        "cint": nint, "cgeo": ngeo, "chist": nhist, "cflag": nflag,
        "n_old": n_old, "cint_old": cint, "chist_old": chist, "cflag_old": cflag,
        "cint_new": nint, "chist_new": nhist, "cflag_new": nflag, "born_failed": 1,
        "pos": pos, "vel": s.vel.copy(), "vmid": s.vmid.copy(), "frc": s.frc.copy(),
        "acc": s.acc.copy(), "joint_law": m.joint_law, "params": m.params, "dt": dt,
        "dt_prev": dt, "time": float(s.sim[S.S_TIME]), "size": s.size, "mass3": s.mass3,
        "inv_m": s.inv_m, "kind": b.kind, "pos0": s.pos0, "cfg": s.cfg, "radius": b.radius,
        "ref_pos": s.ref_pos, "half_margin": 0.5 * float(s.cfg[S.C_MARGIN]),
        "beta": _cfg(s, "C_NORMAL_DAMPING"), "normal_damping": _cfg(s, "C_NORMAL_DAMPING"),
        "drv_block": mo.block, "drv_kind": mo.kind, "drv_off": mo.offsets,
        "drv_tab": mo.table, "drv_cum": mo.cumulative, "bonds": s.bonds.arrays,
        "chat": getattr(s, "chat", np.zeros((1, 1), np.int64)).copy(),
    }  # fmt: skip
    env["core"] = env["world"] = env["core_world"]
    # The step kernels take argument tuples (rockdem.solvers.dem.state) of the same copies.
    env["contacts"] = (nint, ngeo, nhist, nflag)
    env["state"] = S.pack_state(
        s.sim.copy(), s.isim.copy(), env["acc"], pos, env["vel"], env["vmid"], env["frc"],
        env["ref_pos"], s.pos0, env["core_world"], env["chat"],
    )  # fmt: skip
    env["blocks"], env["laws"], env["motion"] = s.pack_blocks(b.kind), s._laws, s._motion
    # Number of contacts of the new detection (also fills the new arrays for the later kernels).
    nc = int(_rep(1, detect_contacts_2d, _bind(detect_contacts_2d, env)))
    env["n"] = env["n_new"] = nc
    kernels = [
        ("piece_boxes", piece_boxes, True),
        ("find_pairs", find_pairs, True),
        ("detect_contacts_2d", detect_contacts_2d, False),
        ("carry_history", carry_history, False),
        ("contact_forces", contact_forces, False),
        ("integrate", integrate, False),
        ("world_vertices", world_vertices, False),
        ("needs_rebuild", needs_rebuild, False),
    ]
    out: dict[str, float] = {}
    bound = {}
    for name, fn, _ in kernels:
        bound[name] = (fn, _bind(fn, env))
        out[name] = _time_reps(fn, bound[name][1], target_s) * 1e6
        if name == "integrate":
            pos[:] = s.pos  # integrate moved the copies; later kernels see the real state
    per_step = [bound[k[0]] for k in kernels if not k[2]]
    flat = [x for pair in per_step for x in pair]
    _rep_step(1, *flat)
    t0 = time.perf_counter()
    _rep_step(1, *flat)
    one = time.perf_counter() - t0
    reps = max(3, math.ceil(target_s / max(one, 1e-9)))
    best = math.inf
    for _ in range(3):
        t0 = time.perf_counter()
        _rep_step(reps, *flat)
        best = min(best, (time.perf_counter() - t0) / reps)
    return out, best * 1e6, nc


# --------------------------------------------------------------------------- one size
def cache_state(dispatcher) -> str:
    st = dispatcher.stats
    hits, misses = sum(st.cache_hits.values()), sum(st.cache_misses.values())
    if hits and not misses:
        return "loaded from numba cache"
    if misses:
        return "compiled (cache miss)"
    return "already in memory"


def peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def run_size(n_target: int, steps: int, warm_steps: int, phase_s: float) -> dict:
    print(f"\n=== N = {n_target:,} bricks " + "=" * 60)
    t0 = time.perf_counter()
    scene = wall_scene(n_target)
    t1 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model = build_model(scene)
    t2 = time.perf_counter()
    s = DemSolver(model)
    t3 = time.perf_counter()
    b = model.blocks
    n_rows, n_cols = wall_layout(n_target)
    n_free = int(np.sum(b.kind == 0))
    print(
        f"wall: {n_rows} courses x {n_cols} bricks, {n_free:,} free blocks + 1 fixed base, "
        f"{n_cols * BRICK_L:.1f} m x {n_rows * BRICK_H:.1f} m"
    )
    print(
        f"contact: rounding {model.contact.rounding:.4g} m, margin {model.contact.margin:.4g} m, "
        f"tolerance {model.contact.tolerance:.4g} m, grid cell {s.cell:.4g} m, "
        f"{int(np.sum(s.is_large))} large piece(s) outside the grid"
    )
    print(f"dt = {s.dt:.4g} s (dt_crit {s.dt_crit:.4g} s)")
    print(
        f"build: scene {t1 - t0:7.3f} s | build_model {t2 - t1:7.3f} s | "
        f"DemSolver() {t3 - t2:7.3f} s | total {t3 - t0:7.3f} s"
    )

    # --- first advance (kernels already loaded by the tiny-wall warm-up in main) --------------
    u0, st0, rb0, c0 = (
        int(s.isim[S.I_UPDATES]),
        s.steps,
        int(s.isim[S.I_NREBUILDS]),
        s.compute_seconds,
    )
    w0 = time.perf_counter()
    status = s.advance(s.time + warm_steps * s.dt)
    first = time.perf_counter() - w0
    if status != codes.OK:
        print(f"warm-up stopped: {s.failure_message(status)}")
    warm_done = s.steps - st0
    print(
        f"first advance: {warm_done} steps in {first:.3f} s = "
        f"{first / max(warm_done, 1) * 1e3:.2f} "
        f"ms/step (kernels already loaded; includes the initial pair build and first-touch of "
        f"the contact buffers; {int(s.isim[S.I_NREBUILDS]) - rb0} rebuilds)"
    )

    # --- steady timed run --------------------------------------------------------------------
    u0, st0, rb0, c0 = (
        int(s.isim[S.I_UPDATES]),
        s.steps,
        int(s.isim[S.I_NREBUILDS]),
        s.compute_seconds,
    )
    status = s.advance(s.time + steps * s.dt)
    if status != codes.OK:
        print(f"timed run stopped: {s.failure_message(status)}")
    n_steps = s.steps - st0
    secs = s.compute_seconds - c0
    updates = int(s.isim[S.I_UPDATES]) - u0
    rebuilds = int(s.isim[S.I_NREBUILDS]) - rb0
    mean_c = updates / max(n_steps, 1)
    peak_c = int(s.isim[S.I_MAXCONT])
    sps = n_steps / secs
    ups = updates / secs
    ns_per = secs / max(updates, 1) * 1e9
    ke = float(s.acc[S.A_KINETIC])
    print(
        f"timed run: {n_steps} steps in {secs:.3f} s -> {sps:,.1f} steps/s, "
        f"{secs / n_steps * 1e6:,.1f} µs/step"
    )
    print(
        f"contacts: mean {mean_c:,.0f}, peak {peak_c:,} ({mean_c / n_free:.2f} per free block); "
        f"candidate pairs {int(s.isim[S.I_NPAIRS]):,}"
    )
    print(
        f"contact-updates/s {ups:.3e}  |  {ns_per:.1f} ns per contact-update  |  "
        f"pair rebuilds {rebuilds} in {n_steps} steps (total {int(s.isim[S.I_NREBUILDS])})"
    )
    print(
        f"state: t = {s.time:.4g} s, kinetic {ke:.3g} J/m, unbalanced ratio "
        f"{float(s.acc[S.A_RATIO]):.3g}, max overlap/size {float(s.acc[S.A_MAX_OVL_SIZE]):.3g}"
    )

    # --- phase split -------------------------------------------------------------------------
    ph, seq_us, nc_split = phase_split(s, phase_s)
    per_step_us = secs / n_steps * 1e6
    rebuild_rate = rebuilds / n_steps
    rebuild_keys = ("piece_boxes", "find_pairs")
    calls = {k: (rebuild_rate if k in rebuild_keys else 1.0) for k in ph}
    amort = {k: v * calls[k] for k, v in ph.items()}
    total = sum(amort.values())
    print(
        f"phase split (each kernel alone, compiled repetition loop on copies of the solver's "
        f"arrays; {nc_split:,} contacts):"
    )
    print(f"  {'kernel':28s} {'µs/call':>12s} {'calls/step':>10s} {'µs/step':>11s} {'% step':>7s}")
    for k, v in ph.items():
        print(
            f"  {k:28s} {v:12,.1f} {calls[k]:10.3f} {amort[k]:11,.1f} "
            f"{100.0 * amort[k] / per_step_us:6.1f}%"
        )
    print(
        f"  {'sum of kernels':28s} {'':12s} {'':10s} {total:11,.1f} "
        f"{100.0 * total / per_step_us:6.1f}%"
    )
    print(
        f"  {'per-step kernels in sequence':28s} {'':12s} {'':10s} {seq_us:11,.1f} "
        f"{100.0 * seq_us / per_step_us:6.1f}%   (same kernels back to back, one loop)"
    )
    print(
        f"  {'measured step (run_chunk)':28s} {'':12s} {'':10s} {per_step_us:11,.1f} {100.0:6.1f}%"
    )
    rebuild_us = ph["piece_boxes"] + ph["find_pairs"]
    n_pairs = max(int(s.isim[S.I_NPAIRS]), 1)
    print(
        f"  one pair rebuild = {rebuild_us:,.1f} µs = {rebuild_us / per_step_us:.2f} steps; "
        f"detect {ph['detect_contacts_2d'] * 1e3 / n_pairs:.1f} ns per candidate pair "
        f"({nc_split / n_pairs:.2f} contacts/pair); contact_forces "
        f"{ph['contact_forces'] * 1e3 / max(nc_split, 1):.1f} ns, carry_history "
        f"{ph['carry_history'] * 1e3 / max(nc_split, 1):.1f} ns per contact"
    )
    print(f"peak RSS so far: {peak_rss_mb():,.0f} MB")
    return {
        "n": n_target,
        "blocks": b.n_blocks,
        "contacts": mean_c,
        "peak": peak_c,
        "sps": sps,
        "ups": ups,
        "ns": ns_per,
        "rebuilds": rebuilds,
        "steps": n_steps,
        "build": t3 - t0,
        "first": first,
    }


def machine() -> str:
    cpu = "unknown"
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    try:
        load = " ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:
        load = "?"
    return (
        f"cpu: {cpu} ({os.cpu_count()} logical CPUs; load avg {load})\n"
        f"python {platform.python_version()}, numpy {np.__version__}, numba {numba.__version__}, "
        f"rockdem {rockdem.__version__}; single thread (kernels are serial, "
        f"NUMBA_NUM_THREADS={os.environ.get('NUMBA_NUM_THREADS')})"
    )


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[1000, 10000, 100000])
    ap.add_argument("--steps", type=int, default=None, help="timed steps per size (default 200)")
    ap.add_argument("--quick", action="store_true", help="50 steps, shorter phase timing")
    args = ap.parse_args(argv)
    steps = args.steps or (50 if args.quick else 200)
    warm = 10 if args.quick else 20
    phase_s = 0.05 if args.quick else 0.3
    print(
        f"rockdem DEM scaling benchmark — {datetime.datetime.now().isoformat(timespec='seconds')}"
    )
    print(machine())
    print(f"timed steps per size: {steps} (after a first advance of {warm} steps)")
    # Numba: load from the on-disk cache (or compile) every kernel once, on a tiny wall, so that
    # the per-size build and first-advance times below are free of it.
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        tiny = DemSolver(build_model(wall_scene(20)))
    tiny.advance(tiny.time + 2 * tiny.dt)
    print(
        f"numba first calls (tiny 20-brick wall: build + 2 steps): {time.perf_counter() - t0:.2f} s"
        f" (run_chunk {cache_state(run_chunk)}, detect_contacts_2d "
        f"{cache_state(detect_contacts_2d)})"
    )
    rows = [run_size(n, steps, warm, phase_s) for n in args.sizes]

    base = next((r for r in rows if r["n"] == 1000), rows[0])
    print("\n=== summary " + "=" * 72)
    hdr = (
        f"{'N':>8s} {'blocks':>8s} {'contacts':>9s} {'steps/s':>9s} {'updates/s':>10s} "
        f"{'ns/update':>9s} {'vs N=' + str(base['n']):>9s} {'rebuilds':>8s} {'build s':>8s}"
    )
    print(hdr)
    print("-" * len(hdr))
    for r in rows:
        print(
            f"{r['n']:8d} {r['blocks']:8d} {r['contacts']:9.0f} {r['sps']:9.1f} {r['ups']:10.3e} "
            f"{r['ns']:9.1f} {r['ns'] / base['ns']:8.2f}x {r['rebuilds']:8d} {r['build']:8.2f}"
        )
    print("targets:")
    r4 = next((r for r in rows if r["n"] == 10000), None)
    if r4 is not None:
        verdict = "met" if r4["ups"] >= TARGET_UPDATES else "NOT met"
        print(
            f"  contact-updates/s at 1e4 blocks >= {TARGET_UPDATES:.0e}: "
            f"{r4['ups']:.3e}  ({verdict})"
        )
        ratio = r4["ns"] / base["ns"]
        verdict = "met" if ratio <= TARGET_RATIO else "NOT met"
        print(
            f"  per-contact cost 1e4 / {base['n']:g} within {TARGET_RATIO}x: "
            f"{ratio:.2f}x  ({verdict})"
        )
    else:
        print("  (run with --sizes including 10000 to compare with the targets)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
