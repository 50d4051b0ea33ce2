"""DDA open–close iteration: attempt set-up, assembly of the contact springs, evaluation.

One attempt of a step (:mod:`rockdem.solvers.dda.phases`): :func:`contact_attempt` sets the
known-displacement terms and initial states, then the iteration alternates
:func:`assemble_contacts` (springs and friction forces into the system) and, after each solve,
:func:`evaluate_contacts` (gaps, slips, the next states) until no state changes; the 2-cycle and
penetration helpers below serve its step control. The formulation is in the module docstring
of :mod:`rockdem.solvers.dda.contacts`, which also holds the column layout.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from rockdem.core.layout import (
    CF_FAILED,
    CF_STATE,
    CG_LEN,
    CH_SN,
    CH_TS,
    CI_BLOCK_A,
    CI_BLOCK_B,
    CI_JOINT,
)
from rockdem.laws.coulomb import (
    COHESION_R,
    TAN_PHI_R,
)
from rockdem.laws.coulomb import LAW_ID as COULOMB_ID
from rockdem.laws.coulomb import strength as coulomb_strength
from rockdem.laws.dispatch import (
    dilation_opening,
    tangent_stiffness,
    update_traction,
)
from rockdem.solvers.dda.contact_gaps import exact_gap
from rockdem.solvers.dda.contacts import (
    CH_DDA_CORR,
    CH_DDA_UE,
    CS_CODE,
    CS_CODE0,
    CS_CODE1,
    CS_CODE2,
    CS_LAW,
    CS_NCHG,
    CS_UA,
    CS_UB,
    CW_CORR,
    CW_DGU,
    CW_DS,
    CW_FF,
    CW_FN,
    CW_FNU,
    CW_FS0,
    CW_FSU,
    CW_GA,
    CW_GA0,
    CW_GAP0,
    CW_GAP1,
    CW_GAPK,
    CW_GB,
    CW_GB0,
    CW_GOPEN,
    CW_KN,
    CW_KS,
    CW_NF0,
    CW_P,
    CW_PLIM,
    CW_RND,
    CW_SA,
    CW_SB,
    CW_SK,
    CW_TOL,
    LOCKED,
    OPEN,
    PIN_AFTER,
    SLIDE_NEG,
    SLIDE_POS,
)


@njit(cache=True)
def _law_trial(law, prm, chist, cflag, c, gap, ds, dt, length, th, tf):
    """The law's response of contact ``c`` to the gap ``gap`` (m) and this step's slip ``ds``
    (m), evaluated on a scratch copy (``th`` (1, N_CHIST), ``tf`` (1, N_CFLAG)) of its history,
    which is left unchanged.

    Returns (σn, τ (Pa), law state (0 open, 1 stick, 2 slip), kn_t, ks_t (Pa/m) at the trial).
    """
    for k in range(chist.shape[1]):
        th[0, k] = chist[c, k]
    tf[0, CF_STATE] = cflag[c, CF_STATE]
    tf[0, CF_FAILED] = cflag[c, CF_FAILED]
    update_traction(law, prm, th, tf, 0, -gap, ds, dt, length)
    kn_t, ks_t, _lim = tangent_stiffness(law, prm, th, tf, 0, -gap)
    return th[0, CH_SN], th[0, CH_TS], tf[0, CF_STATE], kn_t, ks_t


@njit(cache=True)
def _law_springs(c, cw, prm, length, gap, ds, sn, ts, state, kn_t, ks_t):
    """Linearise the law of contact ``c`` at the trial (gap, ds) → (σn, τ, state) for the next
    assembly (see the module docstring); returns its iteration code."""
    fn = sn * length
    fs = ts * length
    kn = kn_t * length
    if not kn > 0.0:
        # A law whose tangent vanishes at σn = 0 (continuously yielding with en > 0): secant
        # through the trial, else its largest stiffness (column 0, the Δt bound's).
        kn = fn / -gap if (fn > 0.0 and gap < 0.0) else prm[0] * length
    cw[c, CW_KN] = kn
    cw[c, CW_NF0] = fn + kn * gap
    if state == 1:
        ks = max(ks_t, 0.0) * length
        cw[c, CW_KS] = ks
        cw[c, CW_FS0] = fs - ks * ds
        return LOCKED
    cw[c, CW_KS] = 0.0
    cw[c, CW_FS0] = fs
    if state == 0:
        return OPEN
    return SLIDE_POS if ts >= 0.0 else SLIDE_NEG


@njit(cache=True)
def contact_attempt(
    nc, cw, cs, dknown, cint, cgeo, chist, cflag, joint_law, joint_params, dt, corr_scale
):
    """Known-displacement terms and initial iteration states for one attempt of a step.

    The gap correction starts from the contact's last one × ``corr_scale`` ((Δt / Δt_prev)²:
    it comes from the rotation's second-order term). A joint-law contact (any law but Coulomb)
    starts from its law's response to the known displacements (``dt`` (s) the attempt's step);
    one that touched at the start stays closed for the first solve even if the law has no
    force there yet (its tangent spring keeps the blocks from falling through).
    """
    th = np.empty((1, chist.shape[1]))
    tf = np.empty((1, cflag.shape[1]), np.int8)
    for c in range(nc):
        for k in range(6):
            cw[c, CW_GA + k] = cw[c, CW_GA0 + k]
            cw[c, CW_GB + k] = cw[c, CW_GB0 + k]
        gk = 0.0
        sk = 0.0
        if cs[c, CS_UA] < 0:
            a = cint[c, CI_BLOCK_A]
            for k in range(6):
                gk += cw[c, CW_GA + k] * dknown[a, k]
                sk += cw[c, CW_SA + k] * dknown[a, k]
        if cs[c, CS_UB] < 0:
            b = cint[c, CI_BLOCK_B]
            for k in range(6):
                gk += cw[c, CW_GB + k] * dknown[b, k]
                sk += cw[c, CW_SB + k] * dknown[b, k]
        cw[c, CW_GAPK] = gk
        cw[c, CW_SK] = sk
        cw[c, CW_FN] = cw[c, CW_P] * max(-cw[c, CW_GAP0], 0.0)
        cw[c, CW_FF] = 0.0
        cw[c, CW_CORR] = chist[c, CH_DDA_CORR] * corr_scale
        code = cs[c, CS_CODE0]
        j = cint[c, CI_JOINT]
        is_law = j >= 0 and joint_law[j] != COULOMB_ID
        cs[c, CS_LAW] = 1 if is_law else 0
        cw[c, CW_GOPEN] = 0.0
        cw[c, CW_DS] = sk
        if is_law:
            law = joint_law[j]
            prm = joint_params[j]
            length = cgeo[c, CG_LEN]
            gap = cw[c, CW_GAP0] + gk + cw[c, CW_CORR]
            cw[c, CW_GOPEN] = dilation_opening(law, chist, c)
            sn, ts, st, kn_t, ks_t = _law_trial(
                law, prm, chist, cflag, c, gap, sk, dt, length, th, tf
            )
            touching = code != OPEN
            code = _law_springs(c, cw, prm, length, gap, sk, sn, ts, st, kn_t, ks_t)
            if code == OPEN and touching:
                code = LOCKED
                cw[c, CW_KS] = ks_t * length
                cw[c, CW_FS0] = ts * length - cw[c, CW_KS] * sk
        cs[c, CS_CODE] = code
        cs[c, CS_CODE1] = -1
        cs[c, CS_CODE2] = -2
        cs[c, CS_NCHG] = 0


@njit(cache=True, inline="always")
def _add_side(kd, rhs, u, cw, c, col_g, col_s, f0, penalty, k_shear, ue, locked, f_sl):
    """One block's diagonal 6 × 6 term and right-hand side of penalty contact ``c``.

    ``col_g`` / ``col_s``: the first ``cw`` column of the block's normal (g) and shear (s) gap
    gradients (CW_GA/CW_SA for block a, CW_GB/CW_SB for b). Normal spring p g gᵀ with force
    f0 = p g0; locked: shear spring k_s s sᵀ with elastic displacement ``ue``; sliding: the
    friction force ``f_sl`` along s instead of the shear spring.
    """
    for i in range(6):
        gi = cw[c, col_g + i]
        si = cw[c, col_s + i]
        rhs[u, i] -= f0 * gi
        if locked:
            rhs[u, i] -= k_shear * ue * si
            for j in range(6):
                kd[u, 6 * i + j] += (
                    penalty * gi * cw[c, col_g + j] + k_shear * si * cw[c, col_s + j]
                )
        else:
            rhs[u, i] -= f_sl * si
            for j in range(6):
                kd[u, 6 * i + j] += penalty * gi * cw[c, col_g + j]


@njit(cache=True)
def assemble_contacts(nc, cw, cs, cint, cgeo, chist, joint_params, shear_ratio, kd, rhs, kx, xact):
    """Add every closed contact's springs and every sliding contact's friction force.

    ``kd`` (nu, 36) and ``rhs`` (nu, 6) must hold the block terms on entry; ``kx`` (nc, 36)
    receives the A–B coupling block of each contact between two unknown blocks (row A, column
    B) and ``xact`` (nc,) flags whether it is non-zero.
    """
    for c in range(nc):
        code = cs[c, CS_CODE]
        xact[c] = 0
        if code == OPEN:
            continue
        ua = cs[c, CS_UA]
        ub = cs[c, CS_UB]
        g0 = cw[c, CW_GAP0] + cw[c, CW_GAPK] + cw[c, CW_CORR]
        locked = code == LOCKED
        f_sl = 0.0
        if cs[c, CS_LAW] != 0:
            # The joint law linearised at the last iterate (normal tangent and force
            # intercept; shear tangent while sticking, the law's shear force while slipping).
            penalty = cw[c, CW_KN]
            f0 = penalty * g0 - cw[c, CW_NF0]  # = −F_n at the unknowns' zero
            k_shear = cw[c, CW_KS]
            ue = 0.0
            if locked:
                fs0 = cw[c, CW_FS0] + k_shear * cw[c, CW_SK]  # F_s at the unknowns' zero
                if k_shear > 0.0:
                    ue = fs0 / k_shear
                else:  # a law at its bound has no shear tangent: its force is explicit
                    locked = False
                    f_sl = fs0
            else:
                # (a state frozen at sliding while the law sticks: its force at the last slip)
                f_sl = cw[c, CW_FS0] + k_shear * cw[c, CW_DS]
                k_shear = 0.0
                cw[c, CW_FF] = abs(f_sl)
        else:
            penalty = cw[c, CW_P]
            k_shear = shear_ratio * penalty
            f0 = penalty * g0
            ue = chist[c, CH_DDA_UE] + cw[c, CW_SK]
            if not locked:
                prm = joint_params[cint[c, CI_JOINT]]
                ff = max(cw[c, CW_FN], 0.0) * prm[TAN_PHI_R] + prm[COHESION_R] * cgeo[c, CG_LEN]
                cw[c, CW_FF] = ff
                f_sl = ff if code == SLIDE_POS else -ff
        if ua >= 0:
            _add_side(kd, rhs, ua, cw, c, CW_GA, CW_SA, f0, penalty, k_shear, ue, locked, f_sl)
        if ub >= 0:
            _add_side(kd, rhs, ub, cw, c, CW_GB, CW_SB, f0, penalty, k_shear, ue, locked, f_sl)
        if ua >= 0 and ub >= 0:
            xact[c] = 1
            for i in range(6):
                gi = cw[c, CW_GA + i]
                si = cw[c, CW_SA + i]
                for j in range(6):
                    val = penalty * gi * cw[c, CW_GB + j]
                    if locked:
                        val += k_shear * si * cw[c, CW_SB + j]
                    kx[c, 6 * i + j] = val


@njit(cache=True)
def evaluate_contacts(
    nc, cw, cs, cur, joint_params, joint_law, dt, shear_ratio, dsol, dknown, bs, exact, rev_tol
):
    """Gaps and slips after a solve and the next iteration's states.

    The gap is also evaluated exactly for the positions the step's update will give (exact
    rotation included) and re-linearised there (Gauss–Newton on the spring energy ½ p gap²):
    the next assembly uses that gradient and constant, so the iteration converges to springs
    consistent with the moved geometry. States are decided on the gap the solve's springs saw,
    so a re-linearisation never flips a state by itself; the iteration goes on until the
    springs' model gap agrees with the moved geometry.

    A joint-law contact's next state is its law's state at the moved gap and the step's slip
    (``dt`` (s) the attempt's step, for the laws that use it), and its "change" is the largest
    difference between the forces the solve used and the law's forces there, relative to its
    normal force.

    Returns (number of state changes, largest relative change of a closed contact's spring
    force or a sliding contact's normal force since the previous iteration, number of the
    changes that open or close a contact, and the share of the friction work of this solve's
    sliding Coulomb contacts that is *created*: F_f |plastic slip| of the contacts whose plastic
    slip runs against their friction force by more than ``rev_tol`` × tol — pinned or not —
    over that plus the work the others dissipate (0: none; 1: friction only creates energy).
    ``cur`` is the current contact arrays (cint, cgeo, chist, cflag); ``dsol`` (nu, 6) the
    solve's increments, ``dknown`` (nb, 6) the known ones of driven blocks.
    """
    cint, cgeo, chist, cflag = cur
    th = np.empty((1, chist.shape[1]))
    tf = np.empty((1, cflag.shape[1]), np.int8)
    changes = 0
    opened_closed = 0
    work_created = 0.0
    work_dissipated = 0.0
    fn_change = 0.0
    ga = np.empty(6)
    gb = np.empty(6)
    jac = np.empty(12)
    for c in range(nc):
        ua = cs[c, CS_UA]
        ub = cs[c, CS_UB]
        a = cint[c, CI_BLOCK_A]
        b = cint[c, CI_BLOCK_B]
        da = dsol[ua] if ua >= 0 else dknown[a]
        db = dsol[ub] if ub >= 0 else dknown[b]
        lin = cw[c, CW_GAP0] + cw[c, CW_GAPK]
        ds = cw[c, CW_SK]
        if ua >= 0:
            for k in range(6):
                lin += cw[c, CW_GA + k] * da[k]
                ds += cw[c, CW_SA + k] * da[k]
        if ub >= 0:
            for k in range(6):
                lin += cw[c, CW_GB + k] * db[k]
                ds += cw[c, CW_SB + k] * db[k]
        # States follow the gap the solve's springs saw (their linear model).
        gap = lin + cw[c, CW_CORR]
        exact_now = exact_gap(c, cw, da, db, exact, ga, gb, jac)
        # Re-linearise around this iterate (Gauss–Newton on ½ p gap²): the next solve's spring
        # is gap ≈ exact_now + g·(D − D_now) over the unknown sides.
        const = exact_now
        for k in range(6):
            if ua >= 0:
                const -= ga[k] * da[k]
                cw[c, CW_GA + k] = ga[k]
            if ub >= 0:
                const -= gb[k] * db[k]
                cw[c, CW_GB + k] = gb[k]
        cw[c, CW_CORR] = const - cw[c, CW_GAP0] - cw[c, CW_GAPK]
        cw[c, CW_GAP1] = exact_now
        ds_assembled = cw[c, CW_DS]  # the slip a law contact's frozen sliding force was taken at
        cw[c, CW_DS] = ds
        # Differences below the gap's round-off are noise, not a change of the model.
        rnd = cw[c, CW_RND]
        model_err = max(abs(exact_now - gap) - rnd, 0.0)
        if cint[c, CI_JOINT] < 0:
            cs[c, CS_CODE2] = cs[c, CS_CODE1]
            cs[c, CS_CODE1] = cs[c, CS_CODE]
            if gap < -cw[c, CW_TOL]:
                cs[c, CS_CODE] = LOCKED  # reported as "no law" by the caller
            continue
        code = cs[c, CS_CODE]
        if cs[c, CS_LAW] != 0:
            j = cint[c, CI_JOINT]
            length = cgeo[c, CG_LEN]
            # Forces of the solve just made (the law linearised at the previous iterate).
            if code == OPEN:
                fnu = 0.0
                fsu = 0.0
            else:
                fnu = cw[c, CW_NF0] - cw[c, CW_KN] * gap
                fsu = cw[c, CW_FS0] + cw[c, CW_KS] * (ds if code == LOCKED else ds_assembled)
            cw[c, CW_FNU] = fnu
            cw[c, CW_FSU] = fsu
            cw[c, CW_DGU] = lin - cw[c, CW_GAP0] - cw[c, CW_GAPK]
            sn, ts, st, kn_t, ks_t = _law_trial(
                joint_law[j], joint_params[j], chist, cflag, c, exact_now, ds, dt, length, th, tf
            )
            new = _law_springs(
                c, cw, joint_params[j], length, exact_now, ds, sn, ts, st, kn_t, ks_t
            )
            if new == code and code != OPEN:
                band = max(abs(sn * length), cw[c, CW_P] * cw[c, CW_TOL])
                dfn = max(abs(sn * length - fnu) - cw[c, CW_KN] * rnd, 0.0)
                rel = max(dfn, abs(ts * length - fsu)) / band
                if rel > fn_change:
                    fn_change = rel
            cw[c, CW_FN] = sn * length
        else:
            prm = joint_params[cint[c, CI_JOINT]]
            length = cgeo[c, CG_LEN]
            penalty = cw[c, CW_P]
            k_shear = shear_ratio * penalty
            tan_phi, coh, ten = coulomb_strength(prm, cflag[c, CF_FAILED])
            fn = -penalty * gap
            tol = cw[c, CW_TOL]
            new = code
            if code == OPEN:
                if gap < -tol:
                    fs = k_shear * ds
                    if abs(fs) <= fn * tan_phi + coh * length:
                        new = LOCKED
                    else:
                        new = SLIDE_POS if fs > 0.0 else SLIDE_NEG
            elif gap > tol + ten * length / penalty:
                new = OPEN
            elif code == LOCKED:
                fs = k_shear * (chist[c, CH_DDA_UE] + ds)
                if abs(fs) > max(fn, 0.0) * tan_phi + coh * length:
                    new = SLIDE_POS if fs > 0.0 else SLIDE_NEG
            else:
                # Plastic slip: the step's slip minus the change of the spring's elastic
                # displacement (held at the friction force while sliding).
                # A friction force inside the force band (no normal force, no cohesion) acts the
                # same whichever way the contact slides: the state stands.
                sgn = 1.0 if code == SLIDE_POS else -1.0
                plastic = ds - (sgn * cw[c, CW_FF] / k_shear - chist[c, CH_DDA_UE])
                if sgn * plastic > 0.0:
                    work_dissipated += cw[c, CW_FF] * sgn * plastic
                if sgn * plastic < -tol and cw[c, CW_FF] > penalty * tol:
                    new = LOCKED
                    if sgn * plastic < -rev_tol * tol:
                        # Its friction force pushes the slip instead of resisting it: accepting
                        # this solve would create energy F_f |slip| (issue 22); counted even
                        # when the contact is pinned below (the caller weighs it against the
                        # friction work of the other sliding contacts).
                        work_created -= cw[c, CW_FF] * sgn * plastic
            if new == code and code != OPEN:
                band = max(abs(fn), penalty * tol)
                rel = penalty * model_err / band
                if code != LOCKED:
                    rel = max(rel, max(abs(fn - cw[c, CW_FN]) - penalty * rnd, 0.0) / band)
                if rel > fn_change:
                    fn_change = rel
            # A contact that closes now was solved without its spring: p × its penetration is an
            # elastic trial, not a force, so its first friction force is zero (the next solve
            # gives the spring force; the iteration goes on until the friction has settled).
            cw[c, CW_FN] = 0.0 if code == OPEN else fn
        cs[c, CS_CODE2] = cs[c, CS_CODE1]
        cs[c, CS_CODE1] = code
        if new != code and cs[c, CS_NCHG] >= PIN_AFTER:
            # Pinned: only the conservative moves (close, start sliding) are still allowed.
            if new == OPEN or (new == LOCKED and code != OPEN):
                new = code
            elif code != OPEN and new != OPEN and code != LOCKED:
                new = code  # sliding keeps its direction once pinned
        if new != code:
            changes += 1
            cs[c, CS_NCHG] += 1
            if (new == OPEN) != (code == OPEN):
                opened_closed += 1
        cs[c, CS_CODE] = new
    created = 0.0
    if work_created > 0.0:
        created = work_created / (work_created + work_dissipated)
    return changes, fn_change, opened_closed, created


@njit(cache=True)
def marginal_changes(nc, cw, cs):
    """True when every contact that wants another state than the one just solved with is at
    the boundary: |gap| ≤ 10 tol (open ↔ closed) or |slip| ≤ 10 tol (locked ↔ sliding)."""
    for c in range(nc):
        used = cs[c, CS_CODE1]
        new = cs[c, CS_CODE]
        if used == new:
            continue
        lim = 10.0 * cw[c, CW_TOL]
        if used == OPEN or new == OPEN:
            if abs(cw[c, CW_GAP1] - cw[c, CW_GOPEN]) > lim:
                return False
        elif abs(cw[c, CW_DS]) > lim:
            return False
    return True


@njit(cache=True)
def two_cycle(nc, cs):
    """True when the states just computed repeat those of two iterations ago (and changed)."""
    any_change = False
    for c in range(nc):
        if cs[c, CS_CODE] != cs[c, CS_CODE2]:
            return False
        if cs[c, CS_CODE] != cs[c, CS_CODE1]:
            any_change = True
    return any_change


@njit(cache=True)
def resolve_two_cycle(nc, cs):
    """Break a 2-cycle: a contact flipping between open and closed is taken closed, one
    flipping between locked and sliding is taken sliding (the state of the two that respects
    the no-penetration and Coulomb limits). Returns the number of contacts resolved."""
    n = 0
    for c in range(nc):
        a = cs[c, CS_CODE]
        b = cs[c, CS_CODE1]
        if a == b:
            continue
        n += 1
        if a == OPEN:
            cs[c, CS_CODE] = b
        elif b == OPEN:
            cs[c, CS_CODE] = a
        elif a == LOCKED:
            cs[c, CS_CODE] = b
    return n


@njit(cache=True)
def max_penetration_ratio(nc, cw, cs):
    """Largest (−gap) / penetration limit over closed contacts, and that contact (joint-law
    contacts excluded: their overlap is the joint's own closure, not a penalty's error)."""
    worst = 0.0
    who = -1
    for c in range(nc):
        if cs[c, CS_CODE] == OPEN or cs[c, CS_LAW] != 0:
            continue
        r = -cw[c, CW_GAP1] / cw[c, CW_PLIM]
        if r > worst:
            worst = r
            who = c
    return worst, who
