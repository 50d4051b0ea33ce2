"""Coulomb slip joint law with cohesion, tension cut-off, dilation and residual strength.

Tractions per unit contact length (2D, unit thickness) or area (3D), compression positive:

    σn = kn (un + u_dil)                         un: overlap (m), u_dil: accumulated dilation (m)
    τ_trial = τ + ks Δus                         Δus: shear displacement increment (m)
    σn < −T            → the joint opens: σn = τ = 0, and a bonded joint fails (peak passed)
    |τ_trial| ≤ τ_max  → elastic (stick), τ_max = c + σn tan φ
    |τ_trial| > τ_max  → slip, radial return: τ = τ_max τ_trial/|τ_trial|; on first failure the
                          strength drops to the residual envelope τ_r = c_r + σn tan φ_r (T → T_r)
    while slipping and |us| < u_cs:  Δu_dil = |Δus_plastic| tan ψ

τ, us and Δus are vectors in the contact plane (:mod:`rockdem.laws.shear`; one component in
2D, where the radial return is τ = sign(τ_trial) τ_max).

The normal stress is a function of the current overlap (path independent, so normal contact is
exactly conservative); the shear stress is incremental as in UDEC (Cundall 1971; Itasca UDEC
theory manual, "Coulomb slip joint model"). Dissipated energy per unit length returned by the
update is the work of the shear displacement increment on the contact minus the change of the
shear spring's energy, ``½ (τ_old + τ_new) Δus − (τ_new² − τ_old²)/(2 ks) − σn Δu_dil`` (exact for
steady sliding, zero for elastic steps, and it includes the energy released when the strength
drops); the last term is the work dilation does against the normal stress, stored in the normal
spring. A joint that opens releases the energy its springs held.

Contacts present at the start of a run are born intact (peak strength c, T, φ); contacts that
form later (blocks colliding, re-closing) are born failed and use the residual envelope
(default φ_r = φ, c_r = T_r = 0).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from rockdem.core.layout import CF_FAILED, CF_STATE, CH_LAW, CH_SN, CH_TS, CH_US
from rockdem.laws.base import PARAM_WIDTH, JointLaw, Param
from rockdem.laws.shear import (
    add_shear_displacement,
    clear_shear,
    commit_return,
    commit_trial,
    shear_norm,
    shear_norm_sq,
    shear_work,
    spring_energy,
    trial_norm,
)

LAW_ID = 0

# Column layout of a packed Coulomb parameter row.
KN, KS, TAN_PHI, COHESION, TENSION, TAN_PSI, U_CS, TAN_PHI_R, COHESION_R, TENSION_R = range(10)

# Contact states shared by all laws.
STATE_OPEN = 0
STATE_STICK = 1
STATE_SLIP = 2

PARAMS = (
    Param("kn", "Pa/m", "normal stiffness", None, 0.0, exclusive_minimum=True),
    Param("ks", "Pa/m", "shear stiffness", None, 0.0, exclusive_minimum=True),
    Param("friction", "deg", "peak friction angle φ", None, 0.0, 89.999),
    Param("cohesion", "Pa", "peak cohesion c", 0.0, 0.0),
    Param("tension", "Pa", "tensile strength T", 0.0, 0.0, allow_inf=True),
    Param("dilation", "deg", "dilation angle ψ", 0.0, 0.0, 89.0),
    Param(
        "dilation_limit",
        "m",
        "shear displacement u_cs beyond which dilation stops (inf: never)",
        math.inf,
        0.0,
        allow_inf=True,
    ),
    Param(
        "residual_friction",
        "deg",
        "residual friction φ_r (default φ)",
        None,
        0.0,
        89.999,
        optional=True,
    ),
    Param("residual_cohesion", "Pa", "residual cohesion c_r", 0.0, 0.0),
    Param("residual_tension", "Pa", "residual tensile strength T_r", 0.0, 0.0),
)


def _pack(v: dict[str, float]) -> np.ndarray:
    row = np.zeros(PARAM_WIDTH)
    phi_r = v["friction"] if v["residual_friction"] is None else v["residual_friction"]
    row[KN] = v["kn"]
    row[KS] = v["ks"]
    row[TAN_PHI] = math.tan(math.radians(v["friction"]))
    row[COHESION] = v["cohesion"]
    row[TENSION] = v["tension"]
    row[TAN_PSI] = math.tan(math.radians(v["dilation"]))
    row[U_CS] = v["dilation_limit"]
    row[TAN_PHI_R] = math.tan(math.radians(phi_r))
    row[COHESION_R] = v["residual_cohesion"]
    row[TENSION_R] = v["residual_tension"]
    return row


COULOMB = JointLaw(
    name="coulomb",
    law_id=LAW_ID,
    params=PARAMS,
    provides=frozenset({"traction", "tangent"}),  # tangent: laws/dispatch.py
    reference="Cundall 1971; Itasca UDEC theory (Coulomb slip joint model)",
    pack_fn=_pack,
)


@njit(cache=True, inline="always")
def strength(prm, failed):
    """(tan φ, c, T) of a packed Coulomb row: the residual set once the contact has failed
    (``failed`` ≠ 0), the peak set before. Shared by the explicit update and DDA's contacts."""
    if failed:
        return prm[TAN_PHI_R], prm[COHESION_R], prm[TENSION_R]
    return prm[TAN_PHI], prm[COHESION], prm[TENSION]


@njit(cache=True, inline="always")
def break_open(chist, cflag, c, dus, kn, ks):
    """Open contact ``c`` past its tensile strength (linear springs kn, ks in Pa/m); return the
    energy released per unit length (J/m²). Shared by the Coulomb and bilinear laws.

    Opening beyond the tensile strength breaks a bonded joint for good. The shear spring
    unloads: its energy and the trapezoid work of this step's increment are dissipated, as is
    any tensile energy the bond held.
    """
    sigma_old = chist[c, CH_SN]
    released = shear_work(chist, c, dus) + spring_energy(chist, c, ks)
    cflag[c, CF_FAILED] = 1
    chist[c, CH_SN] = 0.0
    clear_shear(chist, c)
    cflag[c, CF_STATE] = STATE_OPEN
    if sigma_old < 0.0:
        released += 0.5 * sigma_old * sigma_old / kn
    return released


@njit(cache=True, inline="always")
def slide(chist, c, ks, dus, trial, tau_new):
    """Slip of contact ``c``: radial return of the trial traction (norm ``trial``, Pa) to the
    strength ``tau_new`` (Pa); return the dissipated energy per unit length (J/m²).

    Work of the relative displacement on the contact over the step (trapezoid, second order)
    minus the change of the shear spring's energy: exact for steady sliding (τ_max Δus), zero
    for an elastic step, and the released energy when the strength drops (σn falling, or the
    first failure). Shared by the Coulomb and bilinear laws.
    """
    old_sq = shear_norm_sq(chist, c, CH_TS)
    work, new_sq = commit_return(chist, c, ks, dus, trial, tau_new)
    return work - (new_sq - old_sq) / (2.0 * ks)


@njit(cache=True, inline="always")
def coulomb_update(prm, chist, cflag, c, overlap, dus):
    """Update the tractions of contact ``c`` for one step.

    Parameters
    ----------
    prm : (PARAM_WIDTH,) float64
        Packed parameter row (see module constants).
    chist : (C, N_CHIST) float64
        Contact history (see :mod:`rockdem.core.layout`): σn (Pa, compression +), the shear
        traction τ (Pa, 1 (2D) or 2 (3D) components from CH_TS), the accumulated shear
        displacement us (m, same components from CH_US), then law state; column CH_LAW holds the
        accumulated dilation u_dil (m). Updated in place for row ``c``.
    cflag : (C, N_CFLAG) int8
        Contact state (open / stick / slip) and "peak passed" flag; updated in place.
    c : int
        Contact row.
    overlap : float
        Current normal overlap un = −gap (m); negative when the contact is open.
    dus : float (2D) or tuple of 2 floats (3D)
        Shear displacement increment of this step (m) in the contact plane.

    Returns
    -------
    float
        Energy dissipated per unit contact length in this step (J/m² in 2D per unit thickness).
    """
    kn = prm[KN]
    ks = prm[KS]
    failed = cflag[c, CF_FAILED]
    tan_phi, coh, ten = strength(prm, failed)
    u_dil = chist[c, CH_LAW]
    sigma = kn * (overlap + u_dil)
    add_shear_displacement(chist, c, dus)
    if sigma < -ten:
        return break_open(chist, cflag, c, dus, kn, ks)
    trial = trial_norm(chist, c, ks, dus)
    tau_max = coh + sigma * tan_phi
    if tau_max < 0.0:
        tau_max = 0.0
    if trial <= tau_max:
        commit_trial(chist, c, ks, dus)
        chist[c, CH_SN] = sigma
        cflag[c, CF_STATE] = STATE_STICK
        return 0.0
    # Slip: radial return to the yield surface, dropping to residual strength on first failure.
    plastic = (trial - tau_max) / ks
    tau_new = tau_max
    if not failed:
        cflag[c, CF_FAILED] = 1
        tau_new = prm[COHESION_R] + sigma * prm[TAN_PHI_R]
        if tau_new < 0.0:
            tau_new = 0.0
        if tau_new > tau_max:
            tau_new = tau_max
    dissipated = slide(chist, c, ks, dus, trial, tau_new)
    tan_psi = prm[TAN_PSI]
    if tan_psi > 0.0 and shear_norm(chist, c, CH_US) < prm[U_CS]:
        d_dil = plastic * tan_psi
        chist[c, CH_LAW] = u_dil + d_dil
        # Work done against the normal stress is stored in the normal spring, not dissipated.
        dissipated -= sigma * d_dil
    chist[c, CH_SN] = sigma
    cflag[c, CF_STATE] = STATE_SLIP
    return dissipated
