"""The shear vector of a contact, as every joint law reads and writes it.

The shear traction τ (Pa) and the accumulated shear displacement us (m) of contact ``c`` are
vectors of one component in 2D and two in 3D, in the contact plane, stored in place in the
history row. Component 0 is at ``CH_TS`` / ``CH_US`` in both dimensions; a 3D row
(:mod:`rockdem.core.layout3d`, ``N_CHIST3`` columns) carries component 1 at ``CH3_TS2`` /
``CH3_US2``, after the columns of the 2D row, so that every law column (σn, τ₁, us₁, law state)
has the same index in 2D and 3D and a law compiles once for both. :func:`component_column`
gives the column of component ``i``.

The number of components comes from the shear increment Δus (m) a solver gives a law: a float
(what the 2D solvers pass) or a 1-tuple is one component, a 2-tuple two (the 3D solver), read
from its type at compile time (:func:`n_components`). Helpers that get no increment read it from
the row width (:func:`row_components`). A 2-tuple with a 2D-wide row is a solver bug (it would
write past the row); the 3D solver always passes 2-tuples with 3D rows.

A law works on magnitudes and one direction: the trial traction τ* = τ + k Δus, its norm |τ*|,
its scalar constitutive rule on |τ*| (yield test, strength, hardening), then the radial return
onto the yield surface |τ| ≤ s: τ_i ← s · τ*_i/|τ*|. The helpers below do the vector parts; none
allocates (they loop over the row's columns and over the increment tuple), all are inlined.

Bit-identity with the scalar laws: with one component every helper takes a branch written as
the expression the scalar code used — |τ| is ``abs(τ)``, the unit vector τ*/|τ*| is the sign
±1 of τ* by a comparison, not a division (``s * (τ*/|τ*|)`` would round), sums start from
their first term instead of 0.0 (0.0 + −0.0 is +0.0) — so 2D results are unchanged to the bit.
"""

from __future__ import annotations

import math

from numba import njit, types
from numba.core.errors import TypingError
from numba.extending import overload

from rockdem.core.layout import CH_TS, CH_US, N_CHIST

#: Most shear components of a contact (3D: two in the contact plane).
MAX_SHEAR = 2

#: A zero shear increment (m) of one component, for reading a direction from the current
#: traction alone (the tangent interface of the implicit 2D solver).
ZERO_SHEAR = (0.0,)


def shear_component(dus, i):
    """Component ``i`` of a shear increment: a tuple of 1 or 2 floats, or a float (one
    component); compiled code uses the overload below."""
    return dus[i] if isinstance(dus, tuple) else dus


@overload(shear_component, inline="always")
def _shear_component_typed(dus, i):
    if isinstance(dus, types.UniTuple) and isinstance(dus.dtype, types.Number):
        if not 1 <= dus.count <= MAX_SHEAR:
            raise TypingError(f"a shear increment has 1 or 2 components, got {dus.count}")
        return lambda dus, i: dus[i]
    if isinstance(dus, types.Number):
        return lambda dus, i: dus
    return None


def n_components(dus):
    """Number of components of a shear increment (1 for a float), known at compile time."""
    return len(dus) if isinstance(dus, tuple) else 1


@overload(n_components, inline="always")
def _n_components_typed(dus):
    if isinstance(dus, types.UniTuple) and isinstance(dus.dtype, types.Number):
        count = dus.count
        return lambda dus: count
    if isinstance(dus, types.Number):
        return lambda dus: 1
    return None


@njit(cache=True, inline="always")
def row_components(chist):
    """Shear components of the rows of ``chist``: 1 for the 2D width, 2 for the 3D width."""
    return 1 if chist.shape[1] < N_CHIST + 2 else 2


@njit(cache=True, inline="always")
def component_column(col, i):
    """Column of component ``i`` of the shear block whose component 0 is at ``col`` (CH_TS: τ,
    CH_US: us): ``col`` itself for i = 0, the 3D extension columns CH3_TS2 / CH3_US2 for i = 1
    (:mod:`rockdem.core.layout3d`)."""
    return col if i == 0 else N_CHIST + (col - CH_TS) + 2 * (i - 1)


@njit(cache=True, inline="always")
def unit(t, norm, n):
    """Component of the unit vector t/|t| for the component ``t`` of an ``n``-component vector
    of norm ``norm``.

    One component: the sign, +1 for t ≥ 0 and −1 otherwise (NaN included), exactly; more: t/|t|
    (0 for the zero vector)."""
    if n == 1:
        return 1.0 if t >= 0.0 else -1.0
    return t / norm if norm > 0.0 else 0.0


@njit(cache=True, inline="always")
def shear_norm(chist, c, col):
    """|v| of the shear block at column ``col`` of row ``c`` (CH_TS: |τ|, CH_US: |us|)."""
    n = row_components(chist)
    if n == 1:
        return abs(chist[c, col])
    return math.sqrt(shear_norm_sq(chist, c, col))


@njit(cache=True, inline="always")
def shear_norm_sq(chist, c, col):
    """|v|² of the shear block at column ``col`` of row ``c``."""
    s = chist[c, col] * chist[c, col]
    for i in range(1, row_components(chist)):
        v = chist[c, component_column(col, i)]
        s += v * v
    return s


@njit(cache=True, inline="always")
def shear_is_zero(chist, c, col):
    """Whether every component of the block at ``col`` is exactly zero (a contact never sheared)."""
    for i in range(row_components(chist)):
        if chist[c, component_column(col, i)] != 0.0:
            return False
    return True


@njit(cache=True, inline="always")
def increment_norm(dus):
    """|Δus| (m) of a shear increment."""
    if n_components(dus) == 1:
        return abs(shear_component(dus, 0))
    s = shear_component(dus, 0) * shear_component(dus, 0)
    for i in range(1, n_components(dus)):
        s += shear_component(dus, i) * shear_component(dus, i)
    return math.sqrt(s)


@njit(cache=True, inline="always")
def add_shear_displacement(chist, c, dus):
    """us ← us + Δus, in place."""
    for i in range(n_components(dus)):
        k = component_column(CH_US, i)
        chist[c, k] = chist[c, k] + shear_component(dus, i)


@njit(cache=True, inline="always")
def clear_shear(chist, c):
    """τ ← 0 (an opening joint's shear spring unloads)."""
    for i in range(row_components(chist)):
        chist[c, component_column(CH_TS, i)] = 0.0


@njit(cache=True, inline="always")
def trial_norm(chist, c, k, dus):
    """|τ*| (Pa) of the trial traction τ* = τ + k Δus (k: shear stiffness, Pa/m)."""
    if n_components(dus) == 1:
        return abs(chist[c, CH_TS] + k * shear_component(dus, 0))
    t = chist[c, CH_TS] + k * shear_component(dus, 0)
    s = t * t
    for i in range(1, n_components(dus)):
        t = chist[c, component_column(CH_TS, i)] + k * shear_component(dus, i)
        s += t * t
    return math.sqrt(s)


@njit(cache=True, inline="always")
def along_trial(chist, c, col, k, dus, norm):
    """v · τ*/|τ*|: the component of the block at ``col`` (the old traction, CH_TS, or the shear
    displacement, CH_US) along the trial traction τ* = τ + k Δus of norm ``norm``. One
    component: v times the sign of τ*. ``k = 0`` with a zero increment (:data:`ZERO_SHEAR` in
    2D) reads the direction of the current traction."""
    n = n_components(dus)
    s = chist[c, col] * unit(chist[c, CH_TS] + k * shear_component(dus, 0), norm, n)
    for i in range(1, n):
        t = chist[c, component_column(CH_TS, i)] + k * shear_component(dus, i)
        s += chist[c, component_column(col, i)] * unit(t, norm, n)
    return s


@njit(cache=True, inline="always")
def along_increment(chist, c, dus, norm):
    """τ · Δus/|Δus|: the current traction's component along the increment of norm ``norm``
    (one component: τ times the sign of Δus)."""
    n = n_components(dus)
    s = chist[c, CH_TS] * unit(shear_component(dus, 0), norm, n)
    for i in range(1, n):
        s += chist[c, component_column(CH_TS, i)] * unit(shear_component(dus, i), norm, n)
    return s


@njit(cache=True, inline="always")
def shear_work(chist, c, dus):
    """½ τ · Δus (J/m²) with the current traction τ (the trapezoid work of an increment after
    which the traction is zero)."""
    w = 0.5 * chist[c, CH_TS] * shear_component(dus, 0)
    for i in range(1, n_components(dus)):
        w += 0.5 * chist[c, component_column(CH_TS, i)] * shear_component(dus, i)
    return w


@njit(cache=True, inline="always")
def spring_energy(chist, c, ks):
    """|τ|²/(2 ks) (J/m²): the energy of the shear spring of stiffness ``ks`` (Pa/m)."""
    e = 0.5 * chist[c, CH_TS] * chist[c, CH_TS] / ks
    for i in range(1, row_components(chist)):
        t = chist[c, component_column(CH_TS, i)]
        e += 0.5 * t * t / ks
    return e


@njit(cache=True, inline="always")
def _commit(chist, c, k, dus, norm, magnitude, radial):
    """τ ← τ* = τ + k Δus, or its radial return magnitude · τ*/|τ*| (``radial``), in place;
    returns (work, |τ_new|²) (see :func:`commit_trial`)."""
    n = n_components(dus)
    work = 0.0
    new_sq = 0.0
    for i in range(n):
        col = component_column(CH_TS, i)
        du = shear_component(dus, i)
        t_old = chist[c, col]
        t_new = t_old + k * du
        if radial:
            t_new = magnitude * unit(t_new, norm, n)
        chist[c, col] = t_new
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
    "MAX_SHEAR",
    "ZERO_SHEAR",
    "add_shear_displacement",
    "along_increment",
    "along_trial",
    "clear_shear",
    "commit_return",
    "commit_trial",
    "component_column",
    "increment_norm",
    "n_components",
    "row_components",
    "shear_component",
    "shear_is_zero",
    "shear_norm",
    "shear_norm_sq",
    "shear_work",
    "spring_energy",
    "trial_norm",
    "unit",
]
