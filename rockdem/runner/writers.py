"""The run's outputs, one writer each: the history (in memory and ``history.partial.csv``), the
VTK frames (blocks, contacts, bonds and their ParaView series), the checkpoints, the figure and
the bond table. :mod:`rockdem.runner.runner` wires them to the event loop
(:mod:`rockdem.runner.loop`).

Coordinates: the solvers' are relative to the model's local origin
(:func:`rockdem.model.model.local_origin`); every writer adds it back (m, world frame).
"""

from __future__ import annotations

import contextlib
import math
import os
import re
import time as wallclock
from pathlib import Path

import numpy as np

from rockdem.core.codes import FIXED
from rockdem.core.errors import OutputError
from rockdem.runner.results import HISTORY_COLUMNS_2D


def world_outline(blocks, pos, origin=(0.0, 0.0)) -> np.ndarray:
    """World coordinates of every block outline, (n_outline, 2), for positions ``pos`` relative
    to the model's ``origin`` (3D blocks: every piece vertex, (n_vertices, 3),
    :func:`rockdem.runner.writers3d.world_vertices3d`)."""
    if blocks.dim == 3:
        from rockdem.runner.writers3d import world_vertices3d

        return world_vertices3d(blocks, pos, origin)
    out = np.empty_like(blocks.outline_vertices)
    for b in range(blocks.n_blocks):
        s, e = blocks.outline_offsets[b], blocks.outline_offsets[b + 1]
        c, sn = math.cos(pos[b, 2]), math.sin(pos[b, 2])
        v = blocks.outline_vertices[s:e]
        out[s:e, 0] = (pos[b, 0] + c * v[:, 0] - sn * v[:, 1]) + origin[0]
        out[s:e, 1] = (pos[b, 1] + sn * v[:, 0] + c * v[:, 1]) + origin[1]
    return out


def non_finite(values: dict, names: list) -> str | None:
    """``"'column' of block 'name' = value"`` for the first non-finite history value, or None."""
    for key, col in values.items():
        a = np.asarray(col, dtype=np.float64)
        bad = ~np.isfinite(a)
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            block = names[k] if a.ndim == 1 and k < len(names) else f"#{k}"
            return f"'{key}' of block '{block}' = {a.flat[k]}"
    return None


def solver_outline(solver) -> np.ndarray:
    """The solver's current block outlines, (n_outline, 2): its own ``world_outline()`` when it
    has one (deformable blocks, e.g. DDA), else the rigid outlines at ``solver.pos``."""
    if solver.model.blocks.dim == 3:
        return world_outline(solver.model.blocks, solver.pos, solver.model.origin)
    outline = solver.world_outline()
    if outline is not None:
        return outline + solver.model.origin
    return world_outline(solver.model.blocks, solver.pos, solver.model.origin)


def history_columns(solver) -> dict:
    """``solver.state_columns()`` with x, y in world coordinates (the solver's are relative to
    the model's origin, see :func:`rockdem.model.model.local_origin`); 3D:
    :func:`rockdem.runner.writers3d.history_columns3d`."""
    if solver.model.blocks.dim == 3:
        from rockdem.runner.writers3d import history_columns3d

        return history_columns3d(solver)
    values = solver.state_columns()
    ox, oy = solver.model.origin
    if ox or oy:
        values = {**values, "x": values["x"] + ox, "y": values["y"] + oy}
    return values


_FRAME_FILE = re.compile(r"(blocks|contacts|bonds)_(\d{4,})\.vtu")


class Frames:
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

    @property
    def claimed(self) -> set[str]:
        """The series files this run wrote (recorded in the manifest at the end)."""
        return self._claimed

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
        self._remove_later(n, overwrite)
        for series, entries in (
            ("series.pvd", self.entries),
            ("contacts.pvd", self.contact_entries),
            ("bonds.pvd", [(t, f"bonds_{k:04d}.vtu") for k, (t, _) in enumerate(self.entries)]),
        ):
            if entries and (series != "bonds.pvd" or bonds):
                od.claim(f"frames/{series}")
                self._claimed.add(series)
                self.series[series].rewrite(entries)

    def _remove_later(self, n: int, overwrite: bool) -> None:
        """Remove the frames numbered ``n`` and later (the resumed run writes them again);
        frames rockdem did not write are refused unless ``overwrite``."""
        od = self.outdir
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

    def write(self, solver, t: float) -> None:
        """The frame at time ``t`` (s): blocks, then bonds (when the solver has them) and
        contacts (``[output] contacts``)."""
        if self.folder is None:
            return
        if solver.model.blocks.dim == 3:
            from rockdem.runner.writers3d import write_frame3d

            write_frame3d(self, solver, t)
            return
        from rockdem.io.vtk import write_polygon_frame

        b = solver.model.blocks
        k = len(self.entries)
        name = f"blocks_{k:04d}.vtu"
        disp = solver.pos[:, :2] - solver.displacement_start()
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
            write_polygon_frame(path, solver_outline(solver), b.outline_offsets, cells)
        self.entries.append((t, name))
        self._append("series.pvd", t, name)
        bond_lines = solver.bond_frame()
        if bond_lines is not None:  # bonds: line cells, series bonds.pvd (same times)
            from rockdem.io.vtk import write_line_frame

            bname = f"bonds_{k:04d}.vtu"
            with self._writing(bname) as path:
                write_line_frame(path, *bond_lines)
            self._append("bonds.pvd", t, bname)
        if self.contacts:
            self._write_contacts(solver, t, k)

    def _write_contacts(self, solver, t: float, k: int) -> None:
        from rockdem.io.vtk import write_point_frame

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


class Recorder:
    """The state at the output events: history rows (in memory and appended to
    ``history.partial.csv``) and VTK frames, behind the guard that nothing non-finite is
    written.

    Attributes
    ----------
    times : list of float
        Times of the history rows (s).
    rows : dict of str to list
        Per column, one (n_blocks,) array per row.
    guard : list of str
        Why the state was not finite (the last guard before writing), empty while it is.
    """

    def __init__(self, solver, names: list, columns: list, frames: Frames, appender):
        self.solver = solver
        self.names = names
        self.frames = frames
        self.appender = appender
        self.times: list[float] = []
        self.rows: dict[str, list] = {c: [] for c in columns}
        self.guard: list[str] = []

    def record(self, t: float, is_frame: bool, is_hist: bool) -> bool:
        """Write the state at ``t``; False (nothing written) if it is not finite."""
        solver = self.solver
        values = history_columns(solver)
        bad = non_finite(values, self.names)
        if bad is None and is_frame and not np.isfinite(solver_outline(solver)).all():
            bad = "a block outline"
        if bad is not None:
            last = f"t = {self.times[-1]:.6g} s" if self.times else "none"
            self.guard.append(
                f"the state became non-finite at t = {t:.6g} s ({bad}); nothing of it was "
                f"written: the outputs end at the last good state ({last})"
            )
            return False
        if is_hist:
            self.times.append(t)
            for key in self.rows:
                self.rows[key].append(values[key])
            if self.appender is not None:
                self.appender.append(t, values)
        if is_frame:
            self.frames.write(solver, t)
        return True

    def record_stop(self, t: float) -> bool:
        """Record the state a stopped run holds at its own time ``t`` (unless that time was
        just recorded: the same state)."""
        frames = self.frames.times
        return self.record(t, not frames or frames[-1] != t, not self.times or self.times[-1] != t)


class CheckpointWriter:
    """``checkpoint.npz`` (rockdem.io.checkpoint) with the run's position in its outputs; the
    history prefix it refers to is made durable first.

    Attributes
    ----------
    spec : rockdem.scene.scene.Checkpoints or None
        ``[output] checkpoint`` (every N steps and/or T wall seconds); None: no checkpoints
        (no output folder, or a solver without checkpoint state).
    count : int
        Checkpoints written by the run (a resumed run continues the count).
    seconds : float
        Wall time spent writing them (s).
    """

    def __init__(self, spec, folder, outdir, ostate, fingerprint, solver, recorder: Recorder):
        self.spec = spec
        self.enabled = spec is not None
        self.folder = folder
        self.outdir = outdir
        self.ostate = ostate
        self.fingerprint = fingerprint
        self.solver = solver
        self.recorder = recorder
        self.count = 0
        self.seconds = 0.0

    def write(self, k: int, status: int, message: str, done: bool = False) -> None:
        """Checkpoint before output event ``k`` (``done``: the run has finished)."""
        if not self.enabled:
            return
        from rockdem.io import checkpoint as ck

        tw = wallclock.perf_counter()
        rec, outdir = self.recorder, self.outdir
        n_bytes, sha = rec.appender.sync()
        self.ostate.committed_bytes = n_bytes  # a row boundary, durable
        outdir.sync()  # the frames' records are durable before a checkpoint relies on them
        if not outdir.owns(ck.CHECKPOINT_FILE):
            outdir.claim(ck.CHECKPOINT_FILE)
        self.count += 1
        ck.write_checkpoint(
            self.folder / ck.CHECKPOINT_FILE,
            fingerprint=self.fingerprint,
            method=self.solver.method,
            run={
                "next_event": k,
                "n_records": len(rec.times),
                "history_bytes": n_bytes,
                "history_sha256": sha,
                "frame_times": np.asarray(rec.frames.times, dtype=np.float64),
                "finished": done,
                "status": int(status),
                "message": message,
                "checkpoints": self.count,
            },
            solver=self.solver.checkpoint_state(),
        )
        self.ostate.committed_time = self.solver.time
        self.seconds += wallclock.perf_counter() - tw


def write_figure(outdir, solver, final_pos, final_outline, title: str) -> None:
    """``figure.png``: the blocks at the start (outline) and at the end (coloured by their
    displacement), when every coordinate is finite."""
    model = solver.model
    if model.blocks.dim == 3:
        from rockdem.runner.writers3d import write_figure3d

        write_figure3d(outdir, solver, final_pos, title)
        return
    b, origin = model.blocks, model.origin
    x0 = solver.start_positions()
    disp = np.hypot(*(final_pos[:, :2] - solver.displacement_start()).T)
    if not (np.isfinite(final_outline).all() and np.isfinite(disp).all()):
        return
    from rockdem.viz.figures import plot_blocks

    with outdir.writing("figure.png") as path:
        plot_blocks(
            path,
            world_outline(b, x0, origin),
            b.outline_offsets,
            final_outline,
            b.outline_offsets,
            disp,
            title=title,
            fixed=b.kind == FIXED,
        )


def write_bond_table(outdir, solver) -> None:
    """``bonds.csv`` (final state and breaking time of every bond) when the run has bonds."""
    bond_csv = solver.bond_table()
    if bond_csv is not None:
        from rockdem.io.atomic import atomic_write_text

        with outdir.writing("bonds.csv") as path:
            atomic_write_text(path, bond_csv)


class OutputState:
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
