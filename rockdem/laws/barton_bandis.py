"""Barton–Bandis joint law (the seed's "Barton–Cundall"; Itasca's UDEC-BB lineage).

Scale correction (Barton & Bandis 1982), from the laboratory length L0 to the block length Ln:

    JRCn = JRC0 (Ln/L0)^(−0.02 JRC0),    JCSn = JCS0 (Ln/L0)^(−0.03 JRC0)

Peak strength (Barton & Choubey 1977) with the bracket capped at ``max_friction`` (default 70°;
Barton 1973 recommends arctan(τ/σn) ≤ 70°), and the log term clamped at 0 for σn ≥ JCSn:

    τp = σn tan(φr + i),   i = JRCn log10(JCSn/σn),   φr + i ≤ φ_cap,  i ≥ 0

Peak shear displacement (Barton & Bandis 1982; Barton, Bandis & Bakhtar 1985, eq. 7; Ln in m):

    δp = (Ln/500) (JRCn/Ln)^0.33

Mobilised roughness (Barton 1982; Barton, Bandis & Bakhtar 1985, Table 3): JRC_mob/JRCn as a
function of δ/δp, 0 → −φr/i, 0.3 → 0, 0.6 → 0.75, 1 → 1, 2 → 0.85, 4 → 0.70, 10 → 0.50,
100 → 0, interpolated linearly in δ/δp up to the peak and linearly in log10(δ/δp) beyond it
(Barton's post-peak curves are drawn on a log axis). The mobilised friction angle is
φ_mob = φr + (JRC_mob/JRCn) i, so below 0.3 δp it is φr (δ/δp)/0.3 (friction being mobilised,
independent of σn), it reaches φr + i at δp and softens to φr by 100 δp. Mobilised dilation
angle (Barton et al. 1985): d_mob = (1/M) JRC_mob log10(JCSn/σn) = (JRC_mob/JRCn) i / M for
δ/δp ≥ 0.3 (zero below: Barton's model dilates only once JRC_mob > 0), M the damage
coefficient (default 2, the Barton–Choubey peak-dilation rule; M = 1 at low stress).

Normal closure (Bandis, Lumsden & Barton 1983), compression positive, no tensile strength:

    σn = Kni ΔV / (1 − ΔV/Vm),   kn = dσn/dΔV = Kni / (1 − ΔV/Vm)²,   ΔV = un + u_dil

with un the overlap and u_dil the accumulated dilation (as in the Coulomb law: at fixed walls,
dilation compresses the joint). The hyperbola's tangent grows without bound as ΔV → Vm; it is
followed up to the closure ΔV* = Vm (1 − √(Kni/kn_max)) where kn reaches ``kn_max`` (default
100 Kni, ΔV* = 0.9 Vm) and continued linearly with kn_max beyond, so kn_max is the largest
normal stiffness the law produces — column 0 of the packed row, used by the Δt bound.

Shear: elastic stiffness ks (column 1; the law never produces a larger shear tangent). Barton's
curve τ_B(δ) = σn tan φ_mob(δ) is used as a yield curve in the *mobilisation displacement*
m = κ + |τ|/ks, where κ is the accumulated plastic shear path (both directions). Trial
τ* = τ + ks Δus; elastic if |τ*| ≤ τ_B(κ + |τ*|/ks), otherwise τ = sign(τ*) τ_B(m*) with
m* = κ + |τ*|/ks and κ ← m* − |τ|/ks. Under monotonic loading m is the shear displacement, so
the response *is* Barton's curve (exactly, no iteration) when ks exceeds the curve's steepest
pre-peak slope; with a softer ks the elastic line cuts the toe of the curve and joins it before
the peak. Unloading is elastic with ks.

Shear reversal (after Barton, Bandis & Bakhtar 1985, cyclic shear; Olsson & Barton 2001): the
roughness damage is cumulative — m keeps growing with the plastic path, so the post-peak
softening carries over to every later stroke and reversed strokes do not recover the peak.
Moving back towards the position where the joint was mated (us → 0) the walls ride down the
asperities: φ_mob = max(0, φr − (JRC_mob/JRCn) i) and the joint closes (negative dilation at
d_mob, u_dil ≥ 0); past that position, riding up the other side, φr + (JRC_mob/JRCn) i and
opening again. The pre-peak toe (δ/δp < 0.3) is direction-independent. Contacts that form after
the start (collisions, re-closing of an open contact elsewhere) are unmated: their roughness is
taken as fully mobilised (m = 100 δp: φr, no dilation), in line with the Coulomb law's
"born failed" convention. The failed flag marks contacts past the peak (m ≥ δp).

Hydraulic aperture (Barton, Bandis & Bakhtar 1985): mechanical aperture E = E0 − un (the
walls' separation: E0 − ΔV + u_dil), and the conducting aperture

    e = E² / JRC0^2.5     (e, E in µm; valid for E ≥ e, so e = min(E, E²/JRC0^2.5))

written by the paper as e = JRC0^2.5/(E/e)². It uses the laboratory JRC0 as in the paper (the
shear-dependent modification of Olsson & Barton 2001 is not implemented). E0 is the
``aperture`` key (default Vm).

Energy: the shear spring stores τ²/(2 ks), the normal spring W_n(ΔV) = ∫σn dΔV =
Kni Vm² (−x − ln(1 − x)), x = ΔV/Vm (plus the linear continuation past ΔV*). Dissipation per
unit length returned by the update: ½ (τ_old + τ_new) Δus − Δ(τ²/2ks) − σn Δu_dil — the work
of the shear increment minus what the springs stored, the last term being the work dilation
does against the normal stress, stored in the normal spring (exact at constant normal load, as
in the Coulomb law; at fixed walls the stored energy is larger by ≈ ½ kn Δu_dil² per step, a
second-order residual of the energy ledger). A joint that opens releases its shear spring.

References
----------
Barton, N. (1973). Review of a new shear-strength criterion for rock joints. Eng. Geol. 7,
287–332. Barton, N. & Choubey, V. (1977). The shear strength of rock joints in theory and
practice. Rock Mech. 10, 1–54. Barton, N. (1982). Modelling rock joint behaviour from in situ
block tests: implications for nuclear waste repository design. ONWI-308, Columbus OH.
Barton, N. & Bandis, S. (1982). Effects of block size on the shear behaviour of jointed rock.
23rd US Symp. Rock Mech., Berkeley, 739–760. Bandis, S.C., Lumsden, A.C. & Barton, N.R. (1983).
Fundamentals of rock joint deformation. IJRMMS 20(6), 249–268. Barton, N., Bandis, S. &
Bakhtar, K. (1985). Strength, deformation and conductivity coupling of rock joints. IJRMMS
22(3), 121–140. Olsson, R. & Barton, N. (2001). An improved model for hydromechanical coupling
during shearing of rock joints. IJRMMS 38, 317–329. Itasca, UDEC manual, "Barton–Bandis joint
model" (the DEM implementation this law follows in spirit).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from rockdem.core.errors import SceneError
from rockdem.core.layout import CF_FAILED, CF_STATE, CH_LAW, CH_SN, CH_TS, CH_US
from rockdem.laws.base import PARAM_WIDTH, STIFFNESS_CAP, JointLaw, Param
from rockdem.laws.shear import (
    ZERO_SHEAR,
    add_shear_displacement,
    along_trial,
    clear_shear,
    commit_return,
    commit_trial,
    shear_is_zero,
    shear_norm,
    shear_norm_sq,
    shear_work,
    spring_energy,
    trial_norm,
)

LAW_ID = 2

# Column layout of a packed parameter row.
(
    KN_MAX,
    KS,
    JRCN,
    JCSN,
    PHI_R,
    DELTA_P,
    KNI,
    VM,
    EPS_STAR,
    SIG_STAR,
    W_STAR,
    INV_M,
    CAP,
    E0,
    JRC0,
    LN,
) = range(16)

# Law state columns (from CH_LAW).
S_DIL = CH_LAW  # accumulated dilation u_dil (m)
S_KAPPA = CH_LAW + 1  # accumulated plastic shear path κ (m)

STATE_OPEN = 0
STATE_STICK = 1
STATE_SLIP = 2

#: Mobilisation (in δp) given to an unmated contact (born after the start): JRC_mob = 0.
UNMATED = 100.0
#: Default kn_max / Kni: the hyperbola is followed up to ΔV = 0.9 Vm.
DEFAULT_KMAX_RATIO = 100.0

_LOG2 = math.log10(2.0)

PARAMS = (
    Param("jrc", "-", "joint roughness coefficient JRC0 at the sample length", None, 0.0, 20.0),
    Param("jcs", "Pa", "joint wall compressive strength JCS0", None, 0.0, exclusive_minimum=True),
    Param("residual_friction", "deg", "residual friction angle φr", None, 0.0, 89.0),
    Param(
        "sample_length",
        "m",
        "laboratory sample length L0 of JRC0 and JCS0",
        0.1,
        0.0,
        exclusive_minimum=True,
    ),
    Param(
        "block_length",
        "m",
        "in-situ joint length Ln (default L0: no scale correction)",
        None,
        0.0,
        exclusive_minimum=True,
        optional=True,
    ),
    Param("kni", "Pa/m", "initial normal stiffness Kni", None, 0.0, exclusive_minimum=True),
    Param("vm", "m", "maximum closure Vm", None, 0.0, exclusive_minimum=True),
    Param(
        "kn_max",
        "Pa/m",
        "largest normal tangent stiffness (default 100 Kni: hyperbola up to 0.9 Vm)",
        None,
        0.0,
        maximum=STIFFNESS_CAP,
        exclusive_minimum=True,
        optional=True,
    ),
    Param("ks", "Pa/m", "elastic shear stiffness", None, 0.0, exclusive_minimum=True),
    Param(
        "damage",
        "-",
        "damage coefficient M of the mobilised dilation",
        2.0,
        0.0,
        20.0,
        exclusive_minimum=True,
    ),
    Param(
        "max_friction",
        "deg",
        "cap of the bracket φr + JRCn log10(JCSn/σn)",
        70.0,
        0.0,
        89.0,
    ),
    Param(
        "aperture",
        "m",
        "initial mechanical aperture E0 for the hydraulic aperture (default Vm)",
        None,
        0.0,
        exclusive_minimum=True,
        optional=True,
    ),
)


def _check(v: dict, where: str) -> None:
    kni = v["kni"]
    if v["kn_max"] is not None and v["kn_max"] <= kni:
        raise SceneError(
            f"key 'kn_max' = {v['kn_max']:g} Pa/m must be above 'kni' = {kni:g} Pa/m "
            "(it caps the hyperbola's tangent, which starts at Kni)",
            where,
        )
    if v["max_friction"] < v["residual_friction"]:
        raise SceneError(
            f"key 'max_friction' = {v['max_friction']:g} deg is below 'residual_friction' = "
            f"{v['residual_friction']:g} deg",
            where,
        )
    if v["aperture"] is not None and v["aperture"] < v["vm"]:
        raise SceneError(
            f"key 'aperture' = {v['aperture']:g} m is below the maximum closure 'vm' = "
            f"{v['vm']:g} m: a joint cannot close by more than its aperture",
            where,
        )


def scale_corrected(jrc0: float, jcs0: float, l0: float, ln: float) -> tuple[float, float]:
    """(JRCn, JCSn) of Barton & Bandis (1982)."""
    ratio = ln / l0
    return jrc0 * ratio ** (-0.02 * jrc0), jcs0 * ratio ** (-0.03 * jrc0)


def peak_displacement(jrcn: float, ln: float) -> float:
    """δp = (Ln/500) (JRCn/Ln)^0.33 (m), Barton & Bandis (1982)."""
    return (ln / 500.0) * (jrcn / ln) ** 0.33 if jrcn > 0.0 else 0.0


def peak_strength(sigma_n, jrcn, jcsn, phi_r_deg, cap_deg=70.0):
    """Barton's peak shear strength τp (Pa) at σn (Pa), bracket capped at ``cap_deg``."""
    sigma_n = np.asarray(sigma_n, dtype=float)
    with np.errstate(divide="ignore"):
        i = np.where(sigma_n < jcsn, jrcn * np.log10(jcsn / np.maximum(sigma_n, 1e-300)), 0.0)
    angle = np.minimum(phi_r_deg + i, max(cap_deg, phi_r_deg))
    return sigma_n * np.tan(np.radians(angle))


def _pack(v: dict[str, float]) -> np.ndarray:
    l0 = v["sample_length"]
    ln = l0 if v["block_length"] is None else v["block_length"]
    jrcn, jcsn = scale_corrected(v["jrc"], v["jcs"], l0, ln)
    kni, vm = v["kni"], v["vm"]
    kmax = DEFAULT_KMAX_RATIO * kni if v["kn_max"] is None else v["kn_max"]
    x_star = 1.0 - math.sqrt(kni / kmax)
    row = np.zeros(PARAM_WIDTH)
    row[KN_MAX] = kmax
    row[KS] = v["ks"]
    row[JRCN] = jrcn
    row[JCSN] = jcsn
    row[PHI_R] = math.radians(v["residual_friction"])
    row[DELTA_P] = peak_displacement(jrcn, ln)
    row[KNI] = kni
    row[VM] = vm
    row[EPS_STAR] = x_star * vm
    row[SIG_STAR] = kni * x_star * vm / (1.0 - x_star)
    row[W_STAR] = kni * vm * vm * (-x_star - math.log1p(-x_star))
    row[INV_M] = 1.0 / v["damage"]
    row[CAP] = math.radians(v["max_friction"])
    row[E0] = vm if v["aperture"] is None else v["aperture"]
    row[JRC0] = v["jrc"]
    row[LN] = ln
    return row


BARTON_BANDIS = JointLaw(
    name="barton-bandis",
    law_id=LAW_ID,
    params=PARAMS,
    provides=frozenset({"traction", "tangent"}),
    aliases=("barton-cundall",),
    reference=(
        "Barton & Choubey 1977; Barton & Bandis 1982; Bandis, Lumsden & Barton 1983; "
        "Barton, Bandis & Bakhtar 1985"
    ),
    pack_fn=_pack,
    check_fn=_check,
)


# --------------------------------------------------------------------------- normal closure
@njit(cache=True)
def normal_stress(prm, eps):
    """Bandis hyperbola σn(ΔV) (Pa), linear with kn_max beyond ΔV*; 0 for ΔV ≤ 0."""
    if eps <= 0.0:
        return 0.0
    if eps >= prm[EPS_STAR]:
        return prm[SIG_STAR] + prm[KN_MAX] * (eps - prm[EPS_STAR])
    return prm[KNI] * eps / (1.0 - eps / prm[VM])


@njit(cache=True)
def normal_tangent(prm, eps):
    """dσn/dΔV (Pa/m): Kni/(1 − ΔV/Vm)², kn_max beyond ΔV*, Kni for an open joint."""
    if eps <= 0.0:
        return prm[KNI]
    if eps >= prm[EPS_STAR]:
        return prm[KN_MAX]
    q = 1.0 - eps / prm[VM]
    return prm[KNI] / (q * q)


@njit(cache=True)
def closure(prm, sigma):
    """ΔV(σn) (m), the inverse of :func:`normal_stress`: σn Vm / (Kni Vm + σn) below σ*."""
    if sigma <= 0.0:
        return 0.0
    if sigma >= prm[SIG_STAR]:
        return prm[EPS_STAR] + (sigma - prm[SIG_STAR]) / prm[KN_MAX]
    return sigma * prm[VM] / (prm[KNI] * prm[VM] + sigma)


@njit(cache=True)
def normal_energy(prm, eps):
    """W_n(ΔV) = ∫σn dΔV (J/m²): Kni Vm² (−x − ln(1 − x)), x = ΔV/Vm (series for small x)."""
    if eps <= 0.0:
        return 0.0
    if eps >= prm[EPS_STAR]:
        d = eps - prm[EPS_STAR]
        return prm[W_STAR] + prm[SIG_STAR] * d + 0.5 * prm[KN_MAX] * d * d
    x = eps / prm[VM]
    if x < 1e-3:
        w = x * x * (0.5 + x * (1.0 / 3.0 + x * (0.25 + x * (0.2 + x / 6.0))))
    else:
        w = -x - math.log1p(-x)
    return prm[KNI] * prm[VM] * prm[VM] * w


# --------------------------------------------------------------------------- mobilisation
@njit(cache=True)
def jrc_ratio(x):
    """JRC_mob/JRCn at δ/δp = x ≥ 0.3 (Barton 1982 table; linear to the peak, log after)."""
    if x <= 0.6:
        return 0.75 * (x - 0.3) / 0.3
    if x <= 1.0:
        return 0.75 + 0.25 * (x - 0.6) / 0.4
    if x >= 100.0:
        return 0.0
    lx = math.log10(x)
    if lx <= _LOG2:
        return 1.0 - 0.15 * lx / _LOG2
    if lx <= 2.0 * _LOG2:
        return 0.85 - 0.15 * (lx - _LOG2) / _LOG2
    if lx <= 1.0:
        return 0.70 - 0.20 * (lx - 2.0 * _LOG2) / (1.0 - 2.0 * _LOG2)
    return 0.5 - 0.5 * (lx - 1.0)


@njit(cache=True)
def roughness_angle(prm, sigma):
    """i = JRCn log10(JCSn/σn) (rad), ≥ 0 (0 for σn ≥ JCSn), φr + i capped at φ_cap."""
    lim = prm[CAP] - prm[PHI_R]
    if sigma >= prm[JCSN]:
        return 0.0
    if sigma <= 0.0:
        return lim
    i = prm[JRCN] * math.log10(prm[JCSN] / sigma) * (math.pi / 180.0)
    return i if i < lim else lim


@njit(cache=True)
def mobilised(prm, sigma, m, away):
    """Mobilised friction and dilation angles (rad) at mobilisation displacement ``m`` (m).

    ``away``: the shear moves away from the mated position (riding up the asperities);
    otherwise back towards it (riding down: lower friction, closing).
    """
    phi_r = prm[PHI_R]
    dp = prm[DELTA_P]
    if dp > 0.0:
        x = m / dp
    else:
        x = 1e300  # JRC = 0: no toe, no roughness
    if x < 0.3:
        return phi_r * x / 0.3, 0.0
    ri = jrc_ratio(x) * roughness_angle(prm, sigma)
    if away:
        return phi_r + ri, ri * prm[INV_M]
    ang = phi_r - ri
    if ang < 0.0:
        ang = 0.0
    return ang, -ri * prm[INV_M]


# --------------------------------------------------------------------------- update
@njit(cache=True, inline="always")
def barton_bandis_update(prm, chist, cflag, c, overlap, dus):
    """Update the tractions of contact ``c`` for one step (see the module docstring).

    Same arguments as :func:`rockdem.laws.coulomb.coulomb_update` (``dus``: the shear increment,
    1 (2D) or 2 (3D) components, m); law state: S_DIL (u_dil, m), S_KAPPA (plastic shear path κ, m).
    The mobilisation runs on the trial's magnitude, the return to Barton's curve is radial,
    and "riding up" the asperities means shearing away from the mated position (us · τ* ≥ 0).
    Returns the energy dissipated per unit contact length (J/m²).
    """
    ks = prm[KS]
    u_dil = chist[c, S_DIL]
    kappa = chist[c, S_KAPPA]
    if (
        cflag[c, CF_FAILED] != 0
        and kappa == 0.0
        and u_dil == 0.0
        and shear_is_zero(chist, c, CH_TS)
        and shear_is_zero(chist, c, CH_US)
    ):
        kappa = UNMATED * prm[DELTA_P]  # born failed: an unmated contact
        chist[c, S_KAPPA] = kappa
    eps = overlap + u_dil
    add_shear_displacement(chist, c, dus)
    if eps <= 0.0:
        released = shear_work(chist, c, dus) + spring_energy(chist, c, ks)
        chist[c, CH_SN] = 0.0
        clear_shear(chist, c)
        cflag[c, CF_STATE] = STATE_OPEN
        return released
    sigma = normal_stress(prm, eps)
    chist[c, CH_SN] = sigma
    a = trial_norm(chist, c, ks, dus)
    m_tr = kappa + a / ks
    away = along_trial(chist, c, CH_US, ks, dus, a) >= 0.0
    ang, dil = mobilised(prm, sigma, m_tr, away)
    tau_lim = sigma * math.tan(ang)
    if a <= tau_lim:
        commit_trial(chist, c, ks, dus)
        cflag[c, CF_STATE] = STATE_STICK
        return 0.0
    t_old = along_trial(chist, c, CH_TS, ks, dus, a)  # old traction along the trial's direction
    old_sq = shear_norm_sq(chist, c, CH_TS)
    work, new_sq = commit_return(chist, c, ks, dus, a, tau_lim)
    chist[c, S_KAPPA] = m_tr - tau_lim / ks
    if m_tr >= prm[DELTA_P]:
        cflag[c, CF_FAILED] = 1
    dissipated = work - (new_sq - old_sq) / (2.0 * ks)
    if dil != 0.0:
        if t_old < 0.0:
            t_old = 0.0
        dm = m_tr - (kappa + t_old / ks)
        u_new = u_dil + math.tan(dil) * dm
        if u_new < 0.0:
            u_new = 0.0
        if u_new != u_dil:
            # Work of dilation against the normal stress, stored in the normal spring (σn Δu:
            # exact at constant normal load, as the Coulomb law counts it).
            dissipated -= sigma * (u_new - u_dil)
            chist[c, S_DIL] = u_new
    cflag[c, CF_STATE] = STATE_SLIP
    return dissipated


@njit(cache=True, inline="always")
def barton_bandis_energy(prm, sn, ts):
    """Elastic energy per unit length (J/m²): W_n(ΔV(σn)) + τ²/(2 ks)."""
    return normal_energy(prm, closure(prm, sn)) + 0.5 * ts * ts / prm[KS]


@njit(cache=True)
def barton_bandis_tangent(prm, chist, cflag, c, overlap):
    """(kn_t, ks, τ_limit): Bandis tangent at the current closure, the elastic shear stiffness,
    and Barton's strength σn tan φ_mob at the current mobilisation m = κ + |τ|/ks for shear
    continuing in the direction of the current shear stress."""
    eps = overlap + chist[c, S_DIL]
    sigma = normal_stress(prm, eps)
    a = shear_norm(chist, c, CH_TS)
    m = chist[c, S_KAPPA] + a / prm[KS]
    away = along_trial(chist, c, CH_US, 0.0, ZERO_SHEAR, a) >= 0.0
    ang, _ = mobilised(prm, sigma, m, away)
    return normal_tangent(prm, eps), prm[KS], sigma * math.tan(ang)


@njit(cache=True)
def barton_bandis_aperture(prm, chist, c, overlap):
    """(E, e) (m): mechanical aperture E = max(0, E0 − un) and Barton's hydraulic aperture
    e = min(E, E²/JRC0^2.5) with E, e in µm (e = E for JRC0 = 0)."""
    big_e = prm[E0] - overlap
    if big_e < 0.0:
        big_e = 0.0
    jrc = prm[JRC0]
    if jrc <= 0.0:
        return big_e, big_e
    e_um = (big_e * 1e6) ** 2 / jrc**2.5
    e = e_um * 1e-6
    return big_e, e if e < big_e else big_e
