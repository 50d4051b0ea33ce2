"""Factor of safety by strength reduction (``rockdem fos``, :func:`factor_of_safety`).

A trial factor F divides the strength of the chosen joints,

    tan φ → tan φ / F,   c → c / F,   T → T / F

(peak and residual values alike; see :data:`REDUCED_PARAMS` for the parameters of each law),
and the scene is run to see whether it stands. The factor of safety is the F at which it stops
standing: bracketing (F multiplied or divided by ``step`` from ``start``) until one stable and
one unstable trial are found, then bisection until the bracket is narrower than ``tolerance``
(absolute, on F). The result is the bracket's midpoint with the bracket itself.

Trial (the same for DEM and DDA)
--------------------------------
The scene is run as given (blocks, joints, gravity) with these changes, all recorded in
``fos.json``: DEM runs with Cundall local damping ``damping`` (0.8) unless the scene declares
damping; DDA runs static (k01 = 0); prescribed motions become fixed blocks and initial
velocities are dropped (a static factor of safety). A scene without gravity is refused.

1. *Settle* with the strength divided by F_s = min(``settle_factor``, F / 2) (i.e. stronger
   than the trial) for at most ``settle_windows`` windows, until the blocks are at rest. The
   joints carry their gravity load before they are weakened, so the dynamic overshoot of a
   sudden start cannot break a brittle joint.
2. *Reduce* to the trial strength and run up to ``trial_windows`` windows of length
   ``window`` (default T0 / 2, T0 = sqrt(L / g), L the median block size sqrt(area) of the free
   blocks). After each window, for every free block b of size L_b = sqrt(area_b) and radius
   R_b,

       m_b = (|Δx_c| + R_b |Δθ|) / L_b

   measures its motion (centroid plus the largest rotational motion of a vertex): ``inc`` is the
   largest m_b over the window and ``disp`` the largest m_b since the strength was reduced.

   *unstable* when ``disp`` > ``fail_displacement`` (the slope has moved), or when the motion
   does not decay: ``inc`` > ``creep`` in three consecutive windows, each at least ``decay`` ×
   the one before (an accelerating DEM block; a DDA static block creeping at a constant rate),

   or when the unbalanced-force ratio (largest unbalanced force / mean contact force, the
   solver's own) stays above ``ratio_limit`` in three consecutive windows, each at least
   ``decay`` × the one before (a net force that does not go away accelerates the blocks);

   *stable* when ``inc`` ≤ ``creep`` and the unbalanced-force ratio ≤ ``ratio_limit``;

   *undecided* after ``trial_windows`` windows: counted unstable (the factor can only come out
   low, never high), and said so in the trial table.

The criterion assumes stability is monotone in F (stronger is never less stable).

Laws
----
Coulomb and bilinear Coulomb: every friction angle (through tan φ), every cohesion and every
tensile strength, peak and residual, is divided by F; the bilinear envelope τ(σn) is then
exactly τ(σn) / F. Stiffnesses, dilation and transition stresses are not reduced. Other laws
(Barton–Bandis, continuously yielding, rate-and-state) have no single strength parameter
that a factor divides consistently; ``fos`` refuses them with a :class:`~rockdem.core.errors.
RockdemError` naming the joint (choose the Coulomb joints with ``joints=`` or convert them).

Units: SI (m, s, Pa); angles in degrees in the scene and the outputs.
"""

from __future__ import annotations

import copy
import math
import time as wallclock
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from rockdem.core.methods import METHODS, methods_with
from rockdem.fos.trial import FosError, Trial, _Judge, _run_trial, trial_scene
from rockdem.scene import Scene

#: Parameters divided by F (``tan`` ones through tan φ), per joint law.
REDUCED_PARAMS = {
    "coulomb": {
        "tan": ("friction", "residual_friction"),
        "linear": ("cohesion", "tension", "residual_cohesion", "residual_tension"),
    },
    "bilinear-coulomb": {
        "tan": ("friction", "friction_high", "residual_friction", "residual_friction_high"),
        "linear": ("cohesion", "tension", "residual_cohesion", "residual_tension"),
    },
}
#: Largest friction angle a strengthened joint may take (the laws accept < 90°).
MAX_FRICTION_DEG = 89.9


@dataclass
class FosSettings:
    """Settings of the strength-reduction search (see the module doc for their meaning).

    Attributes
    ----------
    tolerance : float
        Final bracket width on F (absolute), > 0.
    start : float
        First trial factor.
    step : float
        Bracketing factor (> 1): F × step while stable, F / step while unstable.
    f_min, f_max : float
        Search range; a scene still stable at ``f_max`` (or unstable at ``f_min``) is reported
        with a one-sided bracket and no factor.
    max_trials : int
        Most trials in all.
    window : float or None
        Window length (s); default T0 / 2.
    settle_windows, trial_windows : int
        Most windows of the settle and trial phases.
    settle_factor : float
        F_s = min(settle_factor, F / 2) during settling.
    creep : float
        Largest motion per window, relative to block size, of a block at rest.
    fail_displacement : float
        Motion since the reduction, relative to block size, that is a failure.
    ratio_limit : float
        Largest unbalanced-force ratio of a stable trial.
    decay : float
        A window's motion below ``decay`` × the previous one's counts as decaying.
    damping : float
        DEM local damping factor when the scene declares none.
    """

    tolerance: float = 0.01
    start: float = 1.0
    step: float = 1.25
    f_min: float = 0.05
    f_max: float = 20.0
    max_trials: int = 40
    window: float | None = None
    settle_windows: int = 12
    trial_windows: int = 24
    settle_factor: float = 0.1
    creep: float = 1e-5
    fail_displacement: float = 0.02
    ratio_limit: float = 1e-3
    decay: float = 0.8
    damping: float = 0.8

    def __post_init__(self):
        def bad(key, expected):
            raise FosError(f"fos setting '{key}' = {getattr(self, key)!r}; expected {expected}")

        for key in ("settle_factor", "decay", "damping", "f_max"):
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                bad(key, "a finite number")
        for key in ("tolerance", "start", "f_min", "creep", "fail_displacement", "ratio_limit"):
            v = getattr(self, key)
            if not isinstance(v, int | float) or not math.isfinite(v) or v <= 0:
                bad(key, "a finite number > 0")
        if not isinstance(self.step, int | float) or not 1.0 < self.step <= 10.0:
            bad("step", "a number in (1, 10]")
        if not self.f_min < self.start < self.f_max:
            bad("start", f"f_min < start < f_max ({self.f_min:g} … {self.f_max:g})")
        if self.window is not None and not (
            isinstance(self.window, int | float) and math.isfinite(self.window) and self.window > 0
        ):
            bad("window", "a duration > 0 (s) or None")
        for key in ("max_trials", "settle_windows", "trial_windows"):
            v = getattr(self, key)
            if type(v) is not int or v < (3 if key == "trial_windows" else 1):
                bad(key, "an integer >= 3" if key == "trial_windows" else "an integer >= 1")
        if not 0.0 < self.settle_factor <= 1.0:
            bad("settle_factor", "0 < F_s <= 1")
        if not 0.0 < self.decay < 1.0:
            bad("decay", "0 < decay < 1")
        if not 0.0 <= self.damping < 1.0:
            bad("damping", "0 <= factor < 1")


@dataclass
class FosResult:
    """Outcome of :func:`factor_of_safety`.

    ``factor`` is the midpoint of ``bracket`` = (largest stable F, smallest unstable F), or None
    when the search found only stable (``bracket[1]`` None) or only unstable trials.
    """

    factor: float | None
    bracket: tuple
    converged: bool
    solver: str
    joints: list
    trials: list
    settings: FosSettings
    window: float
    scene: str
    wall_s: float
    notes: list = field(default_factory=list)

    def to_dict(self) -> dict:
        return {
            "scene": self.scene,
            "factor": self.factor,
            "bracket": list(self.bracket),
            "converged": self.converged,
            "solver": self.solver,
            "joints": self.joints,
            "n_trials": len(self.trials),
            "window_s": self.window,
            "wall_time_s": self.wall_s,
            "settings": asdict(self.settings),
            "notes": self.notes,
            "trials": [asdict(t) for t in self.trials],
        }

    def table(self) -> str:
        """The trial history as aligned text."""
        head = f"{'#':>3}  {'F':>8}  {'result':<8}  {'verdict':<26}  {'disp/L':>9}  "
        head += f"{'inc/L':>9}  {'ratio':>9}  {'windows':>7}  {'steps':>7}  {'wall s':>7}"
        lines = [head, "-" * len(head)]
        for k, t in enumerate(self.trials, 1):
            lines.append(
                f"{k:>3}  {t.factor:>8.4f}  {'stable' if t.stable else 'unstable':<8}  "
                f"{t.verdict:<26}  {t.disp:>9.2e}  {t.inc:>9.2e}  {t.ratio:>9.2e}  "
                f"{t.windows:>7d}  {t.steps:>7d}  {t.wall_s:>7.2f}"
            )
        return "\n".join(lines)

    def headline(self) -> str:
        lo, hi = self.bracket
        joints = ", ".join(self.joints)
        if self.factor is not None:
            return (
                f"{self.scene}: factor of safety F = {self.factor:.4f} (bracket {lo:.4f} … "
                f"{hi:.4f}, width {hi - lo:.4f}, tolerance {self.settings.tolerance:g}) by "
                f"{self.solver.upper()} after {len(self.trials)} trials ({self.wall_s:.1f} s "
                f"wall); joints reduced: {joints}"
            )
        side = f"stable up to F = {lo:.4g}" if lo is not None else f"unstable down to F = {hi:.4g}"
        return (
            f"{self.scene}: no factor of safety found: {side} ({len(self.trials)} trials, "
            f"{self.solver.upper()}); joints reduced: {joints}"
        )


# --------------------------------------------------------------------------- reduction
def _reducible(scene: Scene, joints) -> list[int]:
    """Indices (in scene.joints) of the joints to weaken; refuses unknown names and laws."""
    names = [j.name for j in scene.joints]
    if not names:
        raise FosError(f"{scene.source or 'scene'}: the scene has no [[joint]] to weaken")
    if isinstance(joints, str):
        joints = [joints]  # one name, not its letters
    elif joints is not None and not isinstance(joints, list | tuple):
        raise FosError(
            f"{scene.source or 'scene'}: joints must be a list of [[joint]] names, got {joints!r}"
        )
    chosen = list(names) if not joints else list(joints)
    for n in chosen:
        if not isinstance(n, str):
            raise FosError(
                f"{scene.source or 'scene'}: joints must be [[joint]] names (strings), got {n!r}"
            )
        if n not in names:
            raise FosError(
                f"{scene.source or 'scene'}: joint {n!r} (--joints) is not defined; defined "
                f"joints: {', '.join(names)}"
            )
    out = []
    for n in dict.fromkeys(chosen):
        k = names.index(n)
        law = scene.joints[k].law
        if law not in REDUCED_PARAMS:
            raise FosError(
                f"{scene.source or 'scene'}: [[joint]] '{n}' uses law '{law}', which strength "
                f"reduction does not support (it reduces {', '.join(sorted(REDUCED_PARAMS))} "
                "joints: tan φ, c and T divided by F); leave it out with --joints or give it "
                "a Coulomb law"
            )
        out.append(k)
    return out


def reduced_params(law: str, params: dict, factor: float) -> dict:
    """Law parameters with the strength divided by ``factor`` (see :data:`REDUCED_PARAMS`).

    Parameters
    ----------
    law : str
        Law name (``coulomb`` or ``bilinear-coulomb``).
    params : dict
        Validated parameters (defaults filled in), angles in degrees, stresses in Pa.
    factor : float
        F > 0; friction angles become atan(tan φ / F), at most :data:`MAX_FRICTION_DEG`.
    """
    spec = REDUCED_PARAMS[law]
    out = dict(params)
    for key in spec["tan"]:
        v = out.get(key)
        if v is not None:
            phi = math.degrees(math.atan(math.tan(math.radians(v)) / factor))
            out[key] = min(phi, MAX_FRICTION_DEG)
    for key in spec["linear"]:
        v = out.get(key)
        if v is not None and math.isfinite(v):
            out[key] = v / factor
    return out


def _packed_rows(scene: Scene, model, chosen: list[int], factor: float) -> np.ndarray:
    """The model's parameter table with the chosen joints weakened by ``factor``."""
    from rockdem.laws import get_law

    table = model.params.copy()
    for k in chosen:
        j = scene.joints[k]
        law = get_law(j.law)
        row = model.joint_names.index(j.name)
        table[row] = law.pack(reduced_params(j.law, j.params, factor))
    return table


# --------------------------------------------------------------------------- search
def _refuse_3d(scene: Scene) -> None:
    """The search's trial runs and failure test are 2D (block areas, in-plane motion)."""
    if scene.scene.dim == 3:
        raise FosError(
            f"{scene.source or 'scene'}: strength reduction runs 2D scenes only so far; this "
            "is a 3D scene ([scene] dim = 3)"
        )


def factor_of_safety(
    scene,
    joints=None,
    solver: str | None = None,
    tolerance: float | None = None,
    out=None,
    settings: FosSettings | None = None,
    echo=None,
) -> FosResult:
    """Factor of safety of ``scene`` by strength reduction of ``joints``.

    Parameters
    ----------
    scene : Scene or str or Path
        The slope (a scene file is loaded).
    joints : list of str or str, optional
        Names of the ``[[joint]]`` tables to weaken (default: all); one name may be given as
        a string.
    solver : str, optional
        A method with the ``strength_reduction`` capability (``dem`` or ``dda``,
        :func:`rockdem.core.methods.methods_with`). Default: the scene's ``[solver] method``
        (which must then be one of them).
    tolerance : float, optional
        Final bracket width on F (overrides ``settings.tolerance``).
    out : str or Path, optional
        Folder for ``fos.json`` and ``fos.png`` (written atomically).
    settings : FosSettings, optional
    echo : callable, optional
        Called with each finished :class:`Trial` (progress printing).

    Returns
    -------
    FosResult

    Raises
    ------
    RockdemError
        Invalid scene, no gravity, unknown joint, a law that cannot be reduced, bad settings.
    """
    from rockdem.model.model import build_model
    from rockdem.scene import load_scene

    w0 = wallclock.perf_counter()
    if not isinstance(scene, Scene):
        scene = load_scene(scene)
    scene.validate()
    cfg = copy.deepcopy(settings) if settings is not None else FosSettings()
    if tolerance is not None:
        cfg.tolerance = tolerance
        cfg.__post_init__()
    _refuse_3d(scene)
    method = solver or scene.solver.method
    able = methods_with("strength_reduction")
    if method not in able:
        raise FosError(
            f"{scene.source or 'scene'}: strength reduction runs with solver "
            f"{' or '.join(repr(m) for m in able)}, not {method!r}"
        )
    chosen = _reducible(scene, joints)
    if out is not None:
        # Check the output folder before the search (minutes), not after it: it must be (or
        # become) a folder we can write in, not held by another run.
        from rockdem.io.outdir import OutputFolder

        OutputFolder.acquire(out, where=scene.source).release()
    make = make_model = None
    staged_notes = []
    if scene.stages:
        scene, make_model, make, staged_notes = _from_final_stage(scene, method)
    trial, notes = trial_scene(scene, method, cfg)
    notes = staged_notes + notes
    model = build_model(trial) if make is None else make_model(trial)
    judge = _Judge(model)
    if len(judge.free) == 0:
        raise FosError(f"{scene.source or 'scene'}: no free block; nothing can fail")
    if cfg.window:
        window = float(cfg.window)
    else:
        window = 0.5 * math.sqrt(float(np.median(judge.size)) / math.hypot(*trial.scene.gravity))
    # The solvers read the duration when they are built (DDA: its largest step).
    model.scene.solver.duration = window * (cfg.settle_windows + cfg.trial_windows + 1)
    trials: list[Trial] = []

    def attempt(f: float) -> bool:
        t = _run_trial(
            model,
            _packed_rows(trial, model, chosen, min(cfg.settle_factor, 0.5 * f)),
            _packed_rows(trial, model, chosen, f),
            judge,
            cfg,
            window,
            f,
            make,
        )
        trials.append(t)
        if echo is not None:
            echo(t)
        return t.stable

    lo, hi = _search(attempt, trials, cfg, notes)
    converged = lo is not None and hi is not None and hi - lo <= cfg.tolerance
    factor = 0.5 * (lo + hi) if lo is not None and hi is not None else None
    result = FosResult(
        factor=factor,
        bracket=(lo, hi),
        converged=converged,
        solver=method,
        joints=[scene.joints[k].name for k in chosen],
        trials=trials,
        settings=cfg,
        window=window,
        scene=scene.scene.name,
        wall_s=wallclock.perf_counter() - w0,
        notes=notes,
    )
    if out is not None:
        write_outputs(result, out, where=scene.source)
    return result


def _from_final_stage(scene: Scene, method: str):
    """A staged scene: the trials start from the state at the end of the last stage, with that
    stage's model (blocks removed, joints, water, bolts as they are then). Returns the final
    stage scene, ``make_model``, ``make_solver`` and the note saying so."""
    from rockdem.runner.stages import final_state, solver_factory

    if not METHODS[method].stages:
        raise FosError(
            f"{scene.source or 'scene'}: a staged scene ([[stage]]) is run by the DEM; "
            f"strength reduction of its final state needs solver "
            f"{' or '.join(repr(m) for m in methods_with('stages'))}, not {method!r}"
        )
    staged = final_state(scene)
    last = staged.stages[-1].summary["stage"]
    if staged.status == "unstable":
        raise FosError(
            f"{scene.source or 'scene'}: the stages did not complete, so there is no final "
            f"state to reduce: {staged.summary['message']}"
        )
    make_model, make = solver_factory(staged)
    note = (
        f"staged scene: trials start from the state at the end of stage {last['index']} "
        f"'{last['name']}' (t = {staged.summary['time']:.4g} s of analysis, "
        f"{staged.summary['steps']} steps, at rest: velocities dropped)"
    )
    return staged.final_scene, make_model, make, [note]


def _search(attempt, trials: list, cfg: FosSettings, notes: list) -> tuple:
    """Bracket then bisect (module doc); returns (largest stable F, smallest unstable F),
    either None when the search found only the other kind."""
    lo = hi = None
    f = cfg.start
    while len(trials) < cfg.max_trials:
        if attempt(f):
            lo = f
            if hi is not None:
                break
            if f >= cfg.f_max:
                break
            f = min(f * cfg.step, cfg.f_max)
        else:
            hi = f
            if lo is not None:
                break
            if f <= cfg.f_min:
                break
            f = max(f / cfg.step, cfg.f_min)
    while lo is not None and hi is not None and hi - lo > cfg.tolerance:
        if len(trials) >= cfg.max_trials:
            notes.append(f"stopped at max_trials = {cfg.max_trials} before the tolerance")
            break
        mid = 0.5 * (lo + hi)
        if attempt(mid):
            lo = mid
        else:
            hi = mid
    return lo, hi


def write_outputs(result: FosResult, out, where: str | None = None) -> Path:
    """Write ``fos.json`` and ``fos.png`` into ``out`` (atomically, with the folder locked);
    return the folder.

    Raises
    ------
    OutputError
        The folder cannot be created or written, or another run holds it.
    """
    from rockdem.io.outdir import OutputFolder
    from rockdem.io.results import write_summary_json

    with OutputFolder.acquire(out, where=where) as folder:
        try:
            write_summary_json(folder.path / "fos.json", result.to_dict())
            plot_trials(result, folder.path / "fos.png")
        except OSError as exc:
            raise folder.os_error(exc, "write fos.json / fos.png") from None
    return folder.path


def plot_trials(result: FosResult, path) -> None:
    """Figure of the trials: F vs final motion and unbalanced ratio, and motion per window."""
    from rockdem.viz.figures import _new_figure, _save

    fig = _new_figure((11.0, 3.6))
    ax1, ax2, ax3 = fig.subplots(1, 3)
    floor = 1e-12
    for t in result.trials:
        marker, color = ("o", "tab:blue") if t.stable else ("x", "tab:red")
        style = dict(marker=marker, color=color)
        ax1.semilogy([t.factor], [max(t.disp, floor)], linestyle="none", **style)
        ax2.semilogy([t.factor], [max(t.ratio, floor)], linestyle="none", **style)
        if t.incs:
            ax3.semilogy(
                np.arange(1, len(t.incs) + 1) * result.window,
                np.maximum(t.incs, floor),
                color=style["color"],
                marker=style["marker"],
                markersize=4,
                alpha=0.6,
                lw=1,
            )
    lo, hi = result.bracket
    for ax in (ax1, ax2):
        if lo is not None and hi is not None:
            ax.axvspan(lo, hi, color="0.85")
        if result.factor is not None:
            ax.axvline(result.factor, color="k", lw=0.8)
        ax.set_xlabel("trial factor F")
    s = result.settings
    ax1.axhline(s.fail_displacement, color="tab:red", lw=0.6, ls="--")
    ax1.set_ylabel("motion since reduction / block size")
    ax2.axhline(s.ratio_limit, color="tab:blue", lw=0.6, ls="--")
    ax2.set_ylabel("unbalanced-force ratio (end)")
    ax3.axhline(s.creep, color="tab:blue", lw=0.6, ls="--")
    ax3.set_xlabel("time after reduction (s)")
    ax3.set_ylabel("motion per window / block size")
    title = result.headline().split(" by ")[0]
    fig.suptitle(f"{title} [{result.solver.upper()}] (o stable, x unstable)", fontsize=9)
    _save(fig, path)


__all__ = [
    "FosError",
    "FosResult",
    "FosSettings",
    "REDUCED_PARAMS",
    "Trial",
    "factor_of_safety",
    "reduced_params",
    "trial_scene",
]
