"""One trial of the strength-reduction search (:mod:`rockdem.fos`): the trial scene, the motion
judge, and the settle–reduce–judge run of one trial factor F (the criterion is described in the
module doc of :mod:`rockdem.fos`). Motions are relative to the block size (dimensionless); times
in s.
"""

from __future__ import annotations

import copy
import math
import time as wallclock
from dataclasses import dataclass, field

import numpy as np

from rockdem.core.codes import OK
from rockdem.core.errors import RockdemError
from rockdem.core.methods import METHODS
from rockdem.scene import Damping, Scene


class FosError(RockdemError):
    """The factor of safety cannot be computed for this scene or these settings."""


@dataclass
class Trial:
    """One strength-reduction trial.

    ``disp`` (largest motion since the reduction / block size), ``inc`` (last window's motion /
    block size) and ``ratio`` (unbalanced-force ratio) at the end of the trial; ``incs`` and
    ``ratios`` per window; ``moving``: the block with the largest ``disp``;
    ``energy_residual``: the run's relative energy-balance residual at the end (the weakening
    releases stored shear energy through the law's dissipation, so the balance still closes).
    """

    factor: float
    stable: bool
    verdict: str
    windows: int
    time: float
    disp: float
    inc: float
    ratio: float
    moving: str
    steps: int
    wall_s: float
    energy_residual: float = math.nan
    incs: list = field(default_factory=list)
    ratios: list = field(default_factory=list)


def trial_scene(scene: Scene, method: str, settings) -> tuple[Scene, list[str]]:
    """A copy of ``scene`` prepared for the trials (see :mod:`rockdem.fos`); the notes say what
    was changed: an explicit solver gets local damping ``settings.damping`` unless the scene
    declares damping, an implicit one runs static (k01 = 0)."""
    if scene.scene.gravity is None or math.hypot(*scene.scene.gravity) == 0.0:
        raise FosError(
            f"{scene.source or 'scene'}: [scene] gravity is not set; a factor of safety needs "
            "the gravity load"
        )
    s = copy.deepcopy(scene)
    notes = []
    s.solver.method = method
    s.solver.mode = "dynamic"  # the windows below decide; no early equilibrium stop
    s.solver.start = "as-placed"  # the trials make their own settle (_run_trial)
    if METHODS[method].explicit:
        if s.solver.local_damping == 0.0:
            s.solver.damping = Damping(factor=settings.damping)
            notes.append(f"DEM with local damping {settings.damping:g} (the scene declares none)")
    else:
        if s.solver.k01 not in (None, 0.0):
            notes.append(f"DDA static: k01 = 0 instead of the scene's {s.solver.k01:g}")
        s.solver.k01 = 0.0
        s.solver.damping = "none"
    for b in s.blocks:
        if b.motion is not None:
            b.motion = None
            b.fixed = True
            notes.append(f"block '{b.name}': prescribed motion replaced by a fixed block")
        if b.velocity is not None or b.omega is not None:
            b.velocity = b.omega = None
            notes.append(f"block '{b.name}': initial velocity dropped")
    s.output.figure = False
    s.output.checkpoint = None
    return s, notes


class _Judge:
    """Window-by-window motion of the free blocks (see the module doc)."""

    def __init__(self, model):
        from rockdem.geometry.blocks import FREE

        b = model.blocks
        self.free = np.flatnonzero(b.kind == FREE)
        self.size = np.sqrt(b.area[self.free])
        self.radius = b.radius[self.free]
        self.names = [b.names[k] for k in self.free]

    def motion(self, pos_a: np.ndarray, pos_b: np.ndarray) -> np.ndarray:
        """(n_free,) motion between two states / block size."""
        d = pos_b[self.free] - pos_a[self.free]
        return (np.hypot(d[:, 0], d[:, 1]) + self.radius * np.abs(d[:, 2])) / self.size


def _run_trial(model, table_settle, table_trial, judge, cfg, window, factor, make=None):
    """Settle, weaken, and judge one trial; returns a :class:`Trial`. ``make(model)`` builds
    the solver (default: from the initial configuration; staged scenes: from the final
    stage's state, rockdem.runner.stages.solver_factory).

    The solver is built after the settle table is in the model (it is the model's input), the
    trial table replaces it mid-run through :meth:`rockdem.solvers.base.Solver.set_joint_params`.
    """
    from rockdem.solvers import make_solver

    w0 = wallclock.perf_counter()
    model.set_joint_params(table_settle)
    solver = (make or make_solver)(model)
    failed = _settle(solver, judge, cfg, window)
    solver.set_joint_params(table_trial)
    start = solver.pos.copy()
    incs, ratios = [], []
    verdict, stable, disp = "undecided (counted unstable)", False, np.zeros(len(judge.free))
    if failed is not None:
        verdict = "solver stopped (unstable)"
    else:
        verdict, stable, disp, failed = _judge_windows(
            solver, judge, cfg, window, start, incs, ratios, (verdict, stable, disp)
        )
    k = int(np.argmax(disp)) if len(disp) else 0
    return Trial(
        factor=factor,
        stable=stable,
        verdict=verdict if failed is None else f"{verdict}: {failed}",
        windows=len(incs),
        time=solver.time,
        disp=float(disp[k]) if len(disp) else 0.0,
        inc=incs[-1] if incs else math.nan,
        ratio=ratios[-1] if ratios else math.nan,
        moving=judge.names[k] if judge.names else "",
        steps=solver.steps,
        wall_s=wallclock.perf_counter() - w0,
        energy_residual=float(solver.energy().get("relative_residual", math.nan)),
        incs=incs,
        ratios=ratios,
    )


def _advance(solver, window: float) -> str | None:
    """One window; None, or why the solver stopped."""
    status = solver.advance(solver.time + window)
    return None if status == OK else solver.failure_message(status)


def _settle(solver, judge, cfg, window) -> str | None:
    """Settle under the stronger table for at most ``settle_windows`` windows, until the free
    blocks are at rest; None, or why the solver stopped."""
    for _ in range(cfg.settle_windows):
        before = solver.pos.copy()
        if (failed := _advance(solver, window)) is not None:
            return failed
        inc = float(np.max(judge.motion(before, solver.pos), initial=0.0))
        if inc <= cfg.creep and solver.unbalanced_ratio() <= cfg.ratio_limit:
            break
    return None


def _judge_windows(solver, judge, cfg, window, start, incs, ratios, undecided):
    """The trial windows after the reduction: (verdict, stable, disp, failed); ``incs`` and
    ``ratios`` get one entry per window. ``undecided`` is the outcome when no window decides."""
    verdict, stable, disp = undecided
    failed = None
    for _ in range(cfg.trial_windows):
        before = solver.pos.copy()
        if (failed := _advance(solver, window)) is not None:
            verdict = "solver stopped (unstable)"
            break
        inc = float(np.max(judge.motion(before, solver.pos), initial=0.0))
        disp = judge.motion(start, solver.pos)
        incs.append(inc)
        ratios.append(solver.unbalanced_ratio())
        if float(np.max(disp, initial=0.0)) > cfg.fail_displacement:
            verdict = "moved (displacement)"
            break
        if (
            len(incs) >= 3
            and min(incs[-3:]) > cfg.creep
            and incs[-1] >= cfg.decay * incs[-2]
            and incs[-2] >= cfg.decay * incs[-3]
        ):
            verdict = "moving (not decaying)"
            break
        if (
            len(ratios) >= 3
            and min(ratios[-3:]) > cfg.ratio_limit
            and ratios[-1] >= cfg.decay * ratios[-2]
            and ratios[-2] >= cfg.decay * ratios[-3]
        ):
            verdict = "unbalanced (not decaying)"
            break
        if inc <= cfg.creep and ratios[-1] <= cfg.ratio_limit:
            verdict, stable = "at rest", True
            break
    return verdict, stable, disp, failed


__all__ = ["FosError", "Trial", "trial_scene"]
