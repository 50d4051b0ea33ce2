"""Layout of the explicit DEM's compiled state: array columns and kernel argument tuples.

The kernels (:mod:`.step`, :mod:`.forces`, :mod:`.integrate`) take their arrays bundled into a
few tuples, built by the functions ``pack_*`` below from the driver's arrays (numba passes a
tuple of arrays by reference: no copy, and the kernels write into the driver's arrays).
Tuples of arrays whose shapes never change are built once and kept on the solver; those of the
buffers the driver grows on an overflow (the broad-phase grid and the contact buffers) are
packed at each chunk call, so a grown buffer is always the one the kernels see.

Columns of the small state arrays (index names used by the kernels, the driver, the settle,
the runner and the tests):

``sim`` (N_SIM,) float64   time (s), Δt of the interval (s), Δt of the previous step (s)
``isim`` (N_ISIM,) int64   counters (steps, contacts, pairs, rebuilds, the failing blocks, ...)
``acc`` (N_ACC,) float64   energy accumulators (J/m) and accuracy measures
``diag`` (N_DIAG,) float64 offending value and limit of a failed check (not state)
``cfg`` (N_CFG,) float64   settings (gravity, damping, tolerances, flags)
``chat`` (n_blocks, N_CHAT) int64  chatter statistics per block
"""

from __future__ import annotations

#: Runaway kinetic energy: KE above this multiple of the energy available (kernel docstring,
#: :mod:`.step`).
KE_FACTOR = 10.0
#: Velocity scale of the kinetic-energy floor, in block sizes per step.
KE_FLOOR_SPEED = 1e-9


# Scalars of the simulation (float64 array `sim`).
S_TIME, S_DT, S_DT_PREV = range(3)
N_SIM = 3
# Integer counters (int64 array `isim`).
(
    I_STEP,
    I_NCONT,
    I_NPAIRS,
    I_REBUILD,
    I_NREBUILDS,
    I_MAXCONT,
    I_BAD,
    I_NEEDED,
    I_UPDATES,
    I_BAD2,
) = range(10)
N_ISIM = 10
# Energy and accuracy accumulators (float64 array `acc`).
(
    A_FRICTION,
    A_DAMPING,
    A_BOUNDARY,
    A_ELASTIC,
    A_KINETIC,
    A_POTENTIAL,
    A_MAX_OVL_SIZE,
    A_MAX_OVL_LEN,
    A_RATIO,
    A_MEAN_FORCE,
    A_MAX_UNBAL,
    A_OVL_SIZE_NOW,
    A_ELASTIC0,
    A_VISCOUS,
    A_MAX_RELEASED,
    A_MAX_WORK,
    A_OPENINGS,
    A_NCLOSED,
    A_CLOSED0,
    A_SLIDE_FRICTION,
    A_SLIDE_CAPACITY,
    A_SLIDE_STEPS,
) = range(22)
N_ACC = 22
# Diagnostics of a failed step (float64 array `diag`, not state): offending value and limit.
D_VALUE, D_LIMIT = range(2)
N_DIAG = 2
# Settings (float64 array `cfg`).
(
    C_GX,
    C_GY,
    C_HAS_GRAVITY,
    C_DAMPING,
    C_MARGIN,
    C_TOL,
    C_RATIO,
    C_QUASI_STATIC,
    C_OVL_LIMIT,
    C_CELL,
    C_NORMAL_DAMPING,
    C_KINETIC0,
    C_KE_FACTOR,
    C_KE_FLOOR,
    C_LOCK,
    C_FACES,
    C_BORN_FAILED0,
) = range(17)
N_CFG = 17
# C_BORN_FAILED0: failed flag of contacts new at step 0 — 0 at the start of a run (contacts
# present at the start are intact), 1 at the start of a later stage of a staged analysis
# (rockdem.runner.stages: the contacts present then are carried over, any other one has just
# formed).
# Chatter statistics per block (int64 array `chat`, state): touching now (a closed contact in
# this step; scratch, cleared at the end of the step), touching in the previous step, steps in
# flight, flights begun (touching → not touching), tracked (had a closed contact at step 0).
CH_TOUCH, CH_PREV, CH_FLIGHT_STEPS, CH_FLIGHTS, CH_TRACKED = range(5)
N_CHAT = 5


def pack_state(sim, isim, acc, pos, vel, vmid, frc, ref_pos, pos0, core_world, chat) -> tuple:
    """The state the steps advance (every member is written by the kernels).

    Parameters
    ----------
    sim : (N_SIM,) float64 ; isim : (N_ISIM,) int64 ; acc : (N_ACC,) float64
        Scalars, counters and accumulators (columns above).
    pos : (n_blocks, 3) float64
        Positions x(t) [x (m), y (m), θ (rad)].
    vel : (n_blocks, 3) float64
        Velocities v(t − Δt/2) [vx, vy (m/s), ω (rad/s)] (after a step: v(t + Δt/2)).
    vmid : (n_blocks, 3) float64
        Velocities at the step's time, ½ (v(t − Δt/2) + v(t + Δt/2)) (outputs).
    frc : (n_blocks, 3) float64
        Resultant [Fx, Fy (N/m), M (N·m/m)] of the step (contacts, loads, bonds).
    ref_pos : (n_blocks, 3) float64
        Positions at the last pair rebuild (Verlet reference).
    pos0 : (n_blocks, 2) float64
        Reference centroids (m) of the potential energy.
    core_world : (n_vertices, 2) float64
        World coordinates (m) of the pieces' core vertices at x(t).
    chat : (n_blocks, N_CHAT) int64
        Chatter statistics.
    """
    return (sim, isim, acc, pos, vel, vmid, frc, ref_pos, pos0, core_world, chat)


def pack_blocks(
    mass3, inv_m, kind, radius, size, piece_block, vertex_offsets, core_body, rounding,
    edge_joint, block_material, piece_free, is_large, pad,
) -> tuple:  # fmt: skip
    """The blocks and pieces as the steps read them (never written by the kernels).

    Parameters
    ----------
    mass3 : (n_blocks, 3) float64
        [m, m (kg/m), I (kg·m²/m)]; ``inv_m`` (n_blocks, 3): their inverses, 0 for a block that
        is not free.
    kind : (n_blocks,) int64
        Block kinds (FREE, FIXED, DRIVEN); the settle passes its own (held blocks FIXED).
    radius : (n_blocks,) float64
        Largest distance (m) of a vertex from the centroid (rebuild test, loads).
    size : (n_blocks,) float64
        √area (m), the scale of the overlap ratios.
    piece_block : (n_pieces,) int64 ; vertex_offsets : (n_pieces + 1,) int64
        Block of each convex piece; its rows of the vertex arrays.
    core_body : (n_vertices, 2) float64
        Core vertices (m) in the body frame; ``rounding`` (n_pieces,): rounding radius (m).
    edge_joint : (n_vertices,) int64 ; block_material : (n_blocks,) int64
        Joint of each edge (-1: by material pair) and material of each block.
    piece_free : (n_pieces,) bool
        The piece's block is free (broad phase: pairs of two non-free pieces are skipped).
    is_large : (n_pieces,) bool
        Pieces too large for the grid cell (tested against every piece).
    pad : (n_pieces,) float64
        Box padding (m): rounding + detection tolerance + half the Verlet margin.
    """
    return (
        mass3, inv_m, kind, radius, size, piece_block, vertex_offsets, core_body, rounding,
        edge_joint, block_material, piece_free, is_large, pad,
    )  # fmt: skip


def pack_laws(pair_joint, joint_law, params) -> tuple:
    """The joints: ``pair_joint`` (n_materials, n_materials) int64 (joint of a material pair,
    -1: none), ``joint_law`` (n_joints,) int64 (law id), ``params`` (n_joints, PARAM_WIDTH)
    float64 (law parameters, SI units: kn, ks in Pa/m first)."""
    return (pair_joint, joint_law, params)


def pack_motion(block, kind, offsets, table, cumulative) -> tuple:
    """The motion tables of the driven blocks (:class:`rockdem.model.model.MotionTables`):
    ``block`` (n_driven,) int64, ``kind`` (n_driven,) int64 (0: acceleration, 1: velocity
    table), ``offsets`` (n_driven + 1,) int64 (rows of each), ``table`` (n_rows, 3) float64
    [t (s), ax|vx, ay|vy (m/s², m/s)], ``cumulative`` (n_rows, 2) float64 (velocity (m/s) at
    each row's time, acceleration tables)."""
    return (block, kind, offsets, table, cumulative)


def pack_undo(bak, acc_bak, diag) -> tuple:
    """Scratch of a step's checks: ``bak`` (3, n_blocks, 3) float64 (pos, vel, vmid at the
    start of the step), ``acc_bak`` (N_ACC,) (the accumulators then), ``diag`` (N_DIAG,)
    (offending value and limit of a failed check)."""
    return (bak, acc_bak, diag)


def pack_grid(boxes, pairs, scratch) -> tuple:
    """Broad-phase buffers: ``boxes`` (n_pieces, 4) float64 (padded boxes, m), ``pairs``
    (capacity, 2) int64 (candidate piece pairs), ``scratch`` (capacity, 4) int64 (grid
    sort). ``pairs`` and ``scratch`` are grown by the driver on an overflow: pack them at
    each call."""
    return (boxes, pairs, scratch)
