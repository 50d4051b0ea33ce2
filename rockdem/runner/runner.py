"""Running a scene: time loop over output events, outputs, checkpoints and the summary.

``run(scene, out)`` builds the model, picks the solver named by ``[solver] method``, advances it
from one output event to the next (history rows every ``output.interval``, VTK frames every
``output.frame_interval``, both including t = 0 and the final time) and writes, atomically,

    out/history.csv     time,block,x,y,rotation,vx,vy,omega
    out/summary.json    solver, status, cost, Δt and Δt/Δt_crit, overlaps, energy balance
    out/frames/         blocks_NNNN.vtu (+ contacts_NNNN.vtu) and series.pvd for ParaView:
                        the solver's outlines (deformed for DDA), per-block cell data, with
                        every column the solver adds to the history (e.g. DDA stresses)
    out/figure.png      blocks at the start (outline) and the end (coloured by displacement)
    out/checkpoint.npz  the full state for ``--resume`` (see rockdem.io.checkpoint)

While the run goes on, history rows are appended to ``history.partial.csv`` (made durable at
every checkpoint), which becomes ``history.csv`` at the end. Checkpoints are written every
``[output] checkpoint`` wall seconds or steps — mid-interval if need be: the solver pauses at a
chunk boundary where its state is exact — and always at the end. ``run(..., resume=True)``
continues from the folder's checkpoint and gives the same files as the uninterrupted run.

A run that becomes unstable stops with ``status = "unstable"`` and a message; the solver holds
the last good state (the start of the failing step), which is recorded as a history row, a VTK
frame and the final checkpoint.

The solver is used only through the protocol of :class:`rockdem.solvers.base.Solver` (what it
can do is its ``capabilities``). This module sets a run up and takes it down; the event loop is
:mod:`rockdem.runner.loop`, each output has its writer in :mod:`rockdem.runner.writers`, the
summary is built by :mod:`rockdem.runner.summary`.
"""

from __future__ import annotations

import time as wallclock
import warnings
from pathlib import Path

import numpy as np

from rockdem.core.codes import FIXED, OK
from rockdem.core.errors import OutputWarning, RockdemError, RunInterrupted, SceneError
from rockdem.model.model import build_model
from rockdem.runner.loop import RunState, Timeline, output_times, run_events
from rockdem.runner.results import HISTORY_COLUMNS_2D, HISTORY_COLUMNS_3D, History, Result
from rockdem.runner.summary import EXECUTION_FIELDS, execution_fields, run_summary
from rockdem.runner.writers import (
    CheckpointWriter,
    Frames,
    OutputState,
    Recorder,
    solver_outline,
    world_outline,
    write_bond_table,
    write_figure,
)
from rockdem.scene import Scene
from rockdem.solvers import make_solver


def _check_output_size(scene, model, columns, n_records, n_frames, outdir) -> None:
    """Refuse outputs larger than ``[output] max_output_gb``; warn above 1 GB or above the
    free space of the disk (the warning names :func:`run`'s frame, as before the split)."""
    from rockdem.io.outdir import WARN_OUTPUT_BYTES, estimate_output_bytes

    b = model.blocks
    # 3D frames hold every piece vertex and the face loops (about one id per face vertex).
    n_outline = len(b.outline_vertices) if b.dim == 2 else len(b.vertices) + len(b.face_vertices)
    est = estimate_output_bytes(
        n_blocks=b.n_blocks,
        n_outline=n_outline,
        n_fixed=int(np.sum(b.kind == FIXED)),
        n_columns=len(columns),
        n_records=n_records,
        n_frames=n_frames,
        contacts=scene.output.contacts,
        name_chars=sum(len(n) for n in b.names),
    )
    total = est["total"]
    limit = scene.output.max_output_gb * 1e9
    what = (
        f"{total / 1e9:.3g} GB ({n_records} history records and {n_frames} frames of "
        f"{b.n_blocks} blocks: history {est['history'] / 1e9:.3g} GB, frames "
        f"{est['frames'] / 1e9:.3g} GB)"
    )
    if total > limit:
        raise outdir.error(
            f"the outputs would take about {what}, more than [output] max_output_gb = "
            f"{scene.output.max_output_gb:g}; set a larger 'interval' / 'frame_interval', or "
            "raise max_output_gb"
        )
    free = outdir.free_bytes()
    if free is not None and total > free:
        warnings.warn(
            f"the outputs will take about {what}, more than the {free / 1e9:.3g} GB free on "
            f"the disk of {str(outdir.path)!r}",
            OutputWarning,
            stacklevel=4,
        )
    elif total > WARN_OUTPUT_BYTES:
        warnings.warn(f"the outputs will take about {what}", OutputWarning, stacklevel=4)


def run(
    scene: Scene,
    out=None,
    progress: bool | None = None,
    resume: bool = False,
    allow_large: bool = False,
    overwrite: bool = False,
    *,
    start=None,
) -> Result:
    """Run a scene and return its :class:`~rockdem.runner.results.Result`.

    Parameters
    ----------
    scene : Scene
        From :func:`rockdem.load_scene` or built in Python.
    out : str or Path, optional
        Output folder; nothing is written when omitted. It is locked for the run (a second
        run into it is refused). A previous rockdem run's outputs in it (the files its
        manifest lists) are replaced, unless ``resume``; no other file is ever removed, and a
        folder holding files rockdem did not write is refused unless ``overwrite``
        (:mod:`rockdem.io.outdir`).
    progress : bool, optional
        Progress bar; default: only on a terminal, and only for runs longer than a few seconds.
    resume : bool, default False
        Continue from ``out/checkpoint.npz`` (which must have been written for this scene by
        this rockdem version, with the history and frames it lists unchanged); nothing in
        ``out`` is removed. The outputs are then the same as those of the uninterrupted run,
        bit for bit (apart from :data:`EXECUTION_FIELDS`).
    overwrite : bool, default False
        Accept an output folder rockdem did not write: files with rockdem's output names in
        it are replaced, every other file is kept.
    allow_large : bool, default False
        Run even if the predicted number of time steps or of domain blocks exceeds the limits
        of :mod:`rockdem.model.limits` (otherwise refused before anything is computed or written).

    start : optional
        One stage of a staged analysis (internal, :mod:`rockdem.runner.stages`): ``start.build()``
        gives the model and the solver (started from the previous stage's state),
        ``start.fingerprint`` ties the checkpoint to the stages so far, ``start.summary()`` is
        added to the summary as ``stage``, and ``start.finish(solver)`` is called at the end.
        A scene with ``[[stage]]`` tables is run by :func:`rockdem.runner.stages.run_stages`.

    Returns
    -------
    Result
        ``status`` is ``completed``, ``equilibrium`` (quasi-static mode) or ``unstable``.
        For a staged scene, a :class:`rockdem.runner.stages.StagedResult`.

    Raises
    ------
    RockdemError
        Invalid scene; with ``resume``, no usable checkpoint (missing, other scene or version,
        history or frames changed since).
    OutputError
        The output folder is refused, locked, not writable, or the outputs would exceed
        ``[output] max_output_gb``; or writing failed during the run (disk full): then the
        history is cut back to the last checkpoint and the message says how to continue.
    RunInterrupted
        Ctrl-C: a checkpoint of the state at the interruption was written (when the run has
        checkpoints); the message says how to resume.
    """
    from rockdem.io.checkpoint import CHECKPOINT_FILE, read_checkpoint
    from rockdem.io.outdir import OutputFolder

    if start is None and getattr(scene, "stages", None):
        from rockdem.runner.stages import run_stages

        return run_stages(scene, out=out, progress=progress, resume=resume, allow_large=allow_large)
    if out is None:
        if resume:
            raise RockdemError("resume needs the output folder holding the checkpoint (--out)")
        return _run(scene, None, progress, False, False, None, allow_large, start)
    if resume and not Path(out).is_dir():
        read_checkpoint(Path(out) / CHECKPOINT_FILE, where=scene.source)  # "no checkpoint"
    outdir = OutputFolder.acquire(out, where=scene.source)
    state = OutputState(outdir)
    try:
        return _run(scene, outdir, progress, resume, overwrite, state, allow_large, start)
    except OSError as exc:
        state.abort()
        raise state.error(exc) from None
    except BaseException:
        state.abort()
        raise
    finally:
        outdir.release()


def _build(scene: Scene, resume: bool, allow_large: bool, start):
    """The model and the solver of the run, checked against the run-size limits and brought
    to their starting state (``[solver] start``; a resumed run restores its checkpoint's)."""
    from rockdem.model.limits import check_blocks, check_steps
    from rockdem.scene import with_source

    try:
        check_blocks(scene, allow_large)
        if start is None:
            model = build_model(scene)
            solver = make_solver(model)  # looked up here: tests replace it
        else:
            model, solver = start.build()
        if not solver.capabilities.static:
            check_steps(scene.solver.duration, solver.dt, solver.method, allow_large)
    except SceneError as err:
        raise with_source(err, scene.source) from None
    if not resume:
        # [solver] start: settle the blocks at rest before the first step (a resumed run
        # restores the settled state from its checkpoint).
        solver.prepare_start()
    return model, solver


def _prepare_folder(scene, model, solver, outdir, resume, overwrite, columns, timeline, start):
    """Check the output folder (with ``resume``: read and check its checkpoint first, before
    touching anything in it) and get it ready. Returns (folder, checkpoint or None,
    fingerprint or None, the checkpoint schedule or None)."""
    from rockdem.io.checkpoint import (
        CHECKPOINT_FILE,
        check_checkpoint,
        read_checkpoint,
        scene_fingerprint,
    )

    if outdir is None:
        return None, None, None, None
    ckpt = fingerprint = None
    if resume:
        fingerprint = scene_fingerprint(scene) if start is None else start.fingerprint
        ckpt = read_checkpoint(outdir.path / CHECKPOINT_FILE, where=scene.source)
        check_checkpoint(ckpt, fingerprint, solver.method, scene.source)
    else:
        n_records, n_frames = len(timeline.hist_times), len(timeline.frame_times)
        _check_output_size(scene, model, columns, n_records, n_frames, outdir)
    folder = outdir.prepare(resume=resume, overwrite=overwrite)
    spec = scene.output.checkpoint if solver.supports_checkpoint else None
    if spec is not None and fingerprint is None:
        fingerprint = scene_fingerprint(scene) if start is None else start.fingerprint
    return folder, ckpt, fingerprint, spec


def _resume(ckpt, solver, rec: Recorder, writer: CheckpointWriter, st: RunState, ostate, outdir,
            columns, overwrite) -> int:  # fmt: skip
    """Continue from the checkpoint ``ckpt``: the solver's state, the history prefix and the
    frames it lists, the run's position; returns the step it resumes from."""
    r = ckpt.run
    solver.restore_state(ckpt.solver)
    try:
        t_read, cols = rec.appender.resume(
            int(r["history_bytes"]), str(r["history_sha256"]), int(r["n_records"])
        )
    except RockdemError as err:
        raise outdir.error(str(err)) from None
    ostate.appender = rec.appender  # from here on, a failure cuts back to this prefix
    ostate.committed_bytes = int(r["history_bytes"])
    ostate.committed_time = solver.time
    rec.times = [float(t) for t in t_read]
    if list(cols) != columns:
        raise outdir.error(
            f"cannot resume: the history has columns {list(cols)}, this run writes "
            f"{columns}; run without --resume to start over"
        )
    rec.rows = {c: list(cols[c]) for c in columns}
    rec.frames.resume(np.atleast_1d(r["frame_times"]), overwrite)
    st.k_next = int(r["next_event"])
    st.finished = bool(r["finished"])
    st.status = int(r["status"])
    st.message = str(r["message"])
    writer.count = int(r["checkpoints"])
    return solver.steps


def _write_final(scene, solver, outdir, ostate, rec: Recorder, summary, final_pos, final_time,
                 wall0) -> None:  # fmt: skip
    """The outputs written at the end: history.csv (published), figure.png, bonds.csv,
    summary.json, and the frame series in the manifest."""
    from rockdem.io.checkpoint import HISTORY_FILE
    from rockdem.io.results import write_summary_json

    outdir.claim(HISTORY_FILE)
    outdir.record(HISTORY_FILE, *rec.appender.publish())
    ostate.published = True
    model = solver.model
    if rec.guard:
        final_outline = world_outline(model.blocks, final_pos, model.origin)
    else:
        final_outline = solver_outline(solver)
    if scene.output.figure:
        title = f"{scene.scene.name}: t = {final_time:.4g} s ({summary['status']})"
        write_figure(outdir, solver, final_pos, final_outline, title)
    write_bond_table(outdir, solver)
    summary["wall_time_s"] = wallclock.perf_counter() - wall0
    with outdir.writing("summary.json") as path:
        write_summary_json(path, summary)
    for series in rec.frames.claimed:
        outdir.record(f"frames/{series}")
    outdir.sync()


def _run(
    scene: Scene, outdir, progress, resume: bool, overwrite: bool, ostate, allow_large: bool, start
) -> Result:
    from rockdem.io.checkpoint import HISTORY_PARTIAL, HistoryAppender

    wall0 = wallclock.perf_counter()
    model, solver = _build(scene, resume, allow_large, start)
    setup_s = wallclock.perf_counter() - wall0
    if resume and not solver.supports_checkpoint:
        where = f"{scene.source}: --resume: " if scene.source else ""
        raise RockdemError(f"{where}solver '{solver.method}' cannot resume from checkpoints yet")
    timeline = Timeline(scene.solver.duration, scene.output.interval, scene.output.frame_interval)
    names = list(model.blocks.names)
    # x, y, rotation, vx, vy, omega first (3D: x y z, quaternion, velocity, angular
    # velocity), then whatever the solver adds (e.g. stresses).
    columns = list(HISTORY_COLUMNS_3D if model.blocks.dim == 3 else HISTORY_COLUMNS_2D)
    columns += [c for c in solver.state_columns() if c not in columns]
    folder, ckpt_data, fingerprint, spec = _prepare_folder(
        scene, model, solver, outdir, resume, overwrite, columns, timeline, start
    )
    frames = Frames(folder / "frames" if folder else None, scene.output.contacts, outdir)
    appender = HistoryAppender(folder, names, columns) if folder else None
    rec = Recorder(solver, names, columns, frames, appender)
    ckpt = CheckpointWriter(spec, folder, outdir, ostate, fingerprint, solver, rec)
    st = RunState()
    resumed_from = None
    if ckpt_data is not None:
        resumed_from = _resume(ckpt_data, solver, rec, ckpt, st, ostate, outdir, columns, overwrite)
    elif appender is not None:
        outdir.claim(HISTORY_PARTIAL)
        appender.start()
        ostate.appender = appender
    if ckpt_data is None:
        # A non-finite start is not written; the run goes on so that the solver can say what
        # is wrong at its first step (the next record stops the run if it does not).
        rec.record(0.0, True, True)

    def interrupted(k: int) -> RunInterrupted:
        ckpt.write(k, st.status, st.message)
        src = scene.source or "SCENE"
        return RunInterrupted(
            f"{scene.source + ': ' if scene.source else ''}interrupted (Ctrl-C) at t = "
            f"{solver.time:.6g} s (step {solver.steps}); checkpoint written: continue with "
            f"`rockdem run {src} --out {folder} --resume`",
            resumable=True,
        )

    try:
        run_events(solver, timeline, st, rec, ckpt, progress, interrupted)
        if (ckpt_data is None or not bool(ckpt_data.run["finished"])) and not rec.guard:
            # Always one at the end (for an unstable run: the last good state). Not after the
            # non-finite guard: the solver no longer holds a good state to write.
            ckpt.write(st.k_next, st.status, st.message, done=True)
    except BaseException:
        if appender is not None:
            appender.close()
        raise

    events = timeline.events
    # A run that reached its last output event ends at that time exactly (the history's last
    # row says so too); the solver's own clock is a sum of steps (e.g. 1.999999999999919 s).
    t_end = float(events[-1]) if st.status == OK and st.k_next >= len(events) else solver.time
    history = History(
        time=np.asarray(rec.times),
        names=names,
        columns={k: np.asarray(v) for k, v in rec.rows.items()},
    )
    summary = run_summary(scene, solver, timeline, st, t_end, start)
    summary.update(execution_fields(solver, summary, wall0, setup_s, ckpt, resumed_from))
    origin = model.origin
    final_pos = solver.pos.copy()  # relative to the model's origin
    final_time = t_end
    if rec.guard and rec.times:
        # The solver's state is not finite: report and draw the last good (recorded) one.
        rows = rec.rows
        if model.blocks.dim == 3:
            final_pos = np.column_stack(
                [rows[c][-1] - origin[k] for k, c in enumerate("xyz")]
                + [rows[c][-1] for c in ("qw", "qx", "qy", "qz")]
            )
        else:
            final_pos = np.column_stack(
                [rows["x"][-1] - origin[0], rows["y"][-1] - origin[1], rows["rotation"][-1]]
            )
        final_time = rec.times[-1]
    if folder is not None:
        _write_final(scene, solver, outdir, ostate, rec, summary, final_pos, final_time, wall0)
    if start is not None:
        start.finish(solver)
    return Result(
        history=history,
        summary=summary,
        final_positions=final_pos + _with_zeros(origin, final_pos.shape[1]),
        out=str(folder) if folder else None,
    )


def _with_zeros(origin: np.ndarray, width: int) -> np.ndarray:
    """The origin (2,) or (3,) padded with zeros to a pose row of ``width`` (the rotation or
    the quaternion are not moved by the origin)."""
    out = np.zeros(width)
    out[: len(origin)] = origin
    return out


__all__ = ["EXECUTION_FIELDS", "output_times", "run"]
