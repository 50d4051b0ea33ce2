"""``[[material]]``: the block materials (density, and the elastic constants of deformable or
bonded blocks)."""

from __future__ import annotations

from dataclasses import dataclass

from rockdem.scene.checks import _name
from rockdem.scene.schema import Field, check_fields

# Physical bounds of the input (docs/scene-format.md, "Bounds"). Each is wider than anything a
# rock-mechanics model meets by orders of magnitude; a value outside is a unit error or a typo,
# and it would otherwise end as an overflow, a division by zero or a run of 1e20 steps.
#: Density (kg/m³): from a tenth of the lightest solid foams (~1 kg/m³) to ~4000 × osmium
#: (22 600 kg/m³), which leaves room for the density scaling of quasi-static runs.
DENSITY_RANGE = (0.1, 1e8)
#: Young's modulus (Pa): from a soft gel (1 kPa) to 100 × diamond (1.2e12 Pa).
YOUNG_RANGE = (1e3, 1e14)

MATERIAL_FIELDS = (
    Field(
        "density", "number", unit="kg/m³", positive=True,
        physical=(DENSITY_RANGE, "solids: 1 … 22 600"), doc="mass density",
    ),
    Field(
        "young", "number", unit="Pa", positive=True, optional=True,
        physical=(YOUNG_RANGE, "soft gel to 100 × diamond"),
        doc="Young's modulus (DDA blocks, bonds); none: rigid",
    ),
    Field(
        "poisson", "number", optional=True, lo=-1.0, hi=0.5, lo_open=True, hi_open=True,
        expect="-1 < ν < 0.5", doc="Poisson ratio",
    ),
)  # fmt: skip


@dataclass
class Material:
    """``[[material]]``: density (kg/m³), optional Young's modulus (Pa) and Poisson ratio."""

    name: str
    density: float
    young: float | None = None
    poisson: float | None = None

    def __post_init__(self):
        self.name = _name(self.name, "name", "[[material]]")
        check_fields(self, MATERIAL_FIELDS, f"[[material]] '{self.name}'")
