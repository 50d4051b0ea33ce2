"""The explicit DEM step, run in compiled chunks (2D, rigid blocks).

One step, for positions x(t) and velocities v(t − Δt/2) (central differences, Cundall 1971):

    detect contacts at x(t) → carry history → tractions from Δus = (v_rel · t) Δt
    F = Σ contact forces (+ m g if declared) ;  F_d = −α |F| sign(v) (if declared, per DOF)
    v(t + Δt/2) = v(t − Δt/2) + (F + F_d) / m · Δt̄ ,  x(t + Δt) = x(t) + v(t + Δt/2) Δt

with Δt̄ = (Δt_prev + Δt)/2 (equal to Δt except at the one shortened final step). Driven blocks
take v(t + Δt/2) from their motion table; fixed blocks never move. The contact forces are
:mod:`.forces`, the update :mod:`.integrate`; the arrays are bundled as :mod:`.state`
describes.

Energy ledger (J per m thickness), all evaluated at time t: kinetic ½ m v(t−½)·v(t+½) (the
leapfrog's second-order kinetic energy), gravitational potential −m g·(x − x0), elastic energy in
the contact springs, and cumulative friction dissipation, damping dissipation and work done on
the blocks by driven boundaries.

Kernels return a status code; they never raise (a numba traceback is never shown to a user).
A step that fails a check (non-finite force or velocity, runaway overlap, runaway kinetic
energy, a contact without a law) is undone before :func:`run_chunk` returns: positions,
velocities and accumulators are restored from a per-step copy and the contact arrays of the
step's start are kept, so the solver holds the last good state — the state at the start of the
failing step — which the runner writes as a checkpoint and a frame.

Runaway kinetic energy: no source can give the blocks more kinetic energy than the energy made
available to them, E_src(t) = KE(0) + elastic(0) + max over [0, t] of the potential energy
released + max over [0, t] of the boundary work. The leapfrog's kinetic energy
½ m v(t−½)·v(t+½) stays below its conserved shadow energy for linear springs, and contact
onset, damping and friction only change it by O(Δt²) of the energy exchanged or remove energy,
so ``KE(t) > KE_FACTOR × E_src(t) + KE_floor`` (checked every step, a handful of flops) is a
numerical blow-up. KE_floor = ½ Σ m (1e-9 size/Δt)² only matters when nothing can move
(E_src = 0).
Physics the scene does not declare is switched off by flags checked once per step, not per
contact: no gravity → no body force loop term, no damping → no damping term, no driven blocks →
no motion-table lookups.

Chunk plumbing: :func:`run_chunk` stops with CONTACT_OVERFLOW, PAIR_OVERFLOW or
SCRATCH_OVERFLOW before the interrupted step has modified the state; the driver grows the
buffer (``isim[I_NEEDED]`` rows) and calls again (``DemSolver.advance``).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from rockdem.contact.broadphase import find_pairs, piece_boxes
from rockdem.contact.history import carry_history
from rockdem.contact.narrowphase2d import detect_contacts_2d_kept
from rockdem.core.codes import (
    CONTACT_OVERFLOW,
    EQUILIBRIUM,
    FREE,
    NO_LAW,
    OK,
    PAIR_OVERFLOW,
    SCRATCH_OVERFLOW,
    UNSTABLE_ENERGY,
    UNSTABLE_NAN,
    UNSTABLE_OVERLAP,
)
from rockdem.core.layout import CG_GAP, CI_BLOCK_A, CI_BLOCK_B
from rockdem.interactions.loads import P_SOURCE, apply_loads
from rockdem.solvers.dem.forces import contact_elastic_energy, contact_forces
from rockdem.solvers.dem.integrate import integrate, needs_rebuild, world_vertices
from rockdem.solvers.dem.state import (
    A_BOUNDARY,
    A_CLOSED0,
    A_ELASTIC,
    A_ELASTIC0,
    A_FRICTION,
    A_KINETIC,
    A_MAX_RELEASED,
    A_MAX_WORK,
    A_MEAN_FORCE,
    A_NCLOSED,
    A_OVL_SIZE_NOW,
    A_POTENTIAL,
    A_RATIO,
    C_BORN_FAILED0,
    C_CELL,
    C_FACES,
    C_KE_FACTOR,
    C_KE_FLOOR,
    C_KINETIC0,
    C_MARGIN,
    C_OVL_LIMIT,
    C_QUASI_STATIC,
    C_RATIO,
    C_TOL,
    CH_FLIGHT_STEPS,
    CH_FLIGHTS,
    CH_PREV,
    CH_TOUCH,
    CH_TRACKED,
    D_LIMIT,
    D_VALUE,
    I_BAD,
    I_BAD2,
    I_MAXCONT,
    I_NCONT,
    I_NEEDED,
    I_NPAIRS,
    I_NREBUILDS,
    I_REBUILD,
    I_STEP,
    I_UPDATES,
    S_DT,
    S_DT_PREV,
    S_TIME,
)
from rockdem.solvers.rbsm import kernels as RK

#: Statuses that end a run as "unstable" (the solver holds the last good state).
UNSTABLE = (UNSTABLE_NAN, UNSTABLE_OVERLAP, UNSTABLE_ENERGY, NO_LAW)


@njit(cache=True)
def _undo_step(state, undo, blocks_moved):
    """Restore the state saved at the start of the step (after a failed check); the touch
    flags the failed step's contacts set are cleared (chatter statistics)."""
    _sim, _isim, acc, pos, vel, vmid, _frc, _ref, _pos0, _world, chat = state
    bak, acc_bak, _diag = undo
    chat[:, CH_TOUCH] = 0
    if blocks_moved:
        pos[:, :] = bak[0]
        vel[:, :] = bak[1]
        vmid[:, :] = bak[2]
    acc[:] = acc_bak


@njit(cache=True)
def _worst_overlap(n, cint, cgeo, size):
    """Index of the contact with the largest overlap / smaller block size, and that ratio."""
    worst = -1
    ratio = -1.0
    for c in range(n):
        r = -cgeo[c, CG_GAP] / min(size[cint[c, CI_BLOCK_A]], size[cint[c, CI_BLOCK_B]])
        if r > ratio:
            ratio = r
            worst = c
    return worst, ratio


@njit(cache=True)
def _energy_bound(acc, cfg):
    """Most kinetic energy the blocks may have before it counts as a blow-up (J/m).

    Updates the running maxima of the potential energy released and of the boundary work:
    KE(t) ≤ KE(0) + elastic(0) + W(t) − PE(t) ≤ KE(0) + elastic(0) + max W + max(−PE), and the
    maxima (not the current values) also bound the integration error, which scales with the
    energy exchanged so far — near the top of a bounce both current values are ~0.
    """
    if -acc[A_POTENTIAL] > acc[A_MAX_RELEASED]:
        acc[A_MAX_RELEASED] = -acc[A_POTENTIAL]
    if acc[A_BOUNDARY] > acc[A_MAX_WORK]:
        acc[A_MAX_WORK] = acc[A_BOUNDARY]
    source = cfg[C_KINETIC0] + acc[A_ELASTIC0] + acc[A_MAX_RELEASED] + acc[A_MAX_WORK]
    return cfg[C_KE_FACTOR] * source + cfg[C_KE_FLOOR]


@njit(cache=True)
def _count_flights(chat, kind, first):
    """Chatter statistics of an accepted step: free blocks that had a closed contact at the
    first step are tracked; a tracked block without a closed contact is in flight (a flight
    begins when it loses its last one)."""
    for b in range(chat.shape[0]):
        touch = chat[b, CH_TOUCH]
        chat[b, CH_TOUCH] = 0
        if first:
            chat[b, CH_TRACKED] = 1 if (touch != 0 and kind[b] == FREE) else 0
            chat[b, CH_PREV] = touch
            continue
        if chat[b, CH_TRACKED] == 0:
            continue
        if touch == 0:
            chat[b, CH_FLIGHT_STEPS] += 1
            if chat[b, CH_PREV] != 0:
                chat[b, CH_FLIGHTS] += 1
        chat[b, CH_PREV] = touch


@njit(cache=True)
def _most_kinetic(vel, mass3, kind):
    """Free block with the largest kinetic energy ½ m v² (velocities v(t + Δt/2))."""
    worst = -1
    best = -1.0
    for b in range(vel.shape[0]):
        if kind[b] != FREE:
            continue
        e = 0.0
        for d in range(3):
            e += 0.5 * mass3[b, d] * vel[b, d] * vel[b, d]
        if not (e <= best):  # NaN counts as the largest
            best = e
            worst = b
    return worst, best


@njit(cache=True)
def run_chunk(n_steps, cfg, state, blocks, laws, cur, nxt, grid, undo, motion, loads, bonds):
    """Run up to ``n_steps`` explicit steps; stop early on an event.

    Parameters
    ----------
    n_steps : int
    cfg : (N_CFG,) float64
        Settings (:mod:`.state`).
    state, blocks, laws, grid, undo, motion : tuple
        The ``pack_*`` tuples of :mod:`rockdem.solvers.dem.state`. ``undo`` is scratch: the
        state at the start of the current step, restored when the step fails a check, and
        ``diag``, which receives the offending value and its limit of a failed check.
    cur, nxt : tuple
        (cint, cgeo, chist, cflag): the current contact list (``isim[I_NCONT]`` rows) and the
        second buffer set the next detection is written to; they swap at every accepted step.
    loads : tuple
        Water and bolt loads (:meth:`rockdem.interactions.loads.LoadArrays.arrays`;
        flag-gated, no cost when absent).
    bonds : tuple
        The bond tuple (rockdem.solvers.rbsm.cells; zero points when the scene has no
        [[bond]]).

    ``chat`` (in ``state``): chatter statistics per block, updated once a step is accepted.

    Returns
    -------
    status : int
        OK, CONTACT_OVERFLOW, PAIR_OVERFLOW, SCRATCH_OVERFLOW (buffers too small: the driver
        grows them and calls again — the interrupted step has not modified the state),
        UNSTABLE_NAN, UNSTABLE_OVERLAP, UNSTABLE_ENERGY, NO_LAW (the failing step is undone:
        the state is the last good one, at ``sim[S_TIME]``; ``isim[I_BAD]`` names the block, or
        ``isim[I_BAD]`` and ``isim[I_BAD2]`` the two blocks of the contact (-1: none);
        ``diag`` holds the offending value and its limit),
        or EQUILIBRIUM.
    swapped : int
        1 when the current contact arrays ended in the second buffer set (the driver swaps).
        A failed step does not count: its new contact list is dropped.
    """
    sim, isim, acc, pos, vel, vmid, frc, ref_pos, _pos0, core_world, chat = state
    (
        mass3, _inv_m, kind, radius, size, piece_block, vertex_offsets, core_body, rounding,
        edge_joint, block_material, piece_free, is_large, pad,
    ) = blocks  # fmt: skip
    pair_joint, joint_law, params = laws
    boxes, pairs, scratch = grid
    bak, acc_bak, diag = undo
    lcfg, lacc, outline_offsets, outline_body, surface, bolt_blocks, bolt_par, bolt_state = loads
    swapped = 0
    half_margin = 0.5 * cfg[C_MARGIN]
    tol = cfg[C_TOL]
    for _ in range(n_steps):
        cint, cgeo, chist, cflag = cur
        nint, ngeo, nhist, nflag = nxt
        if isim[I_REBUILD] != 0:
            # A rebuild is a function of the positions only: the state after it is as good a
            # start of the step as the state before it (restart and undo stay exact).
            piece_boxes(core_world, vertex_offsets, pad, boxes)
            n_pairs = find_pairs(
                boxes, piece_block, piece_free, is_large, cfg[C_CELL], pairs, scratch
            )
            if n_pairs < 0:
                isim[I_NEEDED] = -n_pairs
                return SCRATCH_OVERFLOW, swapped
            if n_pairs > pairs.shape[0]:
                isim[I_NEEDED] = n_pairs
                return PAIR_OVERFLOW, swapped
            isim[I_NPAIRS] = n_pairs
            ref_pos[:, :] = pos
            isim[I_REBUILD] = 0
            isim[I_NREBUILDS] += 1
        nc = detect_contacts_2d_kept(
            pairs, isim[I_NPAIRS], core_world,
            (vertex_offsets, piece_block, rounding, edge_joint, block_material, pair_joint),
            tol, nint, ngeo, (isim[I_NCONT], cint, chist, joint_law, params),
        )  # fmt: skip
        if nc > nint.shape[0]:
            isim[I_NEEDED] = nc
            return CONTACT_OVERFLOW, swapped
        born_failed = np.int64(cfg[C_BORN_FAILED0]) if isim[I_STEP] == 0 else 1
        # History goes into the new arrays; the previous ones stay untouched this step, so a
        # failed step can fall back on them.
        carry_history(isim[I_NCONT], cint, chist, cflag, nc, nint, nhist, nflag, born_failed)
        acc_bak[:] = acc
        bad = contact_forces(nc, nxt, state, blocks, laws, cfg, bonds)
        apply_loads(
            isim[I_STEP], pos, kind, radius, frc, lcfg, lacc, outline_offsets, outline_body,
            surface, bolt_blocks, bolt_par, bolt_state,
        )  # fmt: skip
        if bad != -1:
            c = bad if bad >= 0 else -2 - bad
            _undo_step(state, undo, False)
            isim[I_BAD] = nint[c, CI_BLOCK_A]
            isim[I_BAD2] = nint[c, CI_BLOCK_B]
            return (NO_LAW if bad >= 0 else UNSTABLE_NAN), swapped
        # Bonds (RBSM): one more interaction, added into frc (double-buffered state: nothing to
        # undo on failure). A point index is returned when its stress is not finite.
        bad = RK.bond_step(bonds, pos, frc, sim[S_TIME], isim[I_STEP])
        if bad >= 0:
            _undo_step(state, undo, False)
            isim[I_BAD] = bonds[RK.B_A][bad]
            isim[I_BAD2] = bonds[RK.B_B][bad]
            diag[D_LIMIT] = -1.0  # marks a bond (not a contact) for the message
            return UNSTABLE_NAN, swapped
        if bonds[RK.B_A].shape[0] > 0:
            n_carrying = bonds[RK.B_HANDOVER][2]
            acc[A_MEAN_FORCE] = bonds[RK.B_HANDOVER][1] / n_carrying if n_carrying > 0 else 0.0
        if isim[I_STEP] == 0:
            acc[A_ELASTIC] = contact_elastic_energy(
                nc, nint, ngeo, nhist, nflag, joint_law, params, size, tol, cfg[C_FACES] != 0.0
            )
            # The initial elastic energy is that of the state before this first update: what the
            # update released (a settled start's locked shear stress above its strength drops
            # to the strength here) is booked as friction dissipation of this step.
            acc[A_ELASTIC0] = acc[A_ELASTIC] + acc[A_FRICTION]
            acc[A_CLOSED0] = acc[A_NCLOSED]
        if acc[A_OVL_SIZE_NOW] > cfg[C_OVL_LIMIT]:
            c, ratio = _worst_overlap(nc, nint, ngeo, size)
            _undo_step(state, undo, False)
            isim[I_BAD] = nint[c, CI_BLOCK_A]
            isim[I_BAD2] = nint[c, CI_BLOCK_B]
            diag[D_VALUE] = ratio
            diag[D_LIMIT] = cfg[C_OVL_LIMIT]
            return UNSTABLE_OVERLAP, swapped
        bak[0, :, :] = pos
        bak[1, :, :] = vel
        bak[2, :, :] = vmid
        bad = integrate(state, blocks, cfg, motion)
        if bad >= 0:
            _undo_step(state, undo, True)
            isim[I_BAD] = bad
            isim[I_BAD2] = -1
            return UNSTABLE_NAN, swapped
        limit = _energy_bound(acc, cfg) + lacc[P_SOURCE]
        if not (acc[A_KINETIC] <= limit):
            b, _e = _most_kinetic(vel, mass3, kind)
            ke = acc[A_KINETIC]
            _undo_step(state, undo, True)
            isim[I_BAD] = b
            isim[I_BAD2] = -1
            diag[D_VALUE] = ke
            diag[D_LIMIT] = limit
            return UNSTABLE_ENERGY, swapped
        # The step is good: the new contact list becomes the current one.
        _count_flights(chat, kind, isim[I_STEP] == 0)
        cur, nxt = nxt, cur
        swapped ^= 1
        isim[I_NCONT] = nc
        if nc > isim[I_MAXCONT]:
            isim[I_MAXCONT] = nc
        isim[I_UPDATES] += nc
        world_vertices(pos, piece_block, vertex_offsets, core_body, core_world)
        sim[S_TIME] += sim[S_DT]
        sim[S_DT_PREV] = sim[S_DT]
        isim[I_STEP] += 1
        if needs_rebuild(pos, ref_pos, radius, kind, half_margin):
            isim[I_REBUILD] = 1
        if cfg[C_QUASI_STATIC] != 0.0 and isim[I_STEP] > 10 and acc[A_RATIO] < cfg[C_RATIO]:
            return EQUILIBRIUM, swapped
    return OK, swapped
