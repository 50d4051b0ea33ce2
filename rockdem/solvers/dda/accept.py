"""Phases of the DDA step after a solve: the open–close verdict, step control, acceptance.

Compiled kernels on the bundles of :mod:`rockdem.solvers.dda.step` (see :mod:`.phases`):
``open_close_check`` (PH_EVAL) → ``step_control`` → ``accept_step``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from rockdem.core.layout import CI_JOINT
from rockdem.solvers.dda import blocks as B
from rockdem.solvers.dda import contact_commit as CM
from rockdem.solvers.dda import contact_states as CO
from rockdem.solvers.dda import contacts as C
from rockdem.solvers.dda import interactions as W
from rockdem.solvers.dda import terms as T
from rockdem.solvers.dda.phases import all_finite, cut_dt, fail_nan
from rockdem.solvers.dda.state import (
    A_ALGO,
    A_BOLT_ALGO,
    A_BOLT_ELASTIC,
    A_BOLT_PLASTIC,
    A_BOND_ALGO,
    A_BOND_BROKEN,
    A_BOND_ELASTIC,
    A_BOND_FRACTURE,
    A_BOUNDARY,
    A_DAMPING,
    A_ELASTIC0,
    A_FIXED,
    A_FRICTION,
    A_KINETIC,
    A_MAX_OVL_LEN,
    A_MAX_OVL_SIZE,
    A_MAX_RELEASED,
    A_MAX_WORK,
    A_MEAN_FORCE,
    A_PENALTY_WORK,
    A_POTENTIAL,
    A_RATIO,
    A_SPRING,
    A_STRAIN,
    A_WATER_WORK,
    C_EXACT,
    C_FN_TOL,
    C_FP_FACTOR,
    C_GX,
    C_GY,
    C_K01,
    C_KE_FACTOR,
    C_KE_FLOOR,
    C_KINETIC0,
    C_MARGIN,
    C_MAX_CUTS,
    C_MAX_OCI,
    C_OVL_LIMIT,
    C_PEN_MAX,
    C_PEN_RATIO,
    C_QUASI,
    C_REV_FRAC,
    C_REV_TOL,
    C_SHEAR_RATIO,
    C_TOL_SCALE,
    C_UNBAL_RATIO,
    C_WATER,
    EQUILIBRIUM,
    I_2CYCLES,
    I_BAD,
    I_BAD_BLOCK,
    I_CUTS_STEP,
    I_DT_CUTS,
    I_FINAL,
    I_G2_CUTS,
    I_ITER,
    I_OCI_CUTS,
    I_OCI_MAX,
    I_OCI_TOTAL,
    I_PEN_RAISES,
    I_PHASE,
    I_REBUILD,
    I_REVERSED,
    I_SLIP_CAPPED,
    I_SOLVE_FAIL,
    I_STEP,
    I_UNCONVERGED,
    I_UPDATES,
    LOOP,
    NO_LAW,
    PH_ASSEMBLE,
    PH_SETUP,
    PH_STEP,
    PROCEED,
    S_BAD_LIMIT,
    S_BAD_VALUE,
    S_DT,
    S_DT_MAX,
    S_DT_MAX_USED,
    S_DT_MIN_USED,
    S_DT_PREV,
    S_DT_SUM,
    S_DT_TRY,
    S_PENALTY,
    S_RAISE_RATIO,
    S_RAISE_T,
    S_TIME,
    S_WORST_RATIO,
    UNSTABLE_ENERGY,
    UNSTABLE_NAN,
    UNSTABLE_OCI,
    UNSTABLE_OVERLAP,
)


@njit(cache=True)
def flipping_contact(nc, cw, cs):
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
def reversed_contact(nc, cw, cs, chist, shear_ratio):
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
        plastic = cw[c, C.CW_DS] + chist[c, C.CH_DDA_UE] - sgn * cw[c, C.CW_FF] / k_s
        if -sgn * plastic > worst:
            worst = -sgn * plastic
            who = c
    return who


@njit(cache=True)
def most_kinetic(bs, ublk, mw):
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
def needs_rebuild(bs, ref, radius, ublk, half_margin):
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


@njit(cache=True, inline="always")
def open_close_check(nc, ctl, blk, geo, cur, cwk, lsys, lin):
    """PH_EVAL: gaps and slips of the solve, the next contact states and the open–close
    verdict (converged, 2-cycle broken, accepted at the cap by Shi's criterion, or Δt cut).

    Returns PROCEED (converged: step control next), LOOP (another iteration or a new attempt,
    the phase set) or NO_LAW / UNSTABLE_NAN / UNSTABLE_OCI (``isim[I_BAD]`` the contact).
    """
    sim, isim, acc, cfg = ctl
    bs, bc, pos0, uidx, ublk, size, young, radius, ref = blk
    edge_joint, block_material, pair_joint, joint_params, joint_law = geo[5:]
    cint, cgeo, chist, cflag = cur
    cw, cs = cwk
    kb, fb, mw, kd, rhs, kx, xact, dsol, dprev, dknown = lsys
    order_pos = lin[0]
    nu = ublk.shape[0]
    if not all_finite(dsol, nu):
        isim[I_SOLVE_FAIL] += 1
        if not cut_dt(sim, isim, cfg):
            fail_nan(isim, dsol, nu, ublk, order_pos, -1)
            return UNSTABLE_NAN
        return LOOP
    changes, fn_change, n_oc, n_rev = CO.evaluate_contacts(
        nc,
        cw,
        cs,
        cur,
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
            return NO_LAW
    isim[I_ITER] += 1
    it = isim[I_ITER]
    converged = False
    if isim[I_FINAL] != 0:
        # After breaking a 2-cycle the states are frozen: the first solve is accepted if
        # consistent, or if the contacts that still flip do so at the boundary (zero force),
        # otherwise Δt is cut; then only the springs' geometry and friction must settle.
        if isim[I_FINAL] == 1 and changes > 0 and not CO.marginal_changes(nc, cw, cs):
            isim[I_OCI_CUTS] += 1
            if cut_dt(sim, isim, cfg):
                return LOOP
            isim[I_UNCONVERGED] += 1
            isim[I_BAD] = flipping_contact(nc, cw, cs)
            isim[I_PHASE] = PH_STEP
            return UNSTABLE_OCI
        for c in range(nc):
            cs[c, C.CS_CODE] = cs[c, C.CS_CODE1]
        isim[I_FINAL] = 2
        converged = fn_change <= cfg[C_FN_TOL] or it >= cfg[C_MAX_OCI]
    elif changes == 0 and (fn_change <= cfg[C_FN_TOL] or it >= cfg[C_MAX_OCI]):
        converged = True
    elif changes > 0 and CO.two_cycle(nc, cs):
        CO.resolve_two_cycle(nc, cs)
        isim[I_FINAL] = 1
        isim[I_2CYCLES] += 1
        isim[I_PHASE] = PH_ASSEMBLE
        return LOOP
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
        if cut_dt(sim, isim, cfg):
            return LOOP
        # Cut budget spent: contacts still open and close at Δt × DT_CUT^MAX_CUTS — the
        # step has no consistent contact state; stop with the start of the step kept.
        isim[I_UNCONVERGED] += 1
        isim[I_BAD] = flipping_contact(nc, cw, cs)
        isim[I_PHASE] = PH_STEP
        return UNSTABLE_OCI
    if not converged:
        isim[I_PHASE] = PH_ASSEMBLE
        return LOOP
    if n_rev > cfg[C_REV_FRAC]:
        # Sliding contacts whose slip runs against their friction force (kept so by the
        # pinning rules, a 2-cycle break or the cap) create more than a sliver of the
        # friction work (issue 22: a resting post thrown off its base, 93 % created). Not
        # accepted: Δt is cut as for an open–close failure; with the cuts spent the run
        # stops.
        isim[I_OCI_CUTS] += 1
        isim[I_REVERSED] += 1
        if cut_dt(sim, isim, cfg):
            return LOOP
        isim[I_UNCONVERGED] += 1
        isim[I_BAD] = reversed_contact(nc, cw, cs, chist, cfg[C_SHEAR_RATIO])
        sim[S_BAD_VALUE] = -1.0  # (tells failure_message which OCI failure)
        isim[I_PHASE] = PH_STEP
        return UNSTABLE_OCI
    return PROCEED


@njit(cache=True, inline="always")
def step_control(nc, ctl, blk, cur, cwk, lsys):
    """Step control of a converged iteration: a vertex displacement beyond g2 × the block
    radius cuts Δt, a penetration beyond the limit raises the penalty × 10 (both redo the
    attempt); a penetration with the penalty at its cap stops the run.

    Returns (status, ratio): PROCEED (accept next), LOOP (a new attempt, phase PH_SETUP) or
    UNSTABLE_OVERLAP; and the largest displacement ratio (the next Δt grows with it).
    """
    sim, isim, acc, cfg = ctl
    bs, bc, pos0, uidx, ublk, size, young, radius, ref = blk
    cint, cgeo, chist, cflag = cur
    cw, cs = cwk
    kb, fb, mw, kd, rhs, kx, xact, dsol, dprev, dknown = lsys
    p = sim[S_PENALTY]
    ratio, _who = B.max_displacement_ratio(bs, bc, ublk, dsol)
    if ratio > 1.0 and isim[I_CUTS_STEP] < cfg[C_MAX_CUTS]:
        isim[I_CUTS_STEP] += 1
        isim[I_DT_CUTS] += 1
        isim[I_G2_CUTS] += 1
        sim[S_DT] = sim[S_DT_TRY] * max(0.1, 0.9 / ratio)
        isim[I_PHASE] = PH_SETUP
        return LOOP, ratio
    pen, _pc = CO.max_penetration_ratio(nc, cw, cs)
    if pen > sim[S_WORST_RATIO]:
        sim[S_WORST_RATIO] = pen
    if pen > 1.0 and p < cfg[C_PEN_MAX]:
        p_new = min(10.0 * p, cfg[C_PEN_MAX])
        acc[A_PENALTY_WORK] += CM.rescale_penalty(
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
        return LOOP, ratio
    if pen * cfg[C_PEN_RATIO] > cfg[C_OVL_LIMIT]:
        # The penalty is at its cap and the penetration is a sizeable part of a block.
        isim[I_BAD] = _pc
        sim[S_BAD_VALUE] = pen * cfg[C_PEN_RATIO]
        isim[I_PHASE] = PH_STEP
        return UNSTABLE_OVERLAP, ratio
    return PROCEED, ratio


@njit(cache=True, inline="always")
def accept_step(nc, ratio, ctl, blk, geo, cur, cwk, lsys, bnd, water, springs, bonds, tmp):
    """Accept the step: velocities, exact-rotation update, stresses, bolts, driven blocks,
    bonds, contact history and the energy ledger (``tmp`` (8,) scratch); the next Δt from the
    displacement ``ratio``; the runaway-energy check and the rebuild test on the new state.

    Returns LOOP (phase PH_STEP), UNSTABLE_ENERGY (``isim[I_BAD_BLOCK]`` the most kinetic
    block) or EQUILIBRIUM (quasi-static run below its unbalanced-force ratio).
    """
    sim, isim, acc, cfg = ctl
    bs, bc, pos0, uidx, ublk, size, young, radius, ref = blk
    piece_block, vertex_offsets, core_body, core_world, rounding = geo[:5]
    edge_joint, block_material, pair_joint, joint_params, joint_law = geo[5:]
    cint, cgeo, chist, cflag = cur
    cw, cs = cwk
    kb, fb, mw, kd, rhs, kx, xact, dsol, dprev, dknown = lsys
    drv, pts = bnd
    drv_block, drv_kind, drv_off, drv_tab, drv_cum, drv_x = drv
    w_on, outline_offsets, outline_body, w_xs, w_zs, wload = water
    bolt_blocks, bolt_par, bolt_state, bg, bu, sdrv = springs
    bd_a, bd_b, bd_ra, bd_rb, bd_n, bd_w, bd_kn, bd_ks, bd_strength, bond_state = bonds[:10]
    p = sim[S_PENALTY]
    it = isim[I_ITER]
    nu = ublk.shape[0]
    dt = sim[S_DT_TRY]
    algo_fp, work_pl = T.point_terms_work(bs, uidx, dsol, pts, cfg[C_FP_FACTOR] * p, young)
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
    CM.commit_contacts(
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
    fp_block, fp_body, fp_target = pts[:3]
    acc[A_FIXED] = T.fixed_point_energy(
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
        isim[I_BAD_BLOCK] = most_kinetic(bs, ublk, mw)
        sim[S_BAD_VALUE] = acc[A_KINETIC]
        sim[S_BAD_LIMIT] = limit
        return UNSTABLE_ENERGY
    if needs_rebuild(bs, ref, radius, ublk, 0.5 * cfg[C_MARGIN]):
        isim[I_REBUILD] = 1
    if cfg[C_QUASI] != 0.0 and isim[I_STEP] > 10 and acc[A_RATIO] < cfg[C_UNBAL_RATIO]:
        return EQUILIBRIUM
    return LOOP
