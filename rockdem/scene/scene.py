"""The declarative scene: what a model contains, validated once, with the names of the file.

A scene file's tables map one to one onto these dataclasses (``[[block]]`` → :class:`Block`,
``[solver]`` → :class:`Solver`, ...), so a scene built in Python reads like the TOML file and is
checked by the same code. Every constructor validates its own values and raises
:class:`~rockdem.core.errors.SceneError` naming the table, the block or joint, the key, the value
found and what was expected (polygons are checked here too: simple ring, positive area);
:meth:`Scene.validate` checks types, unique names, cross references (materials, joints), joint-set
line counts and output counts, and prefixes its errors with the scene's ``source`` file. The
scene is plain data: no arrays, no compiled code.

Units: SI throughout (m, kg, s, Pa; joint stiffness Pa/m; angles in degrees in the input).
"""

from __future__ import annotations

import difflib
import math
import numbers
import warnings
from dataclasses import MISSING, dataclass, field, is_dataclass

import numpy as np

from rockdem.core.errors import SceneError
from rockdem.io.outdir import DEFAULT_MAX_OUTPUT_GB
from rockdem.laws import get_law

SOLVER_METHODS = ("dem", "rbsm", "dda")
SOLVER_MODES = ("dynamic", "quasi-static")
#: DDA: linear solvers, plane condition, treatment of fixed blocks, refused penalty (× E).
DDA_LINEAR_SOLVERS = ("direct", "cg", "splu")
DDA_PLANES = ("strain", "stress")
DDA_FIXED_BLOCKS = ("rigid", "points")
DDA_CG_PRECONDITIONERS = ("jacobi", "sgs")
DDA_MAX_PENALTY = 1e10

# Physical bounds of the input (docs/scene-format.md, "Bounds"). Each is wider than anything a
# rock-mechanics model meets by orders of magnitude; a value outside is a unit error or a typo,
# and it would otherwise end as an overflow, a division by zero or a run of 1e20 steps.
#: Density (kg/m³): from a tenth of the lightest solid foams (~1 kg/m³) to ~4000 × osmium
#: (22 600 kg/m³), which leaves room for the density scaling of quasi-static runs.
DENSITY_RANGE = (0.1, 1e8)
#: Young's modulus (Pa): from a soft gel (1 kPa) to 100 × diamond (1.2e12 Pa).
YOUNG_RANGE = (1e3, 1e14)
#: Duration (s): from 1 ns (wave transit through a millimetre block) to ~300 years (creep).
DURATION_RANGE = (1e-9, 1e10)
#: Most steps ``duration / dt`` an explicit ``dt`` may ask for, even with the run-size override
#: of :mod:`rockdem.model.limits` (1e12 steps of a one-block model take about a day; a smaller dt
#: is a unit error, and step counters beyond int64 cannot be checkpointed).
MAX_DT_STEPS = 1e12
#: Largest |gravity| (m/s²): 10 000 g, beyond any geotechnical centrifuge.
MAX_GRAVITY = 1e5


# --------------------------------------------------------------------------- value checks
def _show(value, limit: int = 80) -> str:
    """``repr`` of a value found in the input, shortened so that a message stays one line."""
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _number(value, key: str, where: str, *, positive=False, nonneg=False, unit="") -> float:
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
    seq = _sequence(value)
    if seq is None or len(seq) != n:
        raise SceneError(
            f"key '{key}' must be a list of {n} numbers{f' ({unit})' if unit else ''}, "
            f"got {_show(value)}",
            where,
        )
    return tuple(_number(v, f"{key}[{k}]", where, unit=unit) for k, v in enumerate(seq))


def _string(value, key: str, where: str) -> str:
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


def _bool(value, key: str, where: str) -> bool:
    if not isinstance(value, bool):
        raise SceneError(f"key '{key}' must be true or false, got {_show(value)}", where)
    return value


def _table_rows(value, key: str, where: str, width: int) -> tuple[tuple[float, ...], ...]:
    seq = _sequence(value)
    if not seq:
        raise SceneError(
            f"key '{key}' must be a non-empty list of rows [t, x, y], got {_show(value)}", where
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


# --------------------------------------------------------------------------- sections
@dataclass
class SceneInfo:
    """``[scene]``: name, dimension and gravity (m/s²; no gravity when ``None``)."""

    name: str = "scene"
    dim: int = 2
    gravity: tuple[float, float] | None = None

    def __post_init__(self):
        where = "[scene]"
        self.name = _name(self.name, "name", where)
        if type(self.dim) is not int or self.dim not in (2, 3):
            raise SceneError(f"key 'dim' = {_show(self.dim)}; expected the integer 2", where)
        if self.dim == 3:
            raise SceneError("key 'dim' = 3: 3D scenes are not supported yet; expected 2", where)
        if self.gravity is not None:
            self.gravity = _vector(self.gravity, "gravity", where, 2, "m/s²")
            if math.hypot(*self.gravity) > MAX_GRAVITY:
                raise SceneError(
                    f"key 'gravity' = {list(self.gravity)} m/s²; expected |g| <= {MAX_GRAVITY:g} "
                    "m/s² (10 000 g; check the units)",
                    where,
                )


@dataclass
class Material:
    """``[[material]]``: density (kg/m³), optional Young's modulus (Pa) and Poisson ratio."""

    name: str
    density: float
    young: float | None = None
    poisson: float | None = None

    def __post_init__(self):
        self.name = _name(self.name, "name", "[[material]]")
        where = f"[[material]] '{self.name}'"
        self.density = _number(self.density, "density", where, positive=True, unit="kg/m³")
        _in_range(self.density, "density", where, DENSITY_RANGE, "kg/m³", "solids: 1 … 22 600")
        if self.young is not None:
            self.young = _number(self.young, "young", where, positive=True, unit="Pa")
            _in_range(self.young, "young", where, YOUNG_RANGE, "Pa", "soft gel to 100 × diamond")
        if self.poisson is not None:
            self.poisson = _number(self.poisson, "poisson", where)
            if not -1.0 < self.poisson < 0.5:
                raise SceneError(f"key 'poisson' = {self.poisson:g}; expected -1 < ν < 0.5", where)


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
                close = difflib.get_close_matches(str(key), accepted, n=1)
                hint = f"did you mean '{close[0]}'? " if close else ""
                raise SceneError(
                    f"unknown key {str(key)!r} for law '{law.name}'; {hint}accepted keys: "
                    + ", ".join(accepted),
                    where,
                )
        # Each law parameter checks its own type, range and finiteness (laws/base.py Param).
        self.params = law.validate(dict(self.params), where)
        if self.between is not None:
            if (
                not isinstance(self.between, list | tuple)
                or len(self.between) != 2
                or not all(isinstance(m, str) for m in self.between)
            ):
                raise SceneError(
                    f"key 'between' must be [material_a, material_b], got {_show(self.between)}",
                    where,
                )
            self.between = tuple(self.between)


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

    def __post_init__(self):
        if self.record is not None:
            self._read_record()
        else:
            for key, default in (("unit", None), ("direction", (1.0, 0.0)), ("g", 9.81)):
                if getattr(self, key) != default:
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
            self.acceleration = _table_rows(self.acceleration, "acceleration", self.where, 3)
        else:
            self.velocity = _table_rows(self.velocity, "velocity", self.where, 3)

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
        d = _vector(self.direction, "direction", self.where, 2)
        norm = math.hypot(*d)
        if not norm > 0.0:
            raise SceneError(
                f"key 'direction' = {list(d)}; expected a non-zero vector [dx, dy]", self.where
            )
        self.direction = (d[0] / norm, d[1] / norm) if norm != 1.0 else d
        t, a = read_record_csv(path, self.unit, self.g, self.where)
        ux, uy = self.direction
        # A zero component stays an exact 0.0 (not -0.0), so a record equal to a table gives
        # bit-identical runs.
        self.acceleration = tuple(
            (float(ti), float(ai) * ux if ux != 0.0 else 0.0, float(ai) * uy if uy != 0.0 else 0.0)
            for ti, ai in zip(t, a, strict=True)
        )

    @property
    def kind(self) -> str:
        return "acceleration" if self.acceleration is not None else "velocity"

    @property
    def table(self) -> tuple:
        return self.acceleration if self.acceleration is not None else self.velocity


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
        where = f"[[block]] '{self.name}'"
        self.material = _string(self.material, "material", where)
        self.vertices = _vertices(self.vertices, "vertices", where)
        self.fixed = _bool(self.fixed, "fixed", where)
        if self.velocity is not None:
            self.velocity = _vector(self.velocity, "velocity", where, 2, "m/s")
        if self.omega is not None:
            self.omega = _number(self.omega, "omega", where, unit="rad/s")
        if isinstance(self.motion, dict):
            self.motion = _from_table(
                Motion, self.motion, f"{where}.motion", extra={"where": f"{where}.motion"}
            )
        if self.motion is not None and not isinstance(self.motion, Motion):
            raise SceneError(f"key 'motion' must be a table, got {_show(self.motion)}", where)
        if self.fixed and self.motion is not None:
            raise SceneError(
                "a block cannot be both fixed and driven by 'motion'; remove one", where
            )
        if self.motion is not None and self.omega is not None:
            raise SceneError(
                f"key 'omega' = {self.omega:g} rad/s on a block driven by 'motion', which "
                "translates without rotating; remove 'omega'",
                where,
            )
        if self.motion is not None and self.motion.kind == "velocity" and self.velocity is not None:
            raise SceneError(
                f"key 'velocity' = {list(self.velocity)} m/s on a block driven by a "
                "'motion.velocity' table, which sets its velocity; remove 'velocity'",
                where,
            )
        if self.fixed and (self.velocity is not None or self.omega is not None):
            key, value = (
                ("velocity", list(self.velocity)) if self.velocity else ("omega", self.omega)
            )
            raise SceneError(
                f"key '{key}' = {value} on a fixed block, which never moves; remove '{key}'", where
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
        where = "[domain]"
        self.material = _string(self.material, "material", where)
        self.vertices = _vertices(self.vertices, "vertices", where)
        self.name = _name(self.name, "name", where)
        if not isinstance(self.fixed_blocks, list | tuple):
            raise SceneError(
                f"key 'fixed_blocks' must be a list of block names, got {_show(self.fixed_blocks)}",
                where,
            )
        self.fixed_blocks = tuple(
            _name(b, f"fixed_blocks[{k}]", where) for k, b in enumerate(self.fixed_blocks)
        )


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
        where = f"[[jointset]] '{self.name or self.joint}'"
        self.angle = _number(self.angle, "angle", where, unit="deg")
        if self.spacing is not None:
            self.spacing = _number(self.spacing, "spacing", where, positive=True, unit="m")
        self.origin = _point(self.origin, "origin", where)
        self._check_nonpersistent(where)

    def _check_nonpersistent(self, where: str) -> None:
        """Trace length, rock bridges and seeded scatter (rockdem.geometry.cutting)."""
        if self.trace_length is not None:
            self.trace_length = _number(
                self.trace_length, "trace_length", where, positive=True, unit="m"
            )
        self.gap = _number(self.gap, "gap", where, nonneg=True, unit="m")
        if self.gap > 0.0 and self.trace_length is None:
            raise SceneError(
                f"key 'gap' = {self.gap:g} m needs 'trace_length' (the joints are persistent "
                "without it)",
                where,
            )
        if self.gap > 0.0 and self.spacing is None:
            raise SceneError(
                f"key 'gap' = {self.gap:g} m: without 'spacing' the set is one trace of "
                "'trace_length' (from 'origin' + 'trace_offset'); remove 'gap'",
                where,
            )
        if self.trace_offset is not None:
            if self.trace_length is None:
                raise SceneError("key 'trace_offset' needs 'trace_length'", where)
            self.trace_offset = _number(self.trace_offset, "trace_offset", where, unit="m")
        self.spacing_scatter = _number(
            self.spacing_scatter, "spacing_scatter", where, nonneg=True, unit="m"
        )
        if self.spacing_scatter > 0.0 and self.spacing is None:
            raise SceneError(
                f"key 'spacing_scatter' = {self.spacing_scatter:g} m needs 'spacing'", where
            )
        self.angle_scatter = _number(
            self.angle_scatter, "angle_scatter", where, nonneg=True, unit="deg"
        )
        if self.angle_scatter > 45.0:
            raise SceneError(
                f"key 'angle_scatter' = {self.angle_scatter:g} deg; expected 0 … 45 (standard "
                "deviation of each joint's angle)",
                where,
            )
        seed = int(self.seed) if isinstance(self.seed, np.integer) else self.seed
        if type(seed) is not int or seed < 0:
            raise SceneError(f"key 'seed' = {_show(self.seed)}; expected an integer >= 0", where)
        self.seed = seed

    @property
    def is_persistent_regular(self) -> bool:
        """True when the set is the plain persistent, evenly spaced family (no randomness)."""
        return (
            self.trace_length is None and self.spacing_scatter == 0.0 and self.angle_scatter == 0.0
        )


# --------------------------------------------------------------------------- slope loads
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
        where = "[water]"
        seq = _sequence(self.surface)
        if seq is None or len(seq) < 2:
            raise SceneError(
                f"key 'surface' must be a list of at least 2 [x, z] points (m), got "
                f"{_show(self.surface)}",
                where,
            )
        self.surface = tuple(_point(p, f"surface[{k}]", where) for k, p in enumerate(seq))
        for k in range(1, len(self.surface)):
            if not self.surface[k][0] > self.surface[k - 1][0]:
                raise SceneError(
                    f"key 'surface[{k}]': x = {self.surface[k][0]:g} m is not after the previous "
                    f"point's {self.surface[k - 1][0]:g} m; x must be strictly increasing",
                    where,
                )
        self.unit_weight = _number(
            self.unit_weight, "unit_weight", where, positive=True, unit="N/m³"
        )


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
        where = f"[[bolt]] '{self.name}'"
        self.a = _point(self.a, "a", where)
        self.b = _point(self.b, "b", where)
        if self.a == self.b:
            raise SceneError(f"keys 'a' and 'b' are the same point {list(self.a)}", where)
        if self.blocks is not None:
            seq = _sequence(self.blocks)
            if seq is None or len(seq) != 2:
                raise SceneError(
                    f"key 'blocks' must be [block_a, block_b], got {_show(self.blocks)}", where
                )
            self.blocks = tuple(_name(v, f"blocks[{k}]", where) for k, v in enumerate(seq))
            if self.blocks[0] == self.blocks[1]:
                raise SceneError(
                    f"key 'blocks' = {list(self.blocks)}: a bolt joins two different blocks",
                    where,
                )
        from rockdem.laws.base import STIFFNESS_RANGE

        self.stiffness = _number(self.stiffness, "stiffness", where, positive=True, unit="N/m")
        _in_range(self.stiffness, "stiffness", where, STIFFNESS_RANGE, "N/m", "see [[joint]] kn")
        self.shear_stiffness = _number(
            self.shear_stiffness, "shear_stiffness", where, nonneg=True, unit="N/m"
        )
        self.yield_force = _strength(self.yield_force, "yield_force", where)
        if self.yield_force <= 0.0:
            raise SceneError(f"key 'yield_force' = {self.yield_force:g} N; expected > 0", where)
        self.pretension = _number(self.pretension, "pretension", where, nonneg=True, unit="N")
        if self.pretension > self.yield_force:
            raise SceneError(
                f"key 'pretension' = {self.pretension:g} N is above 'yield_force' = "
                f"{self.yield_force:g} N",
                where,
            )
        self.spacing = _number(self.spacing, "spacing", where, positive=True, unit="m")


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
        where = "[seismic]"
        for key in ("kh", "kv"):
            v = _number(getattr(self, key), key, where)
            if abs(v) > 2.0:
                raise SceneError(
                    f"key '{key}' = {v:g}; expected a fraction of g, |{key}| <= 2", where
                )
            setattr(self, key, v)


# --------------------------------------------------------------------------- RBSM tables
MESH_CELLS = ("voronoi", "quad", "triangle")
BOND_LAWS = ("kawai",)
BOND_PLANES = ("strain", "stress")


def _strength(value, key: str, where: str) -> float:
    """A strength (Pa) >= 0; ``inf`` means "never fails"."""
    if isinstance(value, float) and math.isinf(value) and value > 0:
        return value
    return _number(value, key, where, nonneg=True, unit="Pa")


def _angle(value, key: str, where: str) -> float:
    v = _number(value, key, where, unit="deg")
    if not 0.0 <= v < 90.0:
        raise SceneError(f"key '{key}' = {v:g} deg; expected 0 <= angle < 90", where)
    return v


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
        where = f"[[mesh]] '{self.name}'"
        self.material = _string(self.material, "material", where)
        self.region = _vertices(self.region, "region", where)
        if self.cells not in MESH_CELLS:
            raise SceneError(
                f"key 'cells' = {_show(self.cells)}; expected one of {', '.join(MESH_CELLS)}",
                where,
            )
        self.size = _number(self.size, "size", where, positive=True, unit="m")
        seed = int(self.seed) if isinstance(self.seed, np.integer) else self.seed
        if type(seed) is not int or seed < 0:
            raise SceneError(f"key 'seed' = {_show(self.seed)}; expected an integer >= 0", where)
        self.seed = seed
        self.min_spacing = _number(self.min_spacing, "min_spacing", where, positive=True)
        if self.min_spacing > 0.8:
            raise SceneError(
                f"key 'min_spacing' = {self.min_spacing:g}; expected 0 < f <= 0.8 (random "
                "sequential adsorption cannot place area/size² sites at a larger spacing)",
                where,
            )
        self.merge_fraction = _number(self.merge_fraction, "merge_fraction", where, nonneg=True)
        if self.merge_fraction >= 1.0:
            raise SceneError(
                f"key 'merge_fraction' = {self.merge_fraction:g}; expected 0 <= f < 1", where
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
        where = f"[[bond]] '{self.name}'"
        if (
            not isinstance(self.between, list | tuple)
            or len(self.between) != 2
            or not all(isinstance(m, str) for m in self.between)
        ):
            raise SceneError(
                f"key 'between' must be [material_a, material_b], got {_show(self.between)}",
                where,
            )
        self.between = tuple(self.between)
        if self.law not in BOND_LAWS:
            raise SceneError(
                f"key 'law' = {_show(self.law)}; expected one of {', '.join(BOND_LAWS)}", where
            )
        if self.plane not in BOND_PLANES:
            raise SceneError(
                f"key 'plane' = {_show(self.plane)}; expected one of {', '.join(BOND_PLANES)}",
                where,
            )
        self.tensile_strength = _strength(self.tensile_strength, "tensile_strength", where)
        self.cohesion = _strength(self.cohesion, "cohesion", where)
        self.friction = _angle(self.friction, "friction", where)
        if self.residual_friction is not None:
            self.residual_friction = _angle(self.residual_friction, "residual_friction", where)
        self.residual_cohesion = _number(
            self.residual_cohesion, "residual_cohesion", where, nonneg=True, unit="Pa"
        )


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
        where = f"[[load]] '{self.name}'" if self.name else "[[load]]"
        self.force = _table_rows(self.force, "force", where, 3)
        if (self.region is None) == (self.blocks is None):
            raise SceneError("give exactly one of 'region' (polygon) or 'blocks' (names)", where)
        if self.region is not None:
            self.region = _vertices(self.region, "region", where)
        else:
            seq = _sequence(self.blocks)
            if not seq:
                raise SceneError(
                    f"key 'blocks' must be a non-empty list of block names, got "
                    f"{_show(self.blocks)}",
                    where,
                )
            self.blocks = tuple(_name(b, f"blocks[{k}]", where) for k, b in enumerate(seq))
        if self.on not in ("area", "edges"):
            raise SceneError(f"key 'on' = {_show(self.on)}; expected 'area' or 'edges'", where)
        if self.on == "edges" and self.region is None:
            raise SceneError("on = 'edges' needs a 'region' holding the loaded edges", where)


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
        where = "[contact]"
        for key in ("rounding", "margin", "tolerance"):
            v = getattr(self, key)
            if v is not None:
                v = _number(v, key, where, positive=True, unit="m")
                from rockdem.geometry.polygon import MAX_COORDINATE

                if v > MAX_COORDINATE:
                    raise SceneError(
                        f"key '{key}' = {v:g} m; expected at most {MAX_COORDINATE:g} m", where
                    )
                setattr(self, key, v)
        self.max_initial_overlap = _number(
            self.max_initial_overlap, "max_initial_overlap", where, positive=True
        )
        self.normal_damping = _number(self.normal_damping, "normal_damping", where, nonneg=True)
        if self.normal_damping > 1.0:
            raise SceneError(
                f"key 'normal_damping' = {self.normal_damping:g}; expected 0 <= β <= 1 "
                "(fraction of critical damping)",
                where,
            )


@dataclass
class Damping:
    """Cundall local damping: F_d = −factor |F| sign(v) per degree of freedom (0 ≤ factor < 1)."""

    kind: str = "local"
    factor: float = 0.8

    def __post_init__(self):
        where = "[solver].damping"
        if self.kind != "local":
            raise SceneError(
                f"key 'kind' = {_show(self.kind)}; expected 'local' (or damping = \"none\")", where
            )
        self.factor = _number(self.factor, "factor", where, nonneg=True)
        if self.factor >= 1.0:
            raise SceneError(f"key 'factor' = {self.factor:g}; expected 0 <= factor < 1", where)


#: ``[solver] start`` values (rockdem/solvers/dem/start.py).
START_CHOICES = ("equilibrium", "as-placed")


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
        where = "[solver]"
        if self.start not in START_CHOICES:
            raise SceneError(
                f"key 'start' = {_show(self.start)}; expected one of "
                + ", ".join(f'"{c}"' for c in START_CHOICES),
                where,
            )
        if self.method not in SOLVER_METHODS:
            raise SceneError(
                f"key 'method' = {_show(self.method)}; expected one of {', '.join(SOLVER_METHODS)}",
                where,
            )
        self.duration = _number(self.duration, "duration", where, positive=True, unit="s")
        _in_range(self.duration, "duration", where, DURATION_RANGE, "s", "1 ns to ~300 years")
        if self.dt is not None:
            self.dt = _number(self.dt, "dt", where, positive=True, unit="s")
            if self.duration / self.dt > MAX_DT_STEPS:
                raise SceneError(
                    f"key 'dt' = {_g(self.dt)} s would take {self.duration / self.dt:.3g} steps "
                    f"over duration = {self.duration:g} s; expected at most {MAX_DT_STEPS:g} "
                    f"steps, dt >= {self.duration / MAX_DT_STEPS:g} s (check the units, or omit "
                    "dt)",
                    where,
                )
        self.dt_safety = _number(self.dt_safety, "dt_safety", where, positive=True)
        if self.dt_safety > 1.0:
            raise SceneError(f"key 'dt_safety' = {self.dt_safety:g}; expected 0 < f <= 1", where)
        if isinstance(self.damping, str):
            if self.damping != "none":
                raise SceneError(
                    f"key 'damping' = {_show(self.damping)}; expected \"none\" or "
                    '{kind = "local", factor = 0.8}',
                    where,
                )
        elif isinstance(self.damping, dict):
            self.damping = _from_table(Damping, self.damping, "[solver].damping")
        elif not isinstance(self.damping, Damping):
            raise SceneError(
                f"key 'damping' must be \"none\" or a table, got {_show(self.damping)}", where
            )
        if self.mode not in SOLVER_MODES:
            raise SceneError(
                f"key 'mode' = {_show(self.mode)}; expected one of {', '.join(SOLVER_MODES)}", where
            )
        self.unbalanced_ratio = _number(
            self.unbalanced_ratio, "unbalanced_ratio", where, positive=True
        )
        self._check_dda(where)

    def _check_dda(self, where: str) -> None:
        """The DDA keys (checked for every method: a wrong value is an error anyway)."""
        if self.k01 is not None:
            self.k01 = _number(self.k01, "k01", where, nonneg=True)
            if self.k01 > 1.0:
                raise SceneError(
                    f"key 'k01' = {self.k01:g}; expected 0 <= k01 <= 1 (1 dynamic, 0 static)",
                    where,
                )
        self.penalty = _number(self.penalty, "penalty", where, positive=True, unit="× E")
        if self.penalty >= DDA_MAX_PENALTY:
            raise SceneError(
                f"key 'penalty' = {self.penalty:g} × E is ill-conditioned: the contact springs "
                f"would be {self.penalty:.0e} times stiffer than the blocks and the solve would "
                f"lose about {math.log10(self.penalty):.0f} of its 16 digits; expected "
                f"penalty < {DDA_MAX_PENALTY:g} (10 … 1e4 works well)",
                where,
            )
        self.shear_ratio = _number(self.shear_ratio, "shear_ratio", where, positive=True)
        if self.shear_ratio > 1.0:
            raise SceneError(
                f"key 'shear_ratio' = {self.shear_ratio:g}; expected 0 < ks/p <= 1", where
            )
        self.g2 = _number(self.g2, "g2", where, positive=True)
        if self.g2 > 0.5:
            raise SceneError(
                f"key 'g2' = {self.g2:g}; expected 0 < g2 <= 0.5 (displacement per step / "
                "block radius)",
                where,
            )
        self.max_penetration = _number(
            self.max_penetration, "max_penetration", where, positive=True
        )
        if self.max_penetration > 0.5:
            raise SceneError(
                f"key 'max_penetration' = {self.max_penetration:g}; expected 0 < ratio <= 0.5 "
                "(penetration / block size)",
                where,
            )
        n = self.max_oci_iterations
        n = int(n) if isinstance(n, np.integer) else n
        if type(n) is not int or not 2 <= n <= 1000:
            raise SceneError(
                f"key 'max_oci_iterations' = {_show(self.max_oci_iterations)}; expected an "
                "integer 2 … 1000",
                where,
            )
        self.max_oci_iterations = n
        for key, allowed in (
            ("linear_solver", DDA_LINEAR_SOLVERS),
            ("plane", DDA_PLANES),
            ("fixed_blocks", DDA_FIXED_BLOCKS),
            ("cg_preconditioner", DDA_CG_PRECONDITIONERS),
        ):
            value = getattr(self, key)
            if value not in allowed:
                raise SceneError(
                    f"key '{key}' = {_show(value)}; expected one of "
                    + ", ".join(f'"{a}"' for a in allowed),
                    where,
                )
        self.exact_rotation = _bool(self.exact_rotation, "exact_rotation", where)
        self.cg_tolerance = _number(self.cg_tolerance, "cg_tolerance", where, positive=True)
        if self.cg_tolerance >= 1e-2:
            raise SceneError(
                f"key 'cg_tolerance' = {self.cg_tolerance:g}; expected a relative residual < 1e-2",
                where,
            )

    @property
    def local_damping(self) -> float:
        """Local damping factor, 0 when the scene declares no damping."""
        return self.damping.factor if isinstance(self.damping, Damping) else 0.0


#: Wall-clock interval of checkpoints when ``[output] checkpoint`` is not given (s).
DEFAULT_CHECKPOINT_SECONDS = 60.0


@dataclass
class Checkpoints:
    """``[output] checkpoint = {every_seconds = T, every_steps = N}``: write ``checkpoint.npz``
    every T s of wall time and/or every N steps (whichever comes first; at least one), and
    always at the end of the run (also when it stops unstable, with the last good state)."""

    every_seconds: float | None = None
    every_steps: int | None = None

    def __post_init__(self):
        where = "[output].checkpoint"
        if self.every_seconds is not None:
            self.every_seconds = _number(
                self.every_seconds, "every_seconds", where, positive=True, unit="s"
            )
        if self.every_steps is not None:
            v = self.every_steps
            if isinstance(v, np.integer):
                v = int(v)
            if type(v) is not int or v < 1:
                raise SceneError(
                    f"key 'every_steps' = {_show(self.every_steps)}; expected an integer >= 1",
                    where,
                )
            self.every_steps = v
        if self.every_seconds is None and self.every_steps is None:
            raise SceneError(
                "give 'every_seconds' (wall time, s) and/or 'every_steps', or write "
                'checkpoint = "none"',
                where,
            )


@dataclass
class Output:
    """``[output]``: history ``interval`` (s, default duration/100), VTK ``frame_interval`` (s,
    default the larger of interval and duration/50), ``figure`` and ``contacts`` (write contact
    points and forces with each frame), ``checkpoint`` (a :class:`Checkpoints` table, default
    every 60 s of wall time; ``"none"`` or None: no checkpoint files), ``max_output_gb``
    (largest predicted size of the outputs, GB = 1e9 bytes; a larger run is refused before it
    starts)."""

    interval: float | None = None
    frame_interval: float | None = None
    figure: bool = True
    contacts: bool = True
    checkpoint: Checkpoints | dict | str | None = field(
        default_factory=lambda: Checkpoints(every_seconds=DEFAULT_CHECKPOINT_SECONDS)
    )
    max_output_gb: float = DEFAULT_MAX_OUTPUT_GB

    def __post_init__(self):
        where = "[output]"
        self.max_output_gb = _number(
            self.max_output_gb, "max_output_gb", where, positive=True, unit="GB"
        )
        for key in ("interval", "frame_interval"):
            v = getattr(self, key)
            if v is not None:
                setattr(self, key, _number(v, key, where, positive=True, unit="s"))
        self.figure = _bool(self.figure, "figure", where)
        self.contacts = _bool(self.contacts, "contacts", where)
        if isinstance(self.checkpoint, str):
            if self.checkpoint != "none":
                raise SceneError(
                    f"key 'checkpoint' = {_show(self.checkpoint)}; expected \"none\" or "
                    "{every_seconds = 60} / {every_steps = 10000}",
                    where,
                )
            self.checkpoint = None
        elif isinstance(self.checkpoint, dict):
            self.checkpoint = _from_table(Checkpoints, self.checkpoint, "[output].checkpoint")
        elif self.checkpoint is not None and not isinstance(self.checkpoint, Checkpoints):
            raise SceneError(
                f"key 'checkpoint' must be \"none\" or a table, got {_show(self.checkpoint)}",
                where,
            )


#: Most history records / VTK frames one run may write (a smaller interval is surely a typo).
MAX_HISTORY_RECORDS = 1_000_000
MAX_FRAMES = 100_000
#: Most lines one [[jointset]] may draw across the domain (same limit as the cutter's).
MAX_JOINTSET_LINES = 100_000

_PARTS = {
    "solver": (Solver, False),
    "scene": (SceneInfo, False),
    "contact": (Contact, False),
    "output": (Output, False),
    "materials": (Material, True),
    "joints": (Joint, True),
    "blocks": (Block, True),
    "jointsets": (JointSet, True),
    "meshes": (Mesh, True),
    "bonds": (Bond, True),
    "loads": (Load, True),
    "bolts": (Bolt, True),
}


@dataclass
class Scene:
    """A whole model. Build it from a file with :func:`rockdem.load_scene` or in Python with the
    same names; :meth:`validate` is called by :func:`rockdem.run`. Errors raised by
    :meth:`validate` start with ``source`` (the file name) when it is set."""

    solver: Solver
    materials: list[Material] = field(default_factory=list)
    joints: list[Joint] = field(default_factory=list)
    blocks: list[Block] = field(default_factory=list)
    scene: SceneInfo = field(default_factory=SceneInfo)
    domain: Domain | None = None
    jointsets: list[JointSet] = field(default_factory=list)
    contact: Contact = field(default_factory=Contact)
    output: Output = field(default_factory=Output)
    source: str | None = None
    meshes: list[Mesh] = field(default_factory=list)
    bonds: list[Bond] = field(default_factory=list)
    loads: list[Load] = field(default_factory=list)
    water: Water | None = None
    bolts: list[Bolt] = field(default_factory=list)
    seismic: Seismic | None = None
    #: ``[[stage]]`` tables (rockdem.scene.stages.Stage), run in order by rockdem.runner.stages.
    stages: list = field(default_factory=list)

    def validate(self, *, recheck: bool = True) -> Scene:
        """Check types, names, cross references and output counts; return self.

        With ``recheck`` (the default) every table's own checks run again first, so that a
        value edited after construction (``scene.materials[0].density = -5``) is refused like
        the same value in a file. (:func:`rockdem.scene_from_dict` skips this for the tables it
        has just built.)
        """
        try:
            self._validate(recheck)
        except SceneError as err:
            raise with_source(err, self.source) from None
        return self

    def _validate(self, recheck: bool = True) -> None:
        for attr, (cls, many) in _PARTS.items():
            value = getattr(self, attr)
            items = value if many and isinstance(value, list | tuple) else [value]
            if many and not isinstance(value, list | tuple):
                raise SceneError(f"Scene.{attr} must be a list of {cls.__name__}, got {value!r}")
            for v in items:
                if not isinstance(v, cls):
                    raise SceneError(f"Scene.{attr} must hold {cls.__name__} objects, got {v!r}")
        if self.domain is not None and not isinstance(self.domain, Domain):
            raise SceneError(f"Scene.domain must be a Domain or None, got {self.domain!r}")
        if recheck:
            _recheck_tables(self)
        _unique([m.name for m in self.materials], "[[material]]", "material")
        _unique([j.name for j in self.joints], "[[joint]]", "joint")
        _unique([b.name for b in self.blocks], "[[block]]", "block")
        _unique([s.name for s in self.jointsets if s.name is not None], "[[jointset]]", "jointset")
        materials = {m.name for m in self.materials}
        joints = {j.name for j in self.joints}
        if not self.blocks and self.domain is None and not self.meshes:
            raise SceneError(
                "the scene has no [[block]], [domain] or [[mesh]]; nothing to simulate"
            )
        for b in self.blocks:
            if b.material not in materials:
                raise SceneError(
                    f"key 'material' = {b.material!r} is not a defined material; defined "
                    f"materials: {', '.join(sorted(materials)) or 'none'}",
                    f"[[block]] '{b.name}'",
                )
        if self.domain is not None and self.domain.material not in materials:
            raise SceneError(
                f"key 'material' = {self.domain.material!r} is not a defined material; defined "
                f"materials: {', '.join(sorted(materials)) or 'none'}",
                "[domain]",
            )
        if self.jointsets and self.domain is None:
            s = self.jointsets[0]
            raise SceneError(
                "a [[jointset]] needs a [domain] to cut; add a [domain] or remove the jointset",
                f"[[jointset]] '{s.name or s.joint}'",
            )
        for s in self.jointsets:
            where = f"[[jointset]] '{s.name or s.joint}'"
            if s.joint not in joints:
                raise SceneError(
                    f"key 'joint' = {s.joint!r} is not a defined joint; defined joints: "
                    f"{', '.join(sorted(joints)) or 'none'}",
                    where,
                )
            if s.spacing is not None:
                n = _jointset_line_count(self.domain.vertices, s)
                if not n <= MAX_JOINTSET_LINES:
                    raise SceneError(
                        f"key 'spacing' = {s.spacing:g} m gives {n:.3g} joints across the "
                        f"domain; expected at most {MAX_JOINTSET_LINES} (check the units)",
                        where,
                    )
        set_joints = {s.joint for s in self.jointsets}
        pairs: dict[frozenset, str] = {}
        defaults = []
        for j in self.joints:
            if j.between is not None:
                for m in j.between:
                    if m not in materials:
                        raise SceneError(
                            f"key 'between' = {list(j.between)} names unknown material {m!r}; "
                            f"defined materials: {', '.join(sorted(materials)) or 'none'}",
                            f"[[joint]] '{j.name}'",
                        )
                key = frozenset(j.between)
                if key in pairs:
                    raise SceneError(
                        f"key 'between' = {list(j.between)}: these materials already have "
                        f"joint '{pairs[key]}'",
                        f"[[joint]] '{j.name}'",
                    )
                pairs[key] = j.name
            elif j.name not in set_joints:
                defaults.append(j.name)
        if len(defaults) > 1:
            raise SceneError(
                f"several default joints {defaults}: give all but one a 'between' "
                "or use them in a [[jointset]]",
                "[[joint]]",
            )
        _validate_rbsm_tables(self, materials)
        _validate_slope_loads(self)
        _check_output_counts(self.solver.duration, self.output)
        if self.stages:
            from rockdem.scene.stages import validate_stages

            validate_stages(self)


def _recheck(table) -> None:
    """Run a table's own checks again (its ``__post_init__``, which is idempotent), and those of
    the tables it holds (a motion, damping, checkpoint settings)."""
    if isinstance(table, Motion) and table.record is not None:
        # The record was read once (its file need not be there any more); check the table.
        table.acceleration = _table_rows(table.acceleration, "acceleration", table.where, 3)
        return
    if isinstance(table, Joint) and isinstance(table.params, dict):
        # A named option (e.g. evolution = "aging") is stored as its index: give the checks
        # the name back, as the file wrote it.
        try:
            choices = {p.name: p.choices for p in get_law(table.law).params if p.choices}
        except SceneError:
            choices = {}  # an unknown law: __post_init__ says so
        table.params = {
            k: choices[k][int(v)]
            if k in choices and isinstance(v, float) and v in range(len(choices[k]))
            else v
            for k, v in table.params.items()
        }
    table.__post_init__()
    for attr in ("motion", "damping", "checkpoint"):
        inner = getattr(table, attr, None)
        if is_dataclass(inner):
            _recheck(inner)


def _recheck_tables(scene: Scene) -> None:
    for attr, (_cls, many) in _PARTS.items():
        for table in getattr(scene, attr) if many else [getattr(scene, attr)]:
            _recheck(table)
    for table in (scene.domain, scene.water, scene.seismic):
        if table is not None:
            _recheck(table)


def _validate_slope_loads(scene: Scene) -> None:
    """[water], [[bolt]] and [seismic]: types, names, gravity and solver support."""
    for attr, cls in (("water", Water), ("seismic", Seismic)):
        value = getattr(scene, attr)
        if value is not None and not isinstance(value, cls):
            raise SceneError(f"Scene.{attr} must be a {cls.__name__} or None, got {value!r}")
    _unique([b.name for b in scene.bolts], "[[bolt]]", "bolt")
    g = scene.scene.gravity
    if scene.water is not None and (g is None or g[0] != 0.0 or not g[1] < 0.0):
        raise SceneError(
            f"[water] needs [scene] gravity = [0.0, -g] (vertical = y); gravity is "
            f"{list(g) if g is not None else 'not declared'}",
            "[water]",
        )
    if scene.seismic is not None and (g is None or not any(g)):
        raise SceneError(
            "[seismic] coefficients are fractions of g: declare [scene] gravity", "[seismic]"
        )
    method = scene.solver.method
    for present, table in ((scene.water is not None, "[water]"), (bool(scene.bolts), "[[bolt]]")):
        if present and method not in ("dem", "dda"):
            raise SceneError(
                f"{table} is applied by the DEM and DDA solvers only (method = 'dem' or 'dda'); "
                f"the '{method}' solver cannot apply these configuration-dependent loads yet",
                table,
            )


def _validate_rbsm_tables(scene: Scene, materials: set) -> None:
    """Cross references of [[mesh]], [[bond]] and [[load]] (see docs/rbsm.md)."""
    _unique([m.name for m in scene.meshes], "[[mesh]]", "mesh")
    _unique([b.name for b in scene.bonds], "[[bond]]", "bond")
    for m in scene.meshes:
        if m.material not in materials:
            raise SceneError(
                f"key 'material' = {m.material!r} is not a defined material; defined "
                f"materials: {', '.join(sorted(materials)) or 'none'}",
                f"[[mesh]] '{m.name}'",
            )
    by_name = {m.name: m for m in scene.materials}
    pairs: dict[frozenset, str] = {}
    for b in scene.bonds:
        where = f"[[bond]] '{b.name}'"
        for m in b.between:
            if m not in materials:
                raise SceneError(
                    f"key 'between' = {list(b.between)} names unknown material {m!r}; "
                    f"defined materials: {', '.join(sorted(materials)) or 'none'}",
                    where,
                )
        key = frozenset(b.between)
        if key in pairs:
            raise SceneError(
                f"key 'between' = {list(b.between)}: these materials already have bond "
                f"'{pairs[key]}'",
                where,
            )
        pairs[key] = b.name
        elastic = [m for m in b.between if by_name[m].young is not None]
        if not elastic:
            raise SceneError(
                f"materials {list(b.between)} both lack 'young': a bond needs at least one "
                "elastic material (a material without 'young' is rigid)",
                where,
            )
        for m in elastic:
            nu = by_name[m].poisson
            if nu is None:
                raise SceneError(
                    f"material {m!r} has 'young' but no 'poisson'; the bond stiffness needs both",
                    where,
                )
            if b.plane == "strain" and nu >= 0.5:
                raise SceneError(
                    f"material {m!r} has poisson = {nu:g}: plane-strain springs need ν < 0.5",
                    where,
                )
    method = scene.solver.method
    if scene.bonds and method not in ("rbsm", "dem", "dda"):
        raise SceneError(
            f"[[bond]] tables are used by [solver] method = 'rbsm' (static), 'dem' and 'dda' "
            f"only; method {method!r} cannot carry bonds (see docs/rbsm.md)",
            f"[[bond]] '{scene.bonds[0].name}'",
        )
    if scene.loads and method != "rbsm":
        raise SceneError(
            f"[[load]] tables are used by [solver] method = 'rbsm' only so far (method is "
            f"{method!r})",
            "[[load]]",
        )


def _check_output_counts(duration: float, out: Output) -> None:
    """Refuse output intervals that would write absurd numbers of records or frames."""
    interval = out.interval or duration / 100.0
    frame_interval = out.frame_interval or max(interval, duration / 50.0)
    for key, value, limit, what in (
        ("interval", interval, MAX_HISTORY_RECORDS, "history records"),
        ("frame_interval", frame_interval, MAX_FRAMES, "VTK frames"),
    ):
        if duration / value > limit:
            raise SceneError(
                f"key '{key}' = {value:g} s gives {duration / value:.3g} {what} over "
                f"[solver] duration = {duration:g} s; expected at most {limit} "
                f"(set a larger '{key}')",
                "[output]",
            )


def with_source(err: SceneError, source: str | None) -> SceneError:
    """``err`` with the file name ``source`` in front of its location (once)."""
    if not source or (err.where or "").startswith(source):
        return err
    return SceneError(err.detail, f"{source}: {err.where}" if err.where else source)


def _jointset_line_count(domain_vertices, s: JointSet) -> float:
    """Number of lines of joint set ``s`` across the domain (a float: may be huge)."""
    a = math.radians(s.angle)
    nx, ny = -math.sin(a), math.cos(a)
    offsets = [(x - s.origin[0]) * nx + (y - s.origin[1]) * ny for x, y in domain_vertices]
    return (max(offsets) - min(offsets)) / s.spacing


def _unique(names: list[str], table: str, what: str) -> None:
    seen = set()
    for n in names:
        if n in seen:
            raise SceneError(
                f"duplicate {what} name {n!r}; {what} names must be unique", f"{table} '{n}'"
            )
        seen.add(n)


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
            close = difflib.get_close_matches(str(key), names, n=1)
            hint = f"did you mean '{close[0]}'? " if close else ""
            raise SceneError(
                f"unknown key {str(key)!r}; {hint}accepted keys: {', '.join(names)}", where
            )
    required = [
        f.name
        for f in cls.__dataclass_fields__.values()
        if f.default is MISSING and f.default_factory is MISSING and f.name in names
    ]
    for key in required:
        if key not in table:
            raise SceneError(f"missing required key '{key}'", where)
    return cls(**table, **(extra or {}))
