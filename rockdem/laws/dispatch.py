"""The one compiled switch from a contact's law id to its evaluator.

Adding a law means adding its file, its registry line (:mod:`rockdem.laws`) and one branch in
each function here that the law provides: numba compiles calls statically, so the switch from a
runtime law id to a law's function has to be written out (a table of first-class functions
would make every call indirect and stop the inlining into the contact loop). A scene that uses
only Coulomb takes the first branch every time, so laws it does not use cost nothing but a
predictable comparison. ``update_traction`` is inlined into the contact loop (numba
``inline="always"``) with every law's update behind the Coulomb branch; the nonlinear laws'
elastic energy is one out-of-line call behind the Coulomb branch of ``elastic_energy_density``
(benchmarks/law_cost.py measures what these cost a Coulomb-only scene).

Entry points (all ``@njit``, callable from any solver kernel; none allocates or raises):

``update_traction(law_id, prm, chist, cflag, c, overlap, dus, dt, length) -> dissipated``
    Explicit update of contact ``c``'s tractions and law state for one step (the DEM traction
    update; an implicit solver calls it once a step has converged to commit the state — on a
    copy of the row while iterating, since it updates the row in place). ``dus`` is the shear
    displacement increment, a vector in the contact plane: a float in 2D, a tuple of two floats
    in 3D (m); the shear traction and displacement are the shear-component blocks CH_TS and
    CH_US of the row (:mod:`rockdem.laws.shear`).
``elastic_energy_density(law_id, prm, sn, ts) -> J/m²``
    Energy stored in the contact springs at normal stress ``sn`` and shear stress magnitude
    ``ts`` = |τ| (only τ² enters: a signed component in 2D gives the same).
``tangent_stiffness(law_id, prm, chist, cflag, c, overlap) -> (kn_t, ks_t, tau_limit)``
    What an implicit solver (DDA) assembles for contact ``c`` at the trial ``overlap`` (m),
    without changing any state:

    * ``kn_t`` (Pa/m): tangent normal stiffness dσn/dun at that overlap (for an open contact of
      a law without tension, the stiffness it would have on closing: Kni for Barton–Bandis, kn
      for the linear laws; the continuously yielding law with en > 0 has kn = 0 at σn = 0 — use
      the secant σn/un of the predicted overlap there);
    * ``ks_t`` (Pa/m): shear stiffness of a locked contact (no slip) for shear continuing in the
      direction of the current shear stress (isotropic in the contact plane) — the elastic ks
      for every law except the continuously yielding one, whose tangent F ks already includes
      its gradual yielding;
    * ``tau_limit`` (Pa, ≥ 0): the shear stress at which the contact slides at that overlap
      and the current state — Coulomb/bilinear: the active envelope; Barton–Bandis: σn tan φ_mob
      at the current mobilisation (it hardens/softens with slip, so it is a strength for this
      step only); continuously yielding: the bounding strength |τm|; rate-state: σn |μ| at the
      last slip rate (V0 before any slip).

    Multiply by the contact length for forces (N/m) and stiffnesses (N/m per m).
``dilation_opening(law_id, chist, c) -> m``
    The contact's accumulated dilation u_dil (m, ≥ 0): the gap up to which a dilated joint is
    still closed (its normal stress is a function of overlap + u_dil). 0 for laws without
    dilation (rate-state).
``may_dilate(law_id, prm) -> bool``
    Whether contacts of a joint can accumulate dilation (the narrow phase keeps those).
``hydraulic_aperture(law_id, prm, chist, c, overlap) -> (E, e)``
    Mechanical and hydraulic aperture (m) of laws that define them (Barton–Bandis); NaN, NaN
    for the others.
"""

from __future__ import annotations

import math

from numba import njit

from rockdem.core.layout import CF_FAILED, CH_LAW
from rockdem.laws.barton_bandis import LAW_ID as BARTON_BANDIS_ID
from rockdem.laws.barton_bandis import (
    barton_bandis_aperture,
    barton_bandis_energy,
    barton_bandis_tangent,
    barton_bandis_update,
)
from rockdem.laws.bilinear_coulomb import LAW_ID as BILINEAR_ID
from rockdem.laws.bilinear_coulomb import TENSION as BILINEAR_TENSION
from rockdem.laws.bilinear_coulomb import TENSION_R as BILINEAR_TENSION_R
from rockdem.laws.bilinear_coulomb import bilinear_tangent, bilinear_update
from rockdem.laws.continuously_yielding import LAW_ID as CY_ID
from rockdem.laws.continuously_yielding import cy_energy, cy_tangent, cy_update
from rockdem.laws.coulomb import (
    COHESION,
    COHESION_R,
    KN,
    KS,
    TAN_PHI,
    TAN_PHI_R,
    TAN_PSI,
    coulomb_update,
    strength,
)
from rockdem.laws.coulomb import LAW_ID as COULOMB_ID
from rockdem.laws.rate_state import LAW_ID as RATE_STATE_ID
from rockdem.laws.rate_state import rate_state_tangent, rate_state_update


@njit(cache=True, inline="always")
def update_traction(law_id, prm, chist, cflag, c, overlap, dus, dt, length):
    """Advance the tractions of contact ``c`` by one step; return the energy dissipated per unit
    contact length (J/m²). Returns NaN for an unknown law id (caught by the solver).

    Parameters
    ----------
    law_id : int
    prm : (PARAM_WIDTH,) float64
    chist : (C, N_CHIST) float64 ; cflag : (C, N_CFLAG) int8
        Contact history and flags, row ``c`` updated in place.
    overlap : float
        Normal overlap −gap (m).
    dus : float (2D) or tuple of 2 floats (3D), m
        Shear displacement increment (m) over the step, in the contact plane.
    dt : float
        Step (s): rate-dependent laws use the slip rate dus / dt.
    length : float
        Contact length (m) this step.
    """
    if law_id == COULOMB_ID:
        return coulomb_update(prm, chist, cflag, c, overlap, dus)
    return _other_update(law_id, prm, chist, cflag, c, overlap, dus, dt, length)


@njit(cache=True, inline="always")
def _other_update(law_id, prm, chist, cflag, c, overlap, dus, dt, length):
    """The laws other than Coulomb, behind the Coulomb branch (inlined too: measured, an
    out-of-line call here costs the other laws ~40 ns per contact and saves Coulomb nothing)."""
    if law_id == BILINEAR_ID:
        return bilinear_update(prm, chist, cflag, c, overlap, dus)
    if law_id == BARTON_BANDIS_ID:
        return barton_bandis_update(prm, chist, cflag, c, overlap, dus)
    if law_id == CY_ID:
        return cy_update(prm, chist, cflag, c, overlap, dus)
    if law_id == RATE_STATE_ID:
        return rate_state_update(prm, chist, cflag, c, overlap, dus, dt)
    return math_nan()


@njit(cache=True)
def math_nan():
    return float("nan")


@njit(cache=True, inline="always")
def elastic_energy_density(law_id, prm, sn, ts):
    """Elastic energy stored per unit contact length (J/m²).

    σn²/(2 kn) + τ²/(2 ks) for the linear laws (Coulomb, bilinear, rate-state); the integral of
    the nonlinear normal law plus τ²/(2 ks(σn)) for Barton–Bandis and continuously yielding.
    """
    if law_id == COULOMB_ID:
        return 0.5 * sn * sn / prm[KN] + 0.5 * ts * ts / prm[KS]
    return _other_energy(law_id, prm, sn, ts)


@njit(cache=True)
def _other_energy(law_id, prm, sn, ts):
    if law_id == BARTON_BANDIS_ID:
        return barton_bandis_energy(prm, sn, ts)
    if law_id == CY_ID:
        return cy_energy(prm, sn, ts)
    return 0.5 * sn * sn / prm[KN] + 0.5 * ts * ts / prm[KS]


@njit(cache=True)
def _coulomb_tangent(prm, chist, cflag, c, overlap):
    sigma = prm[KN] * (overlap + chist[c, CH_LAW])
    if cflag[c, CF_FAILED]:
        tmax = prm[COHESION_R] + sigma * prm[TAN_PHI_R]
    else:
        tmax = prm[COHESION] + sigma * prm[TAN_PHI]
    if tmax < 0.0:
        tmax = 0.0
    return prm[KN], prm[KS], tmax


@njit(cache=True)
def tangent_stiffness(law_id, prm, chist, cflag, c, overlap):
    """(kn_t, ks_t, tau_limit) of contact ``c`` at ``overlap`` (m) for an implicit solver; see
    the module docstring. Reads the state, changes nothing. NaNs for an unknown law id."""
    if law_id == COULOMB_ID:
        return _coulomb_tangent(prm, chist, cflag, c, overlap)
    if law_id == BILINEAR_ID:
        return bilinear_tangent(prm, chist, cflag, c, overlap)
    if law_id == BARTON_BANDIS_ID:
        return barton_bandis_tangent(prm, chist, cflag, c, overlap)
    if law_id == CY_ID:
        return cy_tangent(prm, chist, cflag, c, overlap)
    if law_id == RATE_STATE_ID:
        return rate_state_tangent(prm, chist, cflag, c, overlap)
    nan = math_nan()
    return nan, nan, nan


@njit(cache=True, inline="always")
def dilation_opening(law_id, chist, c):
    """Accumulated dilation u_dil (m) of contact ``c``: every law with dilation keeps it in
    column CH_LAW (Coulomb, bilinear, Barton–Bandis, continuously yielding); 0 otherwise."""
    if law_id == RATE_STATE_ID:
        return 0.0
    u = chist[c, CH_LAW]
    return u if u > 0.0 else 0.0


@njit(cache=True, inline="always")
def may_dilate(law_id, prm):
    """True when contacts of this joint can accumulate dilation: every law with a dilation
    state except a Coulomb joint with ψ = 0 (rate-state has none)."""
    if law_id == COULOMB_ID:
        return prm[TAN_PSI] > 0.0
    return law_id != RATE_STATE_ID


@njit(cache=True, inline="always")
def face_mode(law_id, prm, failed):
    """How the two end contacts of a face of this law share its spring bed
    (:mod:`rockdem.contact.face`): 0 lumped (a nonlinear normal law: Barton–Bandis,
    continuously yielding), 1 linear bed without tension, 2 linear bed with tension (a Coulomb
    or bilinear joint with tensile strength T > 0 at the contact's peak/residual state)."""
    if law_id == COULOMB_ID:
        return 2 if strength(prm, failed)[2] > 0.0 else 1
    if law_id == BILINEAR_ID:
        return 2 if prm[BILINEAR_TENSION_R if failed else BILINEAR_TENSION] > 0.0 else 1
    if law_id == RATE_STATE_ID:
        return 1
    return 0


@njit(cache=True)
def hydraulic_aperture(law_id, prm, chist, c, overlap):
    """(E, e): mechanical and hydraulic aperture (m) at ``overlap``; NaN for laws without."""
    if law_id == BARTON_BANDIS_ID:
        return barton_bandis_aperture(prm, chist, c, overlap)
    nan = math.nan
    return nan, nan
