"""Bilinear Mohr–Coulomb joint law with bilinear residual envelope (Patton's bilinear criterion).

Tractions per unit contact length, compression positive (same conventions as the Coulomb law,
:mod:`rockdem.laws.coulomb`):

    σn = kn (un + u_dil)                 un: overlap (m), u_dil: accumulated dilation (m)
    τ_trial = τ + ks Δus

Peak envelope, two straight lines meeting at the transition stress σt (Patton 1966: riding over
the asperities at low normal stress, shearing through them above σt):

    τ_p(σn) = min(c1 + σn tan φ1,  c2 + σn tan φ2),   c2 = c1 + σt (tan φ1 − tan φ2)

so that the two lines meet at σn = σt (φ2 ≤ φ1: a concave envelope). Residual envelope, the same
construction with its own parameters (c_r, φ_r1, φ_r2, σ_tr); by default a single line
τ_r = σn tan φ2 (the asperities are sheared off: the high-stress friction remains).

    σn < −T            → the joint opens (σn = τ = 0) and a bonded joint fails for good
    |τ_trial| ≤ τ_max  → elastic; τ_max = τ_p (intact) or τ_r (failed)
    |τ_trial| > τ_max  → slip, radial return τ = τ_max τ_trial/|τ_trial|; on first failure the
                          strength drops to τ_r (and T → T_r)
    while slipping on the low-stress line (σn < σt of the active envelope) and |us| < u_cs:
        Δu_dil = |Δus_plastic| tan ψ  (no dilation on the high-stress line: asperities shear)

Dissipated energy per unit length, as in the Coulomb law: the trapezoid work of the shear
increment minus the change of the shear spring's energy, minus the work of dilation against the
normal stress (stored in the normal spring); the energy of the springs of an opening joint is
released. Contacts that form after the start are born failed (residual envelope).

References
----------
Patton, F.D. (1966). Multiple modes of shear failure in rock. Proc. 1st ISRM Congress, Lisbon,
1, 509–513. Goodman, R.E. (1989). Introduction to Rock Mechanics, 2nd ed., Wiley, §5.3
(bilinear joint envelope). Itasca UDEC theory manual, Coulomb slip joint model (incremental
update, residual strength).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from rockdem.core.errors import SceneError
from rockdem.core.layout import CF_FAILED, CF_STATE, CH_LAW, CH_SN, CH_US
from rockdem.laws.base import PARAM_WIDTH, JointLaw, Param
from rockdem.laws.coulomb import break_open, slide
from rockdem.laws.shear import add_shear_displacement, commit_trial, shear_norm, trial_norm

LAW_ID = 1

# Column layout of a packed parameter row.
(
    KN,
    KS,
    TAN1,
    C1,
    TAN2,
    C2,
    TENSION,
    TAN_PSI,
    U_CS,
    SIG_T,
    TAN_R1,
    C_R1,
    TAN_R2,
    C_R2,
    TENSION_R,
    SIG_TR,
) = range(16)

STATE_OPEN = 0
STATE_STICK = 1
STATE_SLIP = 2

PARAMS = (
    Param("kn", "Pa/m", "normal stiffness", None, 0.0, exclusive_minimum=True),
    Param("ks", "Pa/m", "shear stiffness", None, 0.0, exclusive_minimum=True),
    Param("friction", "deg", "low-stress friction angle φ1", None, 0.0, 89.999),
    Param("cohesion", "Pa", "low-stress cohesion c1", 0.0, 0.0),
    Param(
        "friction_high",
        "deg",
        "high-stress friction angle φ2 (≤ φ1; default φ1)",
        None,
        0.0,
        89.999,
        optional=True,
    ),
    Param(
        "transition_stress",
        "Pa",
        "normal stress σt where the two lines meet (inf: single line)",
        math.inf,
        0.0,
        allow_inf=True,
    ),
    Param("tension", "Pa", "tensile strength T", 0.0, 0.0, allow_inf=True),
    Param("dilation", "deg", "dilation angle ψ on the low-stress line", 0.0, 0.0, 89.0),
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
        "residual low-stress friction φ_r1 (default φ2)",
        None,
        0.0,
        89.999,
        optional=True,
    ),
    Param("residual_cohesion", "Pa", "residual cohesion c_r", 0.0, 0.0),
    Param(
        "residual_friction_high",
        "deg",
        "residual high-stress friction φ_r2 (≤ φ_r1; default φ_r1)",
        None,
        0.0,
        89.999,
        optional=True,
    ),
    Param(
        "residual_transition_stress",
        "Pa",
        "σ where the residual lines meet (default σt)",
        None,
        0.0,
        allow_inf=True,
        optional=True,
    ),
    Param("residual_tension", "Pa", "residual tensile strength T_r", 0.0, 0.0),
)


def _resolved(v: dict) -> dict:
    out = dict(v)
    if out["friction_high"] is None:
        out["friction_high"] = out["friction"]
    if out["residual_friction"] is None:
        out["residual_friction"] = out["friction_high"]
    if out["residual_friction_high"] is None:
        out["residual_friction_high"] = out["residual_friction"]
    if out["residual_transition_stress"] is None:
        out["residual_transition_stress"] = out["transition_stress"]
    return out


def _check(v: dict, where: str) -> None:
    r = _resolved(v)
    if r["friction_high"] > r["friction"]:
        raise SceneError(
            f"key 'friction_high' = {r['friction_high']:g} deg is above 'friction' = "
            f"{r['friction']:g} deg: the bilinear envelope must be concave (φ2 ≤ φ1)",
            where,
        )
    if r["residual_friction_high"] > r["residual_friction"]:
        raise SceneError(
            f"key 'residual_friction_high' = {r['residual_friction_high']:g} deg is above "
            f"'residual_friction' = {r['residual_friction']:g} deg: the residual envelope must "
            "be concave",
            where,
        )


def _pack(v: dict[str, float]) -> np.ndarray:
    r = _resolved(v)
    row = np.zeros(PARAM_WIDTH)
    t = math.tan
    rad = math.radians
    row[KN] = r["kn"]
    row[KS] = r["ks"]
    row[TAN1] = t(rad(r["friction"]))
    row[C1] = r["cohesion"]
    row[TAN2] = t(rad(r["friction_high"]))
    sig_t = r["transition_stress"]
    row[SIG_T] = sig_t
    row[C2] = r["cohesion"] + (sig_t * (row[TAN1] - row[TAN2]) if math.isfinite(sig_t) else 0.0)
    row[TENSION] = r["tension"]
    row[TAN_PSI] = t(rad(r["dilation"]))
    row[U_CS] = r["dilation_limit"]
    row[TAN_R1] = t(rad(r["residual_friction"]))
    row[C_R1] = r["residual_cohesion"]
    row[TAN_R2] = t(rad(r["residual_friction_high"]))
    sig_tr = r["residual_transition_stress"]
    row[SIG_TR] = sig_tr
    row[C_R2] = r["residual_cohesion"] + (
        sig_tr * (row[TAN_R1] - row[TAN_R2]) if math.isfinite(sig_tr) else 0.0
    )
    row[TENSION_R] = r["residual_tension"]
    return row


BILINEAR_COULOMB = JointLaw(
    name="bilinear-coulomb",
    law_id=LAW_ID,
    params=PARAMS,
    provides=frozenset({"traction", "tangent"}),
    aliases=("bilinear-mohr-coulomb",),
    reference="Patton 1966; Goodman 1989 §5.3; Itasca UDEC (Coulomb slip joint model)",
    pack_fn=_pack,
    check_fn=_check,
)


@njit(cache=True)
def envelope(prm, sigma, failed):
    """Shear strength (Pa) at normal stress ``sigma`` and whether σ lies on the low-stress line.

    Returns (τ_max ≥ 0, low) with τ_max = min of the two lines of the peak (``failed`` = 0) or
    residual envelope.
    """
    if failed:
        t1 = prm[C_R1] + sigma * prm[TAN_R1]
        t2 = prm[C_R2] + sigma * prm[TAN_R2]
        low = sigma < prm[SIG_TR]
    else:
        t1 = prm[C1] + sigma * prm[TAN1]
        t2 = prm[C2] + sigma * prm[TAN2]
        low = sigma < prm[SIG_T]
    tmax = t1 if t1 < t2 else t2
    if tmax < 0.0:
        tmax = 0.0
    return tmax, low


@njit(cache=True, inline="always")
def bilinear_update(prm, chist, cflag, c, overlap, dus):
    """Update the tractions of contact ``c`` for one step (see the module docstring).

    Same arguments and return value as :func:`rockdem.laws.coulomb.coulomb_update` (``dus``: the
    shear increment, 1 (2D) or 2 (3D) components, m): column CH_LAW holds the accumulated
    dilation (m);
    returns the energy dissipated per unit contact length (J/m²).
    """
    kn = prm[KN]
    ks = prm[KS]
    failed = cflag[c, CF_FAILED]
    ten = prm[TENSION_R] if failed else prm[TENSION]
    u_dil = chist[c, CH_LAW]
    sigma = kn * (overlap + u_dil)
    add_shear_displacement(chist, c, dus)
    if sigma < -ten:
        return break_open(chist, cflag, c, dus, kn, ks)
    trial = trial_norm(chist, c, ks, dus)
    tau_max, low = envelope(prm, sigma, failed)
    if trial <= tau_max:
        commit_trial(chist, c, ks, dus)
        chist[c, CH_SN] = sigma
        cflag[c, CF_STATE] = STATE_STICK
        return 0.0
    plastic = (trial - tau_max) / ks
    tau_new = tau_max
    if not failed:
        cflag[c, CF_FAILED] = 1
        tau_r, low = envelope(prm, sigma, 1)
        tau_new = tau_r if tau_r < tau_max else tau_max
    dissipated = slide(chist, c, ks, dus, trial, tau_new)
    tan_psi = prm[TAN_PSI]
    if tan_psi > 0.0 and low and shear_norm(chist, c, CH_US) < prm[U_CS]:
        d_dil = plastic * tan_psi
        chist[c, CH_LAW] = u_dil + d_dil
        dissipated -= sigma * d_dil
    chist[c, CH_SN] = sigma
    cflag[c, CF_STATE] = STATE_SLIP
    return dissipated


@njit(cache=True)
def bilinear_tangent(prm, chist, cflag, c, overlap):
    """(kn, ks, τ_max): the elastic stiffnesses and the strength of the active envelope at the
    normal stress of the current overlap (τ_max ≥ 0)."""
    sigma = prm[KN] * (overlap + chist[c, CH_LAW])
    tmax, _ = envelope(prm, sigma, cflag[c, CF_FAILED])
    return prm[KN], prm[KS], tmax
