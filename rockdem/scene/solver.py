"""``[solver]`` (method, duration, time step, damping and the DDA settings) and ``[contact]``
(corner rounding, broad-phase margin, tolerances).

The accepted methods are those of the capability table :data:`rockdem.core.methods.METHODS`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from rockdem.core.errors import SceneError
from rockdem.core.methods import METHODS
from rockdem.scene.checks import _g, _none_or_table, _number
from rockdem.scene.schema import Field, check_fields

SOLVER_METHODS = tuple(METHODS)
SOLVER_MODES = ("dynamic", "quasi-static")
#: DDA: linear solvers, plane condition, treatment of fixed blocks, refused penalty (× E).
DDA_LINEAR_SOLVERS = ("direct", "cg", "splu")
DDA_PLANES = ("strain", "stress")
DDA_FIXED_BLOCKS = ("rigid", "points")
DDA_CG_PRECONDITIONERS = ("jacobi", "sgs")
DDA_MAX_PENALTY = 1e10
#: ``[solver] start`` values (rockdem/solvers/dem/start.py).
START_CHOICES = ("equilibrium", "as-placed")

#: Duration (s): from 1 ns (wave transit through a millimetre block) to ~300 years (creep).
DURATION_RANGE = (1e-9, 1e10)
#: Most steps ``duration / dt`` an explicit ``dt`` may ask for, even with the run-size override
#: of :mod:`rockdem.model.limits` (1e12 steps of a one-block model take about a day; a smaller dt
#: is a unit error, and step counters beyond int64 cannot be checkpointed).
MAX_DT_STEPS = 1e12


def _length(key: str) -> Field:
    """``key``: a positive length (m), at most the coordinate range of the geometry."""

    def check(c: Contact, value, where: str) -> float:
        # Imported here: the geometry (and shapely) loads only when a scene is checked.
        from rockdem.geometry.polygon import MAX_COORDINATE

        v = _number(value, key, where, positive=True, unit="m")
        if v > MAX_COORDINATE:
            raise SceneError(f"key '{key}' = {v:g} m; expected at most {MAX_COORDINATE:g} m", where)
        return v

    return Field(key, "custom", unit="m", optional=True, check=check)


CONTACT_FIELDS = (
    _length("rounding"),
    _length("margin"),
    _length("tolerance"),
    Field("max_initial_overlap", "number", positive=True, doc="/ the smaller block's size"),
    Field(
        "normal_damping", "number", nonneg=True, hi=1.0,
        expect="0 <= β <= 1 (fraction of critical damping)", doc="β, fraction of critical",
    ),
)  # fmt: skip


@dataclass
class Contact:
    """``[contact]``: contact settings (all optional).

    ``rounding``: corner-rounding radius d (m; default 1 % of the median edge length, limited per
    block to a quarter of its shortest edge, with a warning); ``margin``: Verlet margin of the
    broad phase (m; default 10 % of the median block radius); ``tolerance``: contacts are kept
    while their gap is below it (m; default = rounding); ``max_initial_overlap``: overlap at t = 0
    above this fraction of the smaller block's size is an input error (default 1e-3);
    ``normal_damping``: viscous normal contact damping β as a fraction of critical (0 ≤ β ≤ 1,
    default 0: none).
    """

    rounding: float | None = None
    margin: float | None = None
    tolerance: float | None = None
    max_initial_overlap: float = 1e-3
    normal_damping: float = 0.0

    def __post_init__(self):
        check_fields(self, CONTACT_FIELDS, "[contact]")


DAMPING_FIELDS = (
    Field("kind", "choice", choices=("local",), expect="'local' (or damping = \"none\")"),
    Field(
        "factor", "number", nonneg=True, hi=1.0, hi_open=True, expect="0 <= factor < 1",
        doc="Cundall's local damping factor",
    ),
)  # fmt: skip


@dataclass
class Damping:
    """Cundall local damping: F_d = −factor |F| sign(v) per degree of freedom (0 ≤ factor < 1)."""

    kind: str = "local"
    factor: float = 0.8

    def __post_init__(self):
        check_fields(self, DAMPING_FIELDS, "[solver].damping")


#: What a wrong ``damping`` string is told (``[solver]`` and ``[[stage]]``).
DAMPING_EXPECTED = '"none" or {kind = "local", factor = 0.8}'


def damping_table(value, where: str, table_where: str, *, optional: bool):
    """``damping``: ``"none"`` (kept as that string), a :class:`Damping` table or its dict."""
    return _none_or_table(
        value, "damping", where, Damping, table_where, DAMPING_EXPECTED, optional=optional
    )


def _check_dt(s: Solver, where: str) -> None:
    if s.dt is not None and s.duration / s.dt > MAX_DT_STEPS:
        raise SceneError(
            f"key 'dt' = {_g(s.dt)} s would take {s.duration / s.dt:.3g} steps "
            f"over duration = {s.duration:g} s; expected at most {MAX_DT_STEPS:g} "
            f"steps, dt >= {s.duration / MAX_DT_STEPS:g} s (check the units, or omit "
            "dt)",
            where,
        )


def _check_penalty(s: Solver, where: str) -> None:
    if s.penalty >= DDA_MAX_PENALTY:
        raise SceneError(
            f"key 'penalty' = {s.penalty:g} × E is ill-conditioned: the contact springs "
            f"would be {s.penalty:.0e} times stiffer than the blocks and the solve would "
            f"lose about {math.log10(s.penalty):.0f} of its 16 digits; expected "
            f"penalty < {DDA_MAX_PENALTY:g} (10 … 1e4 works well)",
            where,
        )


def _choice(key: str, choices: tuple, doc: str) -> Field:
    """A DDA option, listed in double quotes by its message."""
    return Field(key, "choice", choices=choices, quoted=True, doc=doc)


SOLVER_FIELDS = (
    Field("start", "choice", choices=START_CHOICES, quoted=True, doc="initial contact forces"),
    Field("method", "choice", choices=SOLVER_METHODS, doc="rockdem.core.methods.METHODS"),
    Field(
        "duration", "number", unit="s", positive=True,
        physical=(DURATION_RANGE, "1 ns to ~300 years"), doc="simulated time",
    ),
    Field("dt", "number", unit="s", positive=True, optional=True, then=_check_dt),
    Field("dt_safety", "number", positive=True, hi=1.0, expect="0 < f <= 1", doc="dt / dt_crit"),
    Field(
        "damping", "custom",
        check=lambda s, v, where: damping_table(v, where, "[solver].damping", optional=False),
    ),
    Field("mode", "choice", choices=SOLVER_MODES, doc="quasi-static stops at equilibrium"),
    Field("unbalanced_ratio", "number", positive=True, doc="quasi-static stop criterion"),
)  # fmt: skip

#: The DDA keys (checked for every method: a wrong value is an error anyway).
DDA_FIELDS = (
    Field(
        "k01", "number", nonneg=True, optional=True, hi=1.0,
        expect="0 <= k01 <= 1 (1 dynamic, 0 static)", doc="velocity carry-over",
    ),
    Field("penalty", "number", unit="× E", positive=True, then=_check_penalty),
    Field("shear_ratio", "number", positive=True, hi=1.0, expect="0 < ks/p <= 1"),
    Field(
        "g2", "number", positive=True, hi=0.5,
        expect="0 < g2 <= 0.5 (displacement per step / block radius)",
    ),
    Field(
        "max_penetration", "number", positive=True, hi=0.5,
        expect="0 < ratio <= 0.5 (penetration / block size)",
    ),
    Field("max_oci_iterations", "integer", lo=2, hi=1000, expect="an integer 2 … 1000"),
    _choice("linear_solver", DDA_LINEAR_SOLVERS, "solver of the global equations"),
    _choice("plane", DDA_PLANES, "plane strain or plane stress blocks"),
    _choice("fixed_blocks", DDA_FIXED_BLOCKS, "rigid, or held by penalty fixed points"),
    _choice("cg_preconditioner", DDA_CG_PRECONDITIONERS, "preconditioner of cg"),
    Field("exact_rotation", "bool", doc="exact rotation of the block vertices"),
    Field(
        "cg_tolerance", "number", positive=True, hi=1e-2, hi_open=True,
        expect="a relative residual < 1e-2",
    ),
)  # fmt: skip


@dataclass
class Solver:
    """``[solver]``: method, duration (s) and time-step control.

    ``dt`` (s) explicit step, refused above the critical estimate; otherwise
    ``dt = dt_safety × dt_crit``. ``damping`` is ``"none"`` or a table (see :class:`Damping`).
    ``mode = "quasi-static"`` stops with status ``equilibrium`` once the unbalanced-force ratio
    falls below ``unbalanced_ratio``.

    DDA settings (``method = "dda"``; the other solvers ignore them, so one file serves both):
    ``k01`` velocity carry-over (default 1 dynamic, 0 quasi-static), ``penalty`` contact spring
    as a multiple of the largest Young's modulus (N/m per m = Pa per unit of E), ``shear_ratio``
    shear / normal spring, ``g2`` largest displacement per step / block radius,
    ``max_penetration`` / block size, ``max_oci_iterations``, ``linear_solver``, ``plane``,
    ``exact_rotation``, ``fixed_blocks`` (``"rigid"`` or ``"points"``: held by penalty fixed
    points at their vertices), ``cg_tolerance``, ``cg_preconditioner``. See
    docs/scene-format.md.
    """

    method: str
    duration: float
    dt: float | None = None
    dt_safety: float = 0.5
    damping: Damping | dict | str = "none"
    mode: str = "dynamic"
    unbalanced_ratio: float = 1e-5
    k01: float | None = None
    penalty: float = 50.0
    shear_ratio: float = 0.4
    g2: float = 0.05
    max_penetration: float = 2e-3
    max_oci_iterations: int = 10
    linear_solver: str = "direct"
    plane: str = "strain"
    exact_rotation: bool = True
    fixed_blocks: str = "rigid"
    cg_tolerance: float = 1e-9
    cg_preconditioner: str = "jacobi"
    #: "equilibrium": blocks placed at rest in contact start from the equilibrium of the placed
    #: configuration; "as-placed": from zero contact force (docs/scene-format.md).
    start: str = "equilibrium"

    def __post_init__(self):
        check_fields(self, SOLVER_FIELDS + DDA_FIELDS, "[solver]")

    @property
    def local_damping(self) -> float:
        """Local damping factor, 0 when the scene declares no damping."""
        return self.damping.factor if isinstance(self.damping, Damping) else 0.0
