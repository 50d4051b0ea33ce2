"""DDA contact commit: history, forces and energy of an accepted step; the penalty raise.

:func:`commit_contacts` writes the converged states into the contact history once per accepted
step (a joint-law contact commits its law there), and books the step's spring, friction,
algorithmic and boundary energy; :func:`rescale_penalty` raises every penalty between two
attempts without a jump of the shear forces. The formulation is in the module docstring of
:mod:`rockdem.solvers.dda.contacts`, which also holds the column layout.
"""

from __future__ import annotations

import math

from numba import njit

from rockdem.core.layout import (
    CF_FAILED,
    CF_STATE,
    CG_FX,
    CG_FY,
    CG_GAP,
    CG_LEN,
    CG_NX,
    CG_NY,
    CH_SN,
    CH_TS,
    CH_US,
    CI_BLOCK_A,
    CI_BLOCK_B,
    CI_JOINT,
)
from rockdem.laws.dispatch import (
    elastic_energy_density,
    update_traction,
)
from rockdem.solvers.dda.contacts import (
    CH_DDA_CORR,
    CH_DDA_FN,
    CH_DDA_SGN,
    CH_DDA_UE,
    CS_CODE,
    CS_CODE0,
    CS_LAW,
    CW_CORR,
    CW_DGU,
    CW_DS,
    CW_FF,
    CW_FNU,
    CW_FSU,
    CW_GAP0,
    CW_GAP1,
    CW_GAPK,
    CW_P,
    CW_RND,
    CW_SK,
    CW_TOL,
    LOCKED,
    OPEN,
    SLIDE_POS,
)


@njit(cache=True)
def commit_contacts(
    nc, cw, cs, cint, cgeo, chist, cflag, size, shear_ratio, joint_law, joint_params, dt, out
):
    """Write the accepted step's states into the contact history and the contact forces.

    Energy terms of the step (J per m), from the identity ΔKE = Dᵀ F(end of step) of the
    β = ½, γ = 1 scheme, per contact with stored energy E = ½ p gap² (closed) + ½ k_s u_e²:

    * a closed normal spring contributes algorithmic dissipation ½ p gap1² − p gap1 gap0 + E0_n
      (= ½ p (Δgap)² when it was already closed) and boundary work −F_n Δgap_known;
    * a locked shear spring: ½ k_s ds² and boundary work F_s ds_known;
    * a sliding contact: friction dissipation f ds − ΔE_s, boundary work f ds_known;
    * a contact that opens releases its stored energy (booked as friction dissipation, as the
      DEM Coulomb law does);
    * a joint-law contact commits its law (``update_traction`` on its history row with the
      converged gap and slip ds over ``dt`` (s): once per accepted step): stored energy
      L × ``elastic_energy_density``, friction dissipation L × the law's dissipation, boundary
      work of the solve's forces on the known displacements, and as algorithmic dissipation
      the rest of the work of the solve's forces F_n, F_s over the step,
      −F_n Δgap + F_s ds − ΔE − L d (½ kn Δgap² + ½ ks ds² for linear springs, as above).

    ``out`` receives (stored spring energy at the end, friction dissipation, algorithmic
    dissipation, boundary work, Σ |contact force|, closed contacts, largest overlap / block
    size, largest overlap / contact length).
    """
    spring = 0.0
    friction = 0.0
    algo = 0.0
    boundary = 0.0
    fsum = 0.0
    nclosed = 0
    ovl_size = 0.0
    ovl_len = 0.0
    for c in range(nc):
        code = cs[c, CS_CODE]
        g0 = cw[c, CW_GAP0]
        gk = cw[c, CW_GAPK]
        sk = cw[c, CW_SK]
        gap1 = cw[c, CW_GAP1]
        ds = cw[c, CW_DS]
        length = cgeo[c, CG_LEN]
        if cs[c, CS_LAW] != 0:
            j = cint[c, CI_JOINT]
            law = joint_law[j]
            prm = joint_params[j]
            e0 = length * elastic_energy_density(law, prm, chist[c, CH_SN], chist[c, CH_TS])
            d = length * update_traction(law, prm, chist, cflag, c, -gap1, ds, dt, length)
            sn = chist[c, CH_SN]
            ts = chist[c, CH_TS]
            e1 = length * elastic_energy_density(law, prm, sn, ts)
            fnu = cw[c, CW_FNU]
            fsu = cw[c, CW_FSU]
            if code == OPEN:
                fnu = 0.0
                fsu = 0.0
            w_known = -fnu * gk + fsu * sk
            w_unknown = -fnu * cw[c, CW_DGU] + fsu * (ds - sk)
            friction += d
            algo += w_known + w_unknown - (e1 - e0) - d
            boundary += w_known
            spring += e1
            fn = sn * length
            fs = ts * length
            if cflag[c, CF_STATE] != 0:
                nclosed += 1
                fsum += math.sqrt(fn * fn + fs * fs)
            if gap1 < 0.0 and cflag[c, CF_STATE] != 0:
                # The overlap indicators of the accuracy ledger cover law contacts too (a soft
                # joint may interpenetrate far more than a penalty contact).
                a = cint[c, CI_BLOCK_A]
                b = cint[c, CI_BLOCK_B]
                r = -gap1 / min(size[a], size[b])
                if r > ovl_size:
                    ovl_size = r
                r = -gap1 / length
                if r > ovl_len:
                    ovl_len = r
            chist[c, CH_DDA_CORR] = cw[c, CW_CORR]
            nx = cgeo[c, CG_NX]
            ny = cgeo[c, CG_NY]
            cgeo[c, CG_FX] = fn * nx + fs * ny
            cgeo[c, CG_FY] = fn * ny - fs * nx
            cgeo[c, CG_GAP] = gap1
            continue
        penalty = cw[c, CW_P]
        k_shear = shear_ratio * penalty
        ue0 = chist[c, CH_DDA_UE]
        closed0 = cflag[c, CF_STATE] != 0
        e0_n = 0.5 * chist[c, CH_DDA_FN] ** 2 / penalty if closed0 else 0.0
        e0_s = 0.5 * k_shear * ue0 * ue0
        if code == OPEN:
            fn = 0.0
            fs = 0.0
            ue = 0.0
            friction += e0_n + e0_s
            if cs[c, CS_CODE0] != OPEN or cflag[c, CF_STATE] != 0:
                cflag[c, CF_FAILED] = 1
            cflag[c, CF_STATE] = 0
        else:
            fn = -penalty * gap1
            if closed0:
                # The scheme's own dissipation; a mismatch between the stored energy and the
                # spring re-measured on the new geometry stays in the ledger's residual.
                algo += 0.5 * penalty * (gap1 - g0) ** 2
            else:
                algo += 0.5 * penalty * gap1 * gap1 - penalty * gap1 * g0
            boundary -= fn * gk
            if code == LOCKED:
                ue = ue0 + ds
                fs = k_shear * ue
                algo += 0.5 * k_shear * ds * ds
                cflag[c, CF_STATE] = 1
            else:
                ff = cw[c, CW_FF]
                fs = ff if code == SLIDE_POS else -ff
                chist[c, CH_DDA_SGN] = 1.0 if code == SLIDE_POS else -1.0
                ue = fs / k_shear
                friction += fs * ds - (0.5 * k_shear * ue * ue - e0_s)
                cflag[c, CF_STATE] = 2
                cflag[c, CF_FAILED] = 1
            boundary += fs * sk
            spring += 0.5 * penalty * gap1 * gap1 + 0.5 * k_shear * ue * ue
            nclosed += 1
            fsum += math.sqrt(fn * fn + fs * fs)
            if gap1 < 0.0:
                a = cint[c, CI_BLOCK_A]
                b = cint[c, CI_BLOCK_B]
                r = -gap1 / min(size[a], size[b])
                if r > ovl_size:
                    ovl_size = r
                r = -gap1 / length
                if r > ovl_len:
                    ovl_len = r
        chist[c, CH_SN] = fn / length
        chist[c, CH_TS] = fs / length
        chist[c, CH_US] += ds
        chist[c, CH_DDA_UE] = ue
        chist[c, CH_DDA_FN] = fn
        chist[c, CH_DDA_CORR] = cw[c, CW_CORR]
        nx = cgeo[c, CG_NX]
        ny = cgeo[c, CG_NY]
        cgeo[c, CG_FX] = fn * nx + fs * ny
        cgeo[c, CG_FY] = fn * ny - fs * nx
        cgeo[c, CG_GAP] = gap1
    out[0] = spring
    out[1] = friction
    out[2] = algo
    out[3] = boundary
    out[4] = fsum
    out[5] = nclosed
    out[6] = ovl_size
    out[7] = ovl_len


@njit(cache=True)
def rescale_penalty(nc, cw, cs, cflag, chist, ratio, shear_ratio):
    """Raise every contact's penalty by ``ratio``; return the energy this puts into the springs
    (J per m). Gaps are geometric and stay; each elastic shear displacement is divided by
    ``ratio`` so that the shear forces do not jump, and the open–close tolerance (a force
    band) shrinks by ``ratio``. Joint-law contacts keep their law's stiffness (only their
    tolerance, a force band over the penalty, follows)."""
    work = 0.0
    for c in range(nc):
        p_old = cw[c, CW_P]
        p_new = p_old * ratio
        if cs[c, CS_LAW] != 0:
            cw[c, CW_P] = p_new
            cw[c, CW_TOL] = (cw[c, CW_TOL] - 0.1 * cw[c, CW_RND]) / ratio + 0.1 * cw[c, CW_RND]
            continue
        if cflag[c, CF_STATE] != 0:
            fn = chist[c, CH_DDA_FN]
            work += 0.5 * fn * fn * (p_new - p_old) / (p_old * p_old)
            chist[c, CH_DDA_FN] = fn * ratio
        ue = chist[c, CH_DDA_UE]
        ue_new = ue / ratio
        work += 0.5 * shear_ratio * (p_new * ue_new * ue_new - p_old * ue * ue)
        chist[c, CH_DDA_UE] = ue_new
        cw[c, CW_P] = p_new
        cw[c, CW_TOL] = (cw[c, CW_TOL] - 0.1 * cw[c, CW_RND]) / ratio + 0.1 * cw[c, CW_RND]
    return work
