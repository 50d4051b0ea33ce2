"""The 3D explicit DEM step, run in compiled chunks (rigid polyhedral blocks).

One step, for x(t) (centroids, quaternions) and v(t − Δt/2), L(t − Δt/2):

    detect sub-contacts at x(t) → carry history (by PAIR, VERTEX) → tractions
    (:mod:`.forces`) → leapfrog update of the blocks (:mod:`.integrate`) → world geometry

as the 2D step (:mod:`rockdem.solvers.dem.step`): kernels return a status code and never raise;
a step that fails a check (a contact without a law, a non-finite force or velocity, runaway
overlap, runaway kinetic energy) is undone before :func:`run_chunk3` returns, so the solver
holds the state at the start of the failing step; a full contact buffer stops the chunk with
CONTACT_OVERFLOW before the step has changed the state (the driver grows it and resumes).

Runaway kinetic energy, as 2D: KE(t) > KE_FACTOR × (KE(0) + elastic(0) + max potential energy
released + max boundary work) + KE_floor.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from rockdem.contact.broadphase3d import needs_rebuild3d
from rockdem.contact.history import carry_history
from rockdem.contact.narrowphase3d import detect_contacts_3d
from rockdem.contact.sat3d import world_geometry3d
from rockdem.core.codes import (
    CONTACT_OVERFLOW,
    EQUILIBRIUM,
    FREE,
    NO_LAW,
    OK,
    UNSTABLE_ENERGY,
    UNSTABLE_NAN,
    UNSTABLE_OVERLAP,
)
from rockdem.core.layout import CI_BLOCK_A, CI_BLOCK_B
from rockdem.core.layout3d import CG3_GAP
from rockdem.solvers.dem3d.forces import contact_elastic_energy3, contact_forces3
from rockdem.solvers.dem3d.integrate import integrate3
from rockdem.solvers.dem3d.state import (
    A_BOUNDARY,
    A_ELASTIC,
    A_ELASTIC0,
    A_FRICTION,
    A_KINETIC,
    A_MAX_RELEASED,
    A_MAX_WORK,
    A_OVL_SIZE_NOW,
    A_POTENTIAL,
    A_RATIO,
    C_BORN_FAILED0,
    C_KE_FACTOR,
    C_KE_FLOOR,
    C_KINETIC0,
    C_MARGIN,
    C_OVL_LIMIT,
    C_QUASI_STATIC,
    C_RATIO,
    D_LIMIT,
    D_VALUE,
    I_BAD,
    I_BAD2,
    I_MAXCONT,
    I_NCONT,
    I_NEEDED,
    I_NPAIRS,
    I_REBUILD,
    I_STEP,
    I_UPDATES,
    REBUILD_PAIRS,
    S_DT,
    S_DT_PREV,
    S_TIME,
)

UNSTABLE = (UNSTABLE_NAN, UNSTABLE_OVERLAP, UNSTABLE_ENERGY, NO_LAW)


@njit(cache=True)
def _undo(state, undo, blocks_moved):
    """Restore the state saved at the start of the step (after a failed check)."""
    acc, pos, vel, mom, vmid = state[2], state[3], state[4], state[5], state[6]
    bak, mom_bak, acc_bak, _diag = undo
    if blocks_moved:
        pos[:, :] = bak[0]
        vel[:, :] = bak[1, :, :6]
        vmid[:, :] = bak[2, :, :6]
        mom[:, :] = mom_bak
    acc[:] = acc_bak


@njit(cache=True)
def _save(state, undo):
    pos, vel, mom, vmid = state[3], state[4], state[5], state[6]
    bak, mom_bak = undo[0], undo[1]
    bak[0, :, :] = pos
    bak[1, :, :6] = vel
    bak[2, :, :6] = vmid
    mom_bak[:, :] = mom


@njit(cache=True)
def _worst_overlap(n, cint, cgeo, size):
    """Contact with the largest overlap / smaller block size, and that ratio."""
    worst = -1
    ratio = -1.0
    for c in range(n):
        r = -cgeo[c, CG3_GAP] / min(size[cint[c, CI_BLOCK_A]], size[cint[c, CI_BLOCK_B]])
        if r > ratio:
            ratio = r
            worst = c
    return worst, ratio


@njit(cache=True)
def _energy_bound(acc, cfg):
    """Most kinetic energy the blocks may have before it counts as a blow-up (J), as 2D."""
    if -acc[A_POTENTIAL] > acc[A_MAX_RELEASED]:
        acc[A_MAX_RELEASED] = -acc[A_POTENTIAL]
    if acc[A_BOUNDARY] > acc[A_MAX_WORK]:
        acc[A_MAX_WORK] = acc[A_BOUNDARY]
    source = cfg[C_KINETIC0] + acc[A_ELASTIC0] + acc[A_MAX_RELEASED] + acc[A_MAX_WORK]
    return cfg[C_KE_FACTOR] * source + cfg[C_KE_FLOOR]


@njit(cache=True)
def _fastest(vel, mass, kind):
    """Free block with the largest translational speed² × mass (a name for the message)."""
    worst = -1
    best = -1.0
    for b in range(vel.shape[0]):
        if kind[b] != FREE:
            continue
        e = mass[b] * (vel[b, 0] ** 2 + vel[b, 1] ** 2 + vel[b, 2] ** 2)
        if not (e <= best):
            best = e
            worst = b
    return worst


@njit(cache=True)
def run_chunk3(n_steps, cfg, state, blocks, laws, cur, nxt, detect, undo, motion):
    """Run up to ``n_steps`` steps; stop early on an event.

    Parameters
    ----------
    n_steps : int
    cfg : (N_CFG,) float64
    state, blocks, laws, undo, motion : tuple
        The ``pack_*`` tuples of :mod:`rockdem.solvers.dem3d.state`.
    cur, nxt : tuple
        (cint, cgeo, chist, cflag) of the current contacts (``isim[I_NCONT]`` rows) and the
        second buffer set the next detection is written to; they swap at every good step.
    detect : tuple
        (pairs, geo, world, tables, ccfg, pstate, scratch, stats): the arguments of
        :func:`rockdem.contact.narrowphase3d.detect_contacts_3d` (candidate pairs, first
        ``isim[I_NPAIRS]`` valid, and their per-pair state; ``world`` kept at x(t)).

    Returns
    -------
    status : int
        OK, REBUILD_PAIRS (the pair list must be rebuilt before the next step: the driver
        does it in Python, rarely, and resumes), CONTACT_OVERFLOW (``isim[I_NEEDED]`` rows
        needed; the state is untouched),
        UNSTABLE_NAN, UNSTABLE_OVERLAP, UNSTABLE_ENERGY, NO_LAW (the failing step undone;
        ``isim[I_BAD]``, ``isim[I_BAD2]`` name the block(s), ``diag`` the value and limit),
        EQUILIBRIUM (quasi-static mode).
    swapped : int
        1 when the current contacts ended in the second buffer set.
    """
    sim, isim, acc, pos, vel, _mom, _vmid, _frc, _ref, _pos0 = state
    mass, kind, radius, size = blocks[0], blocks[3], blocks[4], blocks[5]
    pairs, geo, world, tables, ccfg, pstate, scratch, stats = detect
    half_margin = 0.5 * cfg[C_MARGIN]
    diag = undo[3]
    acc_bak = undo[2]
    swapped = 0
    for _ in range(n_steps):
        if isim[I_REBUILD] != 0:
            return REBUILD_PAIRS, swapped
        cint, _cgeo, chist, cflag = cur
        nint, ngeo, nhist, nflag = nxt
        nc = detect_contacts_3d(
            pairs, isim[I_NPAIRS], pos, geo, world, tables, ccfg, pstate, (nint, ngeo),
            scratch, stats,
        )  # fmt: skip
        if nc > nint.shape[0]:
            isim[I_NEEDED] = nc
            return CONTACT_OVERFLOW, swapped
        born_failed = np.int64(cfg[C_BORN_FAILED0]) if isim[I_STEP] == 0 else 1
        carry_history(isim[I_NCONT], cint, chist, cflag, nc, nint, nhist, nflag, born_failed)
        acc_bak[:] = acc
        bad = contact_forces3(nc, nxt, state, blocks, laws, cfg)
        if bad != -1:
            c = bad if bad >= 0 else -2 - bad
            _undo(state, undo, False)
            isim[I_BAD] = nint[c, CI_BLOCK_A]
            isim[I_BAD2] = nint[c, CI_BLOCK_B]
            return (NO_LAW if bad >= 0 else UNSTABLE_NAN), swapped
        if isim[I_STEP] == 0:
            acc[A_ELASTIC] = contact_elastic_energy3(nc, nint, ngeo, nhist, nflag, laws[1], laws[2])
            acc[A_ELASTIC0] = acc[A_ELASTIC] + acc[A_FRICTION]
        if acc[A_OVL_SIZE_NOW] > cfg[C_OVL_LIMIT]:
            c, ratio = _worst_overlap(nc, nint, ngeo, size)
            _undo(state, undo, False)
            isim[I_BAD] = nint[c, CI_BLOCK_A]
            isim[I_BAD2] = nint[c, CI_BLOCK_B]
            diag[D_VALUE] = ratio
            diag[D_LIMIT] = cfg[C_OVL_LIMIT]
            return UNSTABLE_OVERLAP, swapped
        _save(state, undo)
        bad = integrate3(state, blocks, cfg, motion)
        if bad >= 0:
            _undo(state, undo, True)
            isim[I_BAD] = bad
            isim[I_BAD2] = -1
            return UNSTABLE_NAN, swapped
        limit = _energy_bound(acc, cfg)
        if not (acc[A_KINETIC] <= limit):
            ke = acc[A_KINETIC]
            b = _fastest(vel, mass, kind)
            _undo(state, undo, True)
            isim[I_BAD] = b
            isim[I_BAD2] = -1
            diag[D_VALUE] = ke
            diag[D_LIMIT] = limit
            return UNSTABLE_ENERGY, swapped
        cur, nxt = nxt, cur
        swapped ^= 1
        isim[I_NCONT] = nc
        if nc > isim[I_MAXCONT]:
            isim[I_MAXCONT] = nc
        isim[I_UPDATES] += nc
        world_geometry3d(pos, geo, world)
        sim[S_TIME] += sim[S_DT]
        sim[S_DT_PREV] = sim[S_DT]
        isim[I_STEP] += 1
        if needs_rebuild3d(pos, _ref, radius, kind, half_margin):
            isim[I_REBUILD] = 1
        if cfg[C_QUASI_STATIC] != 0.0 and isim[I_STEP] > 10 and acc[A_RATIO] < cfg[C_RATIO]:
            return EQUILIBRIUM, swapped
    return OK, swapped
