"""Blocks at rest on a fixed slab under tilted gravity, by DDA and DEM (issue 22).

A b × h block (ρ 2500, E 10 GPa, ν 0.25) stands on a fixed horizontal slab; gravity 9.81 m/s²
is tilted by θ from the vertical (the slab is an incline of angle θ). Coulomb joint kn 1e10,
ks 1e9 Pa/m; DDA uses its default penalty (50 E). Rigid-block limit analysis (Ashby; Goodman &
Bray 1976):

* it slides when tan φ < tan θ, with a = g (sin θ − cos θ tan φ) along the slab;
* it topples about its downhill corner when b / h < tan θ (weight outside the base);
* otherwise it stands.

Each case below is on one side of both limits only (the slide-and-topple region is left out).
Issue 22: DDA called the first case "numerically unstable" — the gap of a deformable block was
re-measured at every step start from its unstretched rounding (ε d off the solve's surface,
here 8e-10 m, an extra 800 N/m on a 736 N/m post); the open–close iteration then cycled and
accepted a sliding contact whose slip ran against its friction force, which created
6e-3 J/m (150 × the potential energy released).
"""

from __future__ import annotations

import math
import textwrap

import numpy as np
import pytest

import rockdem
from rockdem.model.model import build_model
from rockdem.solvers.dda import contacts as C
from rockdem.solvers.dda import state as S
from rockdem.solvers.dda.driver import DdaSolver

G = 9.81
DURATION = 0.3


def post_scene(method, b, h, tilt, phi=40.0, duration=DURATION):
    """The block 'post' (b × h m, base centred at the origin) on the fixed slab 'slab'."""
    a = math.radians(tilt)
    w = max(2.0, 4.0 * b)
    return rockdem.Scene(
        scene=rockdem.SceneInfo(name="post", gravity=(G * math.sin(a), -G * math.cos(a))),
        materials=[rockdem.Material(name="rock", density=2500.0, young=10e9, poisson=0.25)],
        joints=[rockdem.Joint(name="j", law="coulomb", params=dict(kn=1e10, ks=1e9, friction=phi))],
        blocks=[
            rockdem.Block(
                name="slab",
                material="rock",
                fixed=True,
                vertices=[[-w / 2, -0.2], [w / 2, -0.2], [w / 2, 0.0], [-w / 2, 0.0]],
            ),
            rockdem.Block(
                name="post",
                material="rock",
                vertices=[[-b / 2, 0.0], [b / 2, 0.0], [b / 2, h], [-b / 2, h]],
            ),
        ],
        solver=rockdem.Solver(method=method, duration=duration),
        output=rockdem.Output(interval=duration / 3, figure=False, contacts=False),
    )


def expectation(b, h, tilt, phi):
    t = math.tan(math.radians(tilt))
    slide = math.tan(math.radians(phi)) < t
    topple = b / h < t
    assert not (slide and topple), "cases are on one side of both limits"
    return "slide" if slide else "topple" if topple else "stand"


def final_motion(result):
    p = result.history["post"]
    disp = math.hypot(p["x"][-1] - p["x"][0], p["y"][-1] - p["y"][0])
    speed = math.hypot(p["vx"][-1], p["vy"][-1])
    return disp, speed, p["rotation"][-1], p["x"][-1] - p["x"][0]


# (b, h, tilt °, φ °): b/h against tan θ (tan 10° = 0.176, tan 15° = 0.268, tan 25° = 0.466)
CASES = [
    (0.1, 0.3, 15.0, 40.0),  # b/h 0.333 > 0.268, φ > θ: stands (issue 22's post)
    (1.0, 1.0, 15.0, 40.0),  # stands
    (2.0, 0.5, 15.0, 40.0),  # stands
    (0.5, 2.0, 10.0, 40.0),  # b/h 0.25 > 0.176: stands
    (1.0, 1.0, 25.0, 40.0),  # stands
    (0.1, 0.3, 25.0, 40.0),  # b/h 0.333 < 0.466: topples
    (0.5, 2.0, 25.0, 40.0),  # b/h 0.25 < 0.466: topples
    (2.0, 0.5, 25.0, 20.0),  # tan 20° = 0.364 < 0.466, b/h 4: slides
    (1.0, 1.0, 25.0, 20.0),  # slides (b/h 1 > 0.466)
]


def check_case(result, b, h, tilt, phi):
    s = result.summary
    disp, speed, rot, dx = final_motion(result)
    kind = expectation(b, h, tilt, phi)
    if kind == "stand":
        assert s["status"] in ("completed", "equilibrium"), s["message"]
        assert s["accuracy"]["verdict"] != "poor", s["accuracy"]
        # at rest: no creep, no rocking (the elastic settlement is ~1e-7 m)
        assert disp < 1e-5 and abs(rot) < 1e-4
        return
    assert s["status"] == "completed", s["message"]
    if kind == "topple":
        # the downhill corner is at +x: it turns clockwise, well past a few degrees in 0.3 s
        # (rigid corner pivot: 0.1 × 0.3 reaches 20°, 0.5 × 2 4° by 0.3 s; rounding helps)
        assert rot < -math.radians(2.0)
        return
    a = G * (
        math.sin(math.radians(tilt)) - math.cos(math.radians(tilt)) * math.tan(math.radians(phi))
    )
    # slides down the slab (+x) as the rigid block, d = a t²/2 (1 %), without turning
    assert dx == pytest.approx(0.5 * a * DURATION**2, rel=0.01)
    assert abs(rot) < 1e-3


@pytest.mark.parametrize("b, h, tilt, phi", CASES)
def test_dda_block_stands_topples_or_slides_as_rigid_limit_analysis(b, h, tilt, phi):
    r = rockdem.run(post_scene("dda", b, h, tilt, phi))
    check_case(r, b, h, tilt, phi)
    e = r.summary["energy"]
    assert e["friction_dissipated"] >= -1e-12 * max(abs(v) for v in e.values())
    if expectation(b, h, tilt, phi) == "stand":
        assert r.summary["accuracy"]["verdict"] == "good"
        disp, speed, _, _ = final_motion(r)
        assert speed < 1e-4  # at rest (a post falling 1 µm would move at 4e-3 m/s)


def _dem_issue_12(case, measured):
    """A DEM case that the explicit DEM does not meet yet (issue 12: the settled start and the
    consistent face contacts fixed the other cases; these two remain). Strict: when the DEM is
    fixed the case passes and the marker must go."""
    return pytest.param(
        *case,
        marks=pytest.mark.xfail(strict=True, reason=f"issue 12 (DEM blocks at rest): {measured}"),
    )


@pytest.mark.parametrize(
    "b, h, tilt, phi",
    [
        _dem_issue_12(
            CASES[0],
            "the settled start is abandoned (kinetic energy rose for 500 steps with friction "
            "locked), then, as placed, the post rocks: 0.145 mm and -0.92 mrad at 0.3 s, still "
            "moving at 2.6 mm/s, verdict 'good' (it stood before the consistent face contacts)",
        ),
        CASES[1],
        CASES[2],
        _dem_issue_12(CASES[3], "creeps (43 µm in 0.3 s before the settled start; still fails)"),
        CASES[4],
        CASES[5],
        CASES[6],
        CASES[7],
        CASES[8],
    ],
)
def test_dem_block_stands_topples_or_slides_as_rigid_limit_analysis(b, h, tilt, phi):
    r = rockdem.run(post_scene("dem", b, h, tilt, phi))
    check_case(r, b, h, tilt, phi)


def test_issue_22_post_as_written_by_a_user(tmp_path):
    """The issue's scene file (defaults otherwise) completes, good, with the post at rest; it
    stopped at step 2 as "numerically unstable" (6.1e-3 J/m against a 4.1e-4 J/m limit)."""
    a = math.radians(15.0)
    text = textwrap.dedent(
        f"""\
        [scene]
        name = "post"
        gravity = [{G * math.sin(a)!r}, {-G * math.cos(a)!r}]

        [[material]]
        name = "rock"
        density = 2500.0
        young = 10e9
        poisson = 0.25

        [[joint]]
        name = "j"
        law = "coulomb"
        kn = 1e10
        ks = 1e9
        friction = 40.0

        [[block]]
        name = "slab"
        material = "rock"
        fixed = true
        vertices = [[-1.0, -0.2], [1.0, -0.2], [1.0, 0.0], [-1.0, 0.0]]

        [[block]]
        name = "post"
        material = "rock"
        vertices = [[-0.05, 0.0], [0.05, 0.0], [0.05, 0.3], [-0.05, 0.3]]

        [solver]
        method = "dda"
        duration = 0.3

        [output]
        figure = false
        """
    )
    path = tmp_path / "post.toml"
    path.write_text(text, encoding="utf-8")
    r = rockdem.run(rockdem.load_scene(path), out=tmp_path / "out")
    assert r.status == "completed", r.summary["message"]
    assert r.summary["accuracy"]["verdict"] == "good"
    disp, speed, rot, _ = final_motion(r)
    assert disp < 1e-6 and speed < 1e-4 and abs(rot) < 1e-5


def test_dda_gap_of_a_deformable_block_carries_over_between_steps():
    """The gap measured at a step's start is the one the previous step converged to: the
    rounded surface of a strained block is its stretched image (before the fix the post's
    gaps jumped by ε_y d = 3.2e-7 × 2.5 mm = 8e-10 m, 60–700 % of the penetration)."""
    s = DdaSolver(build_model(post_scene("dda", 0.1, 0.3, 15.0)))
    for k in range(1, 6):
        assert s.advance(DURATION, pause_step=k) == S.PAUSED
        nc = int(s.isim[S.I_NCONT])
        end = s.cw[:nc, C.CW_GAP1].copy()
        assert s.advance(DURATION, pause_step=k + 1) == S.PAUSED
        assert int(s.isim[S.I_NCONT]) == nc
        start = s.cw[:nc, C.CW_GAP0]
        # the block strains by ~3e-7 per step here; what is left is second order (ε r0 d)
        np.testing.assert_allclose(start, end, rtol=1e-5, atol=1e-18)
