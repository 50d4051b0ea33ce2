"""``[[joint]]`` (a joint law and its parameters) and ``[[jointset]]`` (the joint families that
cut the ``[domain]`` into blocks)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from rockdem.core.errors import SceneError
from rockdem.laws import get_law
from rockdem.scene.checks import _name, _number, _pair, _show, _unknown_key
from rockdem.scene.schema import Field, check_fields


@dataclass
class Joint:
    """``[[joint]]``: a joint law with its parameters.

    ``between = [material_a, material_b]`` assigns it to contacts between those materials; a
    joint named by a ``[[jointset]]`` governs the faces that set created; a joint with neither
    is the default for every other contact (at most one default).
    """

    name: str
    law: str
    params: dict = field(default_factory=dict)
    between: tuple[str, str] | None = None

    def __post_init__(self):
        self.name = _name(self.name, "name", "[[joint]]")
        where = f"[[joint]] '{self.name}'"
        law = get_law(self.law, where)
        self.law = law.name
        if not isinstance(self.params, dict):
            raise SceneError(
                f"params must be a dict of law parameters, got {_show(self.params)}", where
            )
        accepted = ["name", "law", "between", *law.param_names]
        self.params = {
            k: v.item() if isinstance(v, np.generic) else v for k, v in self.params.items()
        }
        for key in self.params:
            if key not in law.param_names:
                raise _unknown_key(key, accepted, where, f" for law '{law.name}'")
        # Each law parameter checks its own type, range and finiteness (laws/base.py Param).
        self.params = law.validate(dict(self.params), where)
        if self.between is not None:
            self.between = _pair(self.between, "between", where)


def _check_gap(s: JointSet, where: str) -> None:
    """Rock bridges (``gap``) exist only between the traces of a spaced, non-persistent set."""
    if s.gap > 0.0 and s.trace_length is None:
        raise SceneError(
            f"key 'gap' = {s.gap:g} m needs 'trace_length' (the joints are persistent without it)",
            where,
        )
    if s.gap > 0.0 and s.spacing is None:
        raise SceneError(
            f"key 'gap' = {s.gap:g} m: without 'spacing' the set is one trace of "
            "'trace_length' (from 'origin' + 'trace_offset'); remove 'gap'",
            where,
        )


def _trace_offset(s: JointSet, value, where: str) -> float:
    if s.trace_length is None:
        raise SceneError("key 'trace_offset' needs 'trace_length'", where)
    return _number(value, "trace_offset", where, unit="m")


def _check_spacing_scatter(s: JointSet, where: str) -> None:
    if s.spacing_scatter > 0.0 and s.spacing is None:
        raise SceneError(f"key 'spacing_scatter' = {s.spacing_scatter:g} m needs 'spacing'", where)


#: The keys of a [[jointset]] after ``name`` and ``joint``, in the order they are checked; the
#: second part (from ``trace_length``) describes non-persistent, scattered sets
#: (rockdem.geometry.cutting).
JOINTSET_FIELDS = (
    Field("angle", "number", unit="deg", doc="dip in the section, counter-clockwise from +x"),
    Field("spacing", "number", unit="m", positive=True, optional=True, doc="normal spacing"),
    Field("origin", "point", doc="a point of one joint of the set"),
    Field("trace_length", "number", unit="m", positive=True, optional=True),
    Field("gap", "number", unit="m", nonneg=True, then=_check_gap, doc="rock bridge length"),
    Field("trace_offset", "custom", optional=True, check=_trace_offset, unit="m"),
    Field("spacing_scatter", "number", unit="m", nonneg=True, then=_check_spacing_scatter),
    Field(
        "angle_scatter", "number", unit="deg", nonneg=True, hi=45.0,
        expect="0 … 45 (standard deviation of each joint's angle)",
    ),
    Field("seed", "integer", lo=0, expect="an integer >= 0", doc="seed of the scatter"),
)  # fmt: skip


@dataclass
class JointSet:
    """``[[jointset]]``: persistent parallel joints cutting the domain.

    ``angle`` (deg, counter-clockwise from +x: the apparent dip in the section), ``spacing`` (m;
    omit for a single joint through ``origin``), ``origin`` [x, y] (m), and ``joint``: the name of
    the ``[[joint]]`` whose law governs the faces this set creates.
    """

    joint: str
    angle: float
    spacing: float | None = None
    origin: tuple[float, float] = (0.0, 0.0)
    name: str | None = None
    trace_length: float | None = None
    gap: float = 0.0
    trace_offset: float | None = None
    spacing_scatter: float = 0.0
    angle_scatter: float = 0.0
    seed: int = 0

    def __post_init__(self):
        if self.name is not None:
            self.name = _name(self.name, "name", "[[jointset]]")
        self.joint = _name(
            self.joint, "joint", f"[[jointset]] '{self.name}'" if self.name else "[[jointset]]"
        )
        check_fields(self, JOINTSET_FIELDS, f"[[jointset]] '{self.name or self.joint}'")

    @property
    def is_persistent_regular(self) -> bool:
        """True when the set is the plain persistent, evenly spaced family (no randomness)."""
        return (
            self.trace_length is None and self.spacing_scatter == 0.0 and self.angle_scatter == 0.0
        )


def jointset_line_count(domain_vertices, s: JointSet) -> float:
    """Number of lines of joint set ``s`` across the domain (a float: may be huge)."""
    a = math.radians(s.angle)
    nx, ny = -math.sin(a), math.cos(a)
    offsets = [(x - s.origin[0]) * nx + (y - s.origin[1]) * ny for x, y in domain_vertices]
    return (max(offsets) - min(offsets)) / s.spacing
