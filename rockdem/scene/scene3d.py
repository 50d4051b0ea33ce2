"""The tables of a 3D scene (``[scene] dim = 3``): ``[[block]]`` (:class:`Block3D`) with its
``motion`` (:class:`Motion3D`), ``[domain]`` (:class:`Domain3D`) and ``[[jointset]]``
(:class:`JointSet3D`).

The same keys as in 2D where they mean the same (``material``, ``fixed``, ``velocity``,
``omega``, ``motion``, ``spacing``, ``origin``, ``fixed_blocks``); vectors get a third
component, a block is a convex polyhedron given by its corners (``vertices``, with optional
``faces``, else their convex hull) or a list of convex ``pieces`` of one rigid body, and a joint
set is oriented by ``dip`` and ``dip_direction`` (degrees; x east, y north, z up; the dip
direction is measured clockwise from north). Upward unit normal of a joint plane:

    n = (sin δ sin α, sin δ cos α, cos δ)

with δ the dip and α the dip direction. The tables check shapes and types here; the
polyhedra are checked as solids when the model is built (rockdem.model.build3d).

Units: SI (m, m/s, rad/s, s); angles in degrees.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from rockdem.core.errors import SceneError
from rockdem.scene.blocks import Motion, _block_names
from rockdem.scene.checks import _from_table, _name, _show
from rockdem.scene.checks3d import (
    _faces,
    _pieces,
    _point3,
    _points3,
    _rows4,
    _vector3,
)
from rockdem.scene.schema import Field, check_fields


@dataclass
class Motion3D(Motion):
    """Prescribed motion of a 3D block: ``acceleration = [[t, ax, ay, az], ...]`` (m/s²) or
    ``velocity = [[t, vx, vy, vz], ...]`` (m/s), or a ``record`` along a unit ``direction``
    [dx, dy, dz] (normalised). The block translates without rotating (as in 2D)."""

    direction: tuple[float, float, float] = (1.0, 0.0, 0.0)

    _WIDTH = 4
    _ROW = "[t, x, y, z]"
    _DIRECTION = "[dx, dy, dz]"

    def _rows(self, value, key: str) -> tuple:
        return _rows4(value, key, self.where)


def _motion3(b: Block3D, value, where: str):
    """``motion``: a table (dict or :class:`Motion3D`) or None."""
    if isinstance(value, dict):
        value = _from_table(Motion3D, value, f"{where}.motion", extra={"where": f"{where}.motion"})
    if value is not None and not isinstance(value, Motion3D):
        raise SceneError(
            f"key 'motion' must be a table (Motion3D in a 3D scene), got {_show(value)}", where
        )
    return value


def _check_block_kind3(b: Block3D, where: str) -> None:
    """Fixed, driven by a motion or free: refuse keys of the other kinds (as in 2D)."""
    if b.fixed and b.motion is not None:
        raise SceneError("a block cannot be both fixed and driven by 'motion'; remove one", where)
    if b.motion is not None and b.omega is not None:
        raise SceneError(
            f"key 'omega' = {list(b.omega)} rad/s on a block driven by 'motion', which "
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
        key, value = ("velocity", b.velocity) if b.velocity else ("omega", b.omega)
        raise SceneError(
            f"key '{key}' = {list(value)} on a fixed block, which never moves; remove '{key}'",
            where,
        )


def _vertices3(b: Block3D, value, where: str):
    if value is None:
        if b.pieces is None:
            raise SceneError(
                "a 3D block needs 'vertices' (its corners; optional 'faces', else their convex "
                "hull) or 'pieces' (convex parts of a concave block)",
                where,
            )
        return None
    if b.pieces is not None:
        raise SceneError(
            "give either 'vertices' (one convex polyhedron) or 'pieces' (convex parts), not both",
            where,
        )
    return _points3(value, "vertices", where)


def _faces3(b: Block3D, value, where: str):
    if b.vertices is None:
        raise SceneError(
            "key 'faces' needs 'vertices' (with 'pieces', give faces inside each piece)", where
        )
    return _faces(value, "faces", where, len(b.vertices))


def _spin(key: str):
    def check(b, value, where: str):
        return _vector3(value, key, where, "rad/s", "[ωx, ωy, ωz]")

    return check


def _velocity(b, value, where: str):
    return _vector3(value, "velocity", where, "m/s", "[vx, vy, vz]")


BLOCK3D_FIELDS = (
    Field("material", "string", doc="name of a [[material]]"),
    Field(
        "pieces", "custom", optional=True, check=lambda b, v, w: _pieces(v, "pieces", w),
        doc="convex parts [{vertices, faces}, ...] of one rigid (concave) block",
    ),
    Field(
        "vertices", "custom", check=_vertices3,
        doc="corners [[x, y, z], ...] (m) of a convex block",
    ),
    Field(
        "faces", "custom", optional=True, check=_faces3,
        doc="face loops of vertex indices, counter-clockwise from outside; default: hull",
    ),
    Field("fixed", "bool", doc="the block never moves"),
    Field("velocity", "custom", unit="m/s", optional=True, check=_velocity, doc="[vx, vy, vz]"),
    Field(
        "omega", "custom", unit="rad/s", optional=True, check=_spin("omega"),
        doc="initial spin [ωx, ωy, ωz] (world frame)",
    ),
    Field("motion", "custom", check=_motion3, then=_check_block_kind3, doc="prescribed motion"),
)  # fmt: skip


@dataclass
class Block3D:
    """``[[block]]`` of a 3D scene: one rigid polyhedral block (m).

    Either ``vertices`` (its corners, with optional ``faces``: loops of vertex indices,
    counter-clockwise seen from outside; without faces, the convex hull of the vertices) or
    ``pieces``: a list of ``{vertices, faces}`` convex parts of one concave rigid block.
    ``fixed`` blocks never move; blocks with ``motion`` (:class:`Motion3D`) follow it; other
    blocks are free, with optional initial ``velocity`` [vx, vy, vz] (m/s) and ``omega``
    [ωx, ωy, ωz] (rad/s, world frame).
    """

    name: str
    material: str
    vertices: tuple | None = None
    faces: tuple | None = None
    pieces: tuple | None = None
    fixed: bool = False
    velocity: tuple[float, float, float] | None = None
    omega: tuple[float, float, float] | None = None
    motion: Motion3D | dict | None = None

    def __post_init__(self):
        self.name = _name(self.name, "name", "[[block]]")
        check_fields(self, BLOCK3D_FIELDS, f"[[block]] '{self.name}'")

    @property
    def polyhedra(self) -> tuple:
        """The block's convex parts as ``(vertices, faces or None)`` pairs."""
        return self.pieces if self.pieces is not None else ((self.vertices, self.faces),)


DOMAIN3D_FIELDS = (
    Field("material", "string", doc="name of a [[material]]"),
    Field(
        "vertices",
        "custom",
        check=lambda d, v, w: _points3(v, "vertices", w),
        doc="corners [[x, y, z], ...] (m); the domain is their convex hull",
    ),
    Field("name", "name", doc="prefix of the generated block names"),
    Field("fixed_blocks", "custom", check=_block_names, doc="generated blocks held fixed"),
)


@dataclass
class Domain3D:
    """``[domain]`` of a 3D scene: the convex hull of ``vertices`` [[x, y, z], ...] (m), cut into
    blocks by the ``[[jointset]]`` planes. Generated blocks are named ``{name}{k}`` and are free
    unless listed in ``fixed_blocks``."""

    material: str
    vertices: tuple
    name: str = "block"
    fixed_blocks: tuple = ()

    def __post_init__(self):
        check_fields(self, DOMAIN3D_FIELDS, "[domain]")


def _check_spacing_scatter(s: JointSet3D, where: str) -> None:
    if s.spacing_scatter > 0.0 and s.spacing is None:
        raise SceneError(f"key 'spacing_scatter' = {s.spacing_scatter:g} m needs 'spacing'", where)
    if s.spacing is not None and s.spacing_scatter >= 10.0 * s.spacing:
        raise SceneError(
            f"key 'spacing_scatter' = {s.spacing_scatter:g} m; expected less than 10 × spacing "
            f"= {10.0 * s.spacing:g} m",
            where,
        )


def _origin3(s, value, where: str):
    return _point3(value, "origin", where)


JOINTSET3D_FIELDS = (
    Field(
        "dip", "number", unit="deg", lo=0.0, hi=90.0,
        expect="0 … 90 (angle of the plane below the horizontal)", doc="dip δ",
    ),
    Field(
        "dip_direction", "number", unit="deg", lo=0.0, hi=360.0,
        expect="0 … 360 (azimuth of the dip, clockwise from north = +y)",
        doc="dip direction α, clockwise from north",
    ),
    Field("spacing", "number", unit="m", positive=True, optional=True, doc="normal spacing"),
    Field("origin", "custom", check=_origin3, doc="a point [x, y, z] of one joint of the set"),
    Field(
        "extent", "number", unit="m", positive=True, optional=True,
        doc="radius of each joint disc about the origin's projection; none: persistent",
    ),
    Field(
        "spacing_scatter", "number", unit="m", nonneg=True, then=_check_spacing_scatter,
        doc="standard deviation of the spacing (log-normal spacings of mean 'spacing')",
    ),
    Field("seed", "integer", lo=0, expect="an integer >= 0", doc="seed of the spacing scatter"),
)  # fmt: skip


@dataclass
class JointSet3D:
    """``[[jointset]]`` of a 3D scene: parallel joint planes cutting the ``[domain]``.

    ``dip`` δ (deg, 0 … 90) and ``dip_direction`` α (deg, clockwise from north = +y) orient the
    planes (upward normal n = (sin δ sin α, sin δ cos α, cos δ)); ``spacing`` (m, along n; omit
    for one plane through ``origin``); ``origin`` [x, y, z] (m) a point of one plane;
    ``extent`` (m, optional): each joint is a disc of this radius centred where the normal
    through ``origin`` meets it — outside it the cut faces are intact rock (bonded); ``joint``:
    the ``[[joint]]`` governing the faces the set creates. ``spacing_scatter`` (m): standard
    deviation of the spacings, drawn log-normal with mean ``spacing`` from ``seed``.
    """

    joint: str
    dip: float
    dip_direction: float
    spacing: float | None = None
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)
    name: str | None = None
    extent: float | None = None
    spacing_scatter: float = 0.0
    seed: int = 0

    def __post_init__(self):
        if self.name is not None:
            self.name = _name(self.name, "name", "[[jointset]]")
        self.joint = _name(
            self.joint, "joint", f"[[jointset]] '{self.name}'" if self.name else "[[jointset]]"
        )
        check_fields(self, JOINTSET3D_FIELDS, f"[[jointset]] '{self.name or self.joint}'")

    @property
    def normal(self) -> tuple[float, float, float]:
        """Upward unit normal (sin δ sin α, sin δ cos α, cos δ) of the set's planes."""
        d, a = math.radians(self.dip), math.radians(self.dip_direction)
        return (math.sin(d) * math.sin(a), math.sin(d) * math.cos(a), math.cos(d))


def jointset_plane_count(domain_vertices, s: JointSet3D) -> float:
    """Number of planes of joint set ``s`` across the domain (a float: may be huge)."""
    n = s.normal
    offsets = [sum(n[i] * (p[i] - s.origin[i]) for i in range(3)) for p in domain_vertices]
    return (max(offsets) - min(offsets)) / s.spacing


__all__ = [
    "Block3D",
    "Domain3D",
    "JointSet3D",
    "Motion3D",
    "jointset_plane_count",
]
