"""Staged analysis: a scene's ``[[stage]]`` tables run in order, each from the state the
previous one ended in (UDEC / 3DEC's build – solve – excavate – solve workflow).

Each stage is one ordinary run (:func:`rockdem.runner.runner.run`) of a *stage scene* — the scene
with the changes of this and every earlier stage applied (joint parameters, water, seismic loads)
and this stage's solve settings (:func:`stage_scene`) — on a *stage model* built from it
(:func:`rockdem.runner.stage_model.build_stage_model`): the removed blocks are taken out of the
block arrays, the stage's base motions make their fixed blocks driven, and the bolts are the
previous stage's (minus ``remove_bolts``) plus the stage's new ones, installed where the blocks
are at the stage's start. The solver (:class:`rockdem.runner.staged_solver.StagedDemSolver`) is
built from that model and then takes the
previous stage's final state: positions, velocities, the contact list with its whole history
(stresses, shear displacements, failed flags; renumbered for the blocks that remain), the
bolts' plastic state, and the last step's Δt for the leapfrog's half step.

What a stage starts afresh: its clock (t = 0 at the stage's start; motion tables are in stage
time), its step count, its Δt (the critical step of the stage's model), and its energy ledger
(the kinetic, elastic, water and bolt energies at the stage's start are its initial energies,
the potential energy counts from the stage's start positions), so every stage's summary has its
own balance and accuracy verdict. A contact that forms in the first step of a later stage is
born failed (residual strength), as any contact that forms during a run.

Outputs (``out`` given): ``out/stage-<k>-<name>/`` holds each stage's history.csv, summary.json
(with a ``stage`` entry), frames/, figure.png and checkpoint.npz, exactly as a single run's
folder; nothing of an earlier stage is overwritten. ``out/summary.json`` lists the stages. The
history of a staged run has two more columns, ``ux`` and ``uy``: the displacement from the
analysis start or from the start of the last stage with ``reset_displacements = true`` (the
frames' ``displacement`` and the figure use the same origin).

Restart: a stage starts from the previous stage's final state as a dictionary
(:meth:`StagedDemSolver.checkpoint_state`) — in memory, or read back from that stage's final
checkpoint on ``resume`` (the same arrays and scalars bit for bit) — so ``resume=True``
continues inside whichever stage was interrupted: the finished stages are resumed from their
final checkpoints (their outputs rewritten identically), the interrupted one from its last
checkpoint, and the later ones run from there. A stage's checkpoint is tied to the scene
without the stages plus the stages up to that one (editing a later stage does not invalidate
the earlier stages' checkpoints).

Solvers: the DEM carries every kind of stage change. DDA and the static RBSM are refused with
a message naming ``[[stage]]`` (their state — deformable blocks and open–close history, or a
static solve without a time history — is not transferred yet). ``[[bond]]`` is refused too.
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import json
import math
import re
import time as wallclock
from dataclasses import dataclass, field
from pathlib import Path

from rockdem.core.errors import RockdemError, SceneError
from rockdem.runner.results import Result
from rockdem.runner.stage_model import StageLayout, _where, build_stage_model
from rockdem.runner.staged_solver import StagedDemSolver
from rockdem.scene import EQUILIBRIUM_DAMPING, Damping, Scene, folder_name, with_source

#: Fields of the top-level summary that measure the execution (they come last).
STAGED_EXECUTION_FIELDS = ("wall_time_s", "resumed_from_stage")
_STAGE_DIR = re.compile(r"stage-\d+-.+")


# --------------------------------------------------------------------------- stage scene
def stage_scene(scene: Scene, k: int) -> Scene:
    """The scene stage ``k`` (0-based) runs: the changes of stages 0 … k applied.

    Joint parameters, ``water`` and ``seismic`` persist from the stage that sets them;
    ``solve``, ``duration``, ``unbalanced_ratio``, ``damping`` and ``output`` are this stage's.
    An equilibrium stage runs quasi-static (``mode = "quasi-static"``) with local damping 0.8
    unless it declares damping; a dynamic stage keeps the ``[solver]`` damping unless it
    declares its own. Bolts and motions are not in the stage scene (they need the state; see
    :func:`build_stage_model`). The stage scene has no stages.
    """
    stages = scene.stages
    st = stages[k]
    s = copy.deepcopy(dataclasses.replace(scene, stages=[]))
    s.bolts = []
    joints = {j.name: j for j in s.joints}
    for prev in stages[: k + 1]:
        for name, change in prev.joint.items():
            j = joints[name]
            j.params = {**j.params, **change}
        if prev.water is not None:
            s.water = None if prev.water == "none" else copy.deepcopy(prev.water)
        if prev.seismic is not None:
            s.seismic = None if prev.seismic == "none" else copy.deepcopy(prev.seismic)
    try:
        for j in s.joints:
            if j.name in {n for p in stages[: k + 1] for n in p.joint}:
                j.__post_init__()  # re-validate the merged parameters
        sv = s.solver
        sv.duration = st.duration if st.duration is not None else scene.solver.duration
        if st.solve == "equilibrium":
            sv.mode = "quasi-static"
            if st.unbalanced_ratio is not None:
                sv.unbalanced_ratio = st.unbalanced_ratio
            sv.damping = (
                copy.deepcopy(st.damping)
                if st.damping is not None
                else Damping(factor=EQUILIBRIUM_DAMPING)
            )
        else:
            sv.mode = "dynamic"
            if st.damping is not None:
                sv.damping = copy.deepcopy(st.damping)
        for key, value in st.output.items():
            setattr(s.output, key, value)
        s.validate()
    except SceneError as err:
        where = f"{_where(st)} ({err.where})" if err.where else _where(st)
        raise with_source(SceneError(err.detail, where), scene.source) from None
    return s


def stage_fingerprint(scene: Scene, k: int) -> tuple[str, str]:
    """Checkpoint fingerprint of stage ``k``: the scene without stages plus stages 0 … k."""
    from rockdem.core.version import __version__
    from rockdem.io.checkpoint import _canonical, scene_fingerprint

    _, text = scene_fingerprint(scene)
    data = json.loads(text)
    data["stages"] = _canonical(list(scene.stages[: k + 1]))
    data["stage_index"] = k
    text = json.dumps(data, sort_keys=True, separators=(",", ":"), allow_nan=False)
    digest = hashlib.sha256(f"rockdem {__version__}\n{text}".encode()).hexdigest()
    return digest, text


# --------------------------------------------------------------------------- one stage
class _StageStart:
    """The runner's hook for stage ``k`` (see :func:`rockdem.runner.runner.run`'s ``start``)."""

    def __init__(self, scene: Scene, k: int, sc: Scene, prev, prev_layout):
        self.scene = scene
        self.k = k
        self.stage = scene.stages[k]
        self.sc = sc
        self.prev = prev
        self.prev_layout = prev_layout
        self.fingerprint = stage_fingerprint(scene, k)
        self.final_state = None
        self.layout = None
        self.analysis_t0 = 0.0

    def build(self):
        model, layout = build_stage_model(
            self.sc,
            self.prev,
            stage=self.stage,
            base_bolts=self.scene.bolts if self.k == 0 else None,
        )
        self.layout = layout
        solver = StagedDemSolver(
            model, layout, self.prev, self.prev_layout, self.stage.reset_displacements
        )
        self.analysis_t0 = solver.analysis_t0
        return model, solver

    def summary(self) -> dict:
        st = self.stage
        return {
            "index": self.k + 1,
            "of": len(self.scene.stages),
            "name": st.name,
            "solve": st.solve,
            "analysis_start_time": self.analysis_t0,
            "removed": list(self.layout.removed) if self.layout else [],
            "reset_displacements": st.reset_displacements,
            "bolts_installed": [b.name for b in st.bolt]
            + ([b.name for b in self.scene.bolts] if self.k == 0 else []),
            "bolts_removed": list(st.remove_bolts),
            "motions": sorted(st.motion),
            "unbalanced_ratio_target": (
                self.sc.solver.unbalanced_ratio if st.solve == "equilibrium" else None
            ),
        }

    def finish(self, solver) -> None:
        self.final_state = solver.checkpoint_state()


@dataclass
class StagedResult(Result):
    """What a staged run returns: the last stage's history and state, the top-level summary,
    and every stage's :class:`~rockdem.runner.results.Result` in ``stages``."""

    stages: list = field(default_factory=list)
    #: The last stage's final state (StagedDemSolver.checkpoint_state) and its layout.
    final_state: dict | None = None
    final_layout: StageLayout | None = None
    final_scene: Scene | None = None


def _clean(folder: Path, planned: set[str]) -> None:
    """A new staged run: remove the outputs of an earlier run in ``folder`` (its own files and
    those of every ``stage-<k>-<name>`` folder; stage folders of no planned stage go if
    empty then)."""
    from rockdem.io.atomic import prepare_output_dir
    from rockdem.io.checkpoint import HISTORY_PARTIAL

    def rmdir(path: Path) -> None:
        try:
            path.rmdir()  # only if empty: anything else in it is the user's
        except OSError:
            pass

    prepare_output_dir(folder)
    (folder / HISTORY_PARTIAL).unlink(missing_ok=True)
    rmdir(folder / "frames")
    for d in sorted(folder.iterdir()):
        if d.is_dir() and not d.is_symlink() and _STAGE_DIR.fullmatch(d.name):
            prepare_output_dir(d)
            (d / HISTORY_PARTIAL).unlink(missing_ok=True)
            if d.name not in planned:
                from rockdem.io.outdir import MANIFEST_FILE

                (d / MANIFEST_FILE).unlink(missing_ok=True)  # its outputs are gone with it
                rmdir(d / "frames")
                rmdir(d)


def run_stages(
    scene: Scene, out=None, progress=None, resume: bool = False, allow_large: bool = False
) -> StagedResult:
    """Run a staged scene (see the module docstring); what :func:`rockdem.run` does for a scene
    with ``[[stage]]`` tables.

    Returns
    -------
    StagedResult
        ``summary`` is the top-level summary (``out/summary.json``): the stages with their
        status, times and verdicts; ``status`` is ``unstable`` if a stage became unstable
        (the later stages are not run), else ``completed``.

    Raises
    ------
    RockdemError
        Invalid scene or stage; with ``resume``, no checkpoint of the first stage, or a
        checkpoint of another scene (naming the stage and key that changed).
    """
    from rockdem.core.version import __version__
    from rockdem.io.checkpoint import CHECKPOINT_FILE
    from rockdem.runner.runner import run as run_one

    wall0 = wallclock.perf_counter()
    scene.validate()
    if resume and out is None:
        raise RockdemError("resume needs the output folder holding the checkpoints (--out)")
    folder = Path(out) if out is not None else None
    subs = [folder_name(k + 1, st) for k, st in enumerate(scene.stages)]
    scenes = [stage_scene(scene, k) for k in range(len(scene.stages))]  # all checked up front
    if folder is not None:
        if folder.exists() and not folder.is_dir():
            raise RockdemError(f"output folder {str(folder)!r} exists and is not a folder")
        if not resume:
            _clean(folder, set(subs))
        folder.mkdir(parents=True, exist_ok=True)
    prev, prev_layout = None, None
    results: list[Result] = []
    starts: list[_StageStart] = []
    resuming = resume
    resumed_from = None
    for k in range(len(scene.stages)):
        sub = folder / subs[k] if folder is not None else None
        again = False
        if resuming:
            if k == 0 or (sub / CHECKPOINT_FILE).exists():
                again = True
            else:
                resuming = False
        start = _StageStart(scene, k, scenes[k], prev, prev_layout)
        if again and resumed_from is None:
            from rockdem.io.checkpoint import read_checkpoint

            path = sub / CHECKPOINT_FILE
            if path.exists() and not bool(read_checkpoint(path).run.get("finished")):
                resumed_from = k + 1
        result = run_one(
            scenes[k], out=sub, progress=progress, resume=again, allow_large=allow_large,
            start=start,
        )  # fmt: skip
        results.append(result)
        starts.append(start)
        prev, prev_layout = start.final_state, start.layout
        if result.status == "unstable":
            break
    summary = _summary(scene, subs, starts, results, __version__)
    summary["wall_time_s"] = wallclock.perf_counter() - wall0
    summary["resumed_from_stage"] = resumed_from
    if folder is not None:
        from rockdem.io.outdir import OutputFolder
        from rockdem.io.results import write_summary_json

        # Recorded in the folder's manifest: a later run may then replace it (and nothing else).
        with OutputFolder.acquire(folder, where=scene.source) as od:
            od.open_manifest()
            with od.writing("summary.json") as path:
                write_summary_json(path, summary)
    last = results[-1]
    return StagedResult(
        history=last.history,
        summary=summary,
        final_positions=last.final_positions,
        out=str(folder) if folder is not None else None,
        stages=results,
        final_state=prev,
        final_layout=prev_layout,
        final_scene=scenes[len(results) - 1],
    )


def _summary(scene, subs, starts, results, version) -> dict:
    rows = []
    warnings = []
    status, message = "completed", ""
    total_t, total_steps = 0.0, 0
    for k, (start, r) in enumerate(zip(starts, results, strict=True)):
        s = r.summary
        st = start.stage
        row = {
            "index": k + 1,
            "name": st.name,
            "folder": subs[k],
            "solve": st.solve,
            "status": s["status"],
            "analysis_start_time": s["stage"]["analysis_start_time"],
            "time": s["time"],
            "steps": s["steps"],
            "n_blocks": s["n_blocks"],
            "removed": s["stage"]["removed"],
            "unbalanced_ratio": s.get("unbalanced_ratio"),
            "accuracy": (s.get("accuracy") or {}).get("verdict"),
            "energy_relative_residual": s["energy"].get("relative_residual"),
        }
        if st.solve == "equilibrium":
            reached = s["status"] == "equilibrium"
            row["equilibrium_reached"] = reached
            if not reached and s["status"] != "unstable":
                warnings.append(
                    f"stage {k + 1} '{st.name}': not at equilibrium: the unbalanced-force ratio "
                    f"{s.get('unbalanced_ratio', math.nan):.3g} is still above "
                    f"{s['stage']['unbalanced_ratio_target']:g} after {s['time']:g} s (the "
                    "stage's duration); the next stage starts from a moving state"
                )
        # The model's warnings (e.g. corner rounding) are the same in every stage: once.
        warnings += [w for w in s.get("warnings", []) if w not in warnings]
        rows.append(row)
        total_t += s["time"]
        total_steps += s["steps"]
        if s["status"] == "unstable":
            status = "unstable"
            message = f"stage {k + 1} '{st.name}': {s['message']}"
    return {
        "rockdem_version": version,
        "scene": scene.scene.name,
        "source": scene.source,
        "solver": scene.solver.method,
        "staged": True,
        "status": status,
        "message": message,
        "n_stages": len(scene.stages),
        "stages_run": len(results),
        "time": total_t,
        "steps": total_steps,
        "stages": rows,
        "warnings": warnings,
    }


# --------------------------------------------------------------------------- fos
def final_state(scene: Scene, progress=None) -> StagedResult:
    """Run the stages without outputs; the result holds the final state (for ``rockdem fos``)."""
    return run_stages(scene, out=None, progress=progress)


def solver_factory(staged: StagedResult):
    """``make_model(trial_scene)`` and ``make_solver(model)`` that start from the final state
    of ``staged`` at rest (strength-reduction trials of the last stage's configuration)."""
    state, layout = staged.final_state, staged.final_layout

    def make_model(trial: Scene):
        model, lay = build_stage_model(trial, state, zero_velocity=True)
        make_model.layout = lay
        return model

    def make_solver(model):
        solver = StagedDemSolver(model, make_model.layout, state, layout)
        solver.vmid[:] = 0.0
        return solver

    return make_model, make_solver


__all__ = [
    "StagedResult",
    "final_state",
    "run_stages",
    "solver_factory",
    "stage_fingerprint",
    "stage_scene",
]
