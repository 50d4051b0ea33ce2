"""Coulomb slip joint law with cohesion, tension cut-off, dilation and residual strength.

Tractions per unit contact length (2D, unit thickness) or area (3D), compression positive:

    σn = kn (un + u_dil)                         un: overlap (m), u_dil: accumulated dilation (m)
    τ_trial = τ + ks Δus                         Δus: shear displacement increment (m)
    σn < −T            → the joint opens: σn = τ = 0, and a bonded joint fails (peak passed)
    |τ_trial| ≤ τ_max  → elastic (stick), τ_max = c + σn tan φ
    |τ_trial| > τ_max  → slip: τ = sign(τ_trial) τ_max; on first failure the strength drops to the
                          residual envelope τ_r = c_r + σn tan φ_r (and T → T_r)
    while slipping and |us| < u_cs:  Δu_dil = |Δus_plastic| tan ψ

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

from rockdem.core.layout import CH_LAW
from rockdem.laws.base import PARAM_WIDTH, JointLaw, Param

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
def coulomb_update(prm, chist, cflag, c, overlap, dus):
    """Update the tractions of contact ``c`` for one step.

    Parameters
    ----------
    prm : (PARAM_WIDTH,) float64
        Packed parameter row (see module constants).
    chist : (C, N_CHIST) float64
        Contact history (see :mod:`rockdem.core.layout`): σn (Pa, compression +), τ (Pa),
        accumulated shear displacement us (m), then law state; column CH_LAW holds the
        accumulated dilation u_dil (m). Updated in place for row ``c``.
    cflag : (C, 2) int8
        Contact state (open / stick / slip) and "peak passed" flag; updated in place.
    c : int
        Contact row.
    overlap : float
        Current normal overlap un = −gap (m); negative when the contact is open.
    dus : float
        Shear displacement increment of this step (m), signed along the contact tangent.

    Returns
    -------
    float
        Energy dissipated per unit contact length in this step (J/m² in 2D per unit thickness).
    """
    kn = prm[KN]
    ks = prm[KS]
    failed = cflag[c, 1]
    tan_phi, coh, ten = strength(prm, failed)
    u_dil = chist[c, CH_LAW]
    sigma = kn * (overlap + u_dil)
    us = chist[c, 2] + dus
    chist[c, 2] = us
    tau_old = chist[c, 1]
    if sigma < -ten:
        # Opening beyond the tensile strength breaks a bonded joint for good. The shear spring
        # unloads: its energy and the trapezoid work of this step's increment are dissipated,
        # as is any tensile energy the bond held.
        sigma_old = chist[c, 0]
        cflag[c, 1] = 1
        chist[c, 0] = 0.0
        chist[c, 1] = 0.0
        cflag[c, 0] = STATE_OPEN
        released = 0.5 * tau_old * dus + 0.5 * tau_old * tau_old / ks
        if sigma_old < 0.0:
            released += 0.5 * sigma_old * sigma_old / kn
        return released
    tau_trial = tau_old + ks * dus
    tau_max = coh + sigma * tan_phi
    if tau_max < 0.0:
        tau_max = 0.0
    if abs(tau_trial) <= tau_max:
        chist[c, 1] = tau_trial
        chist[c, 0] = sigma
        cflag[c, 0] = STATE_STICK
        return 0.0
    # Slip: return to the yield surface, dropping to residual strength on first failure.
    plastic = (abs(tau_trial) - tau_max) / ks
    direction = 1.0 if tau_trial > 0.0 else -1.0
    tau_new = tau_max
    if not failed:
        cflag[c, 1] = 1
        tau_new = prm[COHESION_R] + sigma * prm[TAN_PHI_R]
        if tau_new < 0.0:
            tau_new = 0.0
        if tau_new > tau_max:
            tau_new = tau_max
    tau_new *= direction
    # Work of the relative displacement on the contact over the step (trapezoid, second order)
    # minus the change of the shear spring's energy: exact for steady sliding (τ_max Δus), zero
    # for an elastic step, and the released energy when the strength drops (σn falling, or the
    # first failure).
    dissipated = 0.5 * (tau_old + tau_new) * dus - (tau_new * tau_new - tau_old * tau_old) / (
        2.0 * ks
    )
    tan_psi = prm[TAN_PSI]
    if tan_psi > 0.0 and abs(us) < prm[U_CS]:
        d_dil = plastic * tan_psi
        chist[c, CH_LAW] = u_dil + d_dil
        # Work done against the normal stress is stored in the normal spring, not dissipated.
        dissipated -= sigma * d_dil
    chist[c, 1] = tau_new
    chist[c, 0] = sigma
    cflag[c, 0] = STATE_SLIP
    return dissipated
