"""The speed–accuracy trade: error against wall time over the settings a user can change.

    python validation/tradeoff.py [--quick] [--out DIR]

Sweeps, one setting at a time around the defaults (every other setting at its default):

* DEM: time-step safety factor ``dt_safety`` (Δt / Δt_crit), joint stiffness kn = ks, corner
  rounding d, Cundall local damping;
* DDA: penalty (× E) and the largest time step ``dt``;

on three cases with a reference solution:

* **V1** — block on a 30° incline, φ = 20°: d(1 s) = ½ g (sin θ − cos θ tan φ) t² = 0.906407 m.
* **V3 N1** — block on a flat base, μ = 0.2, base pulse 0.5 g for 0.2 s: Newmark's permanent
  displacement v²/(2 μ g) (1 − μ g / A) = 0.14715 m.
* **V4 Goodman–Bray** (full form only) — the 16-block toppling slope of cases/, critical
  friction by strength reduction, atan(tan 45° / F) against 38.15°, DEM and DDA over the
  bisection tolerance on F (the study's one multi-block case: seconds per run, not milliseconds).
* **Topple** — a 1 m × 3 m column (ρ = 2500 kg/m³) standing on its corner, tilted 5° past
  balance, high friction (φ = 60°, it must rotate about the corner without slipping): rigid
  rotation about the corner, I_p α'' = m g r sin α with I_p = m (w² + h²)/3, r = ½ √(w² + h²),
  α measured from the balance position. The error is that of the rotation reached at the time
  the rigid solution reaches 30° (solved by scipy's solve_ivp to 1e-12).

For each run: relative error |obtained − expected| / expected, wall time of ``rockdem.run``
(kernels loaded beforehand, so compile time is excluded; best of 3 for runs under 0.5 s),
steps. Output: a printed table per case, ``tradeoff.csv`` and ``tradeoff.png`` (log error
against log wall time, the Pareto front drawn, defaults marked) in ``--out`` (default
``tradeoff-out``), and where the default sits relative to the front's knee (the front point
farthest from the chord joining the front's ends in log–log coordinates).

Exit code 1 if the default setting of a case is dominated by more than a factor 10 in both error
and time at once (the defaults are then badly placed); otherwise 0. ``--quick`` runs fewer
points and shorter topple runs (the figure is still written).
"""

from __future__ import annotations

import argparse
import csv
import io
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import dda_common as dc  # noqa: E402
import sliding_block as v1  # noqa: E402

import rockdem  # noqa: E402
from rockdem.io.atomic import atomic_write_bytes, atomic_write_text  # noqa: E402

G = 9.81
RHO = 2500.0

# V1 30/20 at 1 s and V3 N1 (VALIDATION.md).
V1_THETA, V1_PHI, V1_T = 30.0, 20.0, 1.0
V1_EXPECTED = 0.5 * v1.acceleration(V1_THETA, V1_PHI) * V1_T**2
N1_EXPECTED = dc.expected_newmark("N1")[0]

# Topple column.
TOP_W, TOP_H = 1.0, 3.0  # m
TOP_TILT = 5.0  # degrees past balance at t = 0
TOP_TARGET = 30.0  # degrees past balance: where the rotation is compared
TOP_PHI = 60.0


@dataclass
class Trial:
    """One run of the study."""

    case: str
    solver: str
    setting: str
    value: float
    default: bool
    expected: float
    obtained: float
    wall: float
    steps: int

    @property
    def error(self) -> float:
        return abs(self.obtained - self.expected) / abs(self.expected)


# --------------------------------------------------------------------------- topple reference
def topple_reference(target_deg: float = TOP_TARGET) -> float:
    """Time (s) at which the rigid column, released at TOP_TILT past balance, reaches target."""
    from scipy.integrate import solve_ivp

    r = 0.5 * math.hypot(TOP_W, TOP_H)
    omega2 = G * r / ((TOP_W**2 + TOP_H**2) / 3.0)  # m g r / I_p per unit mass

    def rhs(_t, y):
        return [y[1], omega2 * math.sin(y[0])]

    def reached(_t, y):
        return y[0] - math.radians(target_deg)

    reached.terminal = True
    sol = solve_ivp(
        rhs, (0.0, 100.0), [math.radians(TOP_TILT), 0.0], events=reached, rtol=1e-12, atol=1e-14
    )
    return float(sol.t_events[0][0])


def topple_blocks():
    """Fixed base and the column standing on its corner (0, 0), tilted past balance."""
    balance = math.degrees(math.atan2(TOP_W, TOP_H))  # column angle that puts G over the corner
    angle = balance + TOP_TILT  # clockwise rotation about the corner, from upright
    a = math.radians(angle)
    # Upright column with its lower-right corner at the origin, rotated clockwise about it.
    pts = np.array([[-TOP_W, 0.0], [0.0, 0.0], [0.0, TOP_H], [-TOP_W, TOP_H]])
    rot = np.array([[math.cos(a), math.sin(a)], [-math.sin(a), math.cos(a)]])
    col = pts @ rot.T
    base = [[-2.0, -1.0], [6.0, -1.0], [6.0, 0.0], [-2.0, 0.0]]
    return [dc.block("base", base, fixed=True), dc.block("column", col.tolist())], angle


# --------------------------------------------------------------------------- runs
def _timed(scene, short: float = 0.5, repeats: int = 3) -> tuple[rockdem.Result, float]:
    """Run ``scene``; the wall time of a run shorter than ``short`` seconds is the best of
    ``repeats`` runs (millisecond runs on a shared machine scatter by ×2–×5; the results are
    identical, the runs being deterministic)."""
    t0 = time.perf_counter()
    res = rockdem.run(scene, progress=False)
    wall = time.perf_counter() - t0
    if wall < short:
        for _ in range(repeats - 1):
            t0 = time.perf_counter()
            rockdem.run(scene, progress=False)
            wall = min(wall, time.perf_counter() - t0)
    if res.summary["status"] != "completed":
        raise RuntimeError(f"{scene.scene.name}: {res.summary['status']} {res.summary['message']}")
    return res, wall


def _with(scene, *, solver=None, contact=None, joint=None):
    """A copy of ``scene`` with [solver], [contact] and joint parameters replaced."""
    from dataclasses import replace

    if solver:
        scene = replace(scene, solver=replace(scene.solver, **solver))
    if contact:
        scene = replace(scene, contact=replace(scene.contact, **contact))
    if joint:
        joints = [replace(j, params={**j.params, **joint}) for j in scene.joints]
        scene = replace(scene, joints=joints)
    return scene


def v1_scene(method: str):
    blocks = list(dc.incline_blocks(V1_THETA))
    return dc.scene(
        blocks, friction=V1_PHI, duration=V1_T, interval=0.1, method=method, name=f"v1_{method}"
    )


def v1_measure(res) -> float:
    return float(dc.slope_displacement(res, V1_THETA)[-1])


def n1_scene(method: str):
    return dc.newmark_scene("N1", method=method, duration=1.0)[0]


def n1_measure(res) -> float:
    along = dc.newmark_scene("N1")[1]
    return float(dc.relative_slide(res, along)[-1])


def topple_scene(method: str, t_end: float, **over):
    """The topple scene with ``over`` applied (see :func:`_with`), the column lifted so that its
    *rounded* corner just touches the base: a rounded corner is the sharp one moved inward, and
    starting it inside the base would kick the column (an initial overlap of ~½ d)."""
    from dataclasses import replace

    from rockdem.geometry.properties import erode_convex_polygon
    from rockdem.model.model import build_model

    blocks, _ = topple_blocks()
    scene = dc.scene(
        blocks, friction=TOP_PHI, duration=t_end, interval=t_end, method=method, name="topple"
    )
    scene = _with(scene, **over)
    d = build_model(scene).contact.rounding
    column = np.asarray(blocks[1].vertices)
    lift = d - float(erode_convex_polygon(column, d)[:, 1].min())
    lifted = replace(blocks[1], vertices=(column + [0.0, lift]).tolist())
    return replace(scene, blocks=[blocks[0], lifted])


def topple_measure(res) -> float:
    """Rotation past balance (degrees) at the end of the run (clockwise positive)."""
    rot = res.history["column"]["rotation"]
    return TOP_TILT - math.degrees(float(rot[-1] - rot[0]))


GB_CASE = Path(__file__).resolve().parents[1] / "cases" / "v4_goodman_bray.toml"
GB_PHI = 45.0  # friction of the case file, degrees
GB_EXPECTED = 38.15  # Goodman & Bray's critical friction, degrees


def goodman_bray_trials(quick: bool) -> list[Trial]:
    """V4 Goodman–Bray by strength reduction (``rockdem.fos``): φ_crit = atan(tan 45° / F)
    against 38.15°, over the bisection tolerance on F and the solver."""
    from rockdem.fos import factor_of_safety

    trials = []
    tolerances = (0.01,) if quick else (0.04, 0.01, 0.0025)
    for method in ("dem", "dda"):
        for tol in tolerances:
            t0 = time.perf_counter()
            r = factor_of_safety(GB_CASE, solver=method, tolerance=tol)
            wall = time.perf_counter() - t0
            if r.factor is None:  # no factor in the search range: a failed row
                phi = math.nan
            else:
                phi = math.degrees(math.atan(math.tan(math.radians(GB_PHI)) / r.factor))
            steps = sum(t.steps for t in r.trials)
            default = tol == 0.01
            trials.append(
                Trial("V4 Goodman-Bray", method, "fos tolerance", tol, default, GB_EXPECTED,
                      phi, wall, steps)
            )  # fmt: skip
    return trials


def sweeps(quick: bool) -> dict[str, list[tuple[str, str, float, bool, dict]]]:
    """(solver, setting, value, is_default, overrides) per solver; the default run first."""
    dem = [("dem", "default", 0.0, True, {})]
    for s in (1.0, 0.2) if quick else (1.0, 0.2, 0.1):
        dem.append(("dem", "dt_safety", s, False, {"solver": {"dt_safety": s}}))
    for kn in (1e8, 1e9) if quick else (1e8, 1e9, 1e11):
        dem.append(("dem", "kn", kn, False, {"joint": {"kn": kn, "ks": kn}}))
    roundings = (0.002, 0.05) if quick else (0.0005, 0.002, 0.005, 0.05)
    for d in roundings:
        dem.append(("dem", "rounding", d, False, {"contact": {"rounding": d}}))
    for f in (0.1,) if quick else (0.05, 0.1, 0.8):
        damp = rockdem.Damping(factor=f)
        dem.append(("dem", "local damping", f, False, {"solver": {"damping": damp}}))
    dda = [("dda", "default", 0.0, True, {})]
    for p in (10.0, 1000.0) if quick else (10.0, 200.0, 1000.0):
        dda.append(("dda", "penalty", p, False, {"solver": {"penalty": p}}))
    for dt in (2e-3, 2e-2) if quick else (5e-4, 2e-3, 2e-2):
        dda.append(("dda", "dt", dt, False, {"solver": {"dt": dt}}))
    for d in roundings:
        dda.append(("dda", "rounding", d, False, {"contact": {"rounding": d}}))
    return {"dem": dem, "dda": dda}


def run_case(case: str, quick: bool) -> list[Trial]:
    if case == "V4 Goodman-Bray":
        return goodman_bray_trials(quick)
    t_ref = topple_reference()
    builders = {
        "V1 30/20": (lambda m, o: _with(v1_scene(m), **o), v1_measure, V1_EXPECTED),
        "V3 N1": (lambda m, o: _with(n1_scene(m), **o), n1_measure, N1_EXPECTED),
        "topple": (lambda m, o: topple_scene(m, t_ref, **o), topple_measure, TOP_TARGET),
    }
    build, measure, expected = builders[case]
    trials = []
    for method, runs in sweeps(quick).items():
        for solver, setting, value, default, over in runs:
            scene = build(method, over)
            try:
                res, wall = _timed(scene)
                obtained = measure(res)
                steps = int(res.summary["steps"])
            except (RuntimeError, rockdem.RockdemError) as exc:
                print(f"  {case} {solver} {setting}={value:g}: {exc}", file=sys.stderr)
                obtained, wall, steps = math.nan, math.nan, 0
            trials.append(
                Trial(case, solver, setting, value, default, expected, obtained, wall, steps)
            )
    return trials


# --------------------------------------------------------------------------- front and knee
def pareto_front(trials: list[Trial]) -> list[Trial]:
    """Non-dominated trials (no other is at least as fast and as accurate, one strictly)."""
    ok = [t for t in trials if math.isfinite(t.obtained) and math.isfinite(t.wall)]
    front = []
    for t in ok:
        dominated = any(
            o.wall <= t.wall and o.error <= t.error and (o.wall < t.wall or o.error < t.error)
            for o in ok
        )
        if not dominated:
            front.append(t)
    return sorted(front, key=lambda t: t.wall)


def knee(front: list[Trial]) -> Trial:
    """Front point farthest from the chord between its ends in (log wall, log error)."""
    if len(front) <= 2:
        return front[0]
    pts = np.array([[math.log10(t.wall), math.log10(max(t.error, 1e-16))] for t in front])
    a, b = pts[0], pts[-1]
    chord = (b - a) / max(np.linalg.norm(b - a), 1e-300)
    rel = pts - a
    dist = np.abs(rel[:, 0] * chord[1] - rel[:, 1] * chord[0])
    return front[int(np.argmax(dist))]


def placement(trials: list[Trial], default: Trial) -> tuple[str, bool]:
    """Where ``default`` sits: on the front or dominated, its distance to the knee; badly
    placed if a trial is > 10 × better in both error and time."""
    front = pareto_front(trials)
    k = knee(front)
    on_front = default in front
    badly = any(
        t.wall * 10 < default.wall and t.error * 10 < default.error
        for t in trials
        if math.isfinite(t.obtained)
    )
    text = (
        f"{'on the front' if on_front else 'dominated'}; knee = {k.solver} {k.setting}"
        f" {k.value:g} (error {k.error:.2e}, {k.wall:.3f} s); default error"
        f" {default.error:.2e} at {default.wall:.3f} s"
        f" = {default.wall / k.wall:.2f} × the knee's time,"
        f" {default.error / max(k.error, 1e-16):.2g} × its error"
    )
    return text, badly


# --------------------------------------------------------------------------- output
def table_rows(trials: list[Trial]) -> list[list[str]]:
    rows = []
    for t in trials:
        rows.append(
            [
                t.case,
                t.solver,
                t.setting,
                "" if t.setting == "default" else f"{t.value:g}",
                f"{t.expected:.6g}",
                f"{t.obtained:.6g}",
                f"{t.error:.3e}",
                f"{t.wall:.3f}",
                str(t.steps),
            ]
        )
    return rows


HEADERS = ["case", "solver", "setting", "value", "expected", "obtained", "rel error", "wall s"]
HEADERS += ["steps"]


def print_rows(rows: list[list[str]]) -> None:
    widths = [max(len(h), *(len(r[k]) for r in rows)) for k, h in enumerate(HEADERS)]
    print("  ".join(h.ljust(w) for h, w in zip(HEADERS, widths, strict=True)))
    print("  ".join("-" * w for w in widths))
    for r in rows:
        print("  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)))


def write_csv(path: Path, trials: list[Trial]) -> None:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(HEADERS)
    w.writerows(table_rows(trials))
    atomic_write_text(path, buf.getvalue())


def write_figure(path: Path, by_case: dict[str, list[Trial]]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(by_case), figsize=(5.0 * len(by_case), 4.2), squeeze=False)
    markers = {"default": "*", "dt_safety": "o", "kn": "s", "rounding": "^"}
    markers |= {"local damping": "v", "penalty": "D", "dt": "P", "fos tolerance": "X"}
    colours = {"dem": "tab:blue", "dda": "tab:red"}
    for ax, (case, trials) in zip(axes[0], by_case.items(), strict=True):
        ok = [t for t in trials if math.isfinite(t.obtained)]
        for t in ok:
            ax.scatter(
                t.wall,
                max(t.error, 1e-16),
                marker=markers.get(t.setting, "o"),
                c=colours[t.solver],
                s=120 if t.default else 36,
                edgecolors="k" if t.default else "none",
                zorder=3,
            )
        front = pareto_front(ok)
        ax.plot([t.wall for t in front], [max(t.error, 1e-16) for t in front], "k--", lw=1)
        k = knee(front)
        ax.scatter(k.wall, max(k.error, 1e-16), s=260, facecolors="none", edgecolors="g", lw=2)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("wall time (s)")
        ax.set_ylabel("relative error")
        ax.set_title(case)
        ax.grid(True, which="both", alpha=0.3)
    handles = [
        plt.Line2D([], [], ls="", marker=m, color="grey", label=s) for s, m in markers.items()
    ]
    handles += [plt.Line2D([], [], ls="", marker="o", color=c, label=s) for s, c in colours.items()]
    handles.append(plt.Line2D([], [], ls="", marker="o", mfc="none", mec="g", label="knee"))
    handles.append(plt.Line2D([], [], ls="--", color="k", label="Pareto front"))
    fig.legend(handles=handles, loc="lower center", ncol=len(handles), fontsize=8)
    fig.tight_layout(rect=(0, 0.08, 1, 1))
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer points")
    ap.add_argument("--out", default="tradeoff-out", help="folder for tradeoff.csv/.png")
    ap.add_argument("--cases", nargs="*", default=None, help="default: all (quick: no V4)")
    args = ap.parse_args(argv)
    if args.cases is None:
        args.cases = ["V1 30/20", "V3 N1", "topple"]
        if not args.quick:
            args.cases.append("V4 Goodman-Bray")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    # Load (or compile) both solvers' kernels so wall times measure runs, not compilation.
    rockdem.run(_with(v1_scene("dem"), solver={"duration": 0.01}), progress=False)
    rockdem.run(_with(v1_scene("dda"), solver={"duration": 0.05}), progress=False)
    by_case: dict[str, list[Trial]] = {}
    bad = []
    for case in args.cases:
        trials = run_case(case, args.quick)
        by_case[case] = trials
        title = f"{case}: error vs wall time"
        print(title)
        print("=" * len(title))
        print_rows(table_rows(trials))
        for method in ("dem", "dda"):
            default = next(t for t in trials if t.solver == method and t.default)
            if not math.isfinite(default.obtained):
                bad.append(f"{case} {method}: default run failed")
                continue
            text, badly = placement([t for t in trials if t.solver == method], default)
            print(f"  {method} default: {text}")
            if badly:
                bad.append(f"{case} {method}")
        text, _ = placement(trials, next(t for t in trials if t.solver == "dem" and t.default))
        print(f"  both solvers, dem default: {text}")
        print()
    all_trials = [t for ts in by_case.values() for t in ts]
    write_csv(out / "tradeoff.csv", all_trials)
    write_figure(out / "tradeoff.png", by_case)
    print(f"wrote {out / 'tradeoff.csv'} and {out / 'tradeoff.png'}")
    if bad:
        print("defaults badly placed (dominated 10x in error and time): " + ", ".join(bad))
        return 1
    print("verdict: no default is dominated 10x in both error and time")
    return 0


if __name__ == "__main__":
    sys.exit(main())
