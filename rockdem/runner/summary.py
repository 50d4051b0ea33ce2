"""``summary.json`` of a run: what was simulated (solver, status, cost, Δt, overlaps, energy
balance, accuracy verdict), then the fields that measure the execution
(:data:`EXECUTION_FIELDS`). Times in s, energies in J.
"""

from __future__ import annotations

import time as wallclock

import numpy as np

from rockdem.core.codes import EQUILIBRIUM, FREE, OK
from rockdem.core.version import __version__
from rockdem.model.loading import load_sources
from rockdem.solvers.accuracy import assess as assess_accuracy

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

STATUS_TEXT = {OK: "completed", EQUILIBRIUM: "equilibrium"}


def run_summary(scene, solver, timeline, st, t_end: float, start=None) -> dict:
    """The simulation part of the summary (everything but :data:`EXECUTION_FIELDS`).

    Parameters
    ----------
    scene : Scene
    solver : rockdem.solvers.base.Solver
        At the end of the run.
    timeline : rockdem.runner.loop.Timeline
    st : rockdem.runner.loop.RunState
    t_end : float
        The run's end time (s).
    start : optional
        The stage hook of a staged analysis (adds ``stage``).
    """
    model = solver.model
    summary = {
        "rockdem_version": __version__,
        "scene": scene.scene.name,
        "source": scene.source,
        # 3D runs say so (energies in J, not J per metre); a 2D summary is as before.
        **({"dim": 3} if model.blocks.dim == 3 else {}),
        "solver": solver.method,
        "mode": scene.solver.mode,
        "status": STATUS_TEXT.get(st.status, "unstable"),
        "message": st.message,
        "time": t_end,
        "duration": timeline.duration,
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
            "interval": timeline.interval,
            "frame_interval": timeline.frame_interval,
        },
        "warnings": model.warnings,
    }
    if start is not None:
        summary["stage"] = start.summary()
    summary["accuracy"] = assess_accuracy(summary)
    return summary


def execution_fields(solver, summary: dict, wall0: float, setup_s: float, ckpt, resumed_from):
    """The :data:`EXECUTION_FIELDS` (wall clock from ``wall0``, ``time.perf_counter``)."""
    contact_updates = summary.get("contact_updates", 0)
    return {
        "wall_time_s": wallclock.perf_counter() - wall0,
        "setup_time_s": setup_s,
        "compute_time_s": solver.compute_seconds,
        "contact_updates_per_s": (
            contact_updates / solver.compute_seconds if solver.compute_seconds > 0 else 0.0
        ),
        "checkpoints_written": ckpt.count,
        "checkpoint_time_s": ckpt.seconds,
        "resumed_from_step": resumed_from,
    }
