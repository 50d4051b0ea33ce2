"""V1 — a block sliding on an incline (2D), explicit DEM with zero damping.

    python validation/sliding_block.py [--quick]

Prints four tables and exits 1 if a gating row is outside its tolerance:

1. V1 rows of VALIDATION.md (θ/φ = 30/0, 30/10, 30/20, 30/29, 45/30 and the stick row 30/35)
   plus the 30/20 row once with the coordinates exactly as published;
2. convergence of 30/20 d(1 s) over the time step (dt_safety, explicit dt) and over the contact
   stiffness kn = ks;
3. cohesion on the contact (sliding against c = c_r, brittle loss of c, sticking by cohesion);
4. diagnostics: variants built to explain a failure (never gating).

Geometry (VALIDATION.md V1 generalised to θ): a fixed base triangle (0, 0), (40, 0), (0, H),
H = 40 tan θ, whose top dips θ, and a 2 m × 1 m block whose lower face lies on the slope from
2 m to 4 m below the crest, computed in full precision (the published 4-decimal coordinates
leave the up-slope corner 2.6e-5 m above the slope). ρ = 2500 kg/m³, g = (0, −9.81) m/s²,
Coulomb joint kn = ks = 1e10 Pa/m, no damping key (zero damping), default time step and default
start (the placed block is settled to equilibrium first: rockdem/solvers/dem/start.py; the
diagnostics marked "as placed" start from zero contact force).

Expected: a = g (sin θ − cos θ tan φ) (φ < θ, else no motion), d(t) = ½ a t² along the slope,
measured as the centroid displacement projected on the down-slope direction (cos θ, −sin θ).

Tolerances (the same in ``--quick`` and in tests/validation/test_validation_v1.py):

* d > 0.5 m: |d − d_exact| / d_exact ≤ 1 % (VALIDATION.md).
* d ≤ 0.5 m: |d − d_exact| ≤ 5 mm. This is the 1 % tolerance evaluated at the 0.5 m threshold,
  so the criterion |error| ≤ 1 % × max(d_exact, 0.5 m) is continuous across the threshold. It is
  also the size of the one error an elastic contact must make: released from rest with zero
  shear stress, the shear spring lets the block run ahead of the rigid-plastic solution during
  the first stick phase (duration ~ 1/ω, ω = sqrt(k L / m) ≈ 2000 rad/s here), a velocity offset
  of at most ~ g sin θ / ω ≈ 2.5 mm/s, i.e. ≤ 2.5 mm at 1 s and ≤ 5 mm at 2 s. A small d does
  not make that offset smaller, so a relative tolerance would test the contact spring, not the
  sliding law.
* stick: creep (largest |d| over the window) < 1 mm over 5 s (VALIDATION.md). The quick form
  checks 1 s against the same creep rate, 1 mm × 1 s / 5 s = 0.2 mm (never looser than the full
  check for a block creeping at a constant rate; the elastic settlement of a stuck block,
  τ / ks ~ 1e-6 m, is far below either bound).

Per run the tables also give steps, wall time, Δt/Δt_crit and the relative energy residual of the
run's summary, and for sliding runs the least-squares fit d = ½ a_fit t² + v0 t + d0 over
t ≥ 0.1 s: ``a_fit err`` shows whether the sliding acceleration itself is right, ``v0`` is the
start-up velocity offset that explains most of the remaining error.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from common import Check, print_table, print_verdict  # noqa: E402

import rockdem  # noqa: E402

G = 9.81  # m/s²
RHO = 2500.0  # kg/m³
KN = 1e10  # Pa/m (cases/sliding_block.toml)
BLOCK_W, BLOCK_H = 2.0, 1.0  # m, along and across the slope
MASS = RHO * BLOCK_W * BLOCK_H  # kg per m thickness
AREA = BLOCK_W  # contact length (m per m thickness)
OFFSET = 2.0  # m, distance of the block's up-slope corner below the crest
BASE_X = 40.0  # m

REL_TOL = 0.01  # |d - d_exact| / d_exact for d > 0.5 m
SMALL_D = 0.5  # m: below it the absolute tolerance applies
ABS_TOL = REL_TOL * SMALL_D  # 5 mm
CREEP_LIMIT = 1e-3  # m over CREEP_WINDOW
CREEP_WINDOW = 5.0  # s
QUICK_WINDOW = 1.0  # s

#: VALIDATION.md V1 table: (θ, φ) → (a, d(1 s), d(2 s)), as published (5 decimals).
V1_TABLE = {
    (30.0, 0.0): (4.90500, 2.45250, 9.81000),
    (30.0, 10.0): (3.40698, 1.70349, 6.81395),
    (30.0, 20.0): (1.81281, 0.90641, 3.62563),
    (30.0, 29.0): (0.19575, 0.09788, 0.39150),
    (45.0, 30.0): (2.93180, 1.46590, 5.86360),
    (30.0, 35.0): (0.0, 0.0, 0.0),
}
SLIDE_ROWS = [(30.0, 0.0), (30.0, 10.0), (30.0, 20.0), (30.0, 29.0), (45.0, 30.0)]
STICK_ROW = (30.0, 35.0)

#: The 2D geometry exactly as printed in VALIDATION.md (θ = 30°).
PUBLISHED_BASE = [(0.0, 0.0), (40.0, 0.0), (0.0, 23.0940)]
PUBLISHED_BLOCK = [(1.7321, 22.0940), (3.4641, 21.0940), (3.9641, 21.9600), (2.2321, 22.9600)]

#: Cohesion cases (θ/φ = 30/20).
C_SLIDE = 2000.0  # Pa: c A / m = 0.8 m/s², a = 1.01281 m/s², d(1 s) = 0.5064 m
C_STICK = 40000.0  # Pa: above the sudden-load shear peak 2 m g sin θ / A = 24.5 kPa
C_STATIC = 10000.0  # Pa: sticks by the static criterion (c A = 2.2 m a) but not dynamically
BOND_TENSION = 1e6  # Pa: tension (and residual tension) keeping the bonded contact closed


# --------------------------------------------------------------------------- expectations
def acceleration(theta: float, phi: float, cohesion: float = 0.0) -> float:
    """Rigid-plastic acceleration down the slope (m/s²); 0 when the block sticks.

    a = g (sin θ − cos θ tan φ) − c A / m, and no motion when that is ≤ 0.
    """
    th, ph = math.radians(theta), math.radians(phi)
    a = G * (math.sin(th) - math.cos(th) * math.tan(ph)) - cohesion * AREA / MASS
    return max(a, 0.0)


def displacement(theta: float, phi: float, t: float, cohesion: float = 0.0) -> float:
    """d(t) = ½ a t² (m)."""
    return 0.5 * acceleration(theta, phi, cohesion) * t * t


def sudden_load_shear_peak(theta: float) -> float:
    """Peak shear stress (Pa) of a block released at rest on an undamped elastic contact.

    The shear demand τ_s = m g sin θ / A is applied suddenly at t = 0 with zero initial shear
    stress, so the elastic response overshoots to 2 τ_s.
    """
    return 2.0 * MASS * G * math.sin(math.radians(theta)) / AREA


def static_overlap(theta: float, kn: float = KN) -> float:
    """Normal overlap (m) of the block at rest: m g cos θ / (kn A)."""
    return MASS * G * math.cos(math.radians(theta)) / (kn * AREA)


def tolerance_for(d_exact: float) -> tuple[str, float]:
    """(kind, tolerance) of a sliding row: 1 % above 0.5 m, else ± 5 mm."""
    return ("rel", REL_TOL) if d_exact > SMALL_D else ("abs", ABS_TOL)


# --------------------------------------------------------------------------- geometry
def incline_geometry(theta: float, normal_shift: float = 0.0):
    """Base triangle and block vertices (m) for a slope dipping ``theta`` degrees.

    The block's lower face lies on the slope from OFFSET to OFFSET + 2 m below the crest;
    ``normal_shift`` moves the block into the base (m, positive = overlap).
    """
    th = math.radians(theta)
    h = BASE_X * math.tan(th)
    down = np.array([math.cos(th), -math.sin(th)])  # down-slope unit vector
    out = np.array([math.sin(th), math.cos(th)])  # outward normal of the slope
    p0 = np.array([0.0, h]) + OFFSET * down - normal_shift * out
    block = [p0, p0 + BLOCK_W * down, p0 + BLOCK_W * down + BLOCK_H * out, p0 + BLOCK_H * out]
    base = [(0.0, 0.0), (BASE_X, 0.0), (0.0, h)]
    return [tuple(map(float, v)) for v in base], [tuple(map(float, v)) for v in block]


def published_gaps() -> list[float]:
    """Distance (m) of the published block's two lower corners above the published slope."""
    (x0, y0), (x1, y1) = PUBLISHED_BASE[2], PUBLISHED_BASE[1]
    ex, ey = x1 - x0, y1 - y0
    le = math.hypot(ex, ey)
    return [((px - x0) * ey - (py - y0) * ex) / -le for px, py in PUBLISHED_BLOCK[:2]]


# --------------------------------------------------------------------------- runs
@dataclass
class Run:
    """One simulation: times (s), slope displacement d (m), summary, wall time (s)."""

    theta: float
    t: np.ndarray
    d: np.ndarray
    summary: dict
    wall: float

    def at(self, when: float) -> float:
        """d at output time ``when`` (the history may repeat a time; take the last row)."""
        k = np.nonzero(np.abs(self.t - when) <= 1e-9 * max(1.0, when))[0]
        if len(k) == 0:
            raise ValueError(f"no history row at t = {when} s (last {self.t[-1]} s)")
        return float(self.d[k[-1]])

    def creep(self, window: float) -> float:
        """Largest |d| (m) over 0 ≤ t ≤ window."""
        return float(np.max(np.abs(self.d[self.t <= window * (1 + 1e-12)])))

    def fit(self, t_min: float = 0.1) -> tuple[float, float]:
        """Least-squares (a_fit, v0) of d = ½ a t² + v0 t + d0 over t ≥ t_min."""
        keep = self.t >= t_min
        t = self.t[keep]
        mat = np.column_stack([0.5 * t * t, t, np.ones_like(t)])
        coef = np.linalg.lstsq(mat, self.d[keep], rcond=None)[0]
        return float(coef[0]), float(coef[1])

    def cost(self) -> dict:
        s = self.summary
        return {
            "steps": int(s["steps"]),
            "wall s": round(self.wall, 3),
            "dt/dt_crit": float(s["dt_ratio"]),
            "E resid": float(s["energy"]["relative_residual"]),
        }


def incline_scene(
    theta: float,
    phi: float,
    duration: float,
    *,
    kn: float = KN,
    ks: float | None = None,
    dt: float | None = None,
    dt_safety: float | None = None,
    published: bool = False,
    normal_shift: float = 0.0,
    interval: float = 0.01,
    normal_damping: float = 0.0,
    start: str = "equilibrium",
    **joint,
) -> rockdem.Scene:
    """The V1 scene in Python; ``joint`` adds Coulomb keys (cohesion, tension, residual_...)."""
    if published:
        base, block = PUBLISHED_BASE, PUBLISHED_BLOCK
    else:
        base, block = incline_geometry(theta, normal_shift)
    solver = {}
    if dt is not None:
        solver["dt"] = dt
    if dt_safety is not None:
        solver["dt_safety"] = dt_safety
    params = dict(kn=kn, ks=kn if ks is None else ks, friction=phi, **joint)
    return rockdem.Scene(
        scene=rockdem.SceneInfo(name=f"v1_{theta:g}_{phi:g}", dim=2, gravity=(0.0, -G)),
        materials=[rockdem.Material(name="rock", density=RHO)],
        joints=[rockdem.Joint(name="incline", law="coulomb", params=params)],
        blocks=[
            rockdem.Block(
                name="base", material="rock", vertices=[list(v) for v in base], fixed=True
            ),
            rockdem.Block(name="block", material="rock", vertices=[list(v) for v in block]),
        ],
        solver=rockdem.Solver(method="dem", duration=duration, start=start, **solver),
        output=rockdem.Output(interval=interval, figure=False, contacts=False),
        contact=rockdem.Contact(normal_damping=normal_damping),
    )


def run(theta: float, phi: float, duration: float, **kw) -> Run:
    """Run the incline scene; measure the block's centroid displacement along the slope."""
    scene = incline_scene(theta, phi, duration, **kw)
    t0 = time.perf_counter()
    res = rockdem.run(scene, progress=False)
    wall = time.perf_counter() - t0
    if res.summary["status"] != "completed":
        raise RuntimeError(f"{scene.scene.name}: {res.summary['status']} {res.summary['message']}")
    h = res.history["block"]
    th = math.radians(theta)
    d = (h["x"] - h["x"][0]) * math.cos(th) - (h["y"] - h["y"][0]) * math.sin(th)
    return Run(theta=theta, t=np.asarray(res.history.time), d=d, summary=res.summary, wall=wall)


def warm_up() -> None:
    """Load (or compile) the numba kernels once so that wall times measure the runs."""
    run(30.0, 20.0, 0.01, interval=0.01)


# --------------------------------------------------------------------------- rows
def slide_checks(r: Run, theta, phi, times, label, *, cohesion=0.0, gate=True, note=""):
    """One check per time in ``times`` for a sliding run."""
    a_exact = acceleration(theta, phi, cohesion)
    a_fit, v0 = r.fit()
    out = []
    for k, tt in enumerate(times):
        d_exact = displacement(theta, phi, tt, cohesion)
        kind, tol = tolerance_for(d_exact)
        extra = {
            "a exact": a_exact,
            "a_fit err %": 100.0 * (a_fit - a_exact) / a_exact,
            "v0 mm/s": 1e3 * v0,
            **r.cost(),
        }
        out.append(
            Check(
                case=f"{label} d({tt:g} s)",
                expected=d_exact,
                obtained=r.at(tt),
                tolerance=tol,
                kind=kind,
                unit="m",
                err_unit="mm" if kind == "abs" else None,
                err_scale=1e3 if kind == "abs" else 1.0,
                gate=gate,
                extra=extra,
                note=note if k == 0 else "",
            )
        )
    return out


def stick_check(r: Run, label, window, limit, *, gate=True, note=""):
    return Check(
        case=f"{label} creep({window:g} s)",
        expected=0.0,
        obtained=r.creep(window),
        tolerance=limit,
        kind="max",
        unit="m",
        err_unit="mm",
        err_scale=1e3,
        gate=gate,
        extra={"a exact": 0.0, "a_fit err %": None, "v0 mm/s": None, **r.cost()},
        note=note,
    )


def stick_window(quick: bool) -> tuple[float, float]:
    """(window s, creep limit m): 1 mm over 5 s, or the same rate over 1 s."""
    if quick:
        return QUICK_WINDOW, CREEP_LIMIT * QUICK_WINDOW / CREEP_WINDOW
    return CREEP_WINDOW, CREEP_LIMIT


#: Normal contact damping (fraction of critical) of the gating stick row.
STICK_NORMAL_DAMPING = 0.01


def v1_rows(quick: bool = False) -> list[Check]:
    """Table 1: the V1 rows (exact geometry) and the 30/20 row as published."""
    times = (1.0,) if quick else (1.0, 2.0)
    rows = []
    for theta, phi in SLIDE_ROWS:
        r = run(theta, phi, max(times))
        rows += slide_checks(r, theta, phi, times, f"{theta:g}/{phi:g}")
    window, limit = stick_window(quick)
    r = run(*STICK_ROW, window)
    rows.append(
        stick_check(
            r,
            "30/35 stick, zero damping",
            window,
            limit,
            note="default start (equilibrium of the placed block, rockdem/solvers/dem/start.py): "
            "no normal vibration to ratchet on (started as placed it creeps, see diagnostics)",
        )
    )
    r = run(*STICK_ROW, window, normal_damping=STICK_NORMAL_DAMPING)
    rows.append(
        stick_check(
            r,
            f"30/35 stick, normal contact damping {STICK_NORMAL_DAMPING:g}",
            window,
            limit,
            note="viscous damping of the normal contact vibration only ([contact] "
            "normal_damping, fraction of critical); it does no work in steady sliding "
            "(the sliding rows move by < 0.02 % with it, see convergence table)",
        )
    )
    g = published_gaps()
    r = run(30.0, 20.0, max(times), published=True)
    rows += slide_checks(
        r,
        30.0,
        20.0,
        times,
        "30/20 as published",
        note=f"published coordinates: up-slope corner {g[0]:.2e} m above the slope, down-slope "
        f"corner {-g[1]:.2e} m into it; the settle at the start closes the gap (started as "
        "placed the block tips onto its face and, with zero damping, keeps rocking)",
    )
    return rows


def convergence_rows(quick: bool = False) -> list[Check]:
    """Table 2: 30/20 d(1 s) over the time step and the contact stiffness."""
    settings = (
        [("dt_safety 1.0", {"dt_safety": 1.0}), ("kn = ks 1e11", {"kn": 1e11})]
        if quick
        else [
            ("dt_safety 1.0", {"dt_safety": 1.0}),
            ("dt_safety 0.5", {"dt_safety": 0.5}),
            ("dt_safety 0.2", {"dt_safety": 0.2}),
            ("dt_safety 0.1", {"dt_safety": 0.1}),
            ("dt 1e-4 s", {"dt": 1e-4}),
            ("kn = ks 1e8", {"kn": 1e8}),
            ("kn = ks 1e9", {"kn": 1e9}),
            ("kn = ks 1e10", {"kn": 1e10}),
            ("kn = ks 1e11", {"kn": 1e11}),
            ("normal damping 0.01", {"normal_damping": 0.01}),
            ("normal damping 0.1", {"normal_damping": 0.1}),
        ]
    )
    rows = []
    for label, kw in settings:
        r = run(30.0, 20.0, 1.0, **kw)
        (c,) = slide_checks(r, 30.0, 20.0, (1.0,), f"30/20 {label}")
        c.extra = {
            "dt s": float(r.summary["dt"]),
            "dt/dt_crit": c.extra["dt/dt_crit"],
            "steps": c.extra["steps"],
            "wall s": c.extra["wall s"],
            "compute s": round(float(r.summary["compute_time_s"]), 3),
            "v0 mm/s": c.extra["v0 mm/s"],
            "a_fit err %": c.extra["a_fit err %"],
            "E resid": c.extra["E resid"],
        }
        rows.append(c)
    return rows


def cohesion_rows(quick: bool = False) -> list[Check]:
    """Table 3: cohesion on the 30/20 contact (c A / m with A = 2 m, m = 5000 kg)."""
    times = (1.0,) if quick else (1.0, 2.0)
    window, limit = stick_window(quick)
    bond = dict(tension=BOND_TENSION, residual_tension=BOND_TENSION)
    rows = []
    r = run(30.0, 20.0, max(times), cohesion=C_SLIDE, residual_cohesion=C_SLIDE, **bond)
    rows += slide_checks(
        r,
        30.0,
        20.0,
        times,
        f"c = c_r = {C_SLIDE / 1e3:g} kPa, T = 1 MPa",
        cohesion=C_SLIDE,
        note="c_r = c keeps the cohesion after the first slip; the tensile strength keeps the "
        "bond closed through the undamped normal vibration (see diagnostics)",
    )
    r = run(30.0, 20.0, max(times), cohesion=C_SLIDE)
    rows += slide_checks(
        r,
        30.0,
        20.0,
        times,
        f"c = {C_SLIDE / 1e3:g} kPa, c_r = 0",
        note="brittle: the bond fails at once and the block slides on c_r = 0 (a of c = 0)",
    )
    r = run(30.0, 20.0, window, cohesion=C_STICK, **bond)
    peak = sudden_load_shear_peak(30.0)
    rows.append(
        stick_check(
            r,
            f"c = {C_STICK / 1e3:g} kPa, T = 1 MPa stick",
            window,
            limit,
            note=f"c A / (m a0) = {C_STICK * AREA / (MASS * acceleration(30, 20)):.1f}; c above "
            f"the sudden-load shear peak 2 m g sin θ / A = {peak / 1e3:.1f} kPa",
        )
    )
    return rows


def diagnostic_rows(quick: bool = False) -> list[Check]:
    """Table 4: variants that explain failures; never gating."""
    times = (1.0,) if quick else (1.0, 2.0)
    window, limit = stick_window(quick)
    rows = []
    us = static_overlap(30.0)
    r = run(*STICK_ROW, window, normal_shift=us)
    rows.append(
        stick_check(
            r,
            "30/35 stick, block at static overlap",
            window,
            limit,
            gate=False,
            note=f"block placed {us:.3g} m into the base (m g cos θ / (kn A)): no normal "
            "vibration, so σn never returns to 0",
        )
    )
    r = run(*STICK_ROW, window, start="as-placed")
    rows.append(
        stick_check(
            r,
            "30/35 stick, zero damping, as placed",
            window,
            limit,
            gate=False,
            note='start = "as-placed": the sudden load rings the normal springs, the block '
            "bounces and ratchets down (the verdict calls it poor: chatter)",
        )
    )
    r = run(*STICK_ROW, window, kn=1e11)
    rows.append(
        stick_check(
            r,
            "30/35 stick, kn = ks 1e11",
            window,
            limit,
            gate=False,
            note="started as placed it crept at a rate ∝ k^-1/2 (slip per normal cycle ∝ 1/k, "
            "cycles ∝ k^1/2); from the default start nothing rings",
        )
    )
    r = run(*STICK_ROW, window, dt_safety=0.1)
    rows.append(
        stick_check(
            r,
            "30/35 stick, dt_safety 0.1",
            window,
            limit,
            gate=False,
            note="creep independent of the time step (not an integration error); the energy "
            "residual is first order in dt",
        )
    )
    r = run(30.0, 20.0, max(times), cohesion=C_SLIDE, residual_cohesion=C_SLIDE)
    rows += slide_checks(
        r,
        30.0,
        20.0,
        times,
        f"c = c_r = {C_SLIDE / 1e3:g} kPa, T = 0",
        cohesion=C_SLIDE,
        gate=False,
        note="(was FAIL started as placed) T = 0: the contacts opened in the troughs of the "
        "undamped normal "
        "vibration, where τ = 0, so the cohesion acts only part of the time",
    )
    r = run(30.0, 20.0, window, cohesion=C_STICK)
    rows.append(
        stick_check(
            r,
            f"c = {C_STICK / 1e3:g} kPa, T = 0 stick",
            window,
            limit,
            gate=False,
            note="started as placed with T = 0 the bond broke at step 1 (a round-off gap of "
            "1e-15 m gives "
            "σn < 0 = −T), then c_r = 0",
        )
    )
    r = run(
        30.0,
        20.0,
        window,
        cohesion=C_STATIC,
        **dict(tension=BOND_TENSION, residual_tension=BOND_TENSION),
    )
    ratio = C_STATIC * AREA / (MASS * acceleration(30, 20))
    rows.append(
        stick_check(
            r,
            f"c = {C_STATIC / 1e3:g} kPa, T = 1 MPa stick",
            window,
            limit,
            gate=False,
            note=f"static criterion met (c A / (m a0) = {ratio:.1f}); started as placed c + σn "
            "tan φ was below "
            "the dynamic shear peak of the sudden start: the bond breaks",
        )
    )
    if not quick:
        rows.append(cohesion_threshold())
    return rows


def cohesion_threshold(lo: float = C_STATIC, hi: float = C_STICK, tol: float = 500.0) -> Check:
    """Smallest cohesion (Pa) that keeps the 30/20 block stuck for 2 s, by bisection."""
    bond = dict(tension=BOND_TENSION, residual_tension=BOND_TENSION)

    def sticks(c):
        run_ = run(30.0, 20.0, 2.0, cohesion=c, start="as-placed", **bond)
        return run_.creep(2.0) < CREEP_LIMIT

    if sticks(lo) or not sticks(hi):
        raise RuntimeError("cohesion threshold not bracketed")
    n = 0
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if sticks(mid) else (mid, hi)
        n += 1
    return Check(
        case="30/20 smallest c that sticks (T = 1 MPa)",
        expected=sudden_load_shear_peak(30.0) / 1e3,
        obtained=0.5 * (lo + hi) / 1e3,
        tolerance=None,
        kind="info",
        unit="kPa",
        gate=False,
        extra={"bracket kPa": f"[{lo / 1e3:.2f}, {hi / 1e3:.2f}]", "runs": n + 2},
        note="expected column: the sudden-load shear peak 2 m g sin θ / A (friction and "
        "rocking neglected); the static criterion would be m a0 / A = "
        f"{MASS * acceleration(30, 20) / AREA / 1e3:.2f} kPa",
    )


SECTIONS = (
    ("V1 sliding block on an incline (2D, zero damping, kn = ks = 1e10 Pa/m)", v1_rows),
    ("V1 convergence: 30/20 d(1 s) over dt and kn", convergence_rows),
    ("V1 cohesion: 30/20 with cohesion c on A = 2 m (m = 5000 kg/m)", cohesion_rows),
    ("V1 diagnostics (not gating)", diagnostic_rows),
)

LEGEND = (
    "legend: error = relative (%) for d > 0.5 m, absolute (mm) for d <= 0.5 m, largest |d| for "
    "creep rows; (pass)/(FAIL) = diagnostic row, not gating; E resid = relative energy "
    "residual of the summary; v0 = start-up velocity offset of the fit d = a t²/2 + v0 t + d0"
)


def collect(quick: bool = False, echo: bool = False) -> dict[str, list[Check]]:
    """Run every section; return {title: checks}. ``echo`` prints each table when done."""
    warm_up()
    tables = {}
    for title, fn in SECTIONS:
        t0 = time.perf_counter()
        rows = fn(quick)
        tables[title] = rows
        if echo:
            print_table(f"{title} [{time.perf_counter() - t0:.1f} s]", rows, LEGEND)
    return tables


def check_expectations() -> None:
    """The formula reproduces the VALIDATION.md table (rounding of the last digit)."""
    for (theta, phi), (a, d1, d2) in V1_TABLE.items():
        for exp, val in (
            (a, acceleration(theta, phi)),
            (d1, displacement(theta, phi, 1.0)),
            (d2, displacement(theta, phi, 2.0)),
        ):
            if abs(exp - val) > 1.5e-5:
                raise AssertionError(f"V1 table {theta}/{phi}: {exp} vs formula {val}")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument(
        "--quick", action="store_true", help="t = 1 s only, 1 s stick, 2-point convergence (< 60 s)"
    )
    args = p.parse_args(argv)
    check_expectations()
    t0 = time.perf_counter()
    tables = collect(args.quick, echo=True)
    rows = [c for v in tables.values() for c in v]
    code = print_verdict(rows, f"V1 sliding block ({'quick' if args.quick else 'full'})")
    print(f"total time {time.perf_counter() - t0:.1f} s")
    return code


if __name__ == "__main__":
    sys.exit(main())
