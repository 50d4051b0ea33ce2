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
"""

from __future__ import annotations

import contextlib
import math
import os
import re
import signal
import threading
import time as wallclock
import warnings
from pathlib import Path

import numpy as np

from rockdem.core.codes import FIXED, FREE
from rockdem.core.errors import OutputError, OutputWarning, RockdemError, RunInterrupted, SceneError
from rockdem.core.version import __version__
from rockdem.model.loading import load_sources
from rockdem.model.model import build_model
from rockdem.runner.results import HISTORY_COLUMNS_2D, History, Result
from rockdem.scene.scene import Scene
from rockdem.solvers import make_solver
from rockdem.solvers.accuracy import assess as assess_accuracy
from rockdem.solvers.dem import kernels as K

#: Summary fields that measure the execution, not the simulation: they differ between repeats
#: of one run (wall clock) and between an uninterrupted and a resumed run. Everything else in
#: summary.json is identical for the same scene and rockdem version. They come last.
EXECUTION_FIELDS = (
    "wall_time_s",
    "setup_time_s",
    "compute_time_s",
    "contact_updates_per_s",
    "checkpoints_written",
    "checkpoint_time_s",
    "resumed_from_step",
)


def output_times(duration: float, interval: float) -> np.ndarray:
    """0, interval, 2·interval, ... and the duration (s), without near-duplicates."""
    n = int(math.floor(duration / interval * (1.0 + 1e-12)))
    times = np.arange(n + 1) * interval
    if duration - times[-1] > 1e-9 * interval:
        times = np.append(times, duration)
    else:
        times[-1] = duration
    return times


def _merge_times(a: np.ndarray, b: np.ndarray, tol: float) -> np.ndarray:
    """Sorted union of two time grids, treating times closer than ``tol`` as one."""
    t = np.sort(np.concatenate([a, b]))
    keep = np.concatenate([[True], np.diff(t) > tol])
    return t[keep]


def _world_outline(blocks, pos, origin=(0.0, 0.0)) -> np.ndarray:
    """World coordinates of every block outline, (n_outline, 2), for positions ``pos`` relative
    to the model's ``origin``."""
    out = np.empty_like(blocks.outline_vertices)
    for b in range(blocks.n_blocks):
        s, e = blocks.outline_offsets[b], blocks.outline_offsets[b + 1]
        c, sn = math.cos(pos[b, 2]), math.sin(pos[b, 2])
        v = blocks.outline_vertices[s:e]
        out[s:e, 0] = (pos[b, 0] + c * v[:, 0] - sn * v[:, 1]) + origin[0]
        out[s:e, 1] = (pos[b, 1] + sn * v[:, 0] + c * v[:, 1]) + origin[1]
    return out


def _non_finite(values: dict, names: list) -> str | None:
    """``"'column' of block 'name' = value"`` for the first non-finite history value, or None."""
    for key, col in values.items():
        a = np.asarray(col, dtype=np.float64)
        bad = ~np.isfinite(a)
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            block = names[k] if a.ndim == 1 and k < len(names) else f"#{k}"
            return f"'{key}' of block '{block}' = {a.flat[k]}"
    return None


def displacement_origin(solver) -> np.ndarray:
    """Positions (n_blocks, 2) the displacement outputs count from: ``solver.pos0`` (the start),
    or a staged solver's ``displacement_origin`` (rockdem.runner.stages: the analysis start or the
    last stage that reset displacements)."""
    return getattr(solver, "displacement_origin", solver.pos0)


def _solver_outline(solver) -> np.ndarray:
    """The solver's current block outlines, (n_outline, 2): its own ``world_outline()`` when it
    has one (deformable blocks, e.g. DDA), else the rigid outlines at ``solver.pos``."""
    outline = getattr(solver, "world_outline", None)
    if outline is not None:
        return outline() + solver.model.origin
    return _world_outline(solver.model.blocks, solver.pos, solver.model.origin)


def _history_columns(solver) -> dict:
    """``solver.state_columns()`` with x, y in world coordinates (the solver's are relative to
    the model's origin, see :func:`rockdem.model.model.local_origin`)."""
    values = solver.state_columns()
    ox, oy = solver.model.origin
    if ox or oy:
        values = {**values, "x": values["x"] + ox, "y": values["y"] + oy}
    return values


_FRAME_FILE = re.compile(r"(blocks|contacts|bonds)_(\d{4,})\.vtu")


class _Frames:
    """VTK frames and their ParaView series (appended in O(1) per frame), recorded in the
    output folder's manifest."""

    def __init__(self, folder: Path | None, contacts: bool, outdir=None):
        from rockdem.io.vtk import PvdSeries

        self.folder = folder
        self.contacts = contacts
        self.outdir = outdir
        self.entries: list[tuple[float, str]] = []
        self.contact_entries: list[tuple[float, str]] = []
        self.series = {
            name: PvdSeries(folder / name) if folder is not None else None
            for name in ("series.pvd", "contacts.pvd", "bonds.pvd")
        }
        self._claimed: set[str] = set()

    @property
    def times(self) -> list[float]:
        return [t for t, _ in self.entries]

    def _writing(self, name: str):
        if self.outdir is None:
            return contextlib.nullcontext(self.folder / name)
        return self.outdir.writing(f"frames/{name}")

    def _append(self, series: str, t: float, name: str) -> None:
        if self.outdir is not None and series not in self._claimed:
            self.outdir.claim(f"frames/{series}")
            self._claimed.add(series)
        self.series[series].append(t, name)

    def resume(self, times, overwrite: bool = False) -> None:
        """Continue the series of a checkpoint: its first ``len(times)`` frames must be the
        files recorded when they were written (size and SHA-256); any later frame of the
        interrupted run is removed (the resumed run writes them again)."""
        if self.folder is None:
            return
        n = len(times)
        self.entries = [(float(t), f"blocks_{k:04d}.vtu") for k, t in enumerate(times)]
        if self.contacts:
            self.contact_entries = [
                (float(t), f"contacts_{k:04d}.vtu") for k, t in enumerate(times)
            ]
        od = self.outdir
        bonds = od.owns("frames/bonds_0000.vtu")
        expected = [f"frames/{name}" for _, name in self.entries + self.contact_entries]
        expected += [f"frames/bonds_{k:04d}.vtu" for k in range(n) if bonds]
        problems = od.check_recorded(expected)
        if problems:
            raise od.error(
                f"cannot resume: the checkpoint lists {n} frame(s) written before it, but "
                + "; ".join(problems)
                + "; run without --resume to start over"
            )
        later = []
        for p in self.folder.iterdir():
            m = _FRAME_FILE.fullmatch(p.name)
            if m and int(m[2]) >= n:
                later.append(f"frames/{p.name}")
        foreign = [rel for rel in later if not od.owns(rel)]
        if foreign and not overwrite:
            raise od.error(
                f"cannot resume: {len(foreign)} frame file(s) rockdem did not write would be "
                f"replaced ({', '.join(repr(r) for r in foreign[:3])}); move them away or pass "
                "--overwrite"
            )
        od.remove_owned(later)
        for rel in foreign:
            (self.folder.parent / rel).unlink(missing_ok=True)
        for series, entries in (
            ("series.pvd", self.entries),
            ("contacts.pvd", self.contact_entries),
            ("bonds.pvd", [(t, f"bonds_{k:04d}.vtu") for k, (t, _) in enumerate(self.entries)]),
        ):
            if entries and (series != "bonds.pvd" or bonds):
                od.claim(f"frames/{series}")
                self._claimed.add(series)
                self.series[series].rewrite(entries)

    def write(self, solver, t: float) -> None:
        if self.folder is None:
            return
        from rockdem.io.vtk import write_point_frame, write_polygon_frame

        b = solver.model.blocks
        k = len(self.entries)
        name = f"blocks_{k:04d}.vtu"
        disp = solver.pos[:, :2] - displacement_origin(solver)
        cells = {
            "block_id": np.arange(b.n_blocks),
            "kind": b.kind.astype(np.int64),
            "material": b.material,
            "displacement": disp,
            "velocity": solver.vmid[:, :2].copy(),
            "rotation": solver.pos[:, 2].copy(),
            "omega": solver.vmid[:, 2].copy(),
        }
        # Whatever per-block columns the solver adds to the history (e.g. DDA's stresses and
        # strains) are cell data too.
        for key, values in solver.state_columns().items():
            if key not in HISTORY_COLUMNS_2D and key not in cells:
                cells[key] = values
        with self._writing(name) as path:
            write_polygon_frame(path, _solver_outline(solver), b.outline_offsets, cells)
        self.entries.append((t, name))
        self._append("series.pvd", t, name)
        bond_lines = solver.bond_frame() if hasattr(solver, "bond_frame") else None
        if bond_lines is not None:  # RBSM bonds: line cells, series bonds.pvd (same times)
            from rockdem.io.vtk import write_line_frame

            bname = f"bonds_{k:04d}.vtu"
            with self._writing(bname) as path:
                write_line_frame(path, *bond_lines)
            self._append("bonds.pvd", t, bname)
        if self.contacts:
            c = solver.contacts()
            cname = f"contacts_{k:04d}.vtu"
            with self._writing(cname) as path:
                write_point_frame(
                    path,
                    np.asarray(c["point"]).reshape(-1, 2) + solver.model.origin,
                    {
                        "force": c["force"],
                        "normal": c["normal"],
                        "gap": c["gap"],
                        "length": c["length"],
                        "state": c["state"],
                        "normal_stress": c["normal_stress"],
                        "shear_stress": c["shear_stress"],
                    },
                )
            self.contact_entries.append((t, cname))
            self._append("contacts.pvd", t, cname)


STATUS_TEXT = {K.OK: "completed", K.EQUILIBRIUM: "equilibrium"}


class _Schedule:
    """When the next checkpoint is due: every N steps and/or every T s of wall time."""

    def __init__(self, spec):
        self.every_steps = spec.every_steps if spec is not None else None
        self.every_seconds = spec.every_seconds if spec is not None else None
        self.next_step: int | None = None
        self.next_wall: float | None = None

    def reset(self, steps: int) -> None:
        if self.every_steps is not None:
            self.next_step = (steps // self.every_steps + 1) * self.every_steps
        if self.every_seconds is not None:
            self.next_wall = wallclock.perf_counter() + self.every_seconds

    def due(self, steps: int) -> bool:
        return (self.next_step is not None and steps >= self.next_step) or (
            self.next_wall is not None and wallclock.perf_counter() >= self.next_wall
        )

    def pause_kwargs(self) -> dict:
        return {"pause_step": self.next_step, "pause_wall": self.next_wall}


#: Seconds between the solver's returns to the runner while Ctrl-C is watched (a paused
#: interval continues exactly, so this changes no result).
INTERRUPT_POLL_S = 0.5


class _Interrupt:
    """Ctrl-C during a run with checkpoints: the first SIGINT only sets ``requested``; the
    solver pauses at its next chunk boundary (where its state is exact), the runner writes a
    checkpoint and raises :class:`~rockdem.core.errors.RunInterrupted`. A second Ctrl-C raises
    KeyboardInterrupt at once (the last periodic checkpoint stays valid)."""

    def __init__(self, enabled: bool):
        self.enabled = enabled and threading.current_thread() is threading.main_thread()
        self.requested = False
        self._previous = None

    def _handler(self, signum, frame) -> None:
        if self.requested:
            raise KeyboardInterrupt
        self.requested = True

    def __enter__(self) -> _Interrupt:
        if self.enabled:
            self._previous = signal.signal(signal.SIGINT, self._handler)
        return self

    def __exit__(self, *exc) -> None:
        if self.enabled:
            signal.signal(signal.SIGINT, self._previous)

    def pause_kwargs(self, kw: dict) -> dict:
        if not self.enabled:
            return kw
        poll = wallclock.perf_counter() + INTERRUPT_POLL_S
        wall = kw.get("pause_wall")
        return {**kw, "pause_wall": poll if wall is None else min(wall, poll)}


class _OutputState:
    """What a run that fails while writing must put right: the partial history goes back to
    the prefix of the last checkpoint (never a row cut in the middle), a published
    history.csv of an unfinished run goes back to history.partial.csv."""

    def __init__(self, outdir):
        self.outdir = outdir
        self.appender = None
        self.committed_bytes: int | None = None
        self.committed_time: float | None = None
        self.published = False

    def abort(self) -> None:
        from rockdem.io.checkpoint import HISTORY_FILE, HISTORY_PARTIAL

        if self.appender is None:
            return  # failed before this run wrote any history: nothing of ours to put right
        folder = self.outdir.path
        with contextlib.suppress(OSError):
            self.appender.close()
            if self.published:
                os.replace(folder / HISTORY_FILE, folder / HISTORY_PARTIAL)
            partial = folder / HISTORY_PARTIAL
            if self.committed_time is None:
                partial.unlink(missing_ok=True)  # no checkpoint: nothing could resume from it
            elif partial.exists() and partial.stat().st_size > self.committed_bytes:
                # A row-boundary prefix at least as long as the checkpoint's (which a resume
                # cuts back to anyway): only a row cut in the middle goes.
                os.truncate(partial, self.committed_bytes)

    def error(self, exc: OSError) -> OutputError:
        from rockdem.io.outdir import os_error_text

        if self.committed_time is not None:
            kept = (
                f"the outputs up to the last checkpoint (t = {self.committed_time:.6g} s) are "
                "kept: make room and continue with --resume"
            )
        else:
            kept = "no checkpoint was written; make room and run again"
        return self.outdir.error(f"cannot write the outputs: {os_error_text(exc)}; {kept}")


def _check_output_size(scene, model, columns, n_records, n_frames, outdir) -> None:
    """Refuse outputs larger than ``[output] max_output_gb``; warn above 1 GB or above the
    free space of the disk."""
    from rockdem.io.outdir import WARN_OUTPUT_BYTES, estimate_output_bytes

    b = model.blocks
    est = estimate_output_bytes(
        n_blocks=b.n_blocks,
        n_outline=len(b.outline_vertices),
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
            stacklevel=3,
        )
    elif total > WARN_OUTPUT_BYTES:
        warnings.warn(f"the outputs will take about {what}", OutputWarning, stacklevel=3)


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
    state = _OutputState(outdir)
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


def _run(
    scene: Scene, outdir, progress, resume: bool, overwrite: bool, ostate, allow_large: bool, start
) -> Result:
    from rockdem.io.checkpoint import (
        CHECKPOINT_FILE,
        HISTORY_FILE,
        HISTORY_PARTIAL,
        HistoryAppender,
        check_checkpoint,
        read_checkpoint,
        scene_fingerprint,
        write_checkpoint,
    )

    wall0 = wallclock.perf_counter()
    from rockdem.model.limits import check_blocks, check_steps
    from rockdem.scene.scene import with_source

    try:
        check_blocks(scene, allow_large)
        if start is None:
            model = build_model(scene)
            solver = make_solver(model)
        else:
            model, solver = start.build()
        if solver.method in ("dem", "dda"):
            check_steps(scene.solver.duration, solver.dt, solver.method, allow_large)
    except SceneError as err:
        raise with_source(err, scene.source) from None
    if not resume and hasattr(solver, "prepare_start"):
        # [solver] start: settle the blocks at rest before the first step (a resumed run
        # restores the settled state from its checkpoint).
        solver.prepare_start()
    setup_s = wallclock.perf_counter() - wall0
    can_checkpoint = hasattr(solver, "checkpoint_state") and hasattr(solver, "restore_state")
    if resume and not can_checkpoint:
        where = f"{scene.source}: --resume: " if scene.source else ""
        raise RockdemError(f"{where}solver '{solver.method}' cannot resume from checkpoints yet")
    cfg_out = scene.output
    duration = scene.solver.duration
    interval = cfg_out.interval or duration / 100.0
    frame_interval = cfg_out.frame_interval or max(interval, duration / 50.0)
    hist_times = output_times(duration, interval)
    frame_times = output_times(duration, frame_interval)
    events = _merge_times(hist_times, frame_times, 1e-9 * interval)
    names = list(model.blocks.names)
    # x, y, rotation, vx, vy, omega first, then whatever the solver adds (e.g. stresses).
    columns = list(HISTORY_COLUMNS_2D)
    columns += [c for c in solver.state_columns() if c not in columns]

    folder = None
    ckpt = None
    fingerprint = None
    if outdir is not None:
        if resume:
            # Read and check before touching anything in the folder.
            fingerprint = scene_fingerprint(scene) if start is None else start.fingerprint
            ckpt = read_checkpoint(outdir.path / CHECKPOINT_FILE, where=scene.source)
            check_checkpoint(ckpt, fingerprint, solver.method, scene.source)
        else:
            _check_output_size(scene, model, columns, len(hist_times), len(frame_times), outdir)
        folder = outdir.prepare(resume=resume, overwrite=overwrite)
    checkpoints_on = folder is not None and can_checkpoint and cfg_out.checkpoint is not None
    if checkpoints_on and fingerprint is None:
        fingerprint = scene_fingerprint(scene) if start is None else start.fingerprint
    frames = _Frames(folder / "frames" if folder else None, cfg_out.contacts, outdir)

    times: list[float] = []
    rows: dict[str, list] = {c: [] for c in columns}
    appender = HistoryAppender(folder, names, columns) if folder else None

    guard: list[str] = []  # why the state was not finite (the last guard before writing)

    def record(t: float, is_frame: bool, is_hist: bool) -> bool:
        """Write the state at ``t``; False (nothing written) if it is not finite."""
        values = _history_columns(solver)
        bad = _non_finite(values, names)
        if bad is None and is_frame and not np.isfinite(_solver_outline(solver)).all():
            bad = "a block outline"
        if bad is not None:
            last = f"t = {times[-1]:.6g} s" if times else "none"
            guard.append(
                f"the state became non-finite at t = {t:.6g} s ({bad}); nothing of it was "
                f"written: the outputs end at the last good state ({last})"
            )
            return False
        if is_hist:
            times.append(t)
            for key in rows:
                rows[key].append(values[key])
            if appender is not None:
                appender.append(t, values)
        if is_frame:
            frames.write(solver, t)
        return True

    n_checkpoints = 0
    checkpoint_s = 0.0
    resumed_from = None
    status = K.OK
    message = ""
    finished = False
    k_next = 1

    def checkpoint(k: int, done: bool = False) -> None:
        nonlocal n_checkpoints, checkpoint_s
        if not checkpoints_on:
            return
        tw = wallclock.perf_counter()
        n_bytes, sha = appender.sync()
        ostate.committed_bytes = n_bytes  # a row boundary, durable
        outdir.sync()  # the frames' records are durable before a checkpoint relies on them
        if not outdir.owns(CHECKPOINT_FILE):
            outdir.claim(CHECKPOINT_FILE)
        n_checkpoints += 1
        write_checkpoint(
            folder / CHECKPOINT_FILE,
            fingerprint=fingerprint,
            method=solver.method,
            run={
                "next_event": k,
                "n_records": len(times),
                "history_bytes": n_bytes,
                "history_sha256": sha,
                "frame_times": np.asarray(frames.times, dtype=np.float64),
                "finished": done,
                "status": int(status),
                "message": message,
                "checkpoints": n_checkpoints,
            },
            solver=solver.checkpoint_state(),
        )
        ostate.committed_time = solver.time
        checkpoint_s += wallclock.perf_counter() - tw

    if ckpt is not None:
        r = ckpt.run
        solver.restore_state(ckpt.solver)
        try:
            t_read, cols = appender.resume(
                int(r["history_bytes"]), str(r["history_sha256"]), int(r["n_records"])
            )
        except RockdemError as err:
            raise outdir.error(str(err)) from None
        ostate.appender = appender  # from here on, a failure cuts back to this prefix
        ostate.committed_bytes = int(r["history_bytes"])
        ostate.committed_time = solver.time
        times = [float(t) for t in t_read]
        if list(cols) != columns:
            raise outdir.error(
                f"cannot resume: the history has columns {list(cols)}, this run writes "
                f"{columns}; run without --resume to start over"
            )
        rows = {c: list(cols[c]) for c in columns}
        frames.resume(np.atleast_1d(r["frame_times"]), overwrite)
        k_next = int(r["next_event"])
        finished = bool(r["finished"])
        status = int(r["status"])
        message = str(r["message"])
        n_checkpoints = int(r["checkpoints"])
        resumed_from = solver.steps
    elif appender is not None:
        outdir.claim(HISTORY_PARTIAL)
        appender.start()
        ostate.appender = appender
    if ckpt is None:
        # A non-finite start is not written; the run goes on so that the solver can say what
        # is wrong at its first step (the next record stops the run if it does not).
        record(0.0, True, True)

    from rockdem.io.progress import UPDATE_EVERY_S, Progress

    schedule = _Schedule(cfg_out.checkpoint if checkpoints_on else None)
    schedule.reset(solver.steps)

    def interrupted(k: int) -> RunInterrupted:
        checkpoint(k)
        src = scene.source or "SCENE"
        return RunInterrupted(
            f"{scene.source + ': ' if scene.source else ''}interrupted (Ctrl-C) at t = "
            f"{solver.time:.6g} s (step {solver.steps}); checkpoint written: continue with "
            f"`rockdem run {src} --out {folder} --resume`",
            resumable=True,
        )

    try:
        with Progress(duration, enabled=progress) as bar, _Interrupt(checkpoints_on) as stop:
            while not finished and k_next < len(events):
                t_next = float(events[k_next])
                pause = schedule.pause_kwargs() if checkpoints_on else {}
                if bar.active:
                    # Pause at a chunk boundary every UPDATE_EVERY_S of wall time to move the
                    # bar on simulated time, not only at output events (a pause changes no
                    # result: the solvers' chunk boundaries are not part of the state).
                    wall = wallclock.perf_counter() + UPDATE_EVERY_S
                    pw = pause.get("pause_wall")
                    pause = {**pause, "pause_wall": wall if pw is None else min(pw, wall)}
                # With checkpoints, also return every INTERRUPT_POLL_S to notice Ctrl-C.
                status = solver.advance(t_next, **stop.pause_kwargs(pause))
                if status == K.PAUSED:
                    status = K.OK
                    bar.update(solver.time)
                    if stop.requested:
                        raise interrupted(k_next)
                    if checkpoints_on and schedule.due(solver.steps):
                        checkpoint(k_next)
                        schedule.reset(solver.steps)
                    continue
                if status != K.OK:
                    # Unstable or equilibrium: the solver holds the last good state; record it
                    # at its own time (unless that time was just recorded: same state).
                    t_now = solver.time
                    written = record(
                        t_now,
                        not frames.times or frames.times[-1] != t_now,
                        not times or times[-1] != t_now,
                    )
                    if status != K.EQUILIBRIUM:
                        message = solver.failure_message(status)
                    if not written:
                        status = K.UNSTABLE_NAN if status == K.EQUILIBRIUM else status
                        message = f"{message}; {guard[-1]}" if message else guard[-1]
                    finished = True
                    break
                on_hist = bool(np.any(np.abs(hist_times - t_next) <= 1e-9 * interval))
                on_frame = bool(np.any(np.abs(frame_times - t_next) <= 1e-9 * interval))
                if not record(t_next, on_frame, on_hist):
                    status, message, finished = K.UNSTABLE_NAN, guard[-1], True
                    break
                k_next += 1
                bar.update(t_next)
                if k_next < len(events) and stop.requested:
                    raise interrupted(k_next)
                if k_next < len(events) and schedule.due(solver.steps):
                    checkpoint(k_next)
                    schedule.reset(solver.steps)
        if (ckpt is None or not bool(ckpt.run["finished"])) and not guard:
            # Always one at the end (for an unstable run: the last good state). Not after the
            # non-finite guard: the solver no longer holds a good state to write.
            checkpoint(k_next, done=True)
    except BaseException:
        if appender is not None:
            appender.close()
        raise

    # A run that reached its last output event ends at that time exactly (the history's last
    # row says so too); the solver's own clock is a sum of steps (e.g. 1.999999999999919 s).
    t_end = float(events[-1]) if status == K.OK and k_next >= len(events) else solver.time
    history = History(
        time=np.asarray(times),
        names=names,
        columns={k: np.asarray(v) for k, v in rows.items()},
    )
    summary = {
        "rockdem_version": __version__,
        "scene": scene.scene.name,
        "source": scene.source,
        "solver": solver.method,
        "mode": scene.solver.mode,
        "status": STATUS_TEXT.get(status, "unstable"),
        "message": message,
        "time": t_end,
        "duration": duration,
        "steps": solver.steps,
        "n_blocks": model.blocks.n_blocks,
        "n_free_blocks": int(np.sum(model.blocks.kind == FREE)),
        "loads": load_sources(model, solver),
        **solver.ledger(),
        "energy": solver.energy(),
        "settings": {
            "gravity": None if model.gravity is None else model.gravity.tolist(),
            "local_damping": scene.solver.local_damping,
            "rounding": model.contact.rounding,
            "margin": model.contact.margin,
            "tolerance": model.contact.tolerance,
            "interval": interval,
            "frame_interval": frame_interval,
        },
        "warnings": model.warnings,
    }
    if start is not None:
        summary["stage"] = start.summary()
    summary["accuracy"] = assess_accuracy(summary)
    contact_updates = summary.get("contact_updates", 0)
    execution = {
        "wall_time_s": wallclock.perf_counter() - wall0,
        "setup_time_s": setup_s,
        "compute_time_s": solver.compute_seconds,
        "contact_updates_per_s": (
            contact_updates / solver.compute_seconds if solver.compute_seconds > 0 else 0.0
        ),
        "checkpoints_written": n_checkpoints,
        "checkpoint_time_s": checkpoint_s,
        "resumed_from_step": resumed_from,
    }
    summary.update(execution)
    origin = model.origin
    final_pos = solver.pos.copy()  # relative to the model's origin
    final_time = t_end
    if guard and times:
        # The solver's state is not finite: report and draw the last good (recorded) one.
        final_pos = np.column_stack(
            [rows["x"][-1] - origin[0], rows["y"][-1] - origin[1], rows["rotation"][-1]]
        )
        final_time = times[-1]
    if folder is not None:
        from rockdem.io.results import write_summary_json

        outdir.claim(HISTORY_FILE)
        outdir.record(HISTORY_FILE, *appender.publish())
        ostate.published = True
        b = model.blocks
        x0 = getattr(solver, "start_pos", None)  # a later stage: where it started
        if x0 is None:
            x0 = np.zeros_like(solver.pos)
            x0[:, :2] = solver.pos0
        final_outline = _world_outline(b, final_pos, origin) if guard else _solver_outline(solver)
        disp = np.hypot(*(final_pos[:, :2] - displacement_origin(solver)).T)
        if cfg_out.figure and np.isfinite(final_outline).all() and np.isfinite(disp).all():
            from rockdem.viz.figures import plot_blocks

            with outdir.writing("figure.png") as path:
                plot_blocks(
                    path,
                    _world_outline(b, x0, origin),
                    b.outline_offsets,
                    final_outline,
                    b.outline_offsets,
                    disp,
                    title=f"{scene.scene.name}: t = {final_time:.4g} s ({summary['status']})",
                    fixed=b.kind == FIXED,
                )
        bond_csv = solver.bond_table() if hasattr(solver, "bond_table") else None
        if bond_csv is not None:  # RBSM bonds: final state and breaking time of every bond
            from rockdem.io.atomic import atomic_write_text

            with outdir.writing("bonds.csv") as path:
                atomic_write_text(path, bond_csv)
        summary["wall_time_s"] = wallclock.perf_counter() - wall0
        with outdir.writing("summary.json") as path:
            write_summary_json(path, summary)
        for series in frames._claimed:
            outdir.record(f"frames/{series}")
        outdir.sync()
    if start is not None:
        start.finish(solver)
    return Result(
        history=history,
        summary=summary,
        final_positions=final_pos + np.array([origin[0], origin[1], 0.0]),
        out=str(folder) if folder else None,
    )
