"""The initial state of a 3D explicit run: blocks placed at rest start from equilibrium.

The 2D procedure (:mod:`rockdem.solvers.dem.start`, whose docstring gives the reasons) on the
3D solver: placed blocks have zero contact force, so started as placed the loads act as a sudden
load and the normal springs ring between zero and twice their static force; a block that should
stick then slips a little in each cycle and creeps (V1 3D: 61–162 mm in 5 s on a 30° plane with
φ = 40°). With ``[solver] start = "equilibrium"`` (the default):

1. free blocks connected through the contacts at t = 0 to a fixed or driven block are settled;
   the other free blocks (in free flight) are held still, and start as placed;
2. settle: gravity with the joints' friction locked (a contact that would slip stays elastic)
   and local damping 0.8 until the unbalanced-force ratio is below 1e-5 (or it stalls for
   :data:`STALL_CHUNKS` chunks, or :data:`SETTLE_MAX_STEPS`); given up, and the placed state
   restored, when a settled block moves more than the detection tolerance (no equilibrium near
   the placed configuration);
3. slip phase: :data:`SLIP_STEPS` steps with the real strength, no local damping, normal contact
   damping 0.5 of critical (a contact locked above its strength drops to it under damping);
4. release: time, steps and the energy ledger restart at zero, the contacts keep their stresses,
   every block gets its initial velocity, displacements count from here (``pos0``).

Not settled: quasi-static runs (themselves a damped solve), scenes without gravity.
"""

from __future__ import annotations

import math

import numpy as np

from rockdem.core import codes
from rockdem.core.layout import CI_BLOCK_A, CI_BLOCK_B
from rockdem.solvers.dem3d import state as S

SETTLE_DAMPING = 0.8
SETTLE_RATIO = 1e-5
SETTLE_CHUNK = 100
SETTLE_MAX_STEPS = 200_000
#: Chunks without a new lowest unbalanced ratio after which a settle stops as stalled: the ratio
#: has reached the noise floor of the contacts (measured on a 60-block slope: blocks at rest,
#: KE ~1e-13 J, the ratio wandering in 4e-5 … 1e-4 from sub-contacts at zero gap switching
#: on and off).
STALL_CHUNKS = 50
SLIP_STEPS = 200
SLIP_NORMAL_DAMPING = 0.5


def supported_blocks(solver) -> np.ndarray:
    """(nb,) bool: free blocks connected through the contacts detected now to a fixed or
    driven block."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    b = solver.model.blocks
    nc = solver._detect_now()
    ia = solver.new.cint[:nc, CI_BLOCK_A]
    ib = solver.new.cint[:nc, CI_BLOCK_B]
    graph = coo_matrix((np.ones(nc), (ia, ib)), shape=(b.n_blocks, b.n_blocks))
    _, label = connected_components(graph, directed=False)
    anchored = np.zeros(label.max() + 1, bool)
    anchored[label[b.kind != codes.FREE]] = True
    return (b.kind == codes.FREE) & anchored[label]


def _phase(solver, kind, *, steps, damping, lock, normal_damping, ratio, limit):
    """Damped steps from rest with block kinds ``kind`` (held blocks FIXED); returns
    (converged, gave_up message or None). The solver's settings are restored after."""
    keys = (S.C_DAMPING, S.C_QUASI_STATIC, S.C_RATIO, S.C_LOCK, S.C_NORMAL_DAMPING)
    saved = {i: float(solver.cfg[i]) for i in keys}
    solver.cfg[S.C_DAMPING] = damping
    solver.cfg[S.C_QUASI_STATIC] = 1.0 if ratio is not None else 0.0
    solver.cfg[S.C_RATIO] = ratio or 0.0
    ratio_target = ratio
    solver.cfg[S.C_LOCK] = 1.0 if lock else 0.0
    solver.cfg[S.C_NORMAL_DAMPING] = normal_damping
    solver.vel[:] = 0.0
    solver.vmid[:] = 0.0
    solver.mom[:] = 0.0
    solver.sim[S.S_DT] = solver.dt
    solver.sim[S.S_DT_PREV] = 0.0
    blocks = solver._blocks[:3] + (kind,) + solver._blocks[4:]
    moving = kind == codes.FREE
    no_motion = S.pack_motion(
        np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(1, np.int64), np.zeros((1, 4)),
        np.zeros((1, 3)),
    )  # fmt: skip
    start = solver.pos[:, :3].copy()
    step0 = solver.steps
    done = 0
    converged, gave_up = False, None
    best = math.inf
    since_best = 0
    try:
        while done < steps:
            status = solver._run_chunk(min(SETTLE_CHUNK, steps - done), blocks, no_motion)
            done = solver.steps - step0
            if solver._grow(status):
                continue
            if status == codes.EQUILIBRIUM:
                converged = True
                break
            if status != codes.OK:
                gave_up = solver.failure_message(status)
                break
            moved = np.linalg.norm(solver.pos[moving, :3] - start[moving], axis=1)
            if len(moved) and float(moved.max()) > limit:
                gave_up = (
                    f"a block moved {float(moved.max()):.3g} m (more than {limit:.3g} m) with "
                    "friction locked: no equilibrium near the placed configuration"
                )
                break
            now = float(solver.acc[S.A_RATIO])
            if now < best:
                best, since_best = now, 0
            else:
                since_best += 1
            if ratio_target is not None and since_best >= STALL_CHUNKS:
                break
    finally:
        for i, v in saved.items():
            solver.cfg[i] = v
    return converged, gave_up


def release(solver) -> None:
    """Start the run from the current (settled) state (module docstring, step 4)."""
    s = solver
    s.vel[:] = s.velocity0
    s.vmid[:] = s.velocity0
    s.mom[:] = s.mom0
    s.pos0[:] = s.pos[:, :3]
    s.sim[S.S_TIME] = 0.0
    s.sim[S.S_DT] = s.dt
    s.sim[S.S_DT_PREV] = 0.0
    for i in (S.I_STEP, S.I_NREBUILDS, S.I_MAXCONT, S.I_UPDATES, S.I_BAD, S.I_BAD2, S.I_NEEDED):
        s.isim[i] = 0
    s.isim[S.I_REBUILD] = 1
    s.acc[:] = 0.0
    s._target = math.nan
    s._remaining = 0


def prepare_start(solver) -> dict:
    """Make the start ``[solver] start`` asks for; return the summary's report (``start``,
    ``requested``, and for a settle ``settled_blocks``, ``held_blocks``, ``steps``,
    ``converged``, ``unbalanced_ratio``; ``note`` when not settled or not finished)."""
    model = solver.model
    requested = model.scene.solver.start
    info = {"start": "as-placed", "requested": requested}
    if requested == "as-placed":
        return info
    if model.scene.solver.mode == "quasi-static":
        info["note"] = "quasi-static mode is itself a damped solve to equilibrium: not settled"
        return info
    if model.gravity is None:
        info["start"] = "equilibrium"
        info["note"] = "no gravity: the placed configuration is at equilibrium"
        return info
    supported = supported_blocks(solver)
    free = model.blocks.kind == codes.FREE
    info["settled_blocks"] = int(np.sum(supported))
    info["held_blocks"] = int(np.sum(free & ~supported))
    if not np.any(supported):
        info["note"] = "no free block touches a fixed or driven block: nothing to settle"
        return info
    kind = model.blocks.kind.astype(np.int64)
    kind[free & ~supported] = codes.FIXED
    kind[kind == codes.DRIVEN] = codes.FIXED
    before = solver.checkpoint_state()
    step0 = solver.steps
    converged, gave_up = _phase(
        solver, kind, steps=SETTLE_MAX_STEPS, damping=SETTLE_DAMPING, lock=True,
        normal_damping=float(solver.cfg[S.C_NORMAL_DAMPING]), ratio=SETTLE_RATIO,
        limit=solver.tolerance,
    )  # fmt: skip
    info.update(
        steps=solver.steps - step0,
        converged=converged,
        unbalanced_ratio=float(solver.acc[S.A_RATIO]),
    )
    if gave_up is not None:
        solver.restore_state(before)
        info["note"] = f"settle abandoned, started as placed: {gave_up}"
        return info
    _phase(
        solver, kind, steps=SLIP_STEPS, damping=0.0, lock=False,
        normal_damping=SLIP_NORMAL_DAMPING, ratio=None, limit=math.inf,
    )  # fmt: skip
    info["steps"] += SLIP_STEPS
    info["start"] = "equilibrium"
    if not converged:
        info["note"] = (
            f"settle stopped after {info['steps'] - SLIP_STEPS} steps at the unbalanced ratio "
            f"{info['unbalanced_ratio']:.3g} (target {SETTLE_RATIO:g}): it stalled there for "
            f"{STALL_CHUNKS * SETTLE_CHUNK} steps or reached {SETTLE_MAX_STEPS} steps"
        )
    release(solver)
    return info
