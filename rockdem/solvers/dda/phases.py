"""Phases of the DDA step, from detection to the solve (the loop: :mod:`.step`).

Each phase is one compiled kernel on the bundles packed by the driver (``pack_*`` in
:mod:`rockdem.solvers.dda.step`, documented member by member there); it reads and writes the
scalar state (``ctl``: sim, isim, acc, cfg, layout in :mod:`rockdem.solvers.dda.state`), sets
the next phase ``isim[I_PHASE]`` and returns LOOP, PROCEED or a status:

    detect → (swap of the contact buffers) → start_step      PH_STEP
    setup_attempt                                             PH_SETUP
    assemble_solve                                            PH_ASSEMBLE
    open_close_check → step_control → accept_step             PH_EVAL (:mod:`.accept`)

The phase kernels are inlined into ``run_chunk`` (``inline="always"``, numba IR level: the
arithmetic is the same code): a call per phase passed every bundle as flattened arguments, which
cost the 2-block incline ~2 µs of its ~13 µs per step. What remains of the bundles' cost is the
reference counting of the arrays each phase unpacks (~4 µs per step on the 2-block incline,
nothing measurable at 100 blocks).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from rockdem.contact.broadphase import find_pairs, piece_boxes
from rockdem.contact.history import carry_history
from rockdem.contact.narrowphase2d import detect_contacts_2d_kept
from rockdem.core.layout import CF_STATE, CI_JOINT
from rockdem.laws.coulomb import LAW_ID as COULOMB_ID
from rockdem.solvers.dda import blocks as B
from rockdem.solvers.dda import contact_gaps as CG
from rockdem.solvers.dda import contact_states as CO
from rockdem.solvers.dda import contacts as C
from rockdem.solvers.dda import interactions as W
from rockdem.solvers.dda import linalg as LA
from rockdem.solvers.dda import terms as T
from rockdem.solvers.dda.state import (
    A_ELASTIC0,
    BCSR_OVERFLOW,
    C_CELL,
    C_CG_MAXIT,
    C_CG_SGS,
    C_CG_TOL,
    C_CUT,
    C_DET_TOL,
    C_FP_FACTOR,
    C_GAMMA_W,
    C_GX,
    C_GY,
    C_K01,
    C_MAX_CUTS,
    C_OVL_LIMIT,
    C_PEN_RATIO,
    C_SHEAR_RATIO,
    C_SOLVER,
    C_TOL_SCALE,
    C_WATER,
    CONTACT_OVERFLOW,
    COO_OVERFLOW,
    I_BAD,
    I_BAD_BLOCK,
    I_CAPPED,
    I_CG_ITERS,
    I_CG_MAX,
    I_CUTS_STEP,
    I_DT_CUTS,
    I_FINAL,
    I_ITER,
    I_MAXCONT,
    I_NCONT,
    I_NCOO,
    I_NEEDED,
    I_NPAIRS,
    I_NREBUILDS,
    I_PHASE,
    I_REBUILD,
    I_SOLVE_FAIL,
    I_SOLVES,
    I_STEP,
    LOOP,
    NEED_SOLVE,
    OK,
    PAIR_OVERFLOW,
    PAUSED,
    PH_ASSEMBLE,
    PH_EVAL,
    PH_SETUP,
    PH_STEP,
    PROCEED,
    PROFILE_OVERFLOW,
    S_BAD_VALUE,
    S_DT,
    S_DT_MAX,
    S_DT_PREV,
    S_DT_TRY,
    S_PENALTY,
    S_TIME,
    SCRATCH_OVERFLOW,
    SOLVER_DIRECT,
    SOLVER_SPLU,
    UNSTABLE_NAN,
    UNSTABLE_OVERLAP,
)


@njit(cache=True)
def order_unknowns(n_pairs, pairs, piece_block, uidx, nu, order_pos):
    """RCM position of every unknown from the candidate-pair graph."""
    eu = np.empty(max(n_pairs, 1), np.int64)
    ev = np.empty(max(n_pairs, 1), np.int64)
    ne = 0
    for k in range(n_pairs):
        ua = uidx[piece_block[pairs[k, 0]]]
        ub = uidx[piece_block[pairs[k, 1]]]
        if ua >= 0 and ub >= 0 and ua != ub:
            eu[ne] = ua
            ev[ne] = ub
            ne += 1
    LA.rcm_order(nu, eu, ev, ne, order_pos)


@njit(cache=True)
def cut_dt(sim, isim, cfg):
    """Cut Δt after a failed attempt; False when the cut budget of the step is spent."""
    if isim[I_CUTS_STEP] >= cfg[C_MAX_CUTS]:
        return False
    isim[I_CUTS_STEP] += 1
    isim[I_DT_CUTS] += 1
    sim[S_DT] = sim[S_DT_TRY] * cfg[C_CUT]
    isim[I_PHASE] = PH_SETUP
    return True


@njit(cache=True)
def all_finite(dsol, nu):
    for u in range(nu):
        for k in range(6):
            if not abs(dsol[u, k]) < 1e300:
                return False
    return True


@njit(cache=True)
def fail_nan(isim, dsol, nu, ublk, order_pos, pivot_row):
    """Name the block of a failed solve: the first whose solution is not finite, else the one
    owning the non-positive pivot ``pivot_row`` (≥ 0, RCM order) of the direct solver."""
    isim[I_BAD] = -1
    isim[I_BAD_BLOCK] = -1
    for u in range(nu):
        for k in range(6):
            if not abs(dsol[u, k]) < 1e300:
                isim[I_BAD_BLOCK] = ublk[u]
                isim[I_PHASE] = PH_STEP
                return
    if pivot_row >= 0:
        for u in range(nu):
            if order_pos[u] == pivot_row // 6:
                isim[I_BAD_BLOCK] = ublk[u]
    isim[I_PHASE] = PH_STEP


@njit(cache=True)
def _initial_springs(nc, cw, cs, cint, chist, cflag, joint_law):
    """Coulomb contacts closed at the first step start (blocks placed overlapping) are closed
    springs with their start force p × overlap, like a carried contact: the first step then
    books their release as for any other spring, and their energy ½ p overlap² (returned, J/m)
    is the ledger's ``initial_elastic`` and an energy source of the runaway check (as DEM's
    elastic(0)). Idempotent: only ever called at step 0."""
    e0 = 0.0
    for c in range(nc):
        j = cint[c, CI_JOINT]
        if cs[c, C.CS_CODE0] == C.OPEN or j < 0 or joint_law[j] != COULOMB_ID:
            continue
        # (A contact closed within its tolerance at a small positive gap is a spring too: its
        # energy ½ p gap² keeps the ledger exact; the force −p gap is then slightly tensile. A
        # gap within its round-off is exact contact: blocks placed touching start unloaded.)
        p = cw[c, C.CW_P]
        ovl = -cw[c, C.CW_GAP0]
        if abs(ovl) <= cw[c, C.CW_RND]:
            ovl = 0.0
        cflag[c, CF_STATE] = 1
        chist[c, C.CH_DDA_FN] = p * ovl
        e0 += 0.5 * p * ovl * ovl
    return e0


@njit(cache=True)
def _deep_overlap(nc, cw, pen_ratio, limit):
    """Contact whose start-of-step overlap exceeds ``limit`` × the smaller block size √area
    (−1: none), and that ratio."""
    for c in range(nc):
        ratio = -cw[c, C.CW_GAP0] * pen_ratio / cw[c, C.CW_PLIM]
        if ratio > limit:
            return c, ratio
    return -1, 0.0


@njit(cache=True, inline="always")
def detect(t_target, step_limit, nc, ctl, blk, geo, bp, cur, new, lin):
    """PH_STEP, first part: the end-of-chunk tests, the pair rebuild (+ RCM order of the
    unknowns) when a block moved more than half the margin, detection into the ``new`` contact
    arrays and the history carried into them from ``cur`` (``nc`` contacts).

    Returns (status, ncn): ``PROCEED`` and the number of new contacts (the caller swaps the two
    buffer sets), or OK / PAUSED / a buffer overflow (``isim[I_NEEDED]`` the size) and 0.
    """
    sim, isim, acc, cfg = ctl
    bs, bc, pos0, uidx, ublk, size, young, radius, ref = blk
    piece_block, vertex_offsets, core_body, core_world, rounding = geo[:5]
    edge_joint, block_material, pair_joint, joint_params, joint_law = geo[5:]
    pad, is_large, piece_free, boxes, pairs, scratch = bp
    cint, cgeo, chist, cflag = cur
    nint, ngeo, nhist, nflag = new
    order_pos = lin[0]
    nu = ublk.shape[0]
    t = sim[S_TIME]
    if t_target - t <= 1e-12 * max(1.0, abs(t_target)):
        return OK, 0
    if step_limit >= 0 and isim[I_STEP] >= step_limit:
        return PAUSED, 0
    if isim[I_REBUILD] != 0:
        piece_boxes(core_world, vertex_offsets, pad, boxes)
        n_pairs = find_pairs(boxes, piece_block, piece_free, is_large, cfg[C_CELL], pairs, scratch)
        if n_pairs < 0:
            isim[I_NEEDED] = -n_pairs
            return SCRATCH_OVERFLOW, 0
        if n_pairs > pairs.shape[0]:
            isim[I_NEEDED] = n_pairs
            return PAIR_OVERFLOW, 0
        isim[I_NPAIRS] = n_pairs
        for b in range(bs.shape[0]):
            ref[b, 0] = bs[b, B.BS_X]
            ref[b, 1] = bs[b, B.BS_Y]
            for k in range(4):
                ref[b, 2 + k] = bs[b, B.BS_F11 + k]
        if cfg[C_SOLVER] == SOLVER_DIRECT:
            order_unknowns(n_pairs, pairs, piece_block, uidx, nu, order_pos)
        isim[I_REBUILD] = 0
        isim[I_NREBUILDS] += 1
    ncn = detect_contacts_2d_kept(
        pairs,
        isim[I_NPAIRS],
        core_world,
        (vertex_offsets, piece_block, rounding, edge_joint, block_material, pair_joint),
        cfg[C_DET_TOL],
        nint,
        ngeo,
        (nc, cint, chist, joint_law, joint_params),
    )
    if ncn > nint.shape[0]:
        isim[I_NEEDED] = ncn
        return CONTACT_OVERFLOW, 0
    born_failed = 0 if isim[I_STEP] == 0 else 1
    carry_history(nc, cint, chist, cflag, ncn, nint, nhist, nflag, born_failed)
    return PROCEED, ncn


@njit(cache=True, inline="always")
def start_step(nc, ctl, blk, geo, cur, cwk, water, springs, bonds):
    """PH_STEP, second part, on the swapped (current) contact arrays of ``nc`` contacts: bonded
    contacts dropped, every contact's geometry, penalty and initial state, the start-of-step
    checks (initial springs, deep overlap) and the water, bolt and bond terms of the step.

    Returns LOOP (phase PH_SETUP) or UNSTABLE_OVERLAP.
    """
    sim, isim, acc, cfg = ctl
    bs, bc, pos0, uidx, ublk, size, young, radius, ref = blk
    piece_block, vertex_offsets, core_body, core_world, rounding = geo[:5]
    edge_joint, block_material, pair_joint, joint_params, joint_law = geo[5:]
    cint, cgeo, chist, cflag = cur
    cw, cs = cwk
    w_on, outline_offsets, outline_body, w_xs, w_zs, wload = water
    bolt_blocks, bolt_par, bolt_state, bg, bu, sdrv = springs
    bd_a, bd_b, bd_ra, bd_rb, bd_n, bd_w, bd_kn, bd_ks, bd_strength, bond_state = bonds[:10]
    pair_key, pt_pair, pair_count = bonds[10:]
    if bd_a.shape[0] > 0:
        # Contacts of pairs with an intact bond point are skipped (the bond carries them).
        nc = W.drop_bonded_contacts(
            nc, cint, cgeo, chist, cflag, pair_key, pt_pair, bond_state, bs.shape[0],
            pair_count,
        )  # fmt: skip
    isim[I_NCONT] = nc
    if nc > isim[I_MAXCONT]:
        isim[I_MAXCONT] = nc
    n_capped = CG.contact_geometry(
        nc,
        cur,
        (core_body, vertex_offsets, rounding),
        (bs, pos0, uidx, size, young, bc[:, B.BC_MASS]),
        math.sqrt(cfg[C_GX] ** 2 + cfg[C_GY] ** 2),
        sim[S_PENALTY],
        cfg[C_TOL_SCALE],
        cfg[C_PEN_RATIO],
        isim[I_STEP] == 0,
        cw,
        cs,
    )
    if n_capped > isim[I_CAPPED]:
        isim[I_CAPPED] = n_capped
    if isim[I_STEP] == 0:
        acc[A_ELASTIC0] = _initial_springs(nc, cw, cs, cint, chist, cflag, joint_law)
    for c in range(nc):
        if cint[c, CI_JOINT] < 0:
            cs[c, C.CS_CODE0] = C.OPEN
    bad, ratio = _deep_overlap(nc, cw, cfg[C_PEN_RATIO], cfg[C_OVL_LIMIT])
    if bad >= 0:
        # Blocks placed inside one another (or pushed in while the penalty was at its
        # cap): no penalty step can resolve it faithfully.
        isim[I_BAD] = bad
        sim[S_BAD_VALUE] = ratio
        return UNSTABLE_OVERLAP
    # Water and bolt terms on the start-of-step geometry (dda/interactions.py).
    if cfg[C_WATER] != 0.0:
        W.water_terms(
            bs, ublk, w_on, outline_offsets, outline_body, w_xs, w_zs, cfg[C_GAMMA_W], wload
        )
    if bolt_blocks.shape[0] > 0:
        W.bolt_terms(bs, uidx, bolt_blocks, bolt_par, bolt_state, bg, bu)
    if bd_a.shape[0] > 0:
        W.bond_terms(
            bs, uidx, bd_a, bd_b, bd_ra, bd_rb, bd_n, bd_w, bd_kn, bd_ks, bond_state,
            bolt_blocks.shape[0], bg, bu,
        )  # fmt: skip
    isim[I_CUTS_STEP] = 0
    isim[I_PHASE] = PH_SETUP
    return LOOP


@njit(cache=True, inline="always")
def setup_attempt(t_target, nc, ctl, blk, geo, cur, cwk, lsys, bnd, water, springs, bonds, t4):
    """PH_SETUP: one attempt of the step at Δt_try (the remaining time to ``t_target`` in
    equal steps of at most the current Δt): driven increments, the block terms (elastic,
    inertia, body force, stress, fixed points, point loads), the water, bolt and bond loads,
    the contacts' known terms and initial states, and the first guess of the solution (the
    previous step's, scaled). ``t4`` (4, 6) is scratch of the spring terms. Phase → PH_ASSEMBLE.
    """
    sim, isim, acc, cfg = ctl
    bs, bc, pos0, uidx, ublk, size, young, radius, ref = blk
    edge_joint, block_material, pair_joint, joint_params, joint_law = geo[5:]
    cint, cgeo, chist, cflag = cur
    cw, cs = cwk
    kb, fb, mw, kd, rhs, kx, xact, dsol, dprev, dknown = lsys
    drv, pts = bnd
    drv_block, drv_kind, drv_off, drv_tab, drv_cum, drv_x = drv
    w_on, outline_offsets, outline_body, w_xs, w_zs, wload = water
    bolt_blocks, bolt_par, bolt_state, bg, bu, sdrv = springs
    bd_a, bd_b, bd_ra, bd_rb, bd_n, bd_w, bd_kn, bd_ks, bd_strength, bond_state = bonds[:10]
    nu = ublk.shape[0]
    t = sim[S_TIME]
    remaining = t_target - t
    dt = min(sim[S_DT], sim[S_DT_MAX])
    n = max(1, math.ceil(remaining / dt * (1.0 - 1e-9)))
    dt_try = remaining / n
    sim[S_DT_TRY] = dt_try
    dknown[:, :] = 0.0
    B.driven_increments(drv_block, drv_kind, drv_off, drv_tab, drv_cum, drv_x, t, dt_try, dknown)
    p = sim[S_PENALTY]
    T.block_terms(
        bs,
        bc,
        ublk,
        uidx,
        dt_try,
        cfg[C_K01],
        cfg[C_GX],
        cfg[C_GY],
        pts,
        cfg[C_FP_FACTOR] * p,
        young,
        kb,
        fb,
        mw,
    )
    W.add_terms(wload, cfg[C_WATER] != 0.0, bg, bu, t4, kb, fb)
    if bd_a.shape[0] > 0:
        W.driven_loads(bg, bu, sdrv, dknown, fb)
    scale = dt_try / sim[S_DT_PREV] if sim[S_DT_PREV] > 0.0 else 1.0
    CO.contact_attempt(
        nc,
        cw,
        cs,
        dknown,
        cint,
        cgeo,
        chist,
        cflag,
        joint_law,
        joint_params,
        dt_try,
        scale * scale,
    )
    for u in range(nu):
        for k in range(6):
            dsol[u, k] = dprev[u, k] * scale
    isim[I_ITER] = 0
    isim[I_FINAL] = 0
    isim[I_PHASE] = PH_ASSEMBLE


@njit(cache=True, inline="always")
def assemble_solve(nc, ctl, blk, geo, cur, cwk, lsys, lin, springs, t4):
    """PH_ASSEMBLE: the system of this iteration (block terms + contact springs + bolt and bond
    couplings) and its solve into ``dsol`` with the configured solver.

    Returns LOOP (phase PH_EVAL; PH_SETUP after a failed solve with Δt cut), NEED_SOLVE (the
    COO triplets are ready for the driver's SuperLU, phase PH_EVAL), a buffer overflow
    (``isim[I_NEEDED]`` the size) or UNSTABLE_NAN (the cut budget is spent).
    """
    sim, isim, acc, cfg = ctl
    bs, bc, pos0, uidx, ublk, size, young, radius, ref = blk
    edge_joint, block_material, pair_joint, joint_params, joint_law = geo[5:]
    cint, cgeo, chist, cflag = cur
    cw, cs = cwk
    kb, fb, mw, kd, rhs, kx, xact, dsol, dprev, dknown = lsys
    order_pos, first, off, prof, work, cg_r, cg_z, cg_p, cg_q, cg_low = lin[:10]
    bcsr_ptr, bcsr_col, bcsr_val, coo_r, coo_c, coo_v = lin[10:]
    bolt_blocks, bolt_par, bolt_state, bg, bu, sdrv = springs
    nu = ublk.shape[0]
    for u in range(nu):
        for k in range(36):
            kd[u, k] = kb[u, k]
        for k in range(6):
            rhs[u, k] = fb[u, k]
    CO.assemble_contacts(
        nc, cw, cs, cint, cgeo, chist, joint_params, cfg[C_SHEAR_RATIO], kd, rhs, kx, xact
    )
    # Bolts between two unknown blocks: their off-diagonal blocks as extra element rows.
    nce = nc + W.coupling_rows(nc, bg, bu, t4, cs, kx, xact, C.CS_UA, C.CS_UB)
    solver = cfg[C_SOLVER]
    ok = True
    st = -1
    if solver == SOLVER_SPLU:
        n = LA.to_coo(nu, kd, nce, cs, kx, xact, coo_r, coo_c, coo_v)
        if n < 0:
            isim[I_NEEDED] = -n
            return COO_OVERFLOW
        isim[I_NCOO] = n
        isim[I_SOLVES] += 1
        isim[I_PHASE] = PH_EVAL
        return NEED_SOLVE
    if solver == SOLVER_DIRECT:
        st = LA.direct_solve(
            nu, kd, rhs, order_pos, nce, cs, kx, xact, first, off, prof, work, dsol
        )
        if st == -2:
            isim[I_NEEDED] = int(work[0])
            return PROFILE_OVERFLOW
        ok = st == -1
    else:
        nb_csr = LA.build_bcsr(nu, kd, nce, cs, kx, xact, bcsr_ptr, bcsr_col, bcsr_val)
        if nb_csr < 0:
            isim[I_NEEDED] = -nb_csr
            return BCSR_OVERFLOW
        it = LA.pcg(
            nu,
            kd,
            rhs,
            bcsr_ptr,
            bcsr_col,
            bcsr_val,
            dsol,
            cfg[C_CG_TOL],
            int(cfg[C_CG_MAXIT]),
            cg_r,
            cg_z,
            cg_p,
            cg_q,
            cg_low,
            cfg[C_CG_SGS] != 0.0,
        )
        if it >= 0:
            isim[I_CG_ITERS] += it
            if it > isim[I_CG_MAX]:
                isim[I_CG_MAX] = it
        ok = it >= 0
    isim[I_SOLVES] += 1
    if not ok or not all_finite(dsol, nu):
        isim[I_SOLVE_FAIL] += 1
        if not cut_dt(sim, isim, cfg):
            pivot = st if solver == SOLVER_DIRECT and st >= 0 else -1
            fail_nan(isim, dsol, nu, ublk, order_pos, pivot)
            return UNSTABLE_NAN
        return LOOP
    isim[I_PHASE] = PH_EVAL
    return LOOP
