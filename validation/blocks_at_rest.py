"""Blocks at rest (issue 12): scenes written as a user writes them, by the explicit DEM.

    python validation/blocks_at_rest.py [--quick]

Blocks placed touching, at rest, under gravity, with no settling and no damping declared (the
default ``[solver] start = "equilibrium"``, zero damping, default time step, kn = ks = 1e10
Pa/m). Prints three tables and exits 1 if a gating row is outside its tolerance:

1. squat blocks on a plane dipping 35°, φ = 30° (Goodman–Bray chart T3 is the 2 × 2 m block;
   also 1 × 1 and 4 × 4 m) and the 2 × 1 m V1 rows (validation/sliding_block.py geometry, θ/φ =
   30/0, 30/10, 30/20, 30/29, 45/30), each with the slope dipping to the right and mirrored
   (dipping left); d(1 s), d(2 s) against d = ½ g (sin ψ − cos ψ tan φ) t², 1 % relative;
2. the V1 stick row 30/35 with zero damping: creep < 1 mm over 5 s (quick: 0.2 mm over 1 s);
3. an active–passive pair (below): both blocks' accelerations within 2 % of the force balance;
4. (not gating) the same T3 block started ``as-placed``, with its chatter statistics and
   verdict, and the T3 block with normal contact damping 0.1 (for the damping note).

Active–passive pair. Block A (a trapezoid: base 6 m along a fixed plane F1 dipping ψA = 55°,
φA = 35°, vertical right face 5.0 m high, horizontal top) pushes block B (4 m base on a fixed
plane F2 dipping ψB = 20° with φB = 20° — B alone is at its limit — vertical faces, top
horizontal at 7.0 m) through a vertical joint with φI = 25°; A's lower right corner overhangs
F1's end by 0.3 m and stands 1.5 m above F2. Sliding together, the horizontal velocities are
equal, a_B cos ψB = a_A cos ψA, so A slides down B's face and the joint's friction acts (A up,
B down). Force balance of each block along and across its base, with the joint force P
(horizontal) and μI P (vertical), gives two linear equations for a_A and P
(:func:`active_passive`): a_A = 1.1569 m/s², a_B = 0.7061 m/s², P = 47.9 kN/m; without the
joint's friction a_A would be 1.2913 m/s² (+12 %), so the 2 % tolerance sees it. Checked at
1 s and 1.5 s (A's centroid stays over F1, its corner above F2). With ψA = 45° … 50° (φA = 30°)
the same undamped pair develops a frictional wedge flutter — A in flight 20–70 % of its steps
in short flights, a_A off by up to 4 % — which the verdict reports as poor (chatter), and so
does this geometry with A's face raised to 5.5 m (a_A −1.3 % at 1 s); normal contact damping
0.05 removes it. The case shows the joint's friction is transmitted; it does not show that every
undamped frictional wedge is free of flutter.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import sliding_block as sb  # noqa: E402
from common import Check, print_table, print_verdict  # noqa: E402
from v4_cases import single_block_scene  # noqa: E402

import rockdem  # noqa: E402

G = 9.81
REL_TOL = 0.01  # runout, issue 12
AP_TOL = 0.02  # active–passive accelerations, issue 12
SQUAT = [(2.0, 2.0), (1.0, 1.0), (4.0, 4.0)]  # b × h (m) on 35°/30°
SQUAT_ANGLES = (35.0, 30.0)


# --------------------------------------------------------------------------- expectations
def acceleration(psi: float, phi: float) -> float:
    """g (sin ψ − cos ψ tan φ) (m/s²), 0 when the block sticks."""
    a, p = math.radians(psi), math.radians(phi)
    return max(G * (math.sin(a) - math.cos(a) * math.tan(p)), 0.0)


AP = dict(psi_a=55.0, psi_b=20.0, phi_a=35.0, phi_i=25.0, phi_b=20.0)
AP_GEOM = dict(base_a=6.0, face_a=5.0, corner_height=1.5, overhang=0.3, base_b=4.0, top_b=7.0)
AP_TIMES = (1.0, 1.5)  # s: A keeps its centroid over F1 and its corner above F2
RHO = 2500.0


def active_passive(psi_a, psi_b, phi_a, phi_i, phi_b, m_a, m_b):
    """(a_A, a_B, P, N_A, N_B): accelerations along the bases (m/s²), joint and base normal
    forces (N/m) of the sliding pair (module doc). A: m_A a_A = m_A g (sin ψA − μA cos ψA) − P
    kA with N_A = m_A g cos ψA + P (sin ψA − μI cos ψA); B: m_B a_B = m_B g (sin ψB − μB cos ψB)
    + P kB with N_B = m_B g cos ψB − P (sin ψB − μI cos ψB); a_B = a_A cos ψA / cos ψB."""
    ca, sa = math.cos(math.radians(psi_a)), math.sin(math.radians(psi_a))
    cb, s_b = math.cos(math.radians(psi_b)), math.sin(math.radians(psi_b))
    ua, ui, ub = (math.tan(math.radians(p)) for p in (phi_a, phi_i, phi_b))
    ka = ua * sa - ua * ui * ca + ca + ui * sa
    kb = cb + ui * s_b + ub * s_b - ub * ui * cb
    r = ca / cb
    a_a = (m_a * G * (sa - ua * ca) + ka / kb * m_b * G * (s_b - ub * cb)) / (
        m_a + ka / kb * m_b * r
    )
    p = (m_b * r * a_a - m_b * G * (s_b - ub * cb)) / kb
    n_a = m_a * G * ca + p * sa - ui * p * ca
    n_b = m_b * G * cb - p * s_b + ui * p * cb
    return a_a, a_a * r, p, n_a, n_b


def active_passive_geometry():
    """Vertices (m) of A, B, F1, F2 (module doc); the joint is the line x = 0."""
    g = AP_GEOM
    pa, pb = math.radians(AP["psi_a"]), math.radians(AP["psi_b"])
    da = np.array([math.cos(pa), -math.sin(pa)])
    k = np.array([0.0, g["corner_height"]])
    p1 = k - g["base_a"] * da
    top = k[1] + g["face_a"]
    a = [p1, k, [0.0, top], [p1[0], top]]
    db = np.array([math.cos(pb), -math.sin(pb)])
    q = g["base_b"] * db
    b = [[0.0, 0.0], q, [q[0], g["top_b"]], [0.0, g["top_b"]]]
    # F1: its top along A's base, ending `overhang` (horizontally) before A's corner.
    xe = -g["overhang"]
    ye = k[1] - xe * math.tan(pa)  # on A's base line, x = xe
    x0 = p1[0] - 3.0
    f1 = [[x0, -8.0], [xe, -8.0], [xe, ye], [x0, ye + (xe - x0) * math.tan(pa)]]
    x1 = q[0] + 8.0
    f2 = [[xe, -8.0], [x1, -8.0], [x1, -x1 * math.tan(pb)], [xe, -xe * math.tan(pb)]]
    return [np.asarray(v, float).tolist() for v in (a, b, f1, f2)]


def polygon_area(v) -> float:
    x, y = np.asarray(v).T
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def active_passive_scene(duration: float, **solver) -> rockdem.Scene:
    a, b, f1, f2 = active_passive_geometry()

    def joint(name, phi, between):
        return rockdem.Joint(
            name=name,
            law="coulomb",
            params={"kn": 1e10, "ks": 1e10, "friction": phi},
            between=between,
        )

    mats = [rockdem.Material(name=n, density=RHO) for n in ("ra", "rb", "fa", "fb")]
    return rockdem.Scene(
        scene=rockdem.SceneInfo(name="active_passive", gravity=(0.0, -G)),
        materials=mats,
        joints=[
            rockdem.Joint(
                name="default", law="coulomb", params={"kn": 1e10, "ks": 1e10, "friction": 30.0}
            ),
            joint("base_a", AP["phi_a"], ["ra", "fa"]),
            joint("base_b", AP["phi_b"], ["rb", "fb"]),
            joint("interface", AP["phi_i"], ["ra", "rb"]),
        ],  # fmt: skip
        blocks=[
            rockdem.Block(name="F1", material="fa", vertices=f1, fixed=True),
            rockdem.Block(name="F2", material="fb", vertices=f2, fixed=True),
            rockdem.Block(name="A", material="ra", vertices=a),
            rockdem.Block(name="B", material="rb", vertices=b),
        ],
        solver=rockdem.Solver(method="dem", duration=duration, **solver),
        output=rockdem.Output(interval=0.05, figure=False, contacts=False, checkpoint="none"),
    )


# --------------------------------------------------------------------------- runs
def mirrored(scene: rockdem.Scene) -> rockdem.Scene:
    """The same scene reflected in x = 0 (the slope dips the other way)."""
    for blk in scene.blocks:
        blk.vertices = [[-float(x), float(y)] for x, y in blk.vertices]
    return scene


def _run(scene):
    t0 = time.perf_counter()
    res = rockdem.run(scene, progress=False)
    if res.summary["status"] != "completed":
        raise RuntimeError(f"{scene.scene.name}: {res.summary['status']} {res.summary['message']}")
    return res, time.perf_counter() - t0


def slope_displacement(res, name, psi, sign):
    """Displacement (m) of block ``name`` down a slope dipping ψ to the right (sign +1) or
    left (−1), and the history times."""
    h = res.history[name]
    a = math.radians(psi)
    d = sign * (h["x"] - h["x"][0]) * math.cos(a) - (h["y"] - h["y"][0]) * math.sin(a)
    return np.asarray(res.history.time), d


def _at(t, d, when):
    k = np.nonzero(np.abs(t - when) <= 1e-9 * max(1.0, when))[0]
    return float(d[k[-1]])


def _cost(res, wall):
    s = res.summary
    st = s.get("start", {})
    return {
        "start": st.get("start"),
        "settle steps": st.get("steps", 0),
        "steps": s["steps"],
        "wall s": round(wall, 2),
        "E resid": float(s["energy"]["relative_residual"]),
        "verdict": s["accuracy"]["verdict"],
    }


def runout_checks(label, res, wall, name, psi, phi, sign, times, gate=True, note=""):
    t, d = slope_displacement(res, name, psi, sign)
    a = acceleration(psi, phi)
    rows = []
    for k, tt in enumerate(times):
        rows.append(
            Check(
                case=f"{label} d({tt:g} s)",
                expected=0.5 * a * tt * tt,
                obtained=_at(t, d, tt),
                tolerance=REL_TOL,
                kind="rel",
                unit="m",
                gate=gate,
                extra=_cost(res, wall),
                note=note if k == 0 else "",
            )
        )
    return rows


def squat_rows(quick: bool = False) -> list[Check]:
    """Table 1: squat blocks on 35°/30° and the V1 2 × 1 rows, both slope directions."""
    times = (1.0,) if quick else (1.0, 2.0)
    sizes = SQUAT[:1] if quick else SQUAT
    rows = []
    psi, phi = SQUAT_ANGLES
    for b, h in sizes:
        for sign, side in ((1, "right"), (-1, "left")):
            sc = single_block_scene(psi, phi, b, h)
            sc.solver = rockdem.Solver(method="dem", duration=max(times))
            sc.output.interval = 0.05
            if sign < 0:
                mirrored(sc)
            res, wall = _run(sc)
            label = f"{b:g}x{h:g} {psi:g}/{phi:g} dip {side}"
            rows += runout_checks(label, res, wall, "block", psi, phi, sign, times)
    v1 = sb.SLIDE_ROWS[2:3] if quick else sb.SLIDE_ROWS
    for theta, ph in v1:
        for sign, side in ((1, "right"), (-1, "left")):
            sc = sb.incline_scene(theta, ph, max(times), interval=0.05)
            sc.output.checkpoint = "none"
            if sign < 0:
                mirrored(sc)
            res, wall = _run(sc)
            label = f"V1 2x1 {theta:g}/{ph:g} dip {side}"
            rows += runout_checks(label, res, wall, "block", theta, ph, sign, times)
    return rows


def stick_rows(quick: bool = False) -> list[Check]:
    """Table 2: the V1 stick row 30/35, zero damping."""
    window, limit = sb.stick_window(quick)
    sc = sb.incline_scene(*sb.STICK_ROW, window, interval=0.01)
    res, wall = _run(sc)
    t, d = slope_displacement(res, "block", sb.STICK_ROW[0], 1)
    return [
        Check(
            case=f"V1 30/35 stick, zero damping, creep({window:g} s)",
            expected=0.0,
            obtained=float(np.max(np.abs(d))),
            tolerance=limit,
            kind="max",
            unit="m",
            err_unit="mm",
            err_scale=1e3,
            extra=_cost(res, wall),
        )
    ]


def ap_rows(quick: bool = False) -> list[Check]:
    """Table 3: the active–passive pair, accelerations from d = ½ a t²."""
    times = AP_TIMES[:1] if quick else AP_TIMES
    a_geo, b_geo, _, _ = active_passive_geometry()
    m_a, m_b = RHO * polygon_area(a_geo), RHO * polygon_area(b_geo)
    a_a, a_b, p, _, _ = active_passive(**AP, m_a=m_a, m_b=m_b)
    res, wall = _run(active_passive_scene(max(times)))
    rows = []
    for name, psi, a in (("A", AP["psi_a"], a_a), ("B", AP["psi_b"], a_b)):
        t, d = slope_displacement(res, name, psi, 1)
        for tt in times:
            rows.append(
                Check(
                    case=f"active-passive a_{name} from d({tt:g} s)",
                    expected=a,
                    obtained=2.0 * _at(t, d, tt) / (tt * tt),
                    tolerance=AP_TOL,
                    kind="rel",
                    unit="m/s2",
                    extra={
                        **_cost(res, wall),
                        "rotation A": float(res.history["A"]["rotation"][-1]),
                        "rotation B": float(res.history["B"]["rotation"][-1]),
                    },
                    note=f"joint force P = {p / 1e3:.1f} kN/m" if name == "A" and tt == 1 else "",
                )
            )
    return rows


def diagnostic_rows(quick: bool = False) -> list[Check]:
    """Table 4 (not gating): T3 as placed, and with normal contact damping 0.1."""
    psi, phi = SQUAT_ANGLES
    rows = []
    for label, kw, nd in (
        ("T3 as-placed, undamped", {"start": "as-placed"}, 0.0),
        ("T3 as-placed, normal damping 0.1", {"start": "as-placed"}, 0.1),
        ("T3 equilibrium, normal damping 0.1", {}, 0.1),
    ):
        sc = single_block_scene(psi, phi, 2.0, 2.0)
        sc.solver = rockdem.Solver(method="dem", duration=1.0, **kw)
        sc.contact = rockdem.Contact(normal_damping=nd)
        res, wall = _run(sc)
        ch = res.summary["chatter"]
        (c,) = runout_checks(label, res, wall, "block", psi, phi, 1, (1.0,), gate=False)
        c.extra.update(
            {
                "flight share": ch["flight_share"],
                "opening rate": ch["opening_rate"],
                "friction ratio": ch["sliding_friction_ratio"],
            }
        )
        rows.append(c)
    return rows


SECTIONS = (
    ("Blocks at rest: runout, default start, zero damping (1 %)", squat_rows),
    ("Blocks at rest: V1 stick row, zero damping", stick_rows),
    ("Blocks at rest: active-passive pair (2 %)", ap_rows),
    ("Blocks at rest: diagnostics (not gating)", diagnostic_rows),
)

LEGEND = "error = relative (%), creep rows: largest |d|; start = how the run was started"


def collect(quick: bool = False, echo: bool = False) -> dict[str, list[Check]]:
    tables = {}
    for title, fn in SECTIONS:
        t0 = time.perf_counter()
        tables[title] = fn(quick)
        if echo:
            print_table(f"{title} [{time.perf_counter() - t0:.1f} s]", tables[title], LEGEND)
    return tables


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="T3 and 30/20 at 1 s, 1 s stick")
    args = p.parse_args(argv)
    tables = collect(args.quick, echo=True)
    rows = [c for v in tables.values() for c in v]
    return print_verdict(rows, f"blocks at rest ({'quick' if args.quick else 'full'})")


if __name__ == "__main__":
    sys.exit(main())
