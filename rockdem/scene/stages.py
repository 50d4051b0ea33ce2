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

import difflib
import re
from dataclasses import dataclass, field

from rockdem.core.errors import SceneError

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


def _unknown(key, accepted, where: str) -> SceneError:
    close = difflib.get_close_matches(str(key), accepted, n=1)
    hint = f"did you mean '{close[0]}'? " if close else ""
    return SceneError(
        f"unknown key {str(key)!r}; {hint}accepted keys: {', '.join(accepted)}", where
    )


def _names(value, key: str, where: str) -> tuple[str, ...]:
    from rockdem.scene.scene import _name, _sequence, _show

    seq = _sequence(value)
    if seq is None:
        raise SceneError(f"key '{key}' must be a list of names, got {_show(value)}", where)
    return tuple(_name(v, f"{key}[{k}]", where) for k, v in enumerate(seq))


@dataclass
class Stage:
    """One ``[[stage]]`` table (see the module docstring for the keys and their meaning).

    ``water`` / ``seismic``: ``None`` leaves them as they are, ``"none"`` removes them, a
    :class:`~rockdem.scene.scene.Water` / :class:`~rockdem.scene.scene.Seismic` (or a dict) sets
    them.
    ``joint`` maps a joint name to the law parameters that change; ``motion`` maps a block name
    to a :class:`~rockdem.scene.scene.Motion` (or its dict); ``bolt`` lists new
    :class:`~rockdem.scene.scene.Bolt` tables (or dicts).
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
        from rockdem.scene.scene import (
            Bolt,
            Damping,
            Motion,
            Seismic,
            Water,
            _bool,
            _from_table,
            _name,
            _number,
            _show,
        )

        self.name = _name(self.name, "name", "[[stage]]")
        where = f"[[stage]] '{self.name}'"
        if self.solve not in STAGE_SOLVES:
            raise SceneError(
                f"key 'solve' = {_show(self.solve)}; expected one of "
                + ", ".join(f'"{s}"' for s in STAGE_SOLVES),
                where,
            )
        if self.duration is not None:
            self.duration = _number(self.duration, "duration", where, positive=True, unit="s")
        if self.unbalanced_ratio is not None:
            if self.solve != "equilibrium":
                raise SceneError(
                    "key 'unbalanced_ratio' belongs to solve = \"equilibrium\" (a dynamic stage "
                    "runs for its duration); remove it",
                    where,
                )
            self.unbalanced_ratio = _number(
                self.unbalanced_ratio, "unbalanced_ratio", where, positive=True
            )
        if isinstance(self.damping, str):
            if self.damping != "none":
                raise SceneError(
                    f"key 'damping' = {_show(self.damping)}; expected \"none\" or "
                    '{kind = "local", factor = 0.8}',
                    where,
                )
        elif isinstance(self.damping, dict):
            self.damping = _from_table(Damping, self.damping, f"{where}.damping")
        elif self.damping is not None and not isinstance(self.damping, Damping):
            raise SceneError(
                f"key 'damping' must be \"none\" or a table, got {_show(self.damping)}", where
            )
        self.remove = _names(self.remove, "remove", where)
        self.reset_displacements = _bool(self.reset_displacements, "reset_displacements", where)
        if not isinstance(self.joint, dict):
            raise SceneError(
                f"key 'joint' must be tables [stage.joint.<name>] of law parameters, got "
                f"{_show(self.joint)}",
                where,
            )
        for jname, params in self.joint.items():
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
        for key, cls in (("water", Water), ("seismic", Seismic)):
            value = getattr(self, key)
            if isinstance(value, str):
                if value != "none":
                    raise SceneError(
                        f"key '{key}' = {_show(value)}; expected \"none\" (remove it) or a "
                        f"[stage.{key}] table",
                        where,
                    )
            elif isinstance(value, dict):
                setattr(self, key, _from_table(cls, value, f"{where}.{key}"))
            elif value is not None and not isinstance(value, cls):
                raise SceneError(
                    f"key '{key}' must be \"none\" or a table, got {_show(value)}", where
                )
        if not isinstance(self.bolt, list | tuple):
            raise SceneError(
                f"key 'bolt' must be an array of tables [[stage.bolt]], got {_show(self.bolt)}",
                where,
            )
        bolts = []
        for k, b in enumerate(self.bolt):
            if isinstance(b, dict):
                name = b.get("name")
                label = f"'{name}'" if isinstance(name, str) and name.isprintable() else f"#{k + 1}"
                b = _from_table(Bolt, b, f"{where}.bolt {label}")
            if not isinstance(b, Bolt):
                raise SceneError(f"key 'bolt[{k}]' must be a bolt table, got {_show(b)}", where)
            bolts.append(b)
        self.bolt = bolts
        self.remove_bolts = _names(self.remove_bolts, "remove_bolts", where)
        if not isinstance(self.motion, dict):
            raise SceneError(
                f"key 'motion' must be tables [stage.motion.<block>], got {_show(self.motion)}",
                where,
            )
        motions = {}
        for bname, m in self.motion.items():
            _name(bname, "motion", where)
            mw = f"{where}.motion.{bname}"
            if isinstance(m, dict):
                m = _from_table(Motion, m, mw, extra={"where": mw})
            if not isinstance(m, Motion):
                raise SceneError(f"[stage.motion.{bname}] must be a motion table", where)
            motions[bname] = m
        self.motion = motions
        if not isinstance(self.output, dict):
            raise SceneError(
                f"key 'output' must be a table (interval, frame_interval), got "
                f"{_show(self.output)}",
                where,
            )
        out = {}
        for key, value in self.output.items():
            if key not in _OUTPUT_KEYS:
                raise _unknown(key, _OUTPUT_KEYS, f"{where}.output")
            out[key] = _number(value, key, f"{where}.output", positive=True, unit="s")
        self.output = out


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
            raise _unknown(key, _KEYS, where)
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
    from rockdem.scene.scene import Joint, Seismic, Water, _unique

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
    if method != "dem":
        raise SceneError(
            f'staged analysis ([[stage]]) runs with [solver] method = "dem" only; method '
            f"{method!r} would have to carry its state from stage to stage (DDA: deformable "
            "block state and open-close history; RBSM: a static solve per load case, not a "
            'time history), which it cannot yet: use method = "dem" or remove the '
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
