"""Continuously yielding joint law (Cundall & Hart 1984; Cundall & Lemos 1990; Itasca UDEC).

Compression positive; un the overlap, u_dil the accumulated dilation, ΔV = un + u_dil.

Normal: tangent stiffness kn = kn_ref (σn/p_ref)^en (the UDEC form kn = a_n σn^e_n written with
a reference stress so that ``kn`` keeps the unit Pa/m). It is integrated exactly, so normal
contact is path independent (conservative):

    σn(ΔV) = p_ref [(1 − en) kn_ref ΔV / p_ref]^(1/(1 − en))      (en < 1; en = 0: kn_ref ΔV)

capped at the stress where kn reaches ``kn_max`` and continued linearly with kn_max (required
when en > 0; it is column 0 of the packed row, the stiffness of the Δt bound). No tension.

Shear: ks = ks_ref (σn/p_ref)^es (capped at ``ks_max``, required when es > 0; column 1), and

    Δτ = F ks Δus,   F = (1 − τ/τm) / (1 − r),   τm = sign(Δus) σn tan φm

so the stiffness falls continuously from ks (F = 1) to 0 as τ approaches the bounding strength
τm; |τ| never exceeds |τm|. The reversal factor r is 0 at first loading and is reset to τ/τm
(τm of the new direction, so r ≤ 0) whenever the direction of Δus reverses: F = 1 right after a
reversal, the joint restarts elastically (r is capped at 0.75, a guard against F → ∞ if the
reversal were detected while τ is near the new bound; for a true reversal it
is ≤ 0 anyway). Plastic displacement Δup = (1 − F)|Δus| (the part of the increment not taken
by the spring: up = us − τ/ks under monotonic loading at constant ks). The bounding friction
degrades with it,

    dφm = −(φm − φ) dup / R   ⇒   φm − φ = (φm0 − φ) exp(−up/R)

evaluated in closed form from up (no drift), and the joint dilates at the angle i = φm − φ:
Δu_dil = tan(φm − φ) Δup (in either direction of shear: the law has no closing on return).

Energy: W_n(ΔV) = σn ΔV (1 − en)/(2 − en) below the cap, W_s = τ²/(2 ks(σn)). The update
returns ½ (τ_old + τ_new) Δus − [W_s(new) − W_s(old)] − σn Δu_dil (the work of dilation
against the normal stress is stored in the normal spring, as in the Coulomb law). With a
stress-dependent ks (es > 0) the shear spring is hypo-elastic — its energy changes when σn
changes at constant τ — and that non-conservative part is booked as dissipation too (it can be
negative for a step): the energy ledger stays closed, the "dissipation" is then not purely
plastic work.

Contacts that form after the start are unmated: up = 50 R (φm = φ, no dilation).

References
----------
Cundall, P.A. & Hart, R.D. (1984). Analysis of block test No. 1 inelastic rock mass behavior:
phase 2 — a characterization of joint behavior (final report). Itasca Consulting Group report,
Rockwell Hanford Operations, Richland WA. Cundall, P.A. & Lemos, J.V. (1990). Numerical
simulation of fault instabilities with a continuously-yielding joint model. In Rockbursts and
Seismicity in Mines (Fairhurst ed.), Balkema, 147–152. Itasca, UDEC Theory and Background,
"Continuously yielding joint model".
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from rockdem.core.errors import SceneError
from rockdem.core.layout import CF_FAILED, CF_STATE, CH_LAW, CH_SN, CH_TS, CH_US
from rockdem.laws.base import PARAM_WIDTH, STIFFNESS_CAP, JointLaw, Param
from rockdem.laws.shear import (
    add_shear_displacement,
    along_increment,
    clear_shear,
    component_column,
    increment_norm,
    n_components,
    row_components,
    shear_component,
    shear_is_zero,
    shear_norm,
    shear_work,
    spring_energy,
    trial_norm,
    unit,
)

LAW_ID = 3

# Column layout of a packed parameter row.
(
    KN_MAX,
    KS_MAX,
    KN_REF,
    EN,
    KS_REF,
    ES,
    P_REF,
    PHI,
    PHI_M0,
    ROUGH,
    SIG_STAR,
    EPS_STAR,
    W_STAR,
    SIG_STAR_S,
) = range(14)

# Law state columns (from CH_LAW).
S_DIL = CH_LAW  # accumulated dilation (m)
S_UP = CH_LAW + 1  # accumulated plastic shear displacement up (m)
S_R = CH_LAW + 2  # reversal factor r
S_DIR = CH_LAW + 3  # direction of the last shear increment (±1, 0 before any)

STATE_OPEN = 0
STATE_STICK = 1
STATE_SLIP = 2

R_MAX = 0.75
#: Plastic displacement (in R) given to an unmated contact: exp(−50) ≈ 2e-22, φm = φ.
UNMATED = 50.0

PARAMS = (
    Param(
        "kn", "Pa/m", "normal stiffness at the reference stress", None, 0.0, exclusive_minimum=True
    ),
    Param(
        "ks", "Pa/m", "shear stiffness at the reference stress", None, 0.0, exclusive_minimum=True
    ),
    Param("normal_exponent", "-", "exponent en of kn = kn (σn/p_ref)^en", 0.0, 0.0, 0.95),
    Param("shear_exponent", "-", "exponent es of ks = ks (σn/p_ref)^es", 0.0, 0.0, 1.0),
    Param("reference_stress", "Pa", "reference stress p_ref", 1e6, 0.0, exclusive_minimum=True),
    Param(
        "kn_max",
        "Pa/m",
        "largest normal tangent stiffness (required when normal_exponent > 0)",
        None,
        0.0,
        maximum=STIFFNESS_CAP,
        exclusive_minimum=True,
        optional=True,
    ),
    Param(
        "ks_max",
        "Pa/m",
        "largest shear stiffness (required when shear_exponent > 0)",
        None,
        0.0,
        maximum=STIFFNESS_CAP,
        exclusive_minimum=True,
        optional=True,
    ),
    Param("friction", "deg", "basic (residual) friction angle φ", None, 0.0, 89.0),
    Param(
        "initial_friction",
        "deg",
        "initial bounding friction angle φm0 ≥ φ (default φ)",
        None,
        0.0,
        89.0,
        optional=True,
    ),
    Param(
        "roughness", "m", "roughness length R of the decay of φm", None, 0.0, exclusive_minimum=True
    ),
)


def _check(v: dict, where: str) -> None:
    for exp_key, cap_key, k_key in (
        ("normal_exponent", "kn_max", "kn"),
        ("shear_exponent", "ks_max", "ks"),
    ):
        if v[exp_key] > 0.0:
            if v[cap_key] is None:
                raise SceneError(
                    f"missing key '{cap_key}' (Pa/m) required by law 'continuously-yielding' "
                    f"when '{exp_key}' > 0: it caps the stress-dependent stiffness and sets "
                    "the time step",
                    where,
                )
            if v[cap_key] < v[k_key]:
                raise SceneError(
                    f"key '{cap_key}' = {v[cap_key]:g} Pa/m is below '{k_key}' = {v[k_key]:g} Pa/m",
                    where,
                )
    if v["initial_friction"] is not None and v["initial_friction"] < v["friction"]:
        raise SceneError(
            f"key 'initial_friction' = {v['initial_friction']:g} deg is below 'friction' = "
            f"{v['friction']:g} deg (φm0 ≥ φ)",
            where,
        )


def _pack(v: dict[str, float]) -> np.ndarray:
    row = np.zeros(PARAM_WIDTH)
    kn, ks, en, es, p = (
        v["kn"],
        v["ks"],
        v["normal_exponent"],
        v["shear_exponent"],
        v["reference_stress"],
    )
    row[KN_REF], row[KS_REF], row[EN], row[ES], row[P_REF] = kn, ks, en, es, p
    if en > 0.0:
        kmax = v["kn_max"]
        sig = p * (kmax / kn) ** (1.0 / en)
        eps = p * (sig / p) ** (1.0 - en) / ((1.0 - en) * kn)
        row[KN_MAX] = kmax
        row[SIG_STAR], row[EPS_STAR] = sig, eps
        row[W_STAR] = sig * eps * (1.0 - en) / (2.0 - en)
    else:
        row[KN_MAX] = kn
        row[SIG_STAR] = row[EPS_STAR] = row[W_STAR] = math.inf
    if es > 0.0:
        row[KS_MAX] = v["ks_max"]
        row[SIG_STAR_S] = p * (v["ks_max"] / ks) ** (1.0 / es)
    else:
        row[KS_MAX] = ks
        row[SIG_STAR_S] = math.inf
    phi = v["friction"]
    phi0 = phi if v["initial_friction"] is None else v["initial_friction"]
    row[PHI] = math.radians(phi)
    row[PHI_M0] = math.radians(phi0)
    row[ROUGH] = v["roughness"]
    return row


CONTINUOUSLY_YIELDING = JointLaw(
    name="continuously-yielding",
    law_id=LAW_ID,
    params=PARAMS,
    provides=frozenset({"traction", "tangent"}),
    aliases=("cy",),
    reference="Cundall & Hart 1984; Cundall & Lemos 1990; Itasca UDEC (continuously yielding)",
    pack_fn=_pack,
    check_fn=_check,
)


# --------------------------------------------------------------------------- stiffness
@njit(cache=True)
def normal_stress(prm, eps):
    """σn(ΔV) (Pa), exact integral of kn = kn_ref (σn/p_ref)^en, linear past the cap."""
    if eps <= 0.0:
        return 0.0
    en = prm[EN]
    if en == 0.0:
        return prm[KN_REF] * eps
    if eps >= prm[EPS_STAR]:
        return prm[SIG_STAR] + prm[KN_MAX] * (eps - prm[EPS_STAR])
    p = prm[P_REF]
    return p * ((1.0 - en) * prm[KN_REF] * eps / p) ** (1.0 / (1.0 - en))


@njit(cache=True)
def closure(prm, sigma):
    """ΔV(σn) (m), the inverse of :func:`normal_stress`."""
    if sigma <= 0.0:
        return 0.0
    en = prm[EN]
    if en == 0.0:
        return sigma / prm[KN_REF]
    if sigma >= prm[SIG_STAR]:
        return prm[EPS_STAR] + (sigma - prm[SIG_STAR]) / prm[KN_MAX]
    p = prm[P_REF]
    return p * (sigma / p) ** (1.0 - en) / ((1.0 - en) * prm[KN_REF])


@njit(cache=True, inline="always")
def _power_stiffness(prm, sigma, e_col, ref_col, star_col, max_col):
    """k(σn) = k_ref (σn/p_ref)^e (Pa/m), k_max past the cap σ* (0 at σn = 0 when e > 0); the
    columns name the normal or the shear set of parameters."""
    e = prm[e_col]
    if e == 0.0:
        return prm[ref_col]
    if sigma >= prm[star_col]:
        return prm[max_col]
    if sigma <= 0.0:
        return 0.0
    return prm[ref_col] * (sigma / prm[P_REF]) ** e


@njit(cache=True)
def normal_tangent(prm, sigma):
    """kn(σn) = kn_ref (σn/p_ref)^en (Pa/m), kn_max past the cap (0 at σn = 0 when en > 0)."""
    return _power_stiffness(prm, sigma, EN, KN_REF, SIG_STAR, KN_MAX)


@njit(cache=True)
def shear_stiffness(prm, sigma):
    """ks(σn) = ks_ref (σn/p_ref)^es (Pa/m), ks_max past the cap (0 at σn = 0 when es > 0)."""
    return _power_stiffness(prm, sigma, ES, KS_REF, SIG_STAR_S, KS_MAX)


@njit(cache=True)
def normal_energy(prm, eps):
    """W_n(ΔV) = ∫σn dΔV (J/m²) = σn ΔV (1 − en)/(2 − en) below the cap."""
    if eps <= 0.0:
        return 0.0
    en = prm[EN]
    if en == 0.0:
        return 0.5 * prm[KN_REF] * eps * eps
    if eps >= prm[EPS_STAR]:
        d = eps - prm[EPS_STAR]
        return prm[W_STAR] + prm[SIG_STAR] * d + 0.5 * prm[KN_MAX] * d * d
    return normal_stress(prm, eps) * eps * (1.0 - en) / (2.0 - en)


@njit(cache=True)
def _shear_energy(tau, ks):
    return 0.5 * tau * tau / ks if ks > 0.0 else 0.0


@njit(cache=True)
def bounding_friction(prm, up):
    """φm (rad) after plastic displacement ``up``: φ + (φm0 − φ) exp(−up/R)."""
    return prm[PHI] + (prm[PHI_M0] - prm[PHI]) * math.exp(-up / prm[ROUGH])


# --------------------------------------------------------------------------- update
@njit(cache=True, inline="always")
def _spring(chist, c, ks):
    """τ²/(2 ks) of the row's shear traction (J/m²); 0 for a zero stiffness (σn = 0, es > 0)."""
    return spring_energy(chist, c, ks) if ks > 0.0 else 0.0


@njit(cache=True, inline="always")
def _direction_code(first, norm, n):
    """What S_DIR remembers of a direction whose first component is ``first`` (the vector of
    ``n`` components has norm ``norm``): its sign ±1 — in 2D the direction itself; in 3D a
    stand-in (the sign of the first component) until the law keeps the last direction as a
    vector."""
    if n == 1:
        return unit(first, norm, n)
    return 1.0 if first >= 0.0 else -1.0


@njit(cache=True, inline="always")
def _new_component(chist, c, i, k, dus, grow, cap, norm, tmax):
    """(τ_old, τ_new) of component ``i``: τ_new = τ_old + k Δus_i (``grow``), then radially
    returned to |τ| = tmax when the new traction's norm ``norm`` exceeds it (``cap``)."""
    t_old = chist[c, component_column(CH_TS, i)]
    t = t_old + k * shear_component(dus, i) if grow else t_old
    if cap:
        t = tmax * unit(t, norm, n_components(dus))
    return t_old, t


@njit(cache=True, inline="always")
def cy_update(prm, chist, cflag, c, overlap, dus):
    """Update the tractions of contact ``c`` for one step (see the module docstring).

    ``dus``: the shear increment (1 (2D) or 2 (3D) components, m). Shear runs along the increment's
    direction d = Δus/|Δus|: τm = σn tan φm along d, F from the old traction's component along
    d, Δτ = F ks Δus, then a radial return onto |τ| ≤ σn tan φm. Law state: S_DIL (u_dil, m),
    S_UP (up, m), S_R (r), S_DIR (last direction). S_DIR is the sign of the last increment,
    a one-component memory: in 3D the reversal test would need the last direction
    as a vector (two state columns). Returns the energy dissipated per unit contact length
    (J/m²).
    """
    u_dil = chist[c, S_DIL]
    up = chist[c, S_UP]
    r = chist[c, S_R]
    last = chist[c, S_DIR]
    if (
        cflag[c, CF_FAILED] != 0
        and up == 0.0
        and u_dil == 0.0
        and last == 0.0
        and shear_is_zero(chist, c, CH_TS)
        and shear_is_zero(chist, c, CH_US)
    ):
        up = UNMATED * prm[ROUGH]
        chist[c, S_UP] = up
    ks_old = shear_stiffness(prm, chist[c, CH_SN])
    eps = overlap + u_dil
    add_shear_displacement(chist, c, dus)
    if eps <= 0.0:
        released = shear_work(chist, c, dus) + _spring(chist, c, ks_old)
        chist[c, CH_SN] = 0.0
        clear_shear(chist, c)
        cflag[c, CF_STATE] = STATE_OPEN
        return released
    sigma = normal_stress(prm, eps)
    ks = shear_stiffness(prm, sigma)
    phi_m = bounding_friction(prm, up)
    tmax = sigma * math.tan(phi_m)
    moved = increment_norm(dus)
    a_old = shear_norm(chist, c, CH_TS)
    e_old = _spring(chist, c, ks_old)
    grow = moved != 0.0
    k = 0.0
    if grow:
        d = _direction_code(shear_component(dus, 0), moved, n_components(dus))
        if last != 0.0 and d != last:
            r = along_increment(chist, c, dus, moved) / tmax if tmax > 0.0 else 0.0
            if r > R_MAX:
                r = R_MAX
            chist[c, S_R] = r
        chist[c, S_DIR] = d
        if tmax > 0.0:
            f = (1.0 - along_increment(chist, c, dus, moved) / tmax) / (1.0 - r)
            if f < 0.0:
                f = 0.0
            elif f > 1.0:
                f = 1.0
        else:
            f = 0.0
        k = f * ks
        a_new = trial_norm(chist, c, k, dus)
    else:
        a_new = a_old
    cap = a_new > tmax
    # τ_new component by component (no array): the work of the increment and the traction
    # change along the increment's direction.
    du = shear_component(dus, 0)
    t_old, t_new = _new_component(chist, c, 0, k, dus, grow, cap, a_new, tmax)
    work = 0.5 * (t_old + t_new) * du
    n = n_components(dus)
    turn = unit(du, moved, n) * (t_new - t_old)
    chist[c, CH_TS] = t_new
    for q in range(1, n):
        du = shear_component(dus, q)
        t_old, t_new = _new_component(chist, c, q, k, dus, grow, cap, a_new, tmax)
        work += 0.5 * (t_old + t_new) * du
        turn += unit(du, moved, n) * (t_new - t_old)
        chist[c, component_column(CH_TS, q)] = t_new
    if grow:
        dup = moved - turn / ks if ks > 0.0 else moved
    else:
        dup = (a_old - shear_norm(chist, c, CH_TS)) / ks if ks > 0.0 else 0.0
    if dup < 0.0:
        dup = 0.0
    chist[c, S_UP] = up + dup
    dissipated = work - _spring(chist, c, ks) + e_old
    i = phi_m - prm[PHI]
    if i > 0.0 and dup > 0.0:
        d_dil = math.tan(i) * dup
        chist[c, S_DIL] = u_dil + d_dil
        dissipated -= sigma * d_dil  # stored in the normal spring (as in the Coulomb law)
    chist[c, CH_SN] = sigma
    cflag[c, CF_STATE] = STATE_SLIP if dup > 0.5 * moved and dup > 0.0 else STATE_STICK
    return dissipated


@njit(cache=True, inline="always")
def cy_energy(prm, sn, ts):
    """Elastic energy per unit length (J/m²): W_n(ΔV(σn)) + τ²/(2 ks(σn))."""
    return normal_energy(prm, closure(prm, sn)) + _shear_energy(ts, shear_stiffness(prm, sn))


@njit(cache=True)
def cy_tangent(prm, chist, cflag, c, overlap):
    """(kn_t, ks_t, τ_limit): normal tangent kn(σn), the current shear tangent F ks for shear
    continuing in the direction of the current shear stress (F = 1 after a reversal), and the
    bounding strength |τm| = σn tan φm."""
    eps = overlap + chist[c, S_DIL]
    sigma = normal_stress(prm, eps)
    ks = shear_stiffness(prm, sigma)
    tmax = sigma * math.tan(bounding_friction(prm, chist[c, S_UP]))
    a = shear_norm(chist, c, CH_TS)
    d = _direction_code(chist[c, CH_TS], a, row_components(chist))
    last = chist[c, S_DIR]
    if last != 0.0 and last != d:
        f = 1.0  # continuing along τ reverses the last increment: elastic restart
    elif tmax > 0.0:
        f = (1.0 - a / tmax) / (1.0 - chist[c, S_R])
        if f < 0.0:
            f = 0.0
        elif f > 1.0:
            f = 1.0
    else:
        f = 0.0
    return normal_tangent(prm, sigma), f * ks, tmax
