"""The loads a scene declares: ``[water]`` (a phreatic surface), ``[[bolt]]`` (rock bolts),
``[seismic]`` (pseudo-static coefficients) and ``[[load]]`` (prescribed face loads).

Which solver applies which table is declared in :data:`rockdem.core.methods.METHODS`
(``slope_loads``, ``face_loads``); the scene checks it in :mod:`rockdem.scene.scene`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from rockdem.core.errors import SceneError
from rockdem.laws.base import STIFFNESS_RANGE
from rockdem.scene.checks import _name, _names, _point, _sequence, _show, _vertices
from rockdem.scene.schema import Field, check_fields


def _surface(w: Water, value, where: str) -> tuple:
    """``surface``: at least two points [x, z] (m), x strictly increasing."""
    seq = _sequence(value)
    if seq is None or len(seq) < 2:
        raise SceneError(
            f"key 'surface' must be a list of at least 2 [x, z] points (m), got {_show(value)}",
            where,
        )
    surface = tuple(_point(p, f"surface[{k}]", where) for k, p in enumerate(seq))
    for k in range(1, len(surface)):
        if not surface[k][0] > surface[k - 1][0]:
            raise SceneError(
                f"key 'surface[{k}]': x = {surface[k][0]:g} m is not after the previous "
                f"point's {surface[k - 1][0]:g} m; x must be strictly increasing",
                where,
            )
    return surface


WATER_FIELDS = (
    Field("surface", "custom", check=_surface, unit="m", doc="phreatic surface [[x, z], ...]"),
    Field("unit_weight", "number", unit="N/m³", positive=True, doc="γw of the water"),
)


@dataclass
class Water:
    """``[water]``: a static phreatic surface z_w(x) giving hydrostatic pressure on block faces.

    ``surface = [[x, z], ...]`` (m; x strictly increasing; z_w is constant beyond the first and
    last points) and ``unit_weight`` γw (N/m³, default 9810). The pressure on every face of a
    free block is p = γw max(0, z_w(x) − z) (Pa), z the vertical coordinate (y); see
    :mod:`rockdem.interactions.water`.
    """

    surface: tuple
    unit_weight: float = 9810.0

    def __post_init__(self):
        check_fields(self, WATER_FIELDS, "[water]")


def _check_ends(b: Bolt, where: str) -> None:
    if b.a == b.b:
        raise SceneError(f"keys 'a' and 'b' are the same point {list(b.a)}", where)


def _bolt_blocks(b: Bolt, value, where: str) -> tuple[str, str]:
    seq = _sequence(value)
    if seq is None or len(seq) != 2:
        raise SceneError(f"key 'blocks' must be [block_a, block_b], got {_show(value)}", where)
    blocks = tuple(_name(v, f"blocks[{k}]", where) for k, v in enumerate(seq))
    if blocks[0] == blocks[1]:
        raise SceneError(f"key 'blocks' = {list(blocks)}: a bolt joins two different blocks", where)
    return blocks


def _check_yield(b: Bolt, where: str) -> None:
    if b.yield_force <= 0.0:
        raise SceneError(f"key 'yield_force' = {b.yield_force:g} N; expected > 0", where)


def _check_pretension(b: Bolt, where: str) -> None:
    if b.pretension > b.yield_force:
        raise SceneError(
            f"key 'pretension' = {b.pretension:g} N is above 'yield_force' = {b.yield_force:g} N",
            where,
        )


BOLT_FIELDS = (
    Field("a", "point", doc="end in blocks[0]"),
    Field("b", "point", then=_check_ends, doc="end in blocks[1]"),
    Field("blocks", "custom", optional=True, check=_bolt_blocks, doc="[block_a, block_b]"),
    Field(
        "stiffness", "number", unit="N/m", positive=True,
        physical=(STIFFNESS_RANGE, "see [[joint]] kn"), doc="axial stiffness",
    ),
    Field("shear_stiffness", "number", unit="N/m", nonneg=True),
    # A strength kind: inf (never yields) is accepted; its messages name Pa (as they always have).
    Field("yield_force", "strength", unit="N", then=_check_yield, doc="axial yield force"),
    Field("pretension", "number", unit="N", nonneg=True, then=_check_pretension),
    Field("spacing", "number", unit="m", positive=True, doc="out-of-plane spacing"),
)  # fmt: skip


@dataclass
class Bolt:
    """``[[bolt]]``: a rock bolt from point ``a`` (in block ``blocks[0]``) to point ``b`` (in
    ``blocks[1]``), both ends following their blocks (:mod:`rockdem.interactions.bolts`).

    Per bolt: axial ``stiffness`` and ``shear_stiffness`` (N/m), axial ``yield_force`` (N,
    elastic–perfectly plastic in tension and compression, default inf), ``pretension`` (N,
    default 0, at most the yield force) and the out-of-plane ``spacing`` (m, default 1): the 2D
    model (per metre of thickness) carries force / spacing. ``blocks`` may be omitted: each end
    then belongs to the block whose outline contains it.
    """

    name: str
    a: tuple[float, float]
    b: tuple[float, float]
    stiffness: float
    blocks: tuple[str, str] | None = None
    shear_stiffness: float = 0.0
    yield_force: float = math.inf
    pretension: float = 0.0
    spacing: float = 1.0

    def __post_init__(self):
        self.name = _name(self.name, "name", "[[bolt]]")
        check_fields(self, BOLT_FIELDS, f"[[bolt]] '{self.name}'")


SEISMIC_FIELDS = tuple(
    Field(key, "number", lo=-2.0, hi=2.0, expect=f"a fraction of g, |{key}| <= 2", doc=doc)
    for key, doc in (("kh", "horizontal, toward +x"), ("kv", "vertical, upward"))
)


@dataclass
class Seismic:
    """``[seismic]``: pseudo-static coefficients (fractions of g = |[scene] gravity|).

    ``kh``: horizontal body force kh·g per unit mass toward +x (negative: toward −x);
    ``kv``: vertical body force kv·g per unit mass, positive **upward** (reduces the weight).
    They are added to the gravity vector: g_eff = gravity + g (kh, kv).
    """

    kh: float = 0.0
    kv: float = 0.0

    def __post_init__(self):
        check_fields(self, SEISMIC_FIELDS, "[seismic]")


def _load_where(load: Load) -> str:
    return f"[[load]] '{load.name}'" if load.name else "[[load]]"


def _check_target(load: Load, where: str) -> None:
    if (load.region is None) == (load.blocks is None):
        raise SceneError("give exactly one of 'region' (polygon) or 'blocks' (names)", where)


# ``force``'s rule has made sure that exactly one of ``region`` and ``blocks`` is given.
def _region(load: Load, value, where: str):
    return _vertices(value, "region", where)


def _blocks(load: Load, value, where: str):
    return _names(value, "blocks", where, "block names")


def _check_edges(load: Load, where: str) -> None:
    if load.on == "edges" and load.region is None:
        raise SceneError("on = 'edges' needs a 'region' holding the loaded edges", where)


LOAD_FIELDS = (
    Field("force", "rows", unit="N/m", then=_check_target, doc="[[t, fx, fy], ...]"),
    Field("region", "custom", optional=True, check=_region, doc="polygon (m) of the blocks"),
    Field("blocks", "custom", optional=True, check=_blocks, doc="names of the loaded blocks"),
    Field(
        "on", "choice", choices=("area", "edges"), expect="'area' or 'edges'",
        then=_check_edges, doc="a body force or a boundary traction",
    ),
)  # fmt: skip


@dataclass
class Load:
    """``[[load]]``: a total force (N/m) on a set of blocks.

    ``force = [[t, fx, fy], ...]`` is piecewise linear in time (the first row holds before its
    time, the last after). With ``on = "area"`` (default) it is shared in proportion to the areas
    of the blocks named in ``blocks`` or whose centroid lies in ``region`` (polygon, m), acting at
    their centroids (a body force). With ``on = "edges"`` it is a uniform traction on the block
    outline edges lying in ``region`` (both ends inside), shared in proportion to edge length and
    acting at the edge midpoints (a boundary traction). Used by the static RBSM solver.
    """

    force: tuple
    region: tuple | None = None
    blocks: tuple | None = None
    name: str | None = None
    on: str = "area"

    def __post_init__(self):
        if self.name is not None:
            self.name = _name(self.name, "name", "[[load]]")
        check_fields(self, LOAD_FIELDS, _load_where(self))
