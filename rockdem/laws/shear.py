"""The shear vector of a contact, as every joint law reads and writes it.

The shear traction τ (Pa) and the accumulated shear displacement us (m) of contact ``c`` are
vectors of ``N_SHEAR = DIM - 1`` components in the contact plane (one in 2D), stored in place in
the history row: ``chist[c, CH_TS + i]`` and ``chist[c, CH_US + i]`` for ``i < N_SHEAR``
(:mod:`rockdem.core.layout`). The shear increment Δus (m) a solver gives a law is a tuple of
``N_SHEAR`` floats in the same basis; with one component a plain float is accepted too (what the
2D solvers pass).

A law works on magnitudes and one direction: the trial traction τ* = τ + k Δus, its norm |τ*|,
its scalar constitutive rule on |τ*| (yield test, strength, hardening), then the radial return
onto the yield surface |τ| ≤ s: τ_i ← s · τ*_i/|τ*|. The helpers below do the vector parts; none
allocates (they loop over the row's columns and over the increment tuple), all are inlined.

Bit-identity with the scalar laws: for ``N_SHEAR == 1`` every helper takes a branch written as
the expression the scalar code used — |τ| is ``abs(τ)``, the unit vector τ*/|τ*| is the sign
±1 of τ* by a comparison, not a division (``s * (τ*/|τ*|)`` would round), sums start from
their first term instead of 0.0 (0.0 + −0.0 is +0.0) — so 2D results are unchanged to the bit.
The branch tests the module constant ``N_SHEAR``, which numba folds at compile time.
"""

from __future__ import annotations

import math

from numba import njit, types
from numba.core.errors import TypingError
from numba.extending import overload

from rockdem.core.layout import CH_TS, CH_US, N_SHEAR

#: A zero shear increment (m), for reading a direction from the current traction alone.
ZERO_SHEAR = (0.0,) * N_SHEAR


def shear_component(dus, i):
    """Component ``i`` of a shear increment: a tuple of ``N_SHEAR`` floats or, when
    ``N_SHEAR == 1``, a float (compiled code uses the overload below)."""
    return dus[i] if isinstance(dus, tuple) else dus


@overload(shear_component, inline="always")
def _shear_component_typed(dus, i):
    if isinstance(dus, types.UniTuple) and isinstance(dus.dtype, types.Number):
        if dus.count != N_SHEAR:
            raise TypingError(
                f"a shear increment has N_SHEAR = {N_SHEAR} components, got {dus.count}"
            )
        return lambda dus, i: dus[i]
    if isinstance(dus, types.Number):
        if N_SHEAR != 1:
            raise TypingError(f"a shear increment has N_SHEAR = {N_SHEAR} components, not one")
        return lambda dus, i: dus
    return None


@njit(cache=True, inline="always")
def unit(t, norm):
    """Component of the unit vector t/|t| for the component ``t`` of a vector of norm ``norm``.

    One component: the sign, +1 for t ≥ 0 and −1 otherwise (NaN included), exactly; more: t/|t|
    (0 for the zero vector)."""
    if N_SHEAR == 1:
        return 1.0 if t >= 0.0 else -1.0
    return t / norm if norm > 0.0 else 0.0


@njit(cache=True, inline="always")
def shear_norm(chist, c, col):
    """|v| of the N_SHEAR-block at column ``col`` of row ``c`` (CH_TS: |τ|, CH_US: |us|)."""
    if N_SHEAR == 1:
        return abs(chist[c, col])
    s = chist[c, col] * chist[c, col]
    for i in range(1, N_SHEAR):
        s += chist[c, col + i] * chist[c, col + i]
    return math.sqrt(s)


@njit(cache=True, inline="always")
def shear_norm_sq(chist, c, col):
    """|v|² of the N_SHEAR-block starting at column ``col`` of row ``c``."""
    s = chist[c, col] * chist[c, col]
    for i in range(1, N_SHEAR):
        s += chist[c, col + i] * chist[c, col + i]
    return s


@njit(cache=True, inline="always")
def shear_is_zero(chist, c, col):
    """Whether every component of the block at ``col`` is exactly zero (a contact never sheared)."""
    for i in range(N_SHEAR):
        if chist[c, col + i] != 0.0:
            return False
    return True


@njit(cache=True, inline="always")
def increment_norm(dus):
    """|Δus| (m) of a shear increment."""
    if N_SHEAR == 1:
        return abs(shear_component(dus, 0))
    s = shear_component(dus, 0) * shear_component(dus, 0)
    for i in range(1, N_SHEAR):
        s += shear_component(dus, i) * shear_component(dus, i)
    return math.sqrt(s)


@njit(cache=True, inline="always")
def add_shear_displacement(chist, c, dus):
    """us ← us + Δus, in place."""
    for i in range(N_SHEAR):
        chist[c, CH_US + i] = chist[c, CH_US + i] + shear_component(dus, i)


@njit(cache=True, inline="always")
def clear_shear(chist, c):
    """τ ← 0 (an opening joint's shear spring unloads)."""
    for i in range(N_SHEAR):
        chist[c, CH_TS + i] = 0.0


@njit(cache=True, inline="always")
def trial_norm(chist, c, k, dus):
    """|τ*| (Pa) of the trial traction τ* = τ + k Δus (k: shear stiffness, Pa/m)."""
    if N_SHEAR == 1:
        return abs(chist[c, CH_TS] + k * shear_component(dus, 0))
    t = chist[c, CH_TS] + k * shear_component(dus, 0)
    s = t * t
    for i in range(1, N_SHEAR):
        t = chist[c, CH_TS + i] + k * shear_component(dus, i)
        s += t * t
    return math.sqrt(s)


@njit(cache=True, inline="always")
def along_trial(chist, c, col, k, dus, norm):
    """v · τ*/|τ*|: the component of the block at ``col`` (the old traction, CH_TS, or the shear
    displacement, CH_US) along the trial traction τ* = τ + k Δus of norm ``norm``. One
    component: v times the sign of τ*. ``k = 0`` with :data:`ZERO_SHEAR` reads the direction
    of the current traction."""
    s = chist[c, col] * unit(chist[c, CH_TS] + k * shear_component(dus, 0), norm)
    for i in range(1, N_SHEAR):
        s += chist[c, col + i] * unit(chist[c, CH_TS + i] + k * shear_component(dus, i), norm)
    return s


@njit(cache=True, inline="always")
def along_increment(chist, c, dus, norm):
    """τ · Δus/|Δus|: the current traction's component along the increment of norm ``norm``
    (one component: τ times the sign of Δus)."""
    s = chist[c, CH_TS] * unit(shear_component(dus, 0), norm)
    for i in range(1, N_SHEAR):
        s += chist[c, CH_TS + i] * unit(shear_component(dus, i), norm)
    return s


@njit(cache=True, inline="always")
def shear_work(chist, c, dus):
    """½ τ · Δus (J/m²) with the current traction τ (the trapezoid work of an increment after
    which the traction is zero)."""
    w = 0.5 * chist[c, CH_TS] * shear_component(dus, 0)
    for i in range(1, N_SHEAR):
        w += 0.5 * chist[c, CH_TS + i] * shear_component(dus, i)
    return w


@njit(cache=True, inline="always")
def spring_energy(chist, c, ks):
    """|τ|²/(2 ks) (J/m²): the energy of the shear spring of stiffness ``ks`` (Pa/m)."""
    e = 0.5 * chist[c, CH_TS] * chist[c, CH_TS] / ks
    for i in range(1, N_SHEAR):
        e += 0.5 * chist[c, CH_TS + i] * chist[c, CH_TS + i] / ks
    return e


@njit(cache=True, inline="always")
def _commit(chist, c, k, dus, norm, magnitude, radial):
    """τ ← τ* = τ + k Δus, or its radial return magnitude · τ*/|τ*| (``radial``), in place;
    returns (work, |τ_new|²) (see :func:`commit_trial`)."""
    work = 0.0
    new_sq = 0.0
    for i in range(N_SHEAR):
        du = shear_component(dus, i)
        t_old = chist[c, CH_TS + i]
        t_new = t_old + k * du
        if radial:
            t_new = magnitude * unit(t_new, norm)
        chist[c, CH_TS + i] = t_new
        if i == 0:  # start the sums from the first term (bit-identical with one component)
            work = 0.5 * (t_old + t_new) * du
            new_sq = t_new * t_new
        else:
            work += 0.5 * (t_old + t_new) * du
            new_sq += t_new * t_new
    return work, new_sq


@njit(cache=True, inline="always")
def commit_trial(chist, c, k, dus):
    """τ ← τ* = τ + k Δus (elastic step), in place.

    Returns
    -------
    work : float
        ½ (τ_old + τ_new) · Δus (J/m²), the trapezoid work of the increment.
    new_sq : float
        |τ_new|² (Pa²).
    """
    return _commit(chist, c, k, dus, 0.0, 0.0, False)


@njit(cache=True, inline="always")
def commit_return(chist, c, k, dus, norm, magnitude):
    """Radial return: τ ← magnitude · τ*/|τ*| with τ* = τ + k Δus of norm ``norm`` (Pa), in place.

    ``magnitude`` (Pa, ≥ 0) is the strength the law returns to. One component: τ = ±magnitude
    with the sign of τ*, exactly. Returns (work, |τ_new|²) as :func:`commit_trial`.
    """
    return _commit(chist, c, k, dus, norm, magnitude, True)


__all__ = [
    "CH_TS",
    "CH_US",
    "N_SHEAR",
    "ZERO_SHEAR",
    "add_shear_displacement",
    "along_increment",
    "along_trial",
    "clear_shear",
    "commit_return",
    "commit_trial",
    "increment_norm",
    "shear_component",
    "shear_is_zero",
    "shear_norm",
    "shear_norm_sq",
    "shear_work",
    "spring_energy",
    "trial_norm",
    "unit",
]
