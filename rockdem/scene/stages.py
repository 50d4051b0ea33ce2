"""``[[stage]]``: the schema of a staged analysis (what each stage changes and how it solves).

A scene with ``[[stage]]`` tables is run stage by stage (:mod:`rockdem.runner.stages`); each stage
starts from the state the previous one ended in. What a stage may change follows what a UDEC /
3DEC user changes between stages:

* ``solve = "equilibrium"`` (quasi-static: damped, stops once the unbalanced-force ratio is below
  ``unbalanced_ratio``; UDEC's ``SOLVE``) or ``"dynamic"`` (run for ``duration``: ``CYCLE`` /
  ``SOLVE age``), ``duration`` (s; for an equilibrium stage the most stage time allowed),
  ``unbalanced_ratio``, ``damping`` (this stage only);
* ``remove = ["name", "pattern*"]``: excavation (blocks removed for good; shell patterns);
* ``[stage.joint.<name>]``: new law parameters of a joint (kept for later stages);
* ``water`` (a ``[water]`` table, or ``"none"``), ``seismic`` (a ``[seismic]`` table, or
  ``"none"``): kept until a later stage changes them;
* ``[[stage.bolt]]``: bolts installed at the start of the stage (in the positions the blocks
  have then), ``remove_bolts = [names]``;
* ``[stage.motion.<block>]``: a base motion (a ``motion`` table: ``record``, ``acceleration``
  or ``velocity``) of a fixed block for this stage only, in stage time (t = 0 at the stage's
  start); the block is fixed again where it stopped in later stages unless they give it one;
* ``reset_displacements = true``: the ``ux``, ``uy`` history columns and the displacement
  fields of the frames and figure count from this stage's start;
* ``[stage.output]``: ``interval`` and ``frame_interval`` of this stage (defaults from the
  stage's duration as for a single run).

Strict: unknown keys are errors naming the file, the stage and the key. The values are checked
by the same dataclasses as the corresponding scene tables. Cross-references that need the
blocks (``remove`` patterns, motion and bolt blocks) are checked when the stage's model is built.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

from rockdem.core.errors import SceneError
from rockdem.core.methods import methods_with
from rockdem.scene.blocks import Motion
from rockdem.scene.checks import (
    _from_table,
    _name,
    _none_or_table,
    _number,
    _sequence,
    _show,
    _unique,
    _unknown_key,
)
from rockdem.scene.joints import Joint
from rockdem.scene.loads import Bolt, Seismic, Water
from rockdem.scene.schema import Field, check_fields
from rockdem.scene.solver import damping_table

STAGE_SOLVES = ("equilibrium", "dynamic")
#: Local damping factor of an equilibrium stage that declares none (UDEC's SOLVE default).
EQUILIBRIUM_DAMPING = 0.8

_KEYS = (
    "name",
    "solve",
    "duration",
    "unbalanced_ratio",
    "damping",
    "remove",
    "reset_displacements",
    "joint",
    "water",
    "seismic",
    "bolt",
    "remove_bolts",
    "motion",
    "output",
)
_OUTPUT_KEYS = ("interval", "frame_interval")


def _names(s: Stage, value, where: str, key: str) -> tuple[str, ...]:
    """A list of names (possibly empty), as a tuple."""
    seq = _sequence(value)
    if seq is None:
        raise SceneError(f"key '{key}' must be a list of names, got {_show(value)}", where)
    return tuple(_name(v, f"{key}[{k}]", where) for k, v in enumerate(seq))


def _unbalanced_ratio(s: Stage, value, where: str) -> float:
    if s.solve != "equilibrium":
        raise SceneError(
            "key 'unbalanced_ratio' belongs to solve = \"equilibrium\" (a dynamic stage "
            "runs for its duration); remove it",
            where,
        )
    return _number(value, "unbalanced_ratio", where, positive=True)


def _joint_changes(s: Stage, value, where: str) -> dict:
    """``[stage.joint.<name>]``: the law parameters that change (checked against the law by
    :func:`validate_stages`, which knows the joint)."""
    if not isinstance(value, dict):
        raise SceneError(
            f"key 'joint' must be tables [stage.joint.<name>] of law parameters, got "
            f"{_show(value)}",
            where,
        )
    for jname, params in value.items():
        _name(jname, "joint", where)
        if not isinstance(params, dict) or not params:
            raise SceneError(
                f"[stage.joint.{jname}] must be a table of the law parameters that change "
                f"(e.g. friction = 25.0), got {_show(params)}",
                where,
            )
        for key in ("law", "between", "name"):
            if key in params:
                raise SceneError(
                    f"[stage.joint.{jname}] key '{key}' cannot change between stages (the "
                    "contacts' history belongs to the joint's law and assignment); change "
                    "the law parameters only",
                    where,
                )
    return value


def _load_table(key: str, cls) -> Field:
    """``water`` / ``seismic``: ``"none"`` (removed), a table, or None (unchanged)."""

    def check(s: Stage, value, where: str):
        return _none_or_table(
            value, key, where, cls, f"{where}.{key}",
            f'"none" (remove it) or a [stage.{key}] table',
        )  # fmt: skip

    return Field(key, "custom", check=check)


def _bolts(s: Stage, value, where: str) -> list:
    """``[[stage.bolt]]``: the bolts installed at the start of the stage."""
    if not isinstance(value, list | tuple):
        raise SceneError(
            f"key 'bolt' must be an array of tables [[stage.bolt]], got {_show(value)}", where
        )
    bolts = []
    for k, b in enumerate(value):
        if isinstance(b, dict):
            name = b.get("name")
            label = f"'{name}'" if isinstance(name, str) and name.isprintable() else f"#{k + 1}"
            b = _from_table(Bolt, b, f"{where}.bolt {label}")
        if not isinstance(b, Bolt):
            raise SceneError(f"key 'bolt[{k}]' must be a bolt table, got {_show(b)}", where)
        bolts.append(b)
    return bolts


def _motions(s: Stage, value, where: str) -> dict:
    """``[stage.motion.<block>]``: base motions of fixed blocks during this stage."""
    if not isinstance(value, dict):
        raise SceneError(
            f"key 'motion' must be tables [stage.motion.<block>], got {_show(value)}", where
        )
    motions = {}
    for bname, m in value.items():
        _name(bname, "motion", where)
        mw = f"{where}.motion.{bname}"
        if isinstance(m, dict):
            m = _from_table(Motion, m, mw, extra={"where": mw})
        if not isinstance(m, Motion):
            raise SceneError(f"[stage.motion.{bname}] must be a motion table", where)
        motions[bname] = m
    return motions


def _output(s: Stage, value, where: str) -> dict:
    """``[stage.output]``: the output intervals (s) of this stage."""
    if not isinstance(value, dict):
        raise SceneError(
            f"key 'output' must be a table (interval, frame_interval), got {_show(value)}",
            where,
        )
    out = {}
    for key, v in value.items():
        if key not in _OUTPUT_KEYS:
            raise _unknown_key(key, _OUTPUT_KEYS, f"{where}.output")
        out[key] = _number(v, key, f"{where}.output", positive=True, unit="s")
    return out


STAGE_FIELDS = (
    Field("solve", "choice", choices=STAGE_SOLVES, quoted=True, doc="how the stage solves"),
    Field("duration", "number", unit="s", positive=True, optional=True, doc="stage time"),
    Field("unbalanced_ratio", "custom", optional=True, check=_unbalanced_ratio),
    Field(
        "damping", "custom",
        check=lambda s, v, where: damping_table(v, where, f"{where}.damping", optional=True),
    ),
    Field("remove", "custom", check=lambda s, v, where: _names(s, v, where, "remove")),
    Field("reset_displacements", "bool", doc="displacements count from this stage's start"),
    Field("joint", "custom", check=_joint_changes),
    _load_table("water", Water),
    _load_table("seismic", Seismic),
    Field("bolt", "custom", check=_bolts),
    Field("remove_bolts", "custom", check=lambda s, v, where: _names(s, v, where, "remove_bolts")),
    Field("motion", "custom", check=_motions),
    Field("output", "custom", check=_output),
)  # fmt: skip


@dataclass
class Stage:
    """One ``[[stage]]`` table (see the module docstring for the keys and their meaning).

    ``water`` / ``seismic``: ``None`` leaves them as they are, ``"none"`` removes them, a
    :class:`~rockdem.scene.loads.Water` / :class:`~rockdem.scene.loads.Seismic` (or a dict) sets
    them.
    ``joint`` maps a joint name to the law parameters that change; ``motion`` maps a block name
    to a :class:`~rockdem.scene.blocks.Motion` (or its dict); ``bolt`` lists new
    :class:`~rockdem.scene.loads.Bolt` tables (or dicts).
    """

    name: str
    solve: str
    duration: float | None = None
    unbalanced_ratio: float | None = None
    damping: object = None
    remove: tuple = ()
    reset_displacements: bool = False
    joint: dict = field(default_factory=dict)
    water: object = None
    seismic: object = None
    bolt: list = field(default_factory=list)
    remove_bolts: tuple = ()
    motion: dict = field(default_factory=dict)
    output: dict = field(default_factory=dict)

    def __post_init__(self):
        self.name = _name(self.name, "name", "[[stage]]")
        check_fields(self, STAGE_FIELDS, f"[[stage]] '{self.name}'")


def stage_from_table(table, k: int) -> Stage:
    """A :class:`Stage` from the k-th ``[[stage]]`` TOML table (unknown keys refused)."""
    name = table.get("name") if isinstance(table, dict) else None
    where = (
        f"[[stage]] '{name}'"
        if isinstance(name, str) and name.strip() and name.isprintable()
        else f"[[stage]] #{k + 1}"
    )
    if not isinstance(table, dict):
        raise SceneError("expected a table", where)
    for key in table:
        if key not in _KEYS:
            raise _unknown_key(key, _KEYS, where)
    for key in ("name", "solve"):
        if key not in table:
            raise SceneError(f"missing required key '{key}'", where)
    return Stage(**table)


def folder_name(index: int, stage: Stage) -> str:
    """Output sub-folder of stage ``index`` (1-based): ``stage-<index>-<name>``, the name with
    every character other than letters, digits, ``-``, ``_`` and ``.`` replaced by ``-``."""
    slug = re.sub(r"[^A-Za-z0-9_.-]+", "-", stage.name).strip("-.") or "stage"
    return f"stage-{index}-{slug}"


def validate_stages(scene) -> None:
    """Scene-level checks of the ``[[stage]]`` list (called by :meth:`Scene.validate`).

    The solver, unique names, the joints and bolts named, the loads' needs (gravity), and
    the tables a staged scene cannot combine with (prescribed motions of ``[[block]]`` tables,
    ``[[bond]]``).
    """
    stages = scene.stages
    if not isinstance(stages, list | tuple):
        raise SceneError(f"Scene.stages must be a list of Stage, got {stages!r}")
    for s in stages:
        if not isinstance(s, Stage):
            raise SceneError(f"Scene.stages must hold Stage objects, got {s!r}")
    if not stages:
        return
    first = f"[[stage]] '{stages[0].name}'"
    method = scene.solver.method
    staged = methods_with("stages")
    if method not in staged:
        listed = " or ".join(f'"{n}"' for n in staged)
        raise SceneError(
            f"staged analysis ([[stage]]) runs with [solver] method = {listed} only; method "
            f"{method!r} would have to carry its state from stage to stage (DDA: deformable "
            "block state and open-close history; RBSM: a static solve per load case, not a "
            f"time history), which it cannot yet: use method = {listed} or remove the "
            "[[stage]] tables",
            first,
        )
    _unique([s.name for s in stages], "[[stage]]", "stage")
    if scene.bonds:
        raise SceneError(
            "[[bond]] tables cannot be combined with [[stage]] yet (the bond state is not "
            "carried from stage to stage); remove the bonds or the stages",
            first,
        )
    for b in scene.blocks:
        if b.motion is not None:
            raise SceneError(
                "a staged scene gives a prescribed motion in the stage where it acts "
                f"([stage.motion.{b.name}], in stage time), not in the [[block]] table: make "
                "the block fixed and move its motion into a stage",
                f"[[block]] '{b.name}'",
            )
    _validate_sequence(scene, stages)


def _validate_sequence(scene, stages) -> None:
    """Follow the stages in order: the joints they change, the bolts installed and removed, and
    the loads in force (water and seismic need gravity)."""
    joints = {j.name: j for j in scene.joints}
    params = {j.name: dict(j.params) for j in scene.joints}
    bolts = {b.name for b in scene.bolts}
    g = scene.scene.gravity
    water, seismic = scene.water, scene.seismic
    for s in stages:
        where = f"[[stage]] '{s.name}'"
        for jname, change in s.joint.items():
            if jname not in joints:
                raise SceneError(
                    f"[stage.joint.{jname}] names no defined joint; defined joints: "
                    f"{', '.join(sorted(joints)) or 'none'}",
                    where,
                )
            j = joints[jname]
            merged = {**params[jname], **change}
            try:
                Joint(name=j.name, law=j.law, params=merged, between=j.between)
            except SceneError as err:
                raise SceneError(f"[stage.joint.{jname}]: {err.detail}", where) from None
            params[jname] = merged
        _follow_bolts(s, bolts, where)
        if s.water is not None:
            water = None if s.water == "none" else s.water
        if s.seismic is not None:
            seismic = None if s.seismic == "none" else s.seismic
        if isinstance(water, Water) and (g is None or g[0] != 0.0 or not g[1] < 0.0):
            raise SceneError(
                "key 'water' needs [scene] gravity = [0.0, -g] (vertical = y); gravity is "
                f"{list(g) if g is not None else 'not declared'}",
                where,
            )
        if isinstance(seismic, Seismic) and (g is None or not any(g)):
            raise SceneError(
                "key 'seismic': coefficients are fractions of g: declare [scene] gravity", where
            )


def _follow_bolts(s: Stage, bolts: set, where: str) -> None:
    """Remove, then install, the bolts of stage ``s`` in the set of installed bolt names."""
    for b in s.remove_bolts:
        if b not in bolts:
            raise SceneError(
                f"key 'remove_bolts' names {b!r}, which is not a bolt at this stage "
                f"(bolts: {', '.join(sorted(bolts)) or 'none'})",
                where,
            )
        bolts.discard(b)
    for b in s.bolt:
        if b.name in bolts:
            raise SceneError(
                f"[[stage.bolt]] '{b.name}': a bolt of that name is already installed; "
                "bolt names must be unique (remove it first with remove_bolts)",
                where,
            )
        bolts.add(b.name)
