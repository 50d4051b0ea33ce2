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
grow, and resume exactly where it stopped. Kernels never raise.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from rockdem.contact.broadphase import find_pairs, piece_boxes
from rockdem.contact.history import carry_history
from rockdem.contact.narrowphase2d import detect_contacts_2d_kept

# Status codes: one definition for every solver (rockdem.core.codes). DDA's meanings:
# UNSTABLE_OVERLAP is a penetration beyond ``cfg[C_OVL_LIMIT]`` x the smaller block size that the
# penalty raise cannot cure (penalty at its cap), or blocks placed inside one another at the
# start; UNSTABLE_ENERGY is the kinetic energy of an accepted step above ``cfg[C_KE_FACTOR]`` x
# the energy available (initial kinetic + the most potential energy released + the most boundary
# and penalty-raise work so far) + a floor: a numerical blow-up (the implicit scheme itself only
# dissipates), the state kept being that step's, the first past the limit; UNSTABLE_OCI is the
# open-close iteration still changing contacts between open and closed after the last dt cut.
from rockdem.core.codes import (  # noqa: F401  (re-exported: K.OK, K.PAUSED, ...)
    CONTACT_OVERFLOW,
    EQUILIBRIUM,
    NO_LAW,
    OK,
    PAIR_OVERFLOW,
    PAUSED,
    SCRATCH_OVERFLOW,
    UNSTABLE_ENERGY,
    UNSTABLE_NAN,
    UNSTABLE_OCI,
    UNSTABLE_OVERLAP,
)
from rockdem.core.layout import CI_BLOCK_A, CI_BLOCK_B, CI_JOINT
from rockdem.solvers.dda import blocks as B
from rockdem.solvers.dda import contacts as C
from rockdem.solvers.dda import interactions as W
from rockdem.solvers.dda import linalg as L

#: Statuses that end a run as "unstable" (the solver holds the state at the failing step's start).
UNSTABLE = (UNSTABLE_NAN, UNSTABLE_OVERLAP, UNSTABLE_ENERGY, NO_LAW, UNSTABLE_OCI)
PROFILE_OVERFLOW = 20
COO_OVERFLOW = 21
NEED_SOLVE = 22
BCSR_OVERFLOW = 23

# Phases of the state machine.
PH_STEP, PH_SETUP, PH_ASSEMBLE, PH_EVAL = range(4)

# Linear solvers.
SOLVER_DIRECT, SOLVER_CG, SOLVER_SPLU = range(3)

# float64 scalars `sim`.
(
    S_TIME,
    S_DT,
    S_DT_TRY,
    S_DT_MAX,
    S_PENALTY,
    S_DT_MIN_USED,
    S_DT_MAX_USED,
    S_DT_SUM,
    S_RAISE_T,
    S_RAISE_RATIO,
    S_WORST_RATIO,
    S_DT_PREV,
    S_BAD_VALUE,
    S_BAD_LIMIT,
) = range(14)
N_SIM = 14
# int64 counters `isim`.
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
    I_PHASE,
    I_ITER,
    I_CUTS_STEP,
    I_DT_CUTS,
    I_OCI_TOTAL,
    I_OCI_MAX,
    I_SOLVES,
    I_2CYCLES,
    I_UNCONVERGED,
    I_PEN_RAISES,
    I_CG_ITERS,
    I_CG_MAX,
    I_G2_CUTS,
    I_OCI_CUTS,
    I_FINAL,
    I_NCOO,
    I_SOLVE_FAIL,
    I_SLIP_CAPPED,
    I_CAPPED,
    I_BAD_BLOCK,
    I_REVERSED,
) = range(30)
N_ISIM = 30
# float64 accumulators `acc` (J per m unless noted).
(
    A_KINETIC,
    A_POTENTIAL,
    A_STRAIN,
    A_SPRING,
    A_FRICTION,
    A_DAMPING,
    A_ALGO,
    A_BOUNDARY,
    A_PENALTY_WORK,
    A_MAX_OVL_SIZE,
    A_MAX_OVL_LEN,
    A_RATIO,
    A_MEAN_FORCE,
    A_FIXED,
    A_MAX_RELEASED,
    A_MAX_WORK,
    A_WATER_WORK,
    A_BOLT_ELASTIC,
    A_BOLT_PLASTIC,
    A_BOLT_ALGO,
    A_BOND_ELASTIC,
    A_BOND_FRACTURE,
    A_BOND_ALGO,
    A_BOND_BROKEN,
    A_ELASTIC0,
) = range(25)
N_ACC = 25
# float64 settings `cfg`.
(
    C_GX,
    C_GY,
    C_K01,
    C_MAX_OCI,
    C_EXACT,
    C_TOL_SCALE,
    C_PEN_RATIO,
    C_PEN_MAX,
    C_SHEAR_RATIO,
    C_CG_TOL,
    C_CG_MAXIT,
    C_FP_FACTOR,
    C_MARGIN,
    C_CELL,
    C_QUASI,
    C_UNBAL_RATIO,
    C_SOLVER,
    C_DET_TOL,
    C_CUT,
    C_MAX_CUTS,
    C_FN_TOL,
    C_CG_SGS,
    C_OVL_LIMIT,
    C_KINETIC0,
    C_KE_FACTOR,
    C_KE_FLOOR,
    C_WATER,
    C_GAMMA_W,
    C_REV_TOL,
    C_REV_FRAC,
) = range(30)
N_CFG = 30


@njit(cache=True)
def _needs_rebuild(bs, ref, radius, ublk, half_margin):
    """True when a block moved (translation + ‖ΔF‖ × radius) more than half the margin."""
    for u in range(ublk.shape[0]):
        b = ublk[u]
        dx = bs[b, B.BS_X] - ref[b, 0]
        dy = bs[b, B.BS_Y] - ref[b, 1]
        df = 0.0
        for k in range(4):
            df += (bs[b, B.BS_F11 + k] - ref[b, 2 + k]) ** 2
        if math.sqrt(dx * dx + dy * dy) + math.sqrt(df) * radius[b] > half_margin:
            return True
    return False


@njit(cache=True)
def _order_unknowns(n_pairs, pairs, piece_block, uidx, nu, order_pos):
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
    L.rcm_order(nu, eu, ev, ne, order_pos)


@njit(cache=True)
def _cut(sim, isim, cfg):
    """Cut Δt after a failed attempt; False when the cut budget of the step is spent."""
    if isim[I_CUTS_STEP] >= cfg[C_MAX_CUTS]:
        return False
    isim[I_CUTS_STEP] += 1
    isim[I_DT_CUTS] += 1
    sim[S_DT] = sim[S_DT_TRY] * cfg[C_CUT]
    isim[I_PHASE] = PH_SETUP
    return True


@njit(cache=True)
def _finite(dsol, nu):
    for u in range(nu):
        for k in range(6):
            if not abs(dsol[u, k]) < 1e300:
                return False
    return True


@njit(cache=True)
def _fail_nan(isim, dsol, nu, ublk, order_pos, pivot_row):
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
def _flipping_contact(nc, cw, cs):
    """The contact that still opens or closes with the largest |gap| (−1: none)."""
    who = -1
    worst = -1.0
    for c in range(nc):
        used = cs[c, C.CS_CODE1]
        new = cs[c, C.CS_CODE]
        if used != new and (used == C.OPEN) != (new == C.OPEN):
            g = abs(cw[c, C.CW_GAP1])
            if g > worst:
                worst = g
                who = c
    return who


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
        if cs[c, C.CS_CODE0] == C.OPEN or j < 0 or joint_law[j] != C.COULOMB_ID:
            continue
        # (A contact closed within its tolerance at a small positive gap is a spring too: its
        # energy ½ p gap² keeps the ledger exact; the force −p gap is then slightly tensile. A
        # gap within its round-off is exact contact: blocks placed touching start unloaded.)
        p = cw[c, C.CW_P]
        ovl = -cw[c, C.CW_GAP0]
        if abs(ovl) <= cw[c, C.CW_RND]:
            ovl = 0.0
        cflag[c, C.CF_STATE] = 1
        chist[c, C.CH_FN] = p * ovl
        e0 += 0.5 * p * ovl * ovl
    return e0


@njit(cache=True)
def _reversed_contact(nc, cw, cs, chist, shear_ratio):
    """The sliding Coulomb contact whose plastic slip runs furthest against its friction force
    (−1: none)."""
    who = -1
    worst = 0.0
    for c in range(nc):
        code = cs[c, C.CS_CODE1]
        if cs[c, C.CS_LAW] != 0 or (code != C.SLIDE_POS and code != C.SLIDE_NEG):
            continue
        sgn = 1.0 if code == C.SLIDE_POS else -1.0
        k_s = shear_ratio * cw[c, C.CW_P]
        plastic = cw[c, C.CW_DS] + chist[c, C.CH_UE] - sgn * cw[c, C.CW_FF] / k_s
        if -sgn * plastic > worst:
            worst = -sgn * plastic
            who = c
    return who


@njit(cache=True)
def _most_kinetic(bs, ublk, mw):
    """The block with the largest kinetic energy ½ vᵀ M v (−1: none)."""
    worst = -1
    best = -1.0
    for u in range(ublk.shape[0]):
        b = ublk[u]
        ke = 0.0
        for i in range(6):
            for j in range(6):
                ke += 0.5 * mw[u, 6 * i + j] * bs[b, B.BS_V + i] * bs[b, B.BS_V + j]
        if ke > best:
            best = ke
            worst = b
    return worst


@njit(cache=True)
def _deep_overlap(nc, cw, pen_ratio, limit):
    """Contact whose start-of-step overlap exceeds ``limit`` × the smaller block size √area
    (−1: none), and that ratio."""
    for c in range(nc):
        ratio = -cw[c, C.CW_GAP0] * pen_ratio / cw[c, C.CW_PLIM]
        if ratio > limit:
            return c, ratio
    return -1, 0.0


@njit(cache=True)
def run_chunk(
    t_target,
    step_limit,
    sim,
    isim,
    acc,
    cfg,
    bs,
    bc,
    pos0,
    uidx,
    ublk,
    size,
    young,
    radius,
    ref,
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
    pad,
    is_large,
    piece_free,
    boxes,
    pairs,
    scratch,
    cint,
    cgeo,
    chist,
    cflag,
    nint,
    ngeo,
    nhist,
    nflag,
    cw,
    cs,
    kb,
    fb,
    mw,
    kd,
    rhs,
    kx,
    xact,
    dsol,
    dprev,
    dknown,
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
    drv_block,
    drv_kind,
    drv_off,
    drv_tab,
    drv_cum,
    drv_x,
    fp_block,
    fp_body,
    fp_target,
    pl_block,
    pl_body,
    pl_force,
    w_on,
    outline_offsets,
    outline_body,
    w_xs,
    w_zs,
    wload,
    bolt_blocks,
    bolt_par,
    bolt_state,
    bg,
    bu,
    sdrv,
    bd_a,
    bd_b,
    bd_ra,
    bd_rb,
    bd_n,
    bd_w,
    bd_kn,
    bd_ks,
    bd_strength,
    bond_state,
    pair_key,
    pt_pair,
    pair_count,
):
    """Advance until ``t_target`` (s) is reached exactly, or an event; see the module doc.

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
    nu = ublk.shape[0]
    tmp = np.zeros(8)
    t4 = np.zeros((4, 6))  # scratch of the spring terms (dda_interactions)
    while True:
        phase = isim[I_PHASE]
        nc = isim[I_NCONT]
        if phase == PH_STEP:
            t = sim[S_TIME]
            if t_target - t <= 1e-12 * max(1.0, abs(t_target)):
                return OK, swapped
            if step_limit >= 0 and isim[I_STEP] >= step_limit:
                return PAUSED, swapped
            if isim[I_REBUILD] != 0:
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
                for b in range(bs.shape[0]):
                    ref[b, 0] = bs[b, B.BS_X]
                    ref[b, 1] = bs[b, B.BS_Y]
                    for k in range(4):
                        ref[b, 2 + k] = bs[b, B.BS_F11 + k]
                if cfg[C_SOLVER] == SOLVER_DIRECT:
                    _order_unknowns(n_pairs, pairs, piece_block, uidx, nu, order_pos)
                isim[I_REBUILD] = 0
                isim[I_NREBUILDS] += 1
            ncn = detect_contacts_2d_kept(
                pairs,
                isim[I_NPAIRS],
                core_world,
                vertex_offsets,
                piece_block,
                rounding,
                edge_joint,
                block_material,
                pair_joint,
                cfg[C_DET_TOL],
                nint,
                ngeo,
                nc,
                cint,
                chist,
                joint_law,
                joint_params,
            )
            if ncn > nint.shape[0]:
                isim[I_NEEDED] = ncn
                return CONTACT_OVERFLOW, swapped
            born_failed = 0 if isim[I_STEP] == 0 else 1
            carry_history(nc, cint, chist, cflag, ncn, nint, nhist, nflag, born_failed)
            cint, nint = nint, cint
            cgeo, ngeo = ngeo, cgeo
            chist, nhist = nhist, chist
            cflag, nflag = nflag, cflag
            swapped ^= 1
            nc = ncn
            if bd_a.shape[0] > 0:
                # Contacts of pairs with an intact bond point are skipped (the bond carries them).
                nc = W.drop_bonded_contacts(
                    nc, cint, cgeo, chist, cflag, pair_key, pt_pair, bond_state, bs.shape[0],
                    pair_count,
                )  # fmt: skip
            isim[I_NCONT] = nc
            if nc > isim[I_MAXCONT]:
                isim[I_MAXCONT] = nc
            n_capped = C.contact_geometry(
                nc,
                cint,
                cgeo,
                chist,
                cflag,
                core_body,
                vertex_offsets,
                rounding,
                bs,
                pos0,
                uidx,
                size,
                young,
                bc[:, B.BC_MASS],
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
                return UNSTABLE_OVERLAP, swapped
            # Water and bolt terms on the start-of-step geometry (dda_interactions).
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
            continue
        if phase == PH_SETUP:
            t = sim[S_TIME]
            remaining = t_target - t
            dt = min(sim[S_DT], sim[S_DT_MAX])
            n = max(1, math.ceil(remaining / dt * (1.0 - 1e-9)))
            dt_try = remaining / n
            sim[S_DT_TRY] = dt_try
            dknown[:, :] = 0.0
            B.driven_increments(
                drv_block, drv_kind, drv_off, drv_tab, drv_cum, drv_x, t, dt_try, dknown
            )
            p = sim[S_PENALTY]
            B.block_terms(
                bs,
                bc,
                ublk,
                uidx,
                dt_try,
                cfg[C_K01],
                cfg[C_GX],
                cfg[C_GY],
                fp_block,
                fp_body,
                fp_target,
                cfg[C_FP_FACTOR] * p,
                young,
                pl_block,
                pl_body,
                pl_force,
                kb,
                fb,
                mw,
            )
            W.add_terms(wload, cfg[C_WATER] != 0.0, bg, bu, t4, kb, fb)
            if bd_a.shape[0] > 0:
                W.driven_loads(bg, bu, sdrv, dknown, fb)
            scale = dt_try / sim[S_DT_PREV] if sim[S_DT_PREV] > 0.0 else 1.0
            C.contact_attempt(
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
            continue
        if phase == PH_ASSEMBLE:
            p = sim[S_PENALTY]
            for u in range(nu):
                for k in range(36):
                    kd[u, k] = kb[u, k]
                for k in range(6):
                    rhs[u, k] = fb[u, k]
            C.assemble_contacts(
                nc, cw, cs, cint, cgeo, chist, joint_params, cfg[C_SHEAR_RATIO], kd, rhs, kx, xact
            )
            # Bolts between two unknown blocks: their off-diagonal blocks as extra element rows.
            nce = nc + W.coupling_rows(nc, bg, bu, t4, cs, kx, xact, C.CS_UA, C.CS_UB)
            solver = cfg[C_SOLVER]
            ok = True
            st = -1
            if solver == SOLVER_SPLU:
                n = L.to_coo(nu, kd, nce, cs, kx, xact, coo_r, coo_c, coo_v)
                if n < 0:
                    isim[I_NEEDED] = -n
                    return COO_OVERFLOW, swapped
                isim[I_NCOO] = n
                isim[I_SOLVES] += 1
                isim[I_PHASE] = PH_EVAL
                return NEED_SOLVE, swapped
            if solver == SOLVER_DIRECT:
                st = L.direct_solve(
                    nu, kd, rhs, order_pos, nce, cs, kx, xact, first, off, prof, work, dsol
                )
                if st == -2:
                    isim[I_NEEDED] = int(work[0])
                    return PROFILE_OVERFLOW, swapped
                ok = st == -1
            else:
                nb_csr = L.build_bcsr(nu, kd, nce, cs, kx, xact, bcsr_ptr, bcsr_col, bcsr_val)
                if nb_csr < 0:
                    isim[I_NEEDED] = -nb_csr
                    return BCSR_OVERFLOW, swapped
                it = L.pcg(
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
            if not ok or not _finite(dsol, nu):
                isim[I_SOLVE_FAIL] += 1
                if not _cut(sim, isim, cfg):
                    pivot = st if solver == SOLVER_DIRECT and st >= 0 else -1
                    _fail_nan(isim, dsol, nu, ublk, order_pos, pivot)
                    return UNSTABLE_NAN, swapped
                continue
            isim[I_PHASE] = PH_EVAL
            continue
        # ---------------------------------------------------------------- PH_EVAL
        p = sim[S_PENALTY]
        if not _finite(dsol, nu):
            isim[I_SOLVE_FAIL] += 1
            if not _cut(sim, isim, cfg):
                _fail_nan(isim, dsol, nu, ublk, order_pos, -1)
                return UNSTABLE_NAN, swapped
            continue
        changes, fn_change, n_oc, n_rev = C.evaluate_contacts(
            nc,
            cw,
            cs,
            cint,
            cgeo,
            chist,
            cflag,
            joint_params,
            joint_law,
            sim[S_DT_TRY],
            cfg[C_SHEAR_RATIO],
            dsol,
            dknown,
            bs,
            cfg[C_EXACT] != 0.0,
            cfg[C_REV_TOL],
        )
        for c in range(nc):
            if cint[c, CI_JOINT] < 0 and cs[c, C.CS_CODE] != C.OPEN:
                isim[I_BAD] = c
                isim[I_PHASE] = PH_STEP
                return NO_LAW, swapped
        isim[I_ITER] += 1
        it = isim[I_ITER]
        converged = False
        if isim[I_FINAL] != 0:
            # After breaking a 2-cycle the states are frozen: the first solve is accepted if
            # consistent, or if the contacts that still flip do so at the boundary (zero force),
            # otherwise Δt is cut; then only the springs' geometry and friction must settle.
            if isim[I_FINAL] == 1 and changes > 0 and not C.marginal_changes(nc, cw, cs):
                isim[I_OCI_CUTS] += 1
                if _cut(sim, isim, cfg):
                    continue
                isim[I_UNCONVERGED] += 1
                isim[I_BAD] = _flipping_contact(nc, cw, cs)
                isim[I_PHASE] = PH_STEP
                return UNSTABLE_OCI, swapped
            for c in range(nc):
                cs[c, C.CS_CODE] = cs[c, C.CS_CODE1]
            isim[I_FINAL] = 2
            converged = fn_change <= cfg[C_FN_TOL] or it >= cfg[C_MAX_OCI]
        elif changes == 0 and (fn_change <= cfg[C_FN_TOL] or it >= cfg[C_MAX_OCI]):
            converged = True
        elif changes > 0 and C.two_cycle(nc, cs):
            C.resolve_two_cycle(nc, cs)
            isim[I_FINAL] = 1
            isim[I_2CYCLES] += 1
            isim[I_PHASE] = PH_ASSEMBLE
            continue
        elif it >= cfg[C_MAX_OCI] and n_oc == 0:
            # Only locked ↔ sliding changes left at the cap: no contact opens or closes, so the
            # last solve is accepted with the states it was made with (Shi's criterion); the
            # friction states are re-examined next step.
            for c in range(nc):
                cs[c, C.CS_CODE] = cs[c, C.CS_CODE1]
            isim[I_SLIP_CAPPED] += 1
            converged = True
        elif it >= cfg[C_MAX_OCI]:
            isim[I_OCI_CUTS] += 1
            if _cut(sim, isim, cfg):
                continue
            # Cut budget spent: contacts still open and close at Δt × DT_CUT^MAX_CUTS — the
            # step has no consistent contact state; stop with the start of the step kept.
            isim[I_UNCONVERGED] += 1
            isim[I_BAD] = _flipping_contact(nc, cw, cs)
            isim[I_PHASE] = PH_STEP
            return UNSTABLE_OCI, swapped
        if not converged:
            isim[I_PHASE] = PH_ASSEMBLE
            continue
        if n_rev > cfg[C_REV_FRAC]:
            # Sliding contacts whose slip runs against their friction force (kept so by the
            # pinning rules, a 2-cycle break or the cap) create more than a sliver of the
            # friction work (issue 22: a resting post thrown off its base, 93 % created). Not
            # accepted: Δt is cut as for an open–close failure; with the cuts spent the run
            # stops.
            isim[I_OCI_CUTS] += 1
            isim[I_REVERSED] += 1
            if _cut(sim, isim, cfg):
                continue
            isim[I_UNCONVERGED] += 1
            isim[I_BAD] = _reversed_contact(nc, cw, cs, chist, cfg[C_SHEAR_RATIO])
            sim[S_BAD_VALUE] = -1.0  # (tells failure_message which OCI failure)
            isim[I_PHASE] = PH_STEP
            return UNSTABLE_OCI, swapped
        # ---------------------------------------------------------------- step control
        ratio, _who = B.max_displacement_ratio(bs, bc, ublk, dsol)
        if ratio > 1.0 and isim[I_CUTS_STEP] < cfg[C_MAX_CUTS]:
            isim[I_CUTS_STEP] += 1
            isim[I_DT_CUTS] += 1
            isim[I_G2_CUTS] += 1
            sim[S_DT] = sim[S_DT_TRY] * max(0.1, 0.9 / ratio)
            isim[I_PHASE] = PH_SETUP
            continue
        pen, _pc = C.max_penetration_ratio(nc, cw, cs)
        if pen > sim[S_WORST_RATIO]:
            sim[S_WORST_RATIO] = pen
        if pen > 1.0 and p < cfg[C_PEN_MAX]:
            p_new = min(10.0 * p, cfg[C_PEN_MAX])
            acc[A_PENALTY_WORK] += C.rescale_penalty(
                nc, cw, cs, cflag, chist, p_new / p, cfg[C_SHEAR_RATIO]
            )
            if isim[I_PEN_RAISES] == 0:
                sim[S_RAISE_T] = sim[S_TIME]
                sim[S_RAISE_RATIO] = pen
            isim[I_PEN_RAISES] += 1
            # The open–close tolerance is a force band: it shrinks as the penalty grows.
            cfg[C_TOL_SCALE] *= p / p_new
            sim[S_PENALTY] = p_new
            isim[I_PHASE] = PH_SETUP
            continue
        if pen * cfg[C_PEN_RATIO] > cfg[C_OVL_LIMIT]:
            # The penalty is at its cap and the penetration is a sizeable part of a block.
            isim[I_BAD] = _pc
            sim[S_BAD_VALUE] = pen * cfg[C_PEN_RATIO]
            isim[I_PHASE] = PH_STEP
            return UNSTABLE_OVERLAP, swapped
        # ---------------------------------------------------------------- accept
        dt = sim[S_DT_TRY]
        algo_fp, work_pl = B.point_terms_work(
            bs,
            uidx,
            dsol,
            fp_block,
            fp_body,
            fp_target,
            cfg[C_FP_FACTOR] * p,
            young,
            pl_block,
            pl_body,
            pl_force,
        )
        work_w = W.step_work(wload, cfg[C_WATER] != 0.0, dsol)
        nbolt = bolt_blocks.shape[0]
        algo_bolt, _w = W.spring_step_work(bg[:nbolt], bu[:nbolt], sdrv[:nbolt], dsol, dknown)
        algo_bond, work_drv = W.spring_step_work(bg[nbolt:], bu[nbolt:], sdrv[nbolt:], dsol, dknown)
        B.update_blocks(bs, bc, ublk, dsol, dt, cfg[C_K01], cfg[C_EXACT] != 0.0, mw, tmp)
        acc[A_WATER_WORK] += work_w
        acc[A_BOLT_ALGO] += algo_bolt
        if bolt_blocks.shape[0] > 0:
            acc[A_BOLT_ELASTIC], acc[A_BOLT_PLASTIC] = W.bolt_commit(
                bs, bolt_blocks, bolt_par, bolt_state
            )
        acc[A_KINETIC] = tmp[0]
        acc[A_DAMPING] += tmp[1]
        acc[A_STRAIN] = tmp[2]
        acc[A_ALGO] += tmp[3] + algo_fp
        acc[A_BOUNDARY] += work_pl
        unbal = tmp[4]
        t1 = sim[S_TIME] + dt
        B.move_driven(drv_block, drv_kind, drv_off, drv_tab, drv_cum, drv_x, t1, dknown, bs)
        if bd_a.shape[0] > 0:
            el, released, n_new = W.bond_commit(
                bs, bd_a, bd_b, bd_ra, bd_rb, bd_n, bd_w, bd_kn, bd_ks, bd_strength, bond_state, t1
            )
            acc[A_BOND_ELASTIC] = el
            acc[A_BOND_FRACTURE] += released
            acc[A_BOND_BROKEN] += n_new
            acc[A_BOND_ALGO] += algo_bond
            acc[A_BOUNDARY] += work_drv
        C.commit_contacts(
            nc,
            cw,
            cs,
            cint,
            cgeo,
            chist,
            cflag,
            size,
            cfg[C_SHEAR_RATIO],
            joint_law,
            joint_params,
            dt,
            tmp,
        )
        acc[A_SPRING] = tmp[0]
        acc[A_FRICTION] += tmp[1]
        acc[A_ALGO] += tmp[2]
        acc[A_BOUNDARY] += tmp[3]
        acc[A_MEAN_FORCE] = tmp[4] / tmp[5] if tmp[5] > 0 else 0.0
        if tmp[6] > acc[A_MAX_OVL_SIZE]:
            acc[A_MAX_OVL_SIZE] = tmp[6]
        if tmp[7] > acc[A_MAX_OVL_LEN]:
            acc[A_MAX_OVL_LEN] = tmp[7]
        acc[A_FIXED] = B.fixed_point_energy(
            bs, fp_block, fp_body, fp_target, cfg[C_FP_FACTOR] * p, young
        )
        potential = 0.0
        for u in range(nu):
            b = ublk[u]
            potential -= bc[b, B.BC_MASS] * (
                cfg[C_GX] * (bs[b, B.BS_X] - pos0[b, 0]) + cfg[C_GY] * (bs[b, B.BS_Y] - pos0[b, 1])
            )
        acc[A_POTENTIAL] = potential
        acc[A_RATIO] = unbal / acc[A_MEAN_FORCE] if acc[A_MEAN_FORCE] > 0.0 else np.inf
        for u in range(nu):
            for k in range(6):
                dprev[u, k] = dsol[u, k]
        B.world_vertices_affine(bs, piece_block, vertex_offsets, core_body, core_world)
        sim[S_TIME] = t1
        sim[S_DT_PREV] = dt
        sim[S_DT_SUM] += dt
        if dt < sim[S_DT_MIN_USED]:
            sim[S_DT_MIN_USED] = dt
        if dt > sim[S_DT_MAX_USED]:
            sim[S_DT_MAX_USED] = dt
        grow = 0.8 / ratio if ratio > 0.0 else 2.0
        grow = min(1.5, max(0.5, grow))
        sim[S_DT] = min(sim[S_DT_MAX], dt * grow)
        isim[I_STEP] += 1
        isim[I_UPDATES] += nc
        isim[I_OCI_TOTAL] += it
        if it > isim[I_OCI_MAX]:
            isim[I_OCI_MAX] = it
        isim[I_PHASE] = PH_STEP
        # Runaway kinetic energy, on the accepted state (the step's boundary work is known only
        # once it is committed): this state is the first one past the limit.
        if -potential > acc[A_MAX_RELEASED]:
            acc[A_MAX_RELEASED] = -potential
        work_in = acc[A_BOUNDARY] + acc[A_PENALTY_WORK] + acc[A_WATER_WORK]
        if work_in > acc[A_MAX_WORK]:
            acc[A_MAX_WORK] = work_in
        source = cfg[C_KINETIC0] + acc[A_ELASTIC0] + acc[A_MAX_RELEASED] + acc[A_MAX_WORK]
        limit = cfg[C_KE_FACTOR] * source + cfg[C_KE_FLOOR]
        if not acc[A_KINETIC] <= limit:
            isim[I_BAD_BLOCK] = _most_kinetic(bs, ublk, mw)
            sim[S_BAD_VALUE] = acc[A_KINETIC]
            sim[S_BAD_LIMIT] = limit
            return UNSTABLE_ENERGY, swapped
        if _needs_rebuild(bs, ref, radius, ublk, 0.5 * cfg[C_MARGIN]):
            isim[I_REBUILD] = 1
        if cfg[C_QUASI] != 0.0 and isim[I_STEP] > 10 and acc[A_RATIO] < cfg[C_UNBAL_RATIO]:
            return EQUILIBRIUM, swapped


__all__ = ["run_chunk", "CI_BLOCK_A", "CI_BLOCK_B"]
