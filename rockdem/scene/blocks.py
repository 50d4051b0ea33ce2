"""``[[block]]`` (one rigid block and its prescribed motion) and ``[domain]`` (a polygon the
``[[jointset]]`` lines cut into blocks)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from rockdem.core.errors import SceneError
from rockdem.scene.checks import (
    _from_table,
    _name,
    _number,
    _show,
    _string,
    _table_rows,
    _vector,
)
from rockdem.scene.schema import Field, check_fields

#: Keys of a motion table that only a ``record`` may use, with their defaults.
_RECORD_KEYS = (("unit", None), ("direction", (1.0, 0.0)), ("g", 9.81))


@dataclass
class Motion:
    """Prescribed motion of a block: a piecewise-linear table in time.

    Exactly one of ``acceleration = [[t, ax, ay], ...]`` (m/s², integrated from the block's
    initial velocity) or ``velocity = [[t, vx, vy], ...]`` (m/s). Before the first time the first
    row holds; after the last time the acceleration is zero (velocity holds its last value).
    """

    acceleration: tuple | None = None
    velocity: tuple | None = None
    record: str | None = None
    unit: str | None = None
    direction: tuple[float, float] = (1.0, 0.0)
    g: float = 9.81
    where: str = field(default="motion", repr=False, compare=False)

    #: Numbers per table row ([t, x, y]) and components of ``direction``; the 3D motion
    #: (rockdem.scene.scene3d.Motion3D) has one more of each. Class attributes, not fields:
    #: the checkpoint fingerprint hashes the fields only.
    _WIDTH = 3
    _ROW = "[t, x, y]"
    _DIRECTION = "[dx, dy]"

    def __post_init__(self):
        if self.record is not None:
            self._read_record()
        else:
            for key, _default in _RECORD_KEYS:
                # The field's own default (the 3D motion's direction has three components).
                if getattr(self, key) != self.__dataclass_fields__[key].default:
                    raise SceneError(
                        f"key '{key}' = {_show(getattr(self, key))} belongs to a 'record'; "
                        "remove it",
                        self.where,
                    )
        if (self.acceleration is None) == (self.velocity is None):
            raise SceneError(
                "motion needs exactly one of 'acceleration' or 'velocity' tables, or a 'record'",
                self.where,
            )
        if self.acceleration is not None:
            self.acceleration = self._rows(self.acceleration, "acceleration")
        else:
            self.velocity = self._rows(self.velocity, "velocity")

    def _rows(self, value, key: str) -> tuple:
        """The rows of table ``key``, checked (``_WIDTH`` numbers each, times increasing)."""
        return _table_rows(value, key, self.where, self._WIDTH, self._ROW)

    def _read_record(self) -> None:
        """``record = "file.csv"``: a base acceleration record (docs/scene-format.md)."""
        from rockdem.interactions.records import read_record_csv

        if self.acceleration is not None or self.velocity is not None:
            raise SceneError(
                "give one of 'record', 'acceleration' or 'velocity', not several", self.where
            )
        path = _string(self.record, "record", self.where)
        if self.unit is None:
            raise SceneError(
                "key 'record' needs 'unit' = \"g\" or \"m/s2\" (a record in g read as m/s² "
                "is 10 times off)",
                self.where,
            )
        self.g = _number(self.g, "g", self.where, positive=True, unit="m/s²")
        d = _vector(self.direction, "direction", self.where, self._WIDTH - 1)
        norm = math.hypot(*d)
        if not norm > 0.0:
            raise SceneError(
                f"key 'direction' = {list(d)}; expected a non-zero vector {self._DIRECTION}",
                self.where,
            )
        self.direction = tuple(c / norm for c in d) if norm != 1.0 else d
        t, a = read_record_csv(path, self.unit, self.g, self.where)
        u = self.direction
        # A zero component stays an exact 0.0 (not -0.0), so a record equal to a table gives
        # bit-identical runs.
        self.acceleration = tuple(
            (float(ti), *(float(ai) * uk if uk != 0.0 else 0.0 for uk in u))
            for ti, ai in zip(t, a, strict=True)
        )

    @property
    def kind(self) -> str:
        return "acceleration" if self.acceleration is not None else "velocity"

    @property
    def table(self) -> tuple:
        return self.acceleration if self.acceleration is not None else self.velocity


def _motion(b: Block, value, where: str):
    """``motion``: a table (dict or :class:`Motion`) or None."""
    if isinstance(value, dict):
        value = _from_table(Motion, value, f"{where}.motion", extra={"where": f"{where}.motion"})
    if value is not None and not isinstance(value, Motion):
        raise SceneError(f"key 'motion' must be a table, got {_show(value)}", where)
    return value


def _check_block_kind(b: Block, where: str) -> None:
    """A block is fixed, driven by a motion or free: refuse keys of the other kinds."""
    if b.fixed and b.motion is not None:
        raise SceneError("a block cannot be both fixed and driven by 'motion'; remove one", where)
    if b.motion is not None and b.omega is not None:
        raise SceneError(
            f"key 'omega' = {b.omega:g} rad/s on a block driven by 'motion', which "
            "translates without rotating; remove 'omega'",
            where,
        )
    if b.motion is not None and b.motion.kind == "velocity" and b.velocity is not None:
        raise SceneError(
            f"key 'velocity' = {list(b.velocity)} m/s on a block driven by a "
            "'motion.velocity' table, which sets its velocity; remove 'velocity'",
            where,
        )
    if b.fixed and (b.velocity is not None or b.omega is not None):
        key, value = ("velocity", list(b.velocity)) if b.velocity else ("omega", b.omega)
        raise SceneError(
            f"key '{key}' = {value} on a fixed block, which never moves; remove '{key}'", where
        )


BLOCK_FIELDS = (
    Field("material", "string", doc="name of a [[material]]"),
    Field("vertices", "vertices", doc="outline [[x, y], ...] (m), any orientation"),
    Field("fixed", "bool", doc="the block never moves"),
    Field("velocity", "vector", unit="m/s", optional=True, doc="initial velocity"),
    Field("omega", "number", unit="rad/s", optional=True, doc="initial spin, counter-clockwise"),
    Field("motion", "custom", check=_motion, then=_check_block_kind, doc="prescribed motion"),
)


@dataclass
class Block:
    """``[[block]]``: one rigid block given by its vertices (m), any orientation.

    ``fixed`` blocks never move; blocks with ``motion`` follow it and ignore forces; other blocks
    are free, with optional initial ``velocity`` (m/s) and ``omega`` (rad/s, counter-clockwise).
    """

    name: str
    material: str
    vertices: tuple
    fixed: bool = False
    velocity: tuple[float, float] | None = None
    omega: float | None = None
    motion: Motion | dict | None = None

    def __post_init__(self):
        self.name = _name(self.name, "name", "[[block]]")
        check_fields(self, BLOCK_FIELDS, f"[[block]] '{self.name}'")


def _block_names(d: Domain, value, where: str) -> tuple:
    if not isinstance(value, list | tuple):
        raise SceneError(
            f"key 'fixed_blocks' must be a list of block names, got {_show(value)}", where
        )
    return tuple(_name(b, f"fixed_blocks[{k}]", where) for k, b in enumerate(value))


DOMAIN_FIELDS = (
    Field("material", "string", doc="name of a [[material]]"),
    Field("vertices", "vertices", doc="outline [[x, y], ...] (m)"),
    Field("name", "name", doc="prefix of the generated block names"),
    Field("fixed_blocks", "custom", check=_block_names, doc="generated blocks held fixed"),
)


@dataclass
class Domain:
    """``[domain]``: a polygon (m) cut into blocks by the ``[[jointset]]`` lines.

    Generated blocks are named ``{name}{k}`` (k = 1, 2, ... ordered by centroid, bottom to top
    then left to right) and are free unless listed in ``fixed_blocks``.
    """

    material: str
    vertices: tuple
    name: str = "block"
    fixed_blocks: tuple = ()

    def __post_init__(self):
        check_fields(self, DOMAIN_FIELDS, "[domain]")
