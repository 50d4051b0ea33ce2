"""Argument checks shared by the limit-equilibrium modules.

Every refusal is an :class:`AnalysisError`, a :class:`~rockdem.core.errors.RockdemError` (the CLI
prints it after ``error:``) that is also a :class:`ValueError` (ordinary Python handling works).
Messages name the function, the argument, the value found and what was expected.
"""

from __future__ import annotations

import math

from rockdem.core.errors import RockdemError

#: Standard gravity used by the references (VALIDATION.md), m/s².
G = 9.81


class AnalysisError(RockdemError, ValueError):
    """Invalid argument of a limit-equilibrium or Newmark function."""


def number(where: str, name: str, value, unit: str = "") -> float:
    """``value`` as a finite float, else :class:`AnalysisError`."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise AnalysisError(f"{where}: {name} = {value!r}; expected a number") from None
    if not math.isfinite(x):
        raise AnalysisError(f"{where}: {name} = {value!r}; expected a finite number")
    return x


def _fmt(x: float, unit: str) -> str:
    return f"{x:g} {unit}".rstrip()


def positive(where: str, name: str, value, unit: str = "") -> float:
    x = number(where, name, value, unit)
    if not x > 0.0:
        raise AnalysisError(f"{where}: {name} = {_fmt(x, unit)}; expected a value > 0")
    return x


def non_negative(where: str, name: str, value, unit: str = "") -> float:
    x = number(where, name, value, unit)
    if x < 0.0:
        raise AnalysisError(f"{where}: {name} = {_fmt(x, unit)}; expected a value >= 0")
    return x


def angle(
    where: str, name: str, value, lo: float, hi: float, *, closed_lo=False, closed_hi=False
) -> float:
    """An angle in degrees with ``lo < value < hi`` (``<=`` at a closed end)."""
    x = number(where, name, value, "°")
    ok_lo = lo <= x if closed_lo else lo < x
    ok_hi = x <= hi if closed_hi else x < hi
    if not (ok_lo and ok_hi):
        op_lo, op_hi = ("<=" if closed_lo else "<"), ("<=" if closed_hi else "<")
        raise AnalysisError(
            f"{where}: {name} = {x:g}°; expected {lo:g}° {op_lo} {name} {op_hi} {hi:g}°"
        )
    return x
