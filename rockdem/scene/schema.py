"""Scene validation as data: one :class:`Field` per key of a table, one generic checker.

A table's ``__post_init__`` calls :func:`check_fields` with its field table; the checker walks
the fields in order (the order decides which error a file with several mistakes reports first)
and replaces each value by its checked, canonical form. Irregular checks that involve several
keys are written as a field's ``then`` rule, run right after that field, so that they keep
their place in the order; a key whose check fits no kind has a ``check`` function.

The defaults of the keys are NOT repeated here: they are the dataclass defaults, which the
checkpoint fingerprint (rockdem/io/checkpoint.py) hashes by field name and order.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from rockdem.core.errors import SceneError
from rockdem.scene.checks import (
    _bool,
    _in_range,
    _integer,
    _name,
    _number,
    _point,
    _show,
    _strength,
    _string,
    _table_rows,
    _vector,
    _vertices,
)

#: The kinds of value a :class:`Field` may hold.
KINDS = (
    "number", "integer", "strength", "bool", "string", "name", "choice", "vector", "point",
    "vertices", "rows", "custom",
)  # fmt: skip


@dataclass(frozen=True)
class Field:
    """One key of a scene table and how its value is checked.

    Attributes
    ----------
    name : str
        The key (= the dataclass field).
    kind : str
        One of :data:`KINDS`: ``"number"`` (finite float), ``"integer"``, ``"strength"`` (a
        number >= 0 or ``inf``, Pa), ``"bool"``, ``"string"`` (non-empty), ``"name"``
        (printable string), ``"choice"`` (one of ``choices``), ``"vector"`` (``size``
        numbers), ``"point"`` ([x, y] in m), ``"vertices"`` (a polygon, m), ``"rows"``
        (``[t, x, y]`` table rows, times increasing), ``"custom"`` (``check`` does it all).
    unit : str
        SI unit named in the messages (``""``: dimensionless).
    positive, nonneg : bool
        A number must be > 0 / >= 0 (checked before ``physical`` and the bounds).
    optional : bool
        ``None`` is accepted and left without checks.
    physical : ((float, float), str) or None
        Physical range and its reason, for a unit error (see ``_in_range``).
    lo, hi : float
        Bounds of a number or integer beyond ``positive`` / ``nonneg``.
    lo_open, hi_open : bool
        The bound itself is refused.
    expect : str
        What the message of a value out of bounds (or not among the choices) says was expected.
    choices : tuple
        Accepted values of a ``"choice"``.
    quoted : bool
        List the choices in double quotes in the message.
    size : int
        Length of a ``"vector"``.
    check : callable or None
        ``check(obj, value, where) -> value`` for a ``"custom"`` key.
    then : callable or None
        ``then(obj, where)``: a rule over several keys, run after this key is checked (also when
        it is ``None``).
    doc : str
        One line for the documentation.
    """

    name: str
    kind: str
    unit: str = ""
    positive: bool = False
    nonneg: bool = False
    optional: bool = False
    physical: tuple | None = None
    lo: float = -math.inf
    hi: float = math.inf
    lo_open: bool = False
    hi_open: bool = False
    expect: str = ""
    choices: tuple = ()
    quoted: bool = False
    size: int = 2
    check: Callable | None = None
    then: Callable | None = None
    doc: str = ""

    def checked(self, obj, value, where: str):
        """``value`` checked and in canonical form, or a SceneError."""
        key, kind = self.name, self.kind
        if kind == "number":
            v = _number(
                value, key, where, positive=self.positive, nonneg=self.nonneg, unit=self.unit
            )
            if self.physical is not None:
                _in_range(v, key, where, self.physical[0], self.unit, self.physical[1])
            return self._bounded(v, where)
        if kind == "integer":
            return _integer(value, key, where, self.lo, self.hi, self.expect)
        if kind == "strength":
            return _strength(value, key, where)
        if kind == "choice":
            if value not in self.choices:
                listed = ", ".join(f'"{c}"' if self.quoted else c for c in self.choices)
                raise SceneError(
                    f"key '{key}' = {_show(value)}; expected {self.expect or 'one of ' + listed}",
                    where,
                )
            return value
        if kind == "vector":
            return _vector(value, key, where, self.size, self.unit)
        if kind == "rows":
            return _table_rows(value, key, where, 3)
        if kind == "custom":
            return self.check(obj, value, where)
        return _SIMPLE[kind](value, key, where)

    def _bounded(self, v: float, where: str) -> float:
        low_ok = v > self.lo if self.lo_open else v >= self.lo
        high_ok = v < self.hi if self.hi_open else v <= self.hi
        if not (low_ok and high_ok):
            u = f" {self.unit}" if self.unit else ""
            raise SceneError(f"key '{self.name}' = {v:g}{u}; expected {self.expect}", where)
        return v


_SIMPLE = {
    "bool": _bool,
    "string": _string,
    "name": _name,
    "point": _point,
    "vertices": _vertices,
}


def check_fields(obj, fields: tuple[Field, ...], where: str) -> None:
    """Check the keys ``fields`` of table ``obj`` in order, storing each checked value.

    Parameters
    ----------
    obj : dataclass
        A scene table (its attributes are the keys).
    fields : tuple of Field
        The keys to check, in the order their errors are reported.
    where : str
        Location named by the messages (``"[solver]"``, ``"[[block]] 'b1'"``).
    """
    for f in fields:
        value = getattr(obj, f.name)
        if not (f.optional and value is None):
            setattr(obj, f.name, f.checked(obj, value, where))
        if f.then is not None:
            f.then(obj, where)
