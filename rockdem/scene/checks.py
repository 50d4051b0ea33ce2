"""The value checks every scene table is built from, and the helpers shared by the tables.

Each check takes the value found in the input, the key and the location (``where``: the table,
the block or joint by name) and returns the value in its canonical form (floats, tuples) or
raises :class:`~rockdem.core.errors.SceneError` naming the key, the value found and what was
expected. The messages are part of the interface (tests and users match them): change none.

Units: SI (m, kg, s, Pa); the ``unit`` argument only names the unit in the message.
"""

from __future__ import annotations

import difflib
import math
import numbers
import warnings
from dataclasses import MISSING

import numpy as np

from rockdem.core.errors import SceneError


def _show(value, limit: int = 80) -> str:
    """``repr`` of a value found in the input, shortened so that a message stays one line."""
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _number(value, key: str, where: str, *, positive=False, nonneg=False, unit="") -> float:
    """A finite real number (bools refused), optionally > 0 or >= 0, as a float."""
    u = f" {unit}" if unit else ""
    pu = f" ({unit})" if unit else ""
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Real):
        raise SceneError(f"key '{key}' must be a number{pu}, got {_show(value)}", where)
    try:
        v = float(value)
    except OverflowError:
        raise SceneError(
            f"key '{key}' = {_show(value)} is too large; expected a finite number{pu}", where
        ) from None
    if not math.isfinite(v):
        raise SceneError(f"key '{key}' = {v}; expected a finite number{pu}", where)
    if positive and v <= 0.0:
        raise SceneError(f"key '{key}' = {v:g}{u}; expected > 0", where)
    if nonneg and v < 0.0:
        raise SceneError(f"key '{key}' = {v:g}{u}; expected >= 0", where)
    return v


def _sequence(value):
    """A list/tuple (numpy arrays as nested lists), or None if ``value`` is no sequence."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    return list(value) if isinstance(value, list | tuple) else None


def _g(v: float) -> str:
    """``v`` in ``%g`` form or as its repr, whichever is shorter and reads back as ``v`` (a
    subnormal such as 5e-324 prints as 4.94066e-324 in ``%g``)."""
    text = f"{v:g}"
    return min(text, repr(v), key=len) if float(text) == v else repr(v)


def _in_range(v: float, key: str, where: str, bounds: tuple[float, float], unit: str, why: str):
    """``v`` if ``bounds[0] <= v <= bounds[1]``, else a SceneError naming the bounds and why."""
    lo, hi = bounds
    if not lo <= v <= hi:
        raise SceneError(
            f"key '{key}' = {_g(v)} {unit} is outside the physical range {lo:g} … {hi:g} {unit} "
            f"({why}; check the units)",
            where,
        )
    return v


def _point(value, key: str, where: str) -> tuple[float, float]:
    """A point [x, y] (m) within the coordinate range of the geometry (|x|, |y| <= 1e9 m)."""
    # Imported here: the geometry (and shapely) loads only when a scene is checked.
    from rockdem.geometry.polygon import MAX_COORDINATE

    p = _vector(value, key, where, 2, "m")
    if max(abs(p[0]), abs(p[1])) > MAX_COORDINATE:
        raise SceneError(
            f"key '{key}' = {list(p)} is too far from the origin; expected |x|, |y| <= "
            f"{MAX_COORDINATE:g} m (check the units)",
            where,
        )
    return p


def _vector(value, key: str, where: str, n: int = 2, unit="") -> tuple[float, ...]:
    """A list of ``n`` finite numbers, as a tuple of floats."""
    seq = _sequence(value)
    if seq is None or len(seq) != n:
        raise SceneError(
            f"key '{key}' must be a list of {n} numbers{f' ({unit})' if unit else ''}, "
            f"got {_show(value)}",
            where,
        )
    return tuple(_number(v, f"{key}[{k}]", where, unit=unit) for k, v in enumerate(seq))


def _string(value, key: str, where: str) -> str:
    """A non-empty string."""
    if not isinstance(value, str) or not value.strip():
        raise SceneError(f"key '{key}' must be a non-empty string, got {_show(value)}", where)
    return value


def _name(value, key: str, where: str) -> str:
    """A name used in messages and output files: a non-empty string without control characters."""
    _string(value, key, where)
    if any(not c.isprintable() for c in value):
        raise SceneError(
            f"key '{key}' = {_show(value)} contains a line break or control character; "
            "expected a printable name",
            where,
        )
    return value


def _names(value, key: str, where: str, what: str) -> tuple[str, ...]:
    """A non-empty list of names (``what`` names them in the message), as a tuple."""
    seq = _sequence(value)
    if not seq:
        raise SceneError(
            f"key '{key}' must be a non-empty list of {what}, got {_show(value)}", where
        )
    return tuple(_name(v, f"{key}[{k}]", where) for k, v in enumerate(seq))


def _bool(value, key: str, where: str) -> bool:
    """``True`` or ``False`` (no numbers, no strings)."""
    if not isinstance(value, bool):
        raise SceneError(f"key '{key}' must be true or false, got {_show(value)}", where)
    return value


def _integer(value, key: str, where: str, lo: int, hi: float, expect: str) -> int:
    """An integer ``lo <= n <= hi`` (numpy integers accepted, bools and floats refused)."""
    n = int(value) if isinstance(value, np.integer) else value
    if type(n) is not int or not lo <= n <= hi:
        raise SceneError(f"key '{key}' = {_show(value)}; expected {expect}", where)
    return n


def _strength(value, key: str, where: str) -> float:
    """A strength (Pa) >= 0; ``inf`` means "never fails"."""
    if isinstance(value, float) and math.isinf(value) and value > 0:
        return value
    return _number(value, key, where, nonneg=True, unit="Pa")


def _pair(value, key: str, where: str) -> tuple[str, str]:
    """``[material_a, material_b]``: two strings, as a tuple."""
    if (
        not isinstance(value, list | tuple)
        or len(value) != 2
        or not all(isinstance(m, str) for m in value)
    ):
        raise SceneError(f"key '{key}' must be [material_a, material_b], got {_show(value)}", where)
    return tuple(value)


def _table_rows(
    value, key: str, where: str, width: int, row: str = "[t, x, y]"
) -> tuple[tuple[float, ...], ...]:
    """Rows ``row`` (``[t, x, y]``; 3D: ``[t, x, y, z]``) of a piecewise-linear table of
    ``width`` numbers, times strictly increasing (s)."""
    seq = _sequence(value)
    if not seq:
        raise SceneError(
            f"key '{key}' must be a non-empty list of rows {row}, got {_show(value)}", where
        )
    rows = tuple(_vector(r, f"{key}[{k}]", where, width) for k, r in enumerate(seq))
    times = [r[0] for r in rows]
    for k in range(1, len(times)):
        if times[k] <= times[k - 1]:
            raise SceneError(
                f"key '{key}[{k}]': time {times[k]:g} s is not after the previous row's "
                f"{times[k - 1]:g} s; times must be strictly increasing",
                where,
            )
    return rows


def _vertices(value, key: str, where: str) -> tuple[tuple[float, float], ...]:
    """Vertices as a tuple of (x, y), checked as a polygon (simple ring, positive area)."""
    seq = _sequence(value)
    if seq is None or len(seq) < 3:
        raise SceneError(
            f"key '{key}' must be a list of at least 3 [x, y] points (m), got {_show(value)}",
            where,
        )
    points = tuple(_vector(p, f"{key}[{k}]", where, 2, "m") for k, p in enumerate(seq))
    from rockdem.geometry.polygon import clean_polygon

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # overflow of absurd coordinates
        clean_polygon(points, f"{where}.{key}")
    return points


def _none_or_table(
    value, key: str, where: str, cls, table_where: str, expect: str, *, none="none", optional=True
):
    """A sub-table given as ``"none"``, a dict (built as ``cls`` at ``table_where``) or a ``cls``.

    ``"none"`` gives ``none`` (how the owning table stores "absent"); ``None`` is accepted when
    ``optional``. ``expect`` is what the message of a wrong string says was expected.
    """
    if isinstance(value, str):
        if value != "none":
            raise SceneError(f"key '{key}' = {_show(value)}; expected {expect}", where)
        return none
    if isinstance(value, dict):
        return _from_table(cls, value, table_where)
    if (value is not None or not optional) and not isinstance(value, cls):
        raise SceneError(f"key '{key}' must be \"none\" or a table, got {_show(value)}", where)
    return value


def _unknown_key(key, accepted, where: str, prefix: str = "") -> SceneError:
    """The error for an unknown key, with the closest accepted key as a hint."""
    close = difflib.get_close_matches(str(key), accepted, n=1)
    hint = f"did you mean '{close[0]}'? " if close else ""
    return SceneError(
        f"unknown key {str(key)!r}{prefix}; {hint}accepted keys: {', '.join(accepted)}", where
    )


def _from_table(cls, table: dict, where: str, extra: dict | None = None):
    """Build dataclass ``cls`` from a TOML table, refusing unknown and missing keys."""
    if not isinstance(table, dict):
        raise SceneError(f"expected a table, got {_show(table)}", where)
    names = [
        f.name
        for f in cls.__dataclass_fields__.values()
        if f.name not in ("where", "params", "source")
    ]
    for key in table:
        if key not in names:
            raise _unknown_key(key, names, where)
    required = [
        f.name
        for f in cls.__dataclass_fields__.values()
        if f.default is MISSING and f.default_factory is MISSING and f.name in names
    ]
    for key in required:
        if key not in table:
            raise SceneError(f"missing required key '{key}'", where)
    return cls(**table, **(extra or {}))


def _unique(names: list[str], table: str, what: str) -> None:
    """Refuse a name used twice in one kind of table."""
    seen = set()
    for n in names:
        if n in seen:
            raise SceneError(
                f"duplicate {what} name {n!r}; {what} names must be unique", f"{table} '{n}'"
            )
        seen.add(n)


def with_source(err: SceneError, source: str | None) -> SceneError:
    """``err`` with the file name ``source`` in front of its location (once)."""
    if not source or (err.where or "").startswith(source):
        return err
    return SceneError(err.detail, f"{source}: {err.where}" if err.where else source)
