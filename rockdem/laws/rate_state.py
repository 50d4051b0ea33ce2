"""Rate-and-state friction (Dieterich–Ruina), one or two state variables, aging or slip law.

Friction coefficient at slip rate V and states θ (s), θ2 (s):

    μ = μ0 + a ln(V/V0) + b ln(V0 θ/Dc) [+ b2 ln(V0 θ2/Dc2)]

regularised at vanishing slip rate as in Rice & Ben-Zion (1996) and Lapusta et al. (2000):

    μ = a asinh[ V/(2 V0) exp(Ψ/a) ],   Ψ = μ0 + b ln(V0 θ/Dc) + b2 ln(V0 θ2/Dc2)

which equals the logarithmic form to a relative e^(−2Ψ/a) (≈ 1e-50 for Ψ/a = 60) at ordinary
slip rates, is odd in V (sliding backwards resists backwards) and goes to zero linearly as
V → 0 instead of to −∞. State evolution, for each state variable (θ, Dc) and (θ2, Dc2):

    aging (Dieterich 1979; Ruina 1983):  dθ/dt = 1 − |V| θ/Dc
    slip (Ruina 1983):                    dθ/dt = −(|V| θ/Dc) ln(|V| θ/Dc)

Steady state θss = Dc/|V| for both, so μss = μ0 + (a − b − b2) ln(V/V0): velocity weakening
when a < b + b2. A one-degree-of-freedom spring-slider of stiffness k under σn is unstable
(stick-slip) for k < kc = σn (b − a)/Dc (Ruina 1983; Rice & Ruina 1983; one state variable).

Contact update (compression positive, no tension, no cohesion, no dilation): σn = kn un with
un the overlap; an elastic shear spring ks in series with the frictional slip, so with the
trial stress τ* = τ + ks Δus the new stress and the slip rate V = Δu_slip/Δt satisfy

    τ = τ* − ks V Δt = σn μ(V, θ)

solved for τ with the state θ of the start of the step (semi-implicit: exact in the rate,
explicit in the state; the solve is a safeguarded Newton iteration on the unique root of a
monotone function, written in logarithms so that neither e^(Ψ/a) nor sinh overflows). The
state is then advanced over Δt at that constant V with the exact solution of its evolution law
(θ ← Dc/V + (θ − Dc/V) e^(−VΔt/Dc) for aging; ln(Vθ/Dc) ← ln(Vθ/Dc) e^(−VΔt/Dc) for slip),
so θ stays positive and a hold (V → 0) heals as θ + Δt (aging) or not at all (slip).

New contacts start at θ = ``theta0`` (default Dc/V0: steady state at V0, μ = μ0 there).
Dissipated energy per unit length: ½ (τ_old + τ_new) Δus − Δ(τ²/2 ks), the work of the
increment minus the change of the shear spring's energy (= τ̄ V Δt, the frictional work).

Law state: S_THETA (θ, s), S_THETA2 (θ2, s), S_V (slip rate V of the last step, m/s).

References
----------
Dieterich, J.H. (1979). Modeling of rock friction 1. Experimental results and constitutive
equations. JGR 84(B5), 2161–2168. Ruina, A. (1983). Slip instability and state variable
friction laws. JGR 88(B12), 10359–10370. Rice, J.R. & Ruina, A.L. (1983). Stability of steady
frictional slipping. J. Appl. Mech. 50, 343–349. Gu, J.-C., Rice, J.R., Ruina, A.L. & Tse, S.T.
(1984). Slip motion and stability of a single degree of freedom elastic system with rate and
state dependent friction. JMPS 32(3), 167–196. Rice, J.R. & Ben-Zion, Y. (1996). Slip
complexity in earthquake fault models. PNAS 93, 3811–3818. Lapusta, N., Rice, J.R., Ben-Zion,
Y. & Zheng, G. (2000). Elastodynamic analysis for slow tectonic loading with spontaneous
rupture episodes on faults with rate- and state-dependent friction. JGR 105(B10), 23765–23789.
Marone, C. (1998). Laboratory-derived friction laws and their application to seismic
faulting. Annu. Rev. Earth Planet. Sci. 26, 643–696.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from rockdem.core.errors import SceneError
from rockdem.core.layout import CF_STATE, CH_LAW, CH_SN, CH_TS
from rockdem.laws.base import PARAM_WIDTH, JointLaw, Param
from rockdem.laws.shear import (
    add_shear_displacement,
    along_trial,
    clear_shear,
    commit_return,
    commit_trial,
    increment_norm,
    n_components,
    shear_component,
    shear_norm_sq,
    shear_work,
    spring_energy,
    trial_norm,
    unit,
)

LAW_ID = 4

# Column layout of a packed parameter row.
(KN, KS, MU0, A, B, DC, V0, B2, DC2, SLIP_LAW, THETA0, THETA2_0, LN_V0_DC, LN_V0_DC2) = range(14)

S_THETA = CH_LAW
S_THETA2 = CH_LAW + 1
S_V = CH_LAW + 2

STATE_OPEN = 0
STATE_STICK = 1
STATE_SLIP = 2

EVOLUTION = ("aging", "slip")

_LN2 = math.log(2.0)

PARAMS = (
    Param("kn", "Pa/m", "normal stiffness", None, 0.0, exclusive_minimum=True),
    Param(
        "ks",
        "Pa/m",
        "shear stiffness (elastic, in series with the slip)",
        None,
        0.0,
        exclusive_minimum=True,
    ),
    Param("mu0", "-", "friction coefficient μ0 at the reference slip rate V0", None, 0.0, 5.0),
    Param("a", "-", "direct-effect parameter a", None, 0.0, 1.0, exclusive_minimum=True),
    Param("b", "-", "evolution-effect parameter b", None, 0.0, 1.0),
    Param("dc", "m", "characteristic slip distance Dc", None, 0.0, exclusive_minimum=True),
    Param("v0", "m/s", "reference slip rate V0", 1e-6, 0.0, exclusive_minimum=True),
    Param("b2", "-", "second state variable's parameter b2 (0: one state variable)", 0.0, 0.0, 1.0),
    Param(
        "dc2",
        "m",
        "second state variable's slip distance Dc2 (required when b2 > 0)",
        None,
        0.0,
        exclusive_minimum=True,
        optional=True,
    ),
    Param(
        "evolution",
        "-",
        'state evolution law: "aging" (Dieterich) or "slip" (Ruina)',
        0.0,
        choices=EVOLUTION,
    ),
    Param(
        "theta0",
        "s",
        "initial state θ of new contacts (default Dc/V0)",
        None,
        0.0,
        exclusive_minimum=True,
        optional=True,
    ),
    Param(
        "theta2_0",
        "s",
        "initial second state θ2 (default Dc2/V0)",
        None,
        0.0,
        exclusive_minimum=True,
        optional=True,
    ),
)


def _check(v: dict, where: str) -> None:
    if v["b2"] > 0.0 and v["dc2"] is None:
        raise SceneError(
            "missing key 'dc2' (m) required by law 'rate-state' when 'b2' > 0 (two state "
            "variables)",
            where,
        )


def _pack(v: dict[str, float]) -> np.ndarray:
    row = np.zeros(PARAM_WIDTH)
    dc2 = v["dc"] if v["dc2"] is None else v["dc2"]
    row[KN], row[KS], row[MU0] = v["kn"], v["ks"], v["mu0"]
    row[A], row[B], row[DC], row[V0] = v["a"], v["b"], v["dc"], v["v0"]
    row[B2], row[DC2] = v["b2"], dc2
    row[SLIP_LAW] = v["evolution"]
    row[THETA0] = v["dc"] / v["v0"] if v["theta0"] is None else v["theta0"]
    row[THETA2_0] = dc2 / v["v0"] if v["theta2_0"] is None else v["theta2_0"]
    row[LN_V0_DC] = math.log(v["v0"] / v["dc"])
    row[LN_V0_DC2] = math.log(v["v0"] / dc2)
    return row


RATE_STATE = JointLaw(
    name="rate-state",
    law_id=LAW_ID,
    params=PARAMS,
    provides=frozenset({"traction", "tangent"}),
    aliases=("rate-and-state", "dieterich-ruina"),
    reference="Dieterich 1979; Ruina 1983; Rice & Ben-Zion 1996; Lapusta et al. 2000",
    pack_fn=_pack,
    check_fn=_check,
    refused_by={
        "dda": (
            "rate-and-state friction is a law of slip rate and time (μ depends on V = Δus/Δt "
            "and the state θ evolves over physical time), and its reason to exist is the "
            "stick-slip instability of k < kc = σn (b − a)/Dc; DDA's implicit step (Newmark "
            "β = ½, γ = 1) damps every mode with ζ ≈ ωΔt/4 and its quasi-static mode (k01 < 1) "
            "has no physical time, so DDA would suppress exactly that instability. Use "
            '[solver] method = "dem" for this joint'
        )
    },
)


@njit(cache=True)
def state_psi(prm, theta, theta2):
    """Ψ = μ0 + b ln(V0 θ/Dc) + b2 ln(V0 θ2/Dc2)."""
    psi = prm[MU0] + prm[B] * (math.log(theta) + prm[LN_V0_DC])
    if prm[B2] > 0.0:
        psi += prm[B2] * (math.log(theta2) + prm[LN_V0_DC2])
    return psi


@njit(cache=True)
def friction(prm, v, theta, theta2):
    """Regularised μ(V, θ, θ2) = a asinh(V/(2 V0) exp(Ψ/a)), evaluated without overflow."""
    a = prm[A]
    av = abs(v)
    if av == 0.0:
        return 0.0
    z = math.log(av / (2.0 * prm[V0])) + state_psi(prm, theta, theta2) / a
    # asinh(e^z) = z + ln(1 + sqrt(1 + e^-2z)) for large z
    if z > 20.0:
        mu = a * (z + math.log1p(math.sqrt(1.0 + math.exp(-2.0 * z))))
    else:
        mu = a * math.asinh(math.exp(z))
    return mu if v > 0.0 else -mu


@njit(cache=True)
def _ln_sinh(y):
    if y > 20.0:
        return y - _LN2 + math.log1p(-math.exp(-2.0 * y))
    return math.log(math.sinh(y))


@njit(cache=True)
def evolve(theta, v, dt, dc, slip_law):
    """State after Δt at constant |V| (exact solution of the aging or slip law)."""
    av = abs(v)
    x = av * dt / dc
    if slip_law:
        if av == 0.0 or x == 0.0:
            return theta
        return theta * math.exp(math.log(av * theta / dc) * math.expm1(-x))
    if x < 1e-12:
        return theta * (1.0 - x) + dt
    return theta * math.exp(-x) - (dc / av) * math.expm1(-x)


@njit(cache=True)
def solve_stress(x_tr, ln_k, y_guess):
    """Root y ∈ [0, x_tr] of x_tr − y − K sinh(y) = 0, K = e^ln_k (x_tr > 0).

    Newton on G(y) = ln K + ln sinh y − ln(x_tr − y) (increasing, one root, quadratic
    convergence), kept inside the bracket by bisection. Start: ``y_guess`` (the previous step's
    stress: 1–2 iterations in steady sliding) when it lies inside the bracket, else the upper
    bound asinh(x_tr/K) when it is below x_tr, else x_tr − K sinh(x_tr) (slow creep, where
    y = x_tr to round-off is returned at once).
    """
    q = math.log(x_tr) - ln_k
    if q > 20.0:
        ub = q + _LN2
    elif q > -700.0:
        ub = math.asinh(math.exp(q))
    else:
        return 0.0
    lo = 0.0
    if ub < x_tr:
        hi = ub
        y = ub
    else:
        hi = x_tr
        t = ln_k + _ln_sinh(x_tr)  # ln(K sinh x_tr) ≈ the creep deficit x_tr − y
        if t < math.log(x_tr) - 33.0:
            return x_tr  # deficit below ~20 ulp of x_tr: y = x_tr to round-off
        d = math.exp(t)
        y = x_tr - d if d < 0.5 * x_tr else 0.5 * x_tr
    # The guess must stay clear of x_tr: a few ulp below it, ln(x_tr − y) is round-off, the
    # Newton step g/g' (g' ~ 1/(x_tr − y)) is below the convergence test and the loop would
    # return the guess as the root. A 3D contact's guess τ·τ*/|τ*| rounds there when the
    # increment is zero (the 2D guess is then x_tr exactly and is refused by `< hi`).
    if 0.0 < y_guess < hi and hi - y_guess > 1e-12 * hi:
        y = y_guess
    if not y > 0.0:
        y = 0.5 * hi
    for _ in range(100):
        if y < x_tr:
            g = ln_k + _ln_sinh(y) - math.log(x_tr - y)
            gp = 1.0 / math.tanh(y) + 1.0 / (x_tr - y)
            y_new = y - g / gp
        else:
            g = math.inf
            y_new = -1.0
        if g > 0.0:
            hi = y
        else:
            lo = y
        if abs(y_new - y) <= 1e-14 * y:
            return y_new if lo <= y_new <= hi else y  # Newton step at round-off: converged
        if not (lo < y_new < hi):
            y_new = 0.5 * (lo + hi)
        if hi - lo <= 1e-15 * hi:
            return y_new
        y = y_new
    return y


@njit(cache=True, inline="always")
def rate_state_update(prm, chist, cflag, c, overlap, dus, dt):
    """Update the tractions of contact ``c`` for one step of Δt = ``dt`` (see the module
    docstring); ``dus`` is the shear increment (1 (2D) or 2 (3D) components, m). The slip rate
    solves
    the scalar problem on the trial's magnitude, the traction returns radially along the trial
    (S_V: the slip rate along it, signed by the trial's sign in 2D). Returns the energy
    dissipated per unit contact length (J/m²)."""
    ks = prm[KS]
    theta = chist[c, S_THETA]
    if theta <= 0.0:
        theta = prm[THETA0]
    theta2 = chist[c, S_THETA2]
    if theta2 <= 0.0:
        theta2 = prm[THETA2_0]
    sigma = prm[KN] * overlap
    add_shear_displacement(chist, c, dus)
    if sigma <= 0.0:
        released = shear_work(chist, c, dus) + spring_energy(chist, c, ks)
        chist[c, CH_SN] = 0.0
        clear_shear(chist, c)
        chist[c, S_THETA] = theta
        chist[c, S_THETA2] = theta2
        chist[c, S_V] = 0.0
        cflag[c, CF_STATE] = STATE_OPEN
        return released
    a_tr = trial_norm(chist, c, ks, dus)
    a = prm[A]
    sa = sigma * a
    x_tr = a_tr / sa
    v = 0.0
    old_sq = shear_norm_sq(chist, c, CH_TS)
    if x_tr > 0.0 and dt > 0.0:
        psi_a = state_psi(prm, theta, theta2) / a
        # K = ks Δt / (σn a C),  C = exp(Ψ/a) / (2 V0)
        ln_k = math.log(ks * dt * 2.0 * prm[V0] / sa) - psi_a
        s = 1.0
        if n_components(dus) == 1:
            s = unit(chist[c, CH_TS] + ks * shear_component(dus, 0), a_tr, 1)
        y = solve_stress(x_tr, ln_k, along_trial(chist, c, CH_TS, ks, dus, a_tr) / sa)
        work, new_sq = commit_return(chist, c, ks, dus, a_tr, sa * y)
        # V = 2 V0 sinh(y) e^(−Ψ/a), from the friction law itself (no cancellation)
        v = s * math.exp(math.log(2.0 * prm[V0]) + _ln_sinh(y) - psi_a) if y > 0.0 else 0.0
    else:
        work, new_sq = commit_trial(chist, c, ks, dus)
    slip_law = prm[SLIP_LAW] != 0.0
    chist[c, S_THETA] = evolve(theta, v, dt, prm[DC], slip_law)
    if prm[B2] > 0.0:
        chist[c, S_THETA2] = evolve(theta2, v, dt, prm[DC2], slip_law)
    else:
        chist[c, S_THETA2] = theta2
    chist[c, S_V] = v
    chist[c, CH_SN] = sigma
    slip = abs(v) * dt
    moved = increment_norm(dus)
    cflag[c, CF_STATE] = STATE_SLIP if slip > 0.0 and slip >= 0.5 * moved else STATE_STICK
    return work - (new_sq - old_sq) / (2.0 * ks)


@njit(cache=True)
def rate_state_tangent(prm, chist, cflag, c, overlap):
    """(kn, ks, τ_limit) with τ_limit = σn |μ(V, θ, θ2)| at the last slip rate (V0 before any
    slip): the frictional resistance of continued sliding at that rate. It is rate dependent,
    so an implicit solver must iterate the rate (or call :func:`rate_state_update`)."""
    sigma = prm[KN] * overlap
    if sigma <= 0.0:
        return prm[KN], prm[KS], 0.0
    theta = chist[c, S_THETA]
    if theta <= 0.0:
        theta = prm[THETA0]
    theta2 = chist[c, S_THETA2]
    if theta2 <= 0.0:
        theta2 = prm[THETA2_0]
    v = abs(chist[c, S_V])
    if v == 0.0:
        v = prm[V0]
    return prm[KN], prm[KS], sigma * friction(prm, v, theta, theta2)
