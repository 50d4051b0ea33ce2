"""The initial state of an explicit DEM run: blocks at rest start from equilibrium.

A scene's blocks are placed touching, at rest, with gravity (and water, bolts) declared. Their
contacts are detected at zero overlap and zero shear, so started as placed the loads act as a
*sudden* load: the blocks fall into their contacts, the normal springs ring between 0 and twice
their static compression, and every squat block rocks on its corners (issue 12: a 2 × 2 m block
on 35°, φ = 30°, runs 55 % ahead of the rigid solution, a stuck block creeps). A body placed at
rest under gravity is not a body dropped from zero force, so by default (``[solver] start =
"equilibrium"``) the DEM first brings the initial configuration to equilibrium and starts the
run from there:

1. **Which blocks.** Free blocks connected through contacts present at t = 0 (gap below the
   detection tolerance) to a fixed or driven block are settled. Free blocks of a cluster that
   touches no support have no static equilibrium (they are in free flight): they are held
   still during the settle and start as placed. Driven blocks are held at their t = 0 position.
2. **Settle** (:func:`equilibrate`): the loads of t = 0 (gravity, water, bolt pretension) with
   the joints' *friction locked* — a contact that would slip stays elastic, so no block slides
   during the settle and nothing is dissipated by friction that the run should dissipate — and
   Cundall's local damping (0.8), until the unbalanced-force ratio (largest out-of-balance force
   / mean contact force) is below ``ratio`` (1e-5, UDEC's default solve ratio). Tension,
   water and bolts act as in the run. The blocks move by their elastic settlement (µm for rock
   joints).
3. **Slip phase**: :data:`SLIP_STEPS` (200) steps with the joints' real strength, no local
   damping and normal contact damping 0.5 of critical: a contact whose locked shear stress is
   above its strength drops to it here, under damping, instead of at the release, where the
   drop would ring the undamped normal springs around it (a block wedged between two sliding
   joints then chatters). A block that must slide starts to; its motion (≈ ½ a t² over a few
   ms) is discarded at the release (a bolt that yielded meanwhile keeps its plastic
   elongation; the summary counts elongation and plastic work from the release).
4. **Release**: time, step count, energy ledger and chatter statistics restart from zero, the
   contacts keep the normal and shear stresses of the settle (they are the initial stresses of
   the run), every block gets its initial velocity (``velocity``, ``omega``; zero by default)
   and driven blocks start their motion. Displacements (``pos0``) are measured from the settled
   positions. A block that must slide starts from rest with the contact forces of its
   sliding equilibrium.

"At rest" is the *loading* of the start, not a kinematic condition: a block given an initial
velocity while resting on a slope starts with the static contact forces of its weight and that
velocity (the contact forces of a block sliding at constant normal position). A block that
should move from t = 0 without touching anything (an impact or a rockfall) is untouched, since
it is not connected to a support; ``start = "as-placed"`` starts every block as placed — what an
impact test wants (a block dropped onto, or placed on, a surface with zero contact force).

The settle gives up — restores the placed state, starts as placed and says so in the summary —
when a settled block moves more than the detection tolerance (no equilibrium near the placed
configuration: a column past its toppling limit with friction locked), when the kinetic energy
keeps rising for :data:`KE_RISES` consecutive chunks after the first :data:`SETTLE_WARMUP`
(a mechanism), or when a check stops it (overlap, non-finite forces). It stops at
:data:`SETTLE_MAX_STEPS` and starts from where it got to (the summary gives the ratio reached).

Not settled: ``mode = "quasi-static"`` runs (they are themselves a damped solve to equilibrium
with the joints' real strength) and scenes with ``[[bond]]`` (bonds are broken by the loads of
the run as the dynamic RBSM defines them; their break times count the run's steps).
"""

from __future__ import annotations

import math

import numpy as np

from rockdem.core import codes
from rockdem.core.layout import CI_BLOCK_A, CI_BLOCK_B
from rockdem.geometry.blocks import FIXED, FREE
from rockdem.interactions.bolts import BS_DP, BS_DP_TRIAL, BS_STEP, BS_W, BS_W_TRIAL
from rockdem.scene import START_CHOICES
from rockdem.solvers.dem import state as S

#: Local damping of the settle (Cundall's default for static solutions).
SETTLE_DAMPING = 0.8
#: Unbalanced-force ratio that ends the settle.
SETTLE_RATIO = 1e-5
#: Steps per chunk between the settle's progress checks.
SETTLE_CHUNK = 100
#: Most steps a settle may take.
SETTLE_MAX_STEPS = 200_000
#: Chunks at the start of a settle that are not judged for rising kinetic energy.
SETTLE_WARMUP = 10
#: Consecutive chunks of rising kinetic energy that mark a mechanism.
KE_RISES = 5
#: Steps of the damped phase with the real friction after the locked settle: enough for the
#: normal contact damping below to remove the ringing (a contact period is ~ π / dt_safety
#: steps at most), short enough that sliding blocks move little (their motion is discarded).
SLIP_STEPS = 200
#: Normal contact damping (fraction of critical) of the slip phase, which has no local damping:
#: local damping acts at the centroids and would leave a sliding block with the normal-force
#: distribution of a damped moment balance (measured: +1.4 … 2.9 % runout on squat blocks).
SLIP_NORMAL_DAMPING = 0.5


def _no_motion() -> tuple:
    """Motion tuple of the kernels without driven blocks (:func:`.state.pack_motion`)."""
    return S.pack_motion(
        np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(1, np.int64), np.zeros((1, 3)),
        np.zeros((1, 2)),
    )  # fmt: skip


def supported_blocks(solver) -> np.ndarray:
    """(n_blocks,) bool: free blocks connected through the contacts detected now (gap below
    the tolerance) to a fixed or driven block."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    b = solver.model.blocks
    nc = solver._detect_now()
    ia = solver.new.cint[:nc, CI_BLOCK_A]
    ib = solver.new.cint[:nc, CI_BLOCK_B]
    graph = coo_matrix((np.ones(nc), (ia, ib)), shape=(b.n_blocks, b.n_blocks))
    _, label = connected_components(graph, directed=False)
    anchored = np.zeros(label.max() + 1, bool)
    anchored[label[b.kind != FREE]] = True
    return (b.kind == FREE) & anchored[label]


def equilibrate(
    solver,
    *,
    ratio: float = SETTLE_RATIO,
    max_steps: int = SETTLE_MAX_STEPS,
    damping: float = SETTLE_DAMPING,
    lock_friction: bool = True,
    hold: np.ndarray | None = None,
    move_limit: float | None = None,
    mechanism_check: bool = True,
    normal_damping: float | None = None,
) -> dict:
    """Damped solve of the current configuration to equilibrium (the DEM settle).

    The blocks start at rest; driven blocks and the free blocks in ``hold`` are held still.
    Steps of the solver's Δt with Cundall local damping ``damping`` (and friction locked when
    ``lock_friction``) until the unbalanced-force ratio max |F_unbalanced| / mean |F_contact|
    is below ``ratio``. Time, counters and the ledger keep running (see :func:`release`).

    Parameters
    ----------
    solver : DemSolver
    ratio : float
        Unbalanced-force ratio that ends the solve.
    max_steps : int
        Most steps taken.
    damping : float
        Local damping factor α (0 < α < 1).
    lock_friction : bool
        Contacts that would slip stay elastic (no slip, dilation or strength loss).
    hold : (n_blocks,) bool, optional
        Free blocks held still.
    move_limit : float, optional
        Give up when a free block moves more than this (m): |Δx| + R |Δθ|. Default: the
        contact detection tolerance (``math.inf``: never).
    mechanism_check : bool
        Give up when the kinetic energy keeps rising (:data:`KE_RISES` chunks).
    normal_damping : float, optional
        Normal contact damping (fraction of critical) during the solve instead of the scene's.

    Returns
    -------
    dict
        ``converged`` (bool), ``steps``, ``contact_updates``, ``unbalanced_ratio`` reached,
        ``max_displacement`` (m), ``gave_up`` (None, or why the solve was abandoned: the
        solver's state is then restored to the state before the call).
    """
    b = solver.model.blocks
    kind = b.kind.copy()
    if hold is not None:
        kind[hold & (kind == FREE)] = FIXED
    moving = kind == FREE
    limit = solver.model.contact.tolerance if move_limit is None else move_limit
    before = solver.checkpoint_state()
    keys = (S.C_DAMPING, S.C_QUASI_STATIC, S.C_RATIO, S.C_LOCK, S.C_NORMAL_DAMPING)
    saved = {i: float(solver.cfg[i]) for i in keys}
    if normal_damping is not None:
        solver.cfg[S.C_NORMAL_DAMPING] = normal_damping
    solver.cfg[S.C_DAMPING] = damping
    solver.cfg[S.C_QUASI_STATIC] = 1.0
    solver.cfg[S.C_RATIO] = ratio
    solver.cfg[S.C_LOCK] = 1.0 if lock_friction else 0.0
    solver.vel[:] = 0.0
    solver.vmid[:] = 0.0
    solver.sim[S.S_DT] = solver.dt
    solver.sim[S.S_DT_PREV] = solver.dt
    solver.cfg[S.C_KE_FLOOR] = 0.5 * solver._m_size2 * (S.KE_FLOOR_SPEED / solver.dt) ** 2
    solver.isim[S.I_REBUILD] = 1
    motion = _no_motion()
    blocks = solver.pack_blocks(kind)
    step0 = solver.steps
    updates0 = int(solver.isim[S.I_UPDATES])
    try:
        converged, gave_up, moved = _settle(
            solver, blocks, motion, moving, limit, max_steps, mechanism_check
        )
    finally:
        for i, v in saved.items():
            solver.cfg[i] = v
    report = {
        "converged": converged,
        "steps": solver.steps - step0,
        "contact_updates": int(solver.isim[S.I_UPDATES]) - updates0,
        "unbalanced_ratio": float(solver.acc[S.A_RATIO]),
        "max_displacement": moved,
        "gave_up": gave_up,
    }
    if gave_up is not None:
        compute = solver.compute_seconds
        solver.restore_state(before)
        solver.compute_seconds = compute
    return report


def _settle(solver, blocks, motion, moving, limit, max_steps, mechanism_check):
    """The chunks of :func:`equilibrate` (the solver's settings already set); returns
    ``converged``, ``gave_up`` (None or why) and the largest displacement (m) of a block in
    ``moving`` (n_blocks,) bool since the call."""
    b = solver.model.blocks
    start = solver.pos.copy()
    step0 = solver.steps
    gave_up = None
    converged = False
    rises = 0
    ke_last = math.inf
    chunks = 0
    moved = 0.0
    while solver.steps - step0 < max_steps:
        n = min(SETTLE_CHUNK, max_steps - (solver.steps - step0))
        status = solver._run_chunk(n, blocks, motion)
        if solver._grow(status):
            continue
        d = solver.pos[moving] - start[moving]
        moved = float(
            np.max(np.hypot(d[:, 0], d[:, 1]) + b.radius[moving] * np.abs(d[:, 2]), initial=0.0)
        )
        if status == codes.EQUILIBRIUM or (
            status == codes.OK and float(solver.acc[S.A_MAX_UNBAL]) == 0.0
        ):
            converged = True
            break
        if status != codes.OK:
            gave_up = solver.failure_message(status)
            break
        if moved > limit:
            gave_up = (
                f"a block moved {moved:.3g} m (more than {limit:.3g} m) with friction "
                "locked: no equilibrium near the placed configuration"
            )
            break
        chunks += 1
        ke = float(solver.acc[S.A_KINETIC])
        rises = rises + 1 if (chunks > SETTLE_WARMUP and ke > ke_last) else 0
        ke_last = ke
        if mechanism_check and rises >= KE_RISES:
            gave_up = (
                f"the kinetic energy kept rising for {KE_RISES * SETTLE_CHUNK} steps with "
                "friction locked: a mechanism, no equilibrium near the placed configuration"
            )
            break
    return converged, gave_up, moved


def release(solver) -> None:
    """Start the run from the solver's current (settled) state: time, steps, counters, energy
    ledger and chatter statistics restart at zero, the contacts keep their stresses, every block
    gets its initial velocity, and displacements are measured from here (``pos0``)."""
    s = solver
    s.vel[:] = s.model.velocity0
    s.vmid[:] = s.model.velocity0
    s.pos0[:] = s.pos[:, :2]
    s.sim[S.S_TIME] = 0.0
    s.sim[S.S_DT] = s.dt
    s.sim[S.S_DT_PREV] = s.dt
    last = s.steps - 1
    for i in (S.I_STEP, S.I_NREBUILDS, S.I_MAXCONT, S.I_UPDATES, S.I_BAD, S.I_BAD2, S.I_NEEDED):
        s.isim[i] = 0
    s.isim[S.I_REBUILD] = 1
    s.acc[:] = 0.0
    s.chat[:] = 0
    s.lacc[:] = 0.0
    st = s.bolt_state
    if len(st):
        # Commit the last settle step's trial plastic state, then start the bolts' own
        # bookkeeping afresh (their plastic work is counted from the release).
        pending = st[:, BS_STEP] == last
        st[pending, BS_DP] = st[pending, BS_DP_TRIAL]
        s.bolt_dp0[:] = st[:, BS_DP]
        st[:, BS_W] = 0.0
        st[:, BS_W_TRIAL] = 0.0
        st[:, BS_STEP] = -2.0
    s._target = math.nan
    s._remaining = 0


def prepare_start(solver) -> dict:
    """Make the start the scene asks for (``[solver] start``); return the summary's report.

    Returns
    -------
    dict
        ``start`` ("equilibrium" or "as-placed": how the run was started), ``requested``, and
        for a settle ``settled_blocks``, ``held_blocks``, ``steps``, ``contact_updates``,
        ``unbalanced_ratio``, ``converged``, ``max_displacement`` (m); ``note`` says why a
        requested settle was not made or not finished.
    """
    scene = solver.model.scene
    requested = scene.solver.start
    info = {"start": "as-placed", "requested": requested}
    if requested == "as-placed":
        return info
    model = solver.model
    if scene.solver.mode == "quasi-static":
        info["note"] = "quasi-static mode is itself a damped solve to equilibrium: not settled"
        return info
    if solver.bonds.n_points:
        info["note"] = "scenes with [[bond]] start as placed (bond breaking counts run steps)"
        return info
    if model.gravity is None and model.water is None and model.bolts is None:
        info["start"] = "equilibrium"
        info["note"] = "no gravity, water or bolts: the placed configuration is at equilibrium"
        return info
    supported = supported_blocks(solver)
    free = model.blocks.kind == FREE
    info["settled_blocks"] = int(np.sum(supported))
    info["held_blocks"] = int(np.sum(free & ~supported))
    if not np.any(supported):
        info["note"] = "no free block touches a fixed or driven block: nothing to settle"
        return info
    report = equilibrate(solver, hold=free & ~supported)
    info.update({k: v for k, v in report.items() if k != "gave_up"})
    if report["gave_up"] is not None:
        info["note"] = f"settle abandoned, started as placed: {report['gave_up']}"
        release(solver)
        return info
    info["start"] = "equilibrium"
    if not report["converged"]:
        info["note"] = (
            f"settle stopped at {report['steps']} steps with the unbalanced ratio at "
            f"{report['unbalanced_ratio']:.3g} (target {SETTLE_RATIO:g})"
        )
    # Unlocking the friction is itself a sudden load: a contact whose locked shear stress is
    # above its strength drops to it, which rings the normal springs of the blocks around it
    # for ever without damping (measured: a block wedged between two sliding joints then
    # chatters, 60 % of its steps in flight). A second damped phase with the joints' real
    # strength lets those contacts take their sliding forces first; its motion is discarded.
    n2 = SLIP_STEPS
    slip = equilibrate(
        solver,
        hold=free & ~supported,
        lock_friction=False,
        max_steps=n2,
        move_limit=math.inf,
        mechanism_check=False,
        damping=0.0,
        normal_damping=SLIP_NORMAL_DAMPING,
    )
    info["steps"] += slip["steps"]
    info["contact_updates"] += slip["contact_updates"]
    info["slip_phase_steps"] = slip["steps"]
    info["slip_phase_displacement"] = slip["max_displacement"]
    release(solver)
    return info


__all__ = ["equilibrate", "prepare_start", "release", "supported_blocks", "START_CHOICES"]
