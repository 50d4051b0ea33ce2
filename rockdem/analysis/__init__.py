"""Limit-equilibrium and Newmark references (pure Python: numpy and scipy only).

These closed-form and semi-analytical solutions are what the block solvers are validated against
(VALIDATION.md V2–V4) and what a user compares a strength-reduction factor with:

* :mod:`~rockdem.analysis.planar` — Hoek & Bray plane failure (tension crack, water, bolts,
  pseudo-static seismic coefficient) and its geometry;
* :mod:`~rockdem.analysis.toppling` — Goodman & Bray multi-block toppling (force table,
  critical friction angle, mode pattern), the single-block slide/topple chart, and (from
  :mod:`~rockdem.analysis.stepped_base`) the stepped-base geometry and its block polygons;
* :mod:`~rockdem.analysis.wedge` — Hoek & Bray wedge failure in 3D by the vector method (dry,
  cohesion, their water pressures; lift-off onto one plane) and the sliding acceleration;
* :mod:`~rockdem.analysis.newmark` — Newmark sliding block (pulse, sinusoid, arbitrary record)
  and a CSV reader for acceleration records.

Units are SI, per metre of slope in 2D (N/m, Pa, m, s); angles are in degrees at the API. Bad
arguments raise :class:`AnalysisError` (a :class:`~rockdem.core.errors.RockdemError` and a
:class:`ValueError`); a bad record file raises :class:`~rockdem.core.errors.SceneError`.
"""

from rockdem.analysis._checks import AnalysisError, G
from rockdem.analysis.newmark import (
    NewmarkResult,
    SlidingEpisode,
    incline_yield,
    incline_yield_upslope,
    newmark_pulse,
    newmark_record,
    newmark_sinusoid,
    read_acceleration_csv,
)
from rockdem.analysis.planar import (
    HOEK_BRAY_BOLT,
    HOEK_BRAY_PLANE,
    PlanarResult,
    PlaneGeometry,
    bolt_angle_from_plunge,
    factor_of_safety,
    plane_failure,
    plane_geometry,
    water_forces,
)
from rockdem.analysis.toppling import (
    BlockPolygons,
    CriticalFriction,
    ToppleGeometry,
    ToppleResult,
    ToppleRow,
    block_polygons,
    classify_block,
    critical_friction_angle,
    goodman_bray,
    goodman_bray_example,
    step_constants,
    stepped_heights,
    toe_force,
)
from rockdem.analysis.wedge import (
    WedgeGeometry,
    WedgeResult,
    wedge_factor_of_safety,
    wedge_geometry,
    wedge_sliding_acceleration,
)

__all__ = [
    "G",
    "HOEK_BRAY_BOLT",
    "HOEK_BRAY_PLANE",
    "AnalysisError",
    "BlockPolygons",
    "CriticalFriction",
    "NewmarkResult",
    "PlanarResult",
    "PlaneGeometry",
    "SlidingEpisode",
    "ToppleGeometry",
    "ToppleResult",
    "ToppleRow",
    "WedgeGeometry",
    "WedgeResult",
    "block_polygons",
    "bolt_angle_from_plunge",
    "classify_block",
    "critical_friction_angle",
    "factor_of_safety",
    "goodman_bray",
    "goodman_bray_example",
    "incline_yield",
    "incline_yield_upslope",
    "newmark_pulse",
    "newmark_record",
    "newmark_sinusoid",
    "plane_failure",
    "plane_geometry",
    "read_acceleration_csv",
    "step_constants",
    "stepped_heights",
    "toe_force",
    "wedge_factor_of_safety",
    "wedge_geometry",
    "wedge_sliding_acceleration",
    "water_forces",
]
