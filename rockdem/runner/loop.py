"""The event loop of a run: the solver advanced from one output event to the next, with pauses
for checkpoints, the progress bar and Ctrl-C (a pause changes no result: the solvers' chunk
boundaries are not part of their state).

Times in s (simulated) and wall-clock s (``time.perf_counter``).
"""

from __future__ import annotations

import math
import signal
import threading
import time as wallclock
from dataclasses import dataclass

import numpy as np

from rockdem.core.codes import EQUILIBRIUM, OK, PAUSED, UNSTABLE_NAN

#: Seconds between the solver's returns to the runner while Ctrl-C is watched (a paused
#: interval continues exactly, so this changes no result).
INTERRUPT_POLL_S = 0.5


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


class Timeline:
    """The output events of a run (s): history rows every ``interval``, frames every
    ``frame_interval`` (defaults: duration / 100 and max(interval, duration / 50)), both
    including t = 0 and the duration; ``events`` is their union."""

    def __init__(self, duration: float, interval: float | None, frame_interval: float | None):
        self.duration = duration
        self.interval = interval or duration / 100.0
        self.frame_interval = frame_interval or max(self.interval, duration / 50.0)
        self.hist_times = output_times(duration, self.interval)
        self.frame_times = output_times(duration, self.frame_interval)
        self.events = _merge_times(self.hist_times, self.frame_times, 1e-9 * self.interval)

    def kinds(self, t: float) -> tuple[bool, bool]:
        """(is a frame, is a history row) for the event at ``t``."""
        tol = 1e-9 * self.interval
        on_hist = bool(np.any(np.abs(self.hist_times - t) <= tol))
        on_frame = bool(np.any(np.abs(self.frame_times - t) <= tol))
        return on_frame, on_hist


@dataclass
class RunState:
    """Where the run is: the next output event ``k_next`` (index into ``Timeline.events``), the
    solver status (rockdem.core.codes) and its message, and whether the run has ended."""

    k_next: int = 1
    status: int = OK
    message: str = ""
    finished: bool = False


class Schedule:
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


class Interrupt:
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

    def __enter__(self) -> Interrupt:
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


def run_events(solver, timeline: Timeline, st: RunState, rec, ckpt, progress, interrupted):
    """Advance ``solver`` through the remaining output events, recording each one.

    Parameters
    ----------
    solver : rockdem.solvers.base.Solver
    timeline : Timeline
    st : RunState
        Updated in place (next event, status, message, finished).
    rec : rockdem.runner.writers.Recorder
    ckpt : rockdem.runner.writers.CheckpointWriter
        Periodic checkpoints when enabled (``[output] checkpoint`` and an output folder).
    progress : bool or None
        The progress bar (rockdem.io.progress.Progress).
    interrupted : callable
        ``interrupted(k)`` writes a checkpoint and returns the RunInterrupted to raise.
    """
    from rockdem.io.progress import UPDATE_EVERY_S, Progress

    events = timeline.events
    on = ckpt.enabled
    schedule = Schedule(ckpt.spec if on else None)
    schedule.reset(solver.steps)
    with Progress(timeline.duration, enabled=progress) as bar, Interrupt(on) as stop:
        while not st.finished and st.k_next < len(events):
            t_next = float(events[st.k_next])
            pause = schedule.pause_kwargs() if on else {}
            if bar.active:
                # Pause at a chunk boundary every UPDATE_EVERY_S of wall time to move the bar
                # on simulated time, not only at output events.
                wall = wallclock.perf_counter() + UPDATE_EVERY_S
                pw = pause.get("pause_wall")
                pause = {**pause, "pause_wall": wall if pw is None else min(pw, wall)}
            # With checkpoints, also return every INTERRUPT_POLL_S to notice Ctrl-C.
            st.status = solver.advance(t_next, **stop.pause_kwargs(pause))
            if st.status == PAUSED:
                st.status = OK
                bar.update(solver.time)
                if stop.requested:
                    raise interrupted(st.k_next)
                if on and schedule.due(solver.steps):
                    ckpt.write(st.k_next, st.status, st.message)
                    schedule.reset(solver.steps)
                continue
            if st.status != OK:
                _stopped(solver, st, rec)
                break
            on_frame, on_hist = timeline.kinds(t_next)
            if not rec.record(t_next, on_frame, on_hist):
                st.status, st.message, st.finished = UNSTABLE_NAN, rec.guard[-1], True
                break
            st.k_next += 1
            bar.update(t_next)
            if st.k_next < len(events) and stop.requested:
                raise interrupted(st.k_next)
            if st.k_next < len(events) and schedule.due(solver.steps):
                ckpt.write(st.k_next, st.status, st.message)
                schedule.reset(solver.steps)


def _stopped(solver, st: RunState, rec) -> None:
    """Unstable or equilibrium: the solver holds the last good state; record it at its own
    time, with the solver's message (or the non-finite guard's)."""
    written = rec.record_stop(solver.time)
    if st.status != EQUILIBRIUM:
        st.message = solver.failure_message(st.status)
    if not written:
        st.status = UNSTABLE_NAN if st.status == EQUILIBRIUM else st.status
        st.message = f"{st.message}; {rec.guard[-1]}" if st.message else rec.guard[-1]
    st.finished = True
