"""``[[mesh]]`` (a region meshed into cells that become blocks) and ``[[bond]]`` (cohesive
bonds on the faces the cells share), see docs/rbsm.md."""

from __future__ import annotations

import math
from dataclasses import dataclass

from rockdem.scene.checks import _name, _pair
from rockdem.scene.schema import Field, check_fields

MESH_CELLS = ("voronoi", "quad", "triangle")
BOND_LAWS = ("kawai",)
BOND_PLANES = ("strain", "stress")

MESH_FIELDS = (
    Field("material", "string", doc="name of a [[material]]"),
    Field("region", "vertices", doc="polygon (m) to mesh"),
    Field("cells", "choice", choices=MESH_CELLS, doc="cell shape"),
    Field("size", "number", unit="m", positive=True, doc="cell size"),
    Field("seed", "integer", lo=0, expect="an integer >= 0", doc="seed of the Voronoi sites"),
    Field(
        "min_spacing", "number", positive=True, hi=0.8,
        expect="0 < f <= 0.8 (random sequential adsorption cannot place area/size² sites at a "
        "larger spacing)",
        doc="minimum site spacing / size",
    ),
    Field(
        "merge_fraction", "number", nonneg=True, hi=1.0, hi_open=True, expect="0 <= f < 1",
        doc="cells smaller than this × the nominal area are merged",
    ),
)  # fmt: skip


@dataclass
class Mesh:
    """``[[mesh]]``: a region polygon (m) meshed into cells that become blocks.

    ``cells`` is ``"voronoi"`` (sites by dart throwing from ``seed`` with a minimum spacing
    ``min_spacing × size``), ``"quad"`` or ``"triangle"`` (a grid over the region's bounding box,
    cut by the region). ``size`` (m) is the cell size (Voronoi: mean cell area size²). Cells
    smaller than ``merge_fraction`` × the nominal cell area are merged into a neighbour. Cells
    are named ``{name}{k}``, k = 1, 2, ...; they are free blocks of ``material``. See
    :mod:`rockdem.geometry.mesh`.
    """

    material: str
    region: tuple
    cells: str
    size: float
    name: str = "cell"
    seed: int = 0
    min_spacing: float = 0.6
    merge_fraction: float = 0.1

    def __post_init__(self):
        self.name = _name(self.name, "name", "[[mesh]]")
        check_fields(self, MESH_FIELDS, f"[[mesh]] '{self.name}'")


def _angle(key: str, optional: bool = False) -> Field:
    """A friction angle (deg), 0 <= angle < 90."""
    return Field(
        key, "number", unit="deg", optional=optional, lo=0.0, hi=90.0, hi_open=True,
        expect="0 <= angle < 90",
    )  # fmt: skip


BOND_FIELDS = (
    Field("between", "custom", check=lambda b, v, where: _pair(v, "between", where)),
    Field("law", "choice", choices=BOND_LAWS, doc="bond law"),
    Field("plane", "choice", choices=BOND_PLANES, doc="plane strain or plane stress springs"),
    Field("tensile_strength", "strength", unit="Pa", doc="tension cut-off; inf: never fails"),
    Field("cohesion", "strength", unit="Pa", doc="Mohr–Coulomb cohesion; inf: never fails"),
    _angle("friction"),
    _angle("residual_friction", optional=True),
    Field("residual_cohesion", "number", unit="Pa", nonneg=True),
)


@dataclass
class Bond:
    """``[[bond]]``: cohesive bonds on every face shared by two blocks of the ``between``
    materials (Kawai's rigid-body–spring model, ``law = "kawai"``).

    Stiffness from the materials' ``young`` and ``poisson`` (``plane = "strain"`` or
    ``"stress"``; a material without ``young`` is rigid). Strength per Gauss point: tension
    cut-off ``tensile_strength`` and Mohr–Coulomb ``cohesion`` + σn tan ``friction``; ``inf``
    (the default) never fails. A broken point becomes a frictional contact with
    ``residual_cohesion`` (default 0) and ``residual_friction`` (default ``friction``).
    """

    name: str
    between: tuple[str, str]
    law: str = "kawai"
    plane: str = "strain"
    tensile_strength: float = math.inf
    cohesion: float = math.inf
    friction: float = 0.0
    residual_friction: float | None = None
    residual_cohesion: float = 0.0

    def __post_init__(self):
        self.name = _name(self.name, "name", "[[bond]]")
        check_fields(self, BOND_FIELDS, f"[[bond]] '{self.name}'")
