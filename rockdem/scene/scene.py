"""The declarative scene: what a model contains, validated once, with the names of the file.

A scene file's tables map one to one onto dataclasses (``[[block]]`` → :class:`Block`,
``[solver]`` → :class:`Solver`, ...; one module of :mod:`rockdem.scene` per section), so a scene
built in Python reads like the TOML file and is checked by the same code. Every constructor
validates its own values against its field table (:mod:`rockdem.scene.schema`) and raises
:class:`~rockdem.core.errors.SceneError` naming the table, the block or joint, the key, the value
found and what was expected (polygons are checked here too: simple ring, positive area);
:meth:`Scene.validate` checks types, unique names, cross references (materials, joints), joint-set
line counts, what the solver method can run (:data:`rockdem.core.methods.METHODS`) and output
counts, and prefixes its errors with the scene's ``source`` file. The scene is plain data: no
arrays, no compiled code.

The dataclass names, field names, field order and defaults are what the checkpoint fingerprint
hashes (rockdem/io/checkpoint.py): changing any of them stops existing checkpoints resuming.

Units: SI throughout (m, kg, s, Pa; joint stiffness Pa/m; angles in degrees in the input).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, is_dataclass

from rockdem.core.errors import SceneError
from rockdem.core.methods import METHODS, methods_with
from rockdem.laws import get_law
from rockdem.scene.blocks import Block, Domain, Motion
from rockdem.scene.checks import _sequence, _show, _unique, _vector, with_source
from rockdem.scene.dims import NEEDS_3D, validate_dimension
from rockdem.scene.joints import Joint, JointSet, jointset_line_count
from rockdem.scene.loads import Bolt, Load, Seismic, Water
from rockdem.scene.materials import Material
from rockdem.scene.mesh import Bond, Mesh
from rockdem.scene.output import Checkpoints, Output, check_output_counts
from rockdem.scene.scene3d import Block3D, Domain3D, JointSet3D, jointset_plane_count
from rockdem.scene.schema import Field, check_fields
from rockdem.scene.solver import Contact, Solver

# Checkpoints stays reachable as rockdem.scene.scene.Checkpoints (older code and tests use it).
__all__ = ["Checkpoints", "Scene", "SceneInfo", "with_source"]

#: Largest |gravity| (m/s²): 10 000 g, beyond any geotechnical centrifuge.
MAX_GRAVITY = 1e5
#: Most lines one [[jointset]] may draw across the domain (same limit as the cutter's).
MAX_JOINTSET_LINES = 100_000


def _dim(info: SceneInfo, value, where: str) -> int:
    if type(value) is not int or value not in (2, 3):
        raise SceneError(f"key 'dim' = {_show(value)}; expected the integer 2 or 3", where)
    return value


def _gravity(info: SceneInfo, value, where: str) -> tuple:
    """``gravity``: [gx, gy] in 2D, [gx, gy, gz] in 3D (m/s²)."""
    if info.dim == 3:
        from rockdem.scene.checks3d import _vector3

        return _vector3(value, "gravity", where, "m/s²", "[gx, gy, gz]")
    seq = _sequence(value)
    if seq is not None and len(seq) == 3:
        raise SceneError(
            f"key 'gravity' must be a list of 2 numbers (m/s²), got {_show(value)}; {NEEDS_3D}",
            where,
        )
    return _vector(value, "gravity", where, 2, "m/s²")


def _check_gravity(info: SceneInfo, where: str) -> None:
    if info.gravity is not None and math.hypot(*info.gravity) > MAX_GRAVITY:
        raise SceneError(
            f"key 'gravity' = {list(info.gravity)} m/s²; expected |g| <= {MAX_GRAVITY:g} "
            "m/s² (10 000 g; check the units)",
            where,
        )


SCENE_FIELDS = (
    Field("name", "name", doc="name of the scene (outputs, figures)"),
    Field("dim", "custom", check=_dim, doc="dimension (2 or 3)"),
    Field(
        "gravity", "custom", unit="m/s²", optional=True, check=_gravity, then=_check_gravity,
        doc="gravity vector ([gx, gy] in 2D, [gx, gy, gz] in 3D); none: no gravity",
    ),
)  # fmt: skip


@dataclass
class SceneInfo:
    """``[scene]``: name, dimension (2, or 3: rockdem.scene.scene3d) and gravity (m/s²; 2 or
    3 components; no gravity when ``None``)."""

    name: str = "scene"
    dim: int = 2
    gravity: tuple[float, ...] | None = None

    def __post_init__(self):
        check_fields(self, SCENE_FIELDS, "[scene]")


_PARTS = {
    "solver": (Solver, False),
    "scene": (SceneInfo, False),
    "contact": (Contact, False),
    "output": (Output, False),
    "materials": (Material, True),
    "joints": (Joint, True),
    "blocks": ((Block, Block3D), True),
    "jointsets": ((JointSet, JointSet3D), True),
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
        _check_types(self)
        if recheck:
            _recheck_tables(self)
        validate_dimension(self)
        _unique([m.name for m in self.materials], "[[material]]", "material")
        _unique([j.name for j in self.joints], "[[joint]]", "joint")
        _unique([b.name for b in self.blocks], "[[block]]", "block")
        _unique([s.name for s in self.jointsets if s.name is not None], "[[jointset]]", "jointset")
        materials = {m.name for m in self.materials}
        if not self.blocks and self.domain is None and not self.meshes:
            raise SceneError(
                "the scene has no [[block]], [domain] or [[mesh]]; nothing to simulate"
            )
        for b in self.blocks:
            _check_material(b.material, materials, f"[[block]] '{b.name}'")
        if self.domain is not None:
            _check_material(self.domain.material, materials, "[domain]")
        _validate_jointsets(self)
        _validate_joint_assignment(self, materials)
        _validate_rbsm_tables(self, materials)
        _validate_slope_loads(self)
        check_output_counts(self.solver.duration, self.output)
        if self.stages:
            from rockdem.scene.stages import validate_stages

            validate_stages(self)


def _check_types(scene: Scene) -> None:
    """Every table attribute holds its dataclass (a list of them for ``[[...]]`` tables)."""
    for attr, (cls, many) in _PARTS.items():
        value = getattr(scene, attr)
        # 2D and 3D tables (Block, Block3D) are both accepted here; validate_dimension matches
        # them to [scene] dim. Messages name the 2D class, as before 3D.
        named = (cls[0] if isinstance(cls, tuple) else cls).__name__
        items = value if many and isinstance(value, list | tuple) else [value]
        if many and not isinstance(value, list | tuple):
            raise SceneError(f"Scene.{attr} must be a list of {named}, got {value!r}")
        for v in items:
            if not isinstance(v, cls):
                raise SceneError(f"Scene.{attr} must hold {named} objects, got {v!r}")
    if scene.domain is not None and not isinstance(scene.domain, Domain | Domain3D):
        raise SceneError(f"Scene.domain must be a Domain or None, got {scene.domain!r}")


def _defined(names) -> str:
    return ", ".join(sorted(names)) or "none"


def _check_material(name: str, materials: set, where: str) -> None:
    if name not in materials:
        raise SceneError(
            f"key 'material' = {name!r} is not a defined material; defined "
            f"materials: {_defined(materials)}",
            where,
        )


def _check_pair(between, materials: set, where: str) -> None:
    """Both materials of a ``between`` pair are defined."""
    for m in between:
        if m not in materials:
            raise SceneError(
                f"key 'between' = {list(between)} names unknown material {m!r}; "
                f"defined materials: {_defined(materials)}",
                where,
            )


def _register_pair(pairs: dict, table, materials: set, where: str, what: str) -> None:
    """Record the ``between`` pair of a joint or bond in ``pairs``: both materials defined, and
    no other table of that kind for the same pair."""
    _check_pair(table.between, materials, where)
    key = frozenset(table.between)
    if key in pairs:
        raise SceneError(
            f"key 'between' = {list(table.between)}: these materials already have {what} "
            f"'{pairs[key]}'",
            where,
        )
    pairs[key] = table.name


def _validate_jointsets(scene: Scene) -> None:
    """A [[jointset]] cuts the [domain] with a defined joint, in a bounded number of lines."""
    joints = {j.name for j in scene.joints}
    if scene.jointsets and scene.domain is None:
        s = scene.jointsets[0]
        raise SceneError(
            "a [[jointset]] needs a [domain] to cut; add a [domain] or remove the jointset",
            f"[[jointset]] '{s.name or s.joint}'",
        )
    for s in scene.jointsets:
        where = f"[[jointset]] '{s.name or s.joint}'"
        if s.joint not in joints:
            raise SceneError(
                f"key 'joint' = {s.joint!r} is not a defined joint; defined joints: "
                f"{_defined(joints)}",
                where,
            )
        if s.spacing is not None:
            count = jointset_plane_count if isinstance(s, JointSet3D) else jointset_line_count
            n = count(scene.domain.vertices, s)
            if not n <= MAX_JOINTSET_LINES:
                raise SceneError(
                    f"key 'spacing' = {s.spacing:g} m gives {n:.3g} joints across the "
                    f"domain; expected at most {MAX_JOINTSET_LINES} (check the units)",
                    where,
                )


def _validate_joint_assignment(scene: Scene, materials: set) -> None:
    """Each material pair has at most one joint, and at most one joint is the default."""
    set_joints = {s.joint for s in scene.jointsets}
    pairs: dict[frozenset, str] = {}
    defaults = []
    for j in scene.joints:
        if j.between is not None:
            _register_pair(pairs, j, materials, f"[[joint]] '{j.name}'", "joint")
        elif j.name not in set_joints:
            defaults.append(j.name)
    if len(defaults) > 1:
        raise SceneError(
            f"several default joints {defaults}: give all but one a 'between' "
            "or use them in a [[jointset]]",
            "[[joint]]",
        )


def _recheck(table) -> None:
    """Run a table's own checks again (its ``__post_init__``, which is idempotent), and those of
    the tables it holds (a motion, damping, checkpoint settings)."""
    if isinstance(table, Motion) and table.record is not None:
        # The record was read once (its file need not be there any more); check the table.
        table.acceleration = table._rows(table.acceleration, "acceleration")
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


def _listed(names, quote: str = "'", last: str = " or ") -> str:
    """``'a', 'b' or 'c'``: method names for a message, in :data:`METHODS` order."""
    quoted = [f"{quote}{n}{quote}" for n in names]
    return quoted[0] if len(quoted) == 1 else ", ".join(quoted[:-1]) + last + quoted[-1]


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
    able = methods_with("slope_loads")
    for present, table in ((scene.water is not None, "[water]"), (bool(scene.bolts), "[[bolt]]")):
        if present and method not in able:
            raise SceneError(
                f"{table} is applied by the {' and '.join(n.upper() for n in able)} solvers "
                f"only (method = {_listed(able)}); the '{method}' solver cannot apply these "
                "configuration-dependent loads yet",
                table,
            )


def _validate_bond(b: Bond, by_name: dict, where: str) -> None:
    """The materials of a bond give it a stiffness (at least one elastic, with ν)."""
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


def _validate_rbsm_tables(scene: Scene, materials: set) -> None:
    """Cross references of [[mesh]], [[bond]] and [[load]] (see docs/rbsm.md)."""
    _unique([m.name for m in scene.meshes], "[[mesh]]", "mesh")
    _unique([b.name for b in scene.bonds], "[[bond]]", "bond")
    for m in scene.meshes:
        _check_material(m.material, materials, f"[[mesh]] '{m.name}'")
    by_name = {m.name: m for m in scene.materials}
    pairs: dict[frozenset, str] = {}
    for b in scene.bonds:
        where = f"[[bond]] '{b.name}'"
        _register_pair(pairs, b, materials, where, "bond")
        _validate_bond(b, by_name, where)
    method = scene.solver.method
    bonded = methods_with("bonds")
    if scene.bonds and method not in bonded:
        # Static methods first, as "'rbsm' (static), 'dem' and 'dda'".
        order = sorted(bonded, key=lambda n: not METHODS[n].static)
        listed = [f"'{n}'" + (" (static)" if METHODS[n].static else "") for n in order]
        raise SceneError(
            f"[[bond]] tables are used by [solver] method = "
            f"{', '.join(listed[:-1]) + ' and ' + listed[-1] if len(listed) > 1 else listed[0]} "
            f"only; method {method!r} cannot carry bonds (see docs/rbsm.md)",
            f"[[bond]] '{scene.bonds[0].name}'",
        )
    loaded = methods_with("face_loads")
    if scene.loads and method not in loaded:
        raise SceneError(
            f"[[load]] tables are used by [solver] method = {_listed(loaded)} only so far "
            f"(method is {method!r})",
            "[[load]]",
        )
