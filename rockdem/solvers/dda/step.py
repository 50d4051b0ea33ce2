"""The compiled DDA time loop: detection, open–close iteration, step control, acceptance.

One step from time t (all compiled; Python runs once per chunk of steps):

    [pair rebuild + RCM order if a block moved > margin/2] → core vertices c + F·X_body
    → detect_contacts_2d_kept (tolerance ≥ 2 × the largest per-step displacement allowed, so
      no contact can be missed; a dilating joint's contact also while its gap is below that
      plus its dilation) → carry_history → gradients of every gap and slip
    attempt(Δt): driven displacements, block terms (elastic, inertia, body force, stress,
      fixed points, point loads), initial contact states from the history
      open–close iteration: assemble → solve → evaluate gaps/slips → new states, until no state
      changes (and sliding normal forces settle); a 2-cycle is broken once (closed / sliding
      side taken) and the next solve accepted; at the iteration cap the step is accepted if no
      contact still opens or closes (only friction states pending, Shi's criterion), else
      Δt ← 0.3 Δt and redo
    step control: largest vertex displacement > g2 × block radius → Δt cut and redo;
      penetration > max_penetration × block size → penalty × 10 and redo
    accept: velocities, exact-rotation update, stresses, contact history, energy ledger

The loop is a small state machine (``isim[I_PHASE]``) so that it can hand a linear system to
Python (``linear_solver = "splu"``: status NEED_SOLVE with COO triplets) or stop for a buffer to
grow, and resume exactly where it stopped. Kernels never raise. Each phase is a kernel of its
own (:mod:`.phases`: detect, start_step, setup_attempt, assemble_solve; :mod:`.accept`:
open_close_check, step_control, accept_step); :func:`run_chunk` only dispatches on the phase.

The arrays reach the kernels in bundles (tuples: numba passes them by reference), each built by
a ``pack_*`` function below that documents its members; the driver packs them at its one call
of :func:`run_chunk` (its buffers may have grown since the last chunk). The scalar state's
layout (sim, isim, acc, cfg) is in :mod:`rockdem.solvers.dda.state`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from rockdem.solvers.dda.accept import accept_step, open_close_check, step_control
from rockdem.solvers.dda.phases import assemble_solve, detect, setup_attempt, start_step
from rockdem.solvers.dda.state import (
    I_NCONT,
    I_PHASE,
    LOOP,
    PH_ASSEMBLE,
    PH_SETUP,
    PH_STEP,
    PROCEED,
)


def pack_control(sim, isim, acc, cfg):
    """The scalar state ``ctl`` (layout: :mod:`rockdem.solvers.dda.state`).

    sim : (N_SIM,) float64 — time (s), Δt (s), penalty (N/m), step statistics;
    isim : (N_ISIM,) int64 — step, contact count, phase, iteration and failure counters;
    acc : (N_ACC,) float64 — energy ledger (J per m) and accuracy indicators;
    cfg : (N_CFG,) float64 — settings (gravity m/s², tolerances, solver choice, limits).
    """
    return (sim, isim, acc, cfg)


def pack_blocks(bs, bc, pos0, uidx, ublk, size, young, radius, ref):
    """The blocks ``blk``.

    bs : (nb, N_BS) float64 — block state (centroid m, deformation gradient, velocities,
        stress Pa, strain; layout :mod:`rockdem.solvers.dda.blocks`);
    bc : (nb, N_BC) float64 — block constants (mass kg/m, area m², moments, moduli Pa, limits);
    pos0 : (nb, 2) float64 — initial centroids (m);
    uidx : (nb,) int64 — unknown index of each block (−1: fixed or driven);
    ublk : (nu,) int64 — block of each unknown;
    size : (nb,) float64 — block size √area (m);
    young : (nb,) float64 — Young's modulus (Pa, 0: rigid fixed block);
    radius : (nb,) float64 — bounding radius about the centroid (m);
    ref : (nb, 6) float64 — centroid and F at the last pair rebuild (the rebuild test).
    """
    return (bs, bc, pos0, uidx, ublk, size, young, radius, ref)


def pack_geometry(
    piece_block,
    vertex_offsets,
    core_body,
    core_world,
    rounding,
    edge_joint,
    block_material,
    pair_joint,
    joint_params,
    joint_law,
):
    """Pieces and joints ``geo``.

    piece_block : (np,) int64 — block of each convex piece;
    vertex_offsets : (np + 1,) int64 — CSR of the pieces' core vertices;
    core_body : (nv, 2) float64 — core vertices in the body frame (m);
    core_world : (nv, 2) float64 — core vertices in the world (m), updated on acceptance;
    rounding : (np,) float64 — corner rounding radius of each piece (m);
    edge_joint : (nv,) int64 — joint that made each piece edge (−1 none, −2 internal);
    block_material : (nb,) int64 — material of each block;
    pair_joint : (n_mat, n_mat) int64 — joint of a material pair (−1: none);
    joint_params : (n_joints, PARAM_WIDTH) float64 — joint parameters (kn, ks Pa/m first);
    joint_law : (n_joints,) int64 — law id of each joint.
    """
    return (
        piece_block,
        vertex_offsets,
        core_body,
        core_world,
        rounding,
        edge_joint,
        block_material,
        pair_joint,
        joint_params,
        joint_law,
    )


def pack_broadphase(pad, is_large, piece_free, boxes, pairs, scratch):
    """Broad phase ``bp``: pad (np,) float64 box padding (m), is_large (np,) bool pieces kept
    out of the hash grid, piece_free (np,) bool pieces that can move, boxes (np, 4) float64
    (m), pairs (P, 2) int64 candidate piece pairs, scratch (S, 4) int64 grid work space."""
    return (pad, is_large, piece_free, boxes, pairs, scratch)


def pack_contacts(cint, cgeo, chist, cflag):
    """One contact buffer set, ``cur`` or ``new`` (layout :mod:`rockdem.core.layout`):
    cint (C, N_CINT) int64, cgeo (C, N_CGEO) float64, chist (C, N_CHIST) float64 (DDA's column
    meanings: :mod:`rockdem.solvers.dda.contacts`), cflag (C, N_CFLAG) int8."""
    return (cint, cgeo, chist, cflag)


def pack_work(cw, cs):
    """Contact work ``cwk``: cw (C, N_CW) float64 gradients, gaps (m), forces (N/m) of the
    step; cs (C, N_CS) int64 unknowns and iteration states (:mod:`.contacts`)."""
    return (cw, cs)


def pack_system(kb, fb, mw, kd, rhs, kx, xact, dsol, dprev, dknown):
    """The linear system ``lsys`` (6 unknowns per block, 6 × 6 blocks row-major).

    kb, mw : (nu, 36) float64 — block terms and mass matrix of each unknown;
    fb : (nu, 6) float64 — block right-hand side (N per m);
    kd : (nu, 36) float64 ; rhs : (nu, 6) float64 — the assembled diagonal blocks and RHS;
    kx : (R, 36) float64 ; xact : (R,) int64 — coupling block of each element row, active flag;
    dsol : (nu, 6) float64 — the solution (step increments, m and strain);
    dprev : (nu, 6) float64 — last accepted increments (the next first guess);
    dknown : (nb, 6) float64 — known increments of driven blocks.
    """
    return (kb, fb, mw, kd, rhs, kx, xact, dsol, dprev, dknown)


def pack_linear(
    order_pos,
    first,
    off,
    prof,
    work,
    cg_r,
    cg_z,
    cg_p,
    cg_q,
    cg_low,
    bcsr_ptr,
    bcsr_col,
    bcsr_val,
    coo_r,
    coo_c,
    coo_v,
):
    """Linear-solver work ``lin`` (:mod:`rockdem.solvers.dda.linalg`).

    order_pos : (nu,) int64 — RCM position of each unknown (direct solver);
    first, off : (6 nu,), (6 nu + 1,) int64 ; prof : (P,) float64 ; work : (6 nu,) float64 —
        skyline layout, profile and work space;
    cg_r, cg_z, cg_p, cg_q : (nu, 6) float64 ; cg_low : (nu, 36) float64 — CG vectors and the
        preconditioner's 6 × 6 factors;
    bcsr_ptr : (nu + 1,) int64 ; bcsr_col : (N,) int64 ; bcsr_val : (N, 36) float64 — block CSR;
    coo_r, coo_c : (M,) int64 ; coo_v : (M,) float64 — COO triplets for SuperLU.
    """
    return (
        order_pos,
        first,
        off,
        prof,
        work,
        cg_r,
        cg_z,
        cg_p,
        cg_q,
        cg_low,
        bcsr_ptr,
        bcsr_col,
        bcsr_val,
        coo_r,
        coo_c,
        coo_v,
    )


def pack_boundary(
    drv_block, drv_kind, drv_off, drv_tab, drv_cum, drv_x, fp_block, fp_body, fp_target, pl_block,
    pl_body, pl_force,
):  # fmt: skip
    """Prescribed motions, fixed points and point loads ``bnd`` = (drv, pts).

    drv (rockdem.model.model.MotionTables): drv_block (nd,) int64 driven blocks, drv_kind (nd,)
    int64 motion kind, drv_off (nd + 1,) int64 CSR of their table rows, drv_tab (T, 3) float64
    the tables, drv_cum (T, 2) float64 their cumulative column, drv_x motion positions
    (``blocks.motion_positions``). pts: fp_block (nf,) int64, fp_body (nf, 2) float64
    body-frame point (m), fp_target (nf, 2) float64 target (m); pl_block (nl,) int64, pl_body
    (nl, 2) float64 (m), pl_force (nl, 2) float64 world force (N per m).
    """
    drv = (drv_block, drv_kind, drv_off, drv_tab, drv_cum, drv_x)
    return (drv, (fp_block, fp_body, fp_target, pl_block, pl_body, pl_force))


def pack_water(w_on, outline_offsets, outline_body, w_xs, w_zs, wload):
    """Water ``water`` (:mod:`rockdem.solvers.dda.interactions`): w_on (nu,) int8 unknowns the
    water loads, outline_offsets (nb + 1,) int64 and outline_body (no, 2) float64 (m) the block
    outlines, w_xs, w_zs (nw,) float64 the phreatic polyline (m), wload (nu, 6) float64 the
    generalised water load of the step (N per m)."""
    return (w_on, outline_offsets, outline_body, w_xs, w_zs, wload)


def pack_springs(bolt_blocks, bolt_par, bolt_state, bg, bu, sdrv):
    """Bolts and the shared spring terms ``springs`` (:mod:`.interactions`): bolt_blocks
    (nbolt, 2) int64, bolt_par (nbolt, 15) float64 geometry (m) and properties, bolt_state
    (nbolt, N_BOLT) float64; bg (ns, N_BG) float64, bu (ns, 2) int64, sdrv (ns, 2) int64: the
    geometry, unknowns and driven ends of every bolt and bond spring, bolts first."""
    return (bolt_blocks, bolt_par, bolt_state, bg, bu, sdrv)


def pack_bonds(
    bd_a, bd_b, bd_ra, bd_rb, bd_n, bd_w, bd_kn, bd_ks, bd_strength, bond_state, pair_key,
    pt_pair, pair_count,
):  # fmt: skip
    """RBSM bonds in DDA ``bonds`` (:mod:`.interactions`): bd_a, bd_b cells, bd_ra, bd_rb
    body-frame points (m), bd_n reference normals, bd_w length shares (m), bd_kn, bd_ks
    stiffnesses (Pa/m), bd_strength (Pa), bond_state (npt, N_BOND) float64 (one row per Gauss
    point); pair_key, pt_pair, pair_count (int64): the bonded pairs, for dropping their contacts.
    """
    return (
        bd_a, bd_b, bd_ra, bd_rb, bd_n, bd_w, bd_kn, bd_ks, bd_strength, bond_state, pair_key,
        pt_pair, pair_count,
    )  # fmt: skip


@njit(cache=True)
def run_chunk(
    t_target, step_limit, ctl, blk, geo, bp, cur, new, cwk, lsys, lin, bnd, water, springs, bonds
):
    """Advance until ``t_target`` (s) is reached exactly, or an event; see the module doc.

    Parameters
    ----------
    t_target : float
        End time of the chunk (s).
    step_limit : int
        Stop with PAUSED once ``isim[I_STEP]`` reaches it (−1: no limit).
    ctl, blk, geo, bp, cur, new, cwk, lsys, lin, bnd, water, springs, bonds : tuple
        The bundles of the ``pack_*`` functions of this module (``cur`` and ``new``: the two
        contact buffer sets, swapped at every detection).

    Returns
    -------
    status : int
        OK, EQUILIBRIUM, PAUSED (``steps`` reached ``step_limit`` ≥ 0), a buffer overflow
        (the driver grows it and calls again), NEED_SOLVE (the driver solves the COO system
        into ``dsol`` and calls again), NO_LAW, UNSTABLE_OVERLAP, UNSTABLE_OCI (``isim[I_BAD]``
        names the contact) or UNSTABLE_NAN (``isim[I_BAD_BLOCK]`` the block, −1 if unknown);
        the state is the last accepted one, at a step boundary.
    swapped : int
        1 when the current contact arrays ended in the second buffer set.
    """
    swapped = 0
    isim = ctl[1]
    tmp = np.zeros(8)
    t4 = np.zeros((4, 6))  # scratch of the spring terms (dda/interactions.py)
    while True:
        phase = isim[I_PHASE]
        nc = isim[I_NCONT]
        if phase == PH_STEP:
            st, ncn = detect(t_target, step_limit, nc, ctl, blk, geo, bp, cur, new, lin)
            if st != PROCEED:
                return st, swapped
            cur, new = new, cur
            swapped ^= 1
            st = start_step(ncn, ctl, blk, geo, cur, cwk, water, springs, bonds)
            if st != LOOP:
                return st, swapped
            continue
        if phase == PH_SETUP:
            setup_attempt(
                t_target, nc, ctl, blk, geo, cur, cwk, lsys, bnd, water, springs, bonds, t4
            )
            continue
        if phase == PH_ASSEMBLE:
            st = assemble_solve(nc, ctl, blk, geo, cur, cwk, lsys, lin, springs, t4)
            if st != LOOP:
                return st, swapped
            continue
        # PH_EVAL
        st = open_close_check(nc, ctl, blk, geo, cur, cwk, lsys, lin)
        if st == LOOP:
            continue
        if st != PROCEED:
            return st, swapped
        st, ratio = step_control(nc, ctl, blk, cur, cwk, lsys)
        if st == LOOP:
            continue
        if st != PROCEED:
            return st, swapped
        st = accept_step(nc, ratio, ctl, blk, geo, cur, cwk, lsys, bnd, water, springs, bonds, tmp)
        if st != LOOP:
            return st, swapped


__all__ = [
    "pack_blocks",
    "pack_bonds",
    "pack_boundary",
    "pack_broadphase",
    "pack_contacts",
    "pack_control",
    "pack_geometry",
    "pack_linear",
    "pack_springs",
    "pack_system",
    "pack_water",
    "pack_work",
    "run_chunk",
]
