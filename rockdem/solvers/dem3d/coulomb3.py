"""The Coulomb slip law on a two-component shear vector, for the 3D DEM until the shared laws
take one (the lead's "laws: shear vectors of two components"; then :func:`traction3` calls
:func:`rockdem.laws.dispatch.update_traction` with ``dus = (du1, du2)`` instead).

The same law as :func:`rockdem.laws.coulomb.coulomb_update` (same parameter row, same states,
same energy bookkeeping), written for the 3D history row of :mod:`rockdem.core.layout3d`: the
shear traction τ = (chist[CH_TS], chist[CH3_TS2]) and displacement us = (chist[CH_US],
chist[CH3_US2]) in the contact's transported basis (t₁, t₂):

    σn = kn (un + u_dil);  σn < −T → open (σn = τ = 0, failed)
    τ* = τ + ks Δus;  |τ*| ≤ τmax = c + σn tan φ → stick;  else slip, radial return
    τ = τr τ*/|τ*| (τr: residual strength on first failure), Δu_dil = |Δus_pl| tan ψ

Dissipation per unit area (returned, J/m²): ½ (τ_old + τ_new)·Δus − (|τ_new|² − |τ_old|²)/(2 ks)
− σn Δu_dil (zero for an elastic step; μ σn |Δus| for steady sliding).
"""

from __future__ import annotations

import math

from numba import njit

from rockdem.core.layout import CF_FAILED, CF_STATE, CH_LAW, CH_SN, CH_TS, CH_US
from rockdem.core.layout3d import CH3_TS2, CH3_US2
from rockdem.laws.coulomb import (
    COHESION_R,
    KN,
    KS,
    STATE_OPEN,
    STATE_SLIP,
    STATE_STICK,
    TAN_PHI_R,
    TAN_PSI,
    U_CS,
    strength,
)
from rockdem.laws.coulomb import LAW_ID as COULOMB_ID


@njit(cache=True, inline="always")
def coulomb3_update(prm, chist, cflag, c, overlap, du1, du2):
    """Update row ``c`` of the 3D history for one step; return the dissipation (J/m²).

    Parameters
    ----------
    prm : (PARAM_WIDTH,) float64 — packed Coulomb row (:mod:`rockdem.laws.coulomb`)
    chist : (C, N_CHIST3) float64 ; cflag : (C, N_CFLAG) int8 — updated in place
    c : int ; overlap : float (m, −gap) ; du1, du2 : float (m), the shear increment in (t₁, t₂)
    """
    kn = prm[KN]
    ks = prm[KS]
    failed = cflag[c, CF_FAILED]
    tan_phi, coh, ten = strength(prm, failed)
    u_dil = chist[c, CH_LAW]
    sigma = kn * (overlap + u_dil)
    chist[c, CH_US] += du1
    chist[c, CH3_US2] += du2
    t1 = chist[c, CH_TS]
    t2 = chist[c, CH3_TS2]
    if sigma < -ten:
        released = 0.5 * (t1 * du1 + t2 * du2) + 0.5 * (t1 * t1 + t2 * t2) / ks
        if chist[c, CH_SN] < 0.0:
            released += 0.5 * chist[c, CH_SN] ** 2 / kn
        cflag[c, CF_FAILED] = 1
        cflag[c, CF_STATE] = STATE_OPEN
        chist[c, CH_SN] = 0.0
        chist[c, CH_TS] = 0.0
        chist[c, CH3_TS2] = 0.0
        return released
    s1 = t1 + ks * du1
    s2 = t2 + ks * du2
    trial = math.sqrt(s1 * s1 + s2 * s2)
    tau_max = max(coh + sigma * tan_phi, 0.0)
    chist[c, CH_SN] = sigma
    if trial <= tau_max:
        chist[c, CH_TS] = s1
        chist[c, CH3_TS2] = s2
        cflag[c, CF_STATE] = STATE_STICK
        return 0.0
    plastic = (trial - tau_max) / ks
    tau_new = tau_max
    if not failed:
        cflag[c, CF_FAILED] = 1
        tau_new = min(max(prm[COHESION_R] + sigma * prm[TAN_PHI_R], 0.0), tau_max)
    n1 = tau_new * s1 / trial
    n2 = tau_new * s2 / trial
    chist[c, CH_TS] = n1
    chist[c, CH3_TS2] = n2
    work = 0.5 * ((t1 + n1) * du1 + (t2 + n2) * du2)
    dissipated = work - (n1 * n1 + n2 * n2 - t1 * t1 - t2 * t2) / (2.0 * ks)
    tan_psi = prm[TAN_PSI]
    if tan_psi > 0.0:
        us = math.sqrt(chist[c, CH_US] ** 2 + chist[c, CH3_US2] ** 2)
        if us < prm[U_CS]:
            d_dil = plastic * tan_psi
            chist[c, CH_LAW] = u_dil + d_dil
            dissipated -= sigma * d_dil
    cflag[c, CF_STATE] = STATE_SLIP
    return dissipated


@njit(cache=True, inline="always")
def _law_update(law_id, prm, chist, cflag, c, overlap, du1, du2, dt, area):
    """The law switch (Coulomb only until the shared laws take a shear vector)."""
    if law_id == COULOMB_ID:
        return coulomb3_update(prm, chist, cflag, c, overlap, du1, du2)
    return math.nan


@njit(cache=True)
def _locked_update(law_id, prm, chist, cflag, c, overlap, du1, du2, dt, area):
    """The law update with friction locked (out of line: the settle only)."""
    t1, t2 = chist[c, CH_TS], chist[c, CH3_TS2]
    failed = cflag[c, CF_FAILED]
    s0, s1, s2, s3 = (
        chist[c, CH_LAW],
        chist[c, CH_LAW + 1],
        chist[c, CH_LAW + 2],
        chist[c, CH_LAW + 3],
    )
    d = _law_update(law_id, prm, chist, cflag, c, overlap, du1, du2, dt, area)
    if cflag[c, CF_STATE] == STATE_SLIP:
        chist[c, CH_TS] = t1 + prm[KS] * du1
        chist[c, CH3_TS2] = t2 + prm[KS] * du2
        chist[c, CH_LAW] = s0
        chist[c, CH_LAW + 1] = s1
        chist[c, CH_LAW + 2] = s2
        chist[c, CH_LAW + 3] = s3
        cflag[c, CF_FAILED] = failed
        cflag[c, CF_STATE] = STATE_STICK
        d = 0.0
    return d


@njit(cache=True, inline="always")
def traction3(law_id, prm, chist, cflag, c, overlap, du1, du2, dt, area, locked):
    """The law call of the 3D contact loop: dissipation (J/m²), NaN for a law the 3D solver
    cannot run yet (the driver refuses those at construction).

    ``locked`` (the settle, :mod:`.start`): a contact that would slip stays elastic,
    τ = τ_old + ks Δus, with its failed flag and law state put back (no slip, dilation or
    strength loss; nothing dissipated). Out of line, so that the run's loop does not carry it
    (measured: inlined, the lock's saves cost 50 of 150 ns per sub-contact).

    The call site the shared laws will take: ``update_traction(law_id, prm, chist, cflag, c,
    overlap, (du1, du2), dt, area)`` (:mod:`rockdem.laws.dispatch`)."""
    if locked:
        return _locked_update(law_id, prm, chist, cflag, c, overlap, du1, du2, dt, area)
    return _law_update(law_id, prm, chist, cflag, c, overlap, du1, du2, dt, area)


#: Law ids :func:`traction3` runs (the driver refuses the others with a SceneError).
LAWS_3D = (COULOMB_ID,)
