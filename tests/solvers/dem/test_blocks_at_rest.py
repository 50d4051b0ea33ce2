"""Blocks at rest (issue 12): consistent face contacts and the settled start of the DEM."""

from __future__ import annotations

import math
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest
from helpers import block, coulomb, rect, scene

import rockdem
from rockdem.contact.face import face_forces
from rockdem.core import codes
from rockdem.core.errors import SceneError
from rockdem.model.model import build_model
from rockdem.scene.toml import scene_from_dict
from rockdem.solvers.dem.driver import DemSolver

L1 = L2 = 1.0  # m: the two end contacts of a face of D = 2 m
H = 0.01  # m: blend width


def _u(w1, w2, l1=L1, l2=L2, tension=False):
    return face_forces(w1, w2, l1, l2, tension, H)[2]


def _forces(w1, w2, l1=L1, l2=L2, tension=False):
    w1e, w2e, _ = face_forces(w1, w2, l1, l2, tension, H)
    return w1e * l1, w2e * l2


def test_face_bed_is_the_integral_of_a_linear_overlap():
    """Both ends compressed, L1 = L2 = D/2: the energy is ½ ∫ w² ds and the end forces are the
    consistent nodal forces D (w1/3 + w2/6), D (w1/6 + w2/3) of the linear overlap (per kn)."""
    d = L1 + L2
    for w1, w2 in ((1e-6, 1e-6), (3e-6, 1e-6), (2e-6, 0.0)):
        s = np.linspace(0.0, d, 200001)
        w = w1 + (w2 - w1) * s / d
        assert _u(w1, w2) == pytest.approx(0.5 * np.trapezoid(w * w, s), rel=1e-9)
        f1, f2 = _forces(w1, w2)
        assert f1 == pytest.approx(d * (w1 / 3 + w2 / 6), rel=1e-12)
        assert f2 == pytest.approx(d * (w1 / 6 + w2 / 3), rel=1e-12)
    # Its rocking stiffness is the bed's D³/12 (the lumped ends: D³/4).
    th = 1e-7
    m = (_forces(1e-6 + th, 1e-6 - th)[0] - _forces(1e-6 + th, 1e-6 - th)[1]) * d / 2
    assert m / (2 * th / d) == pytest.approx(d**3 / 12, rel=1e-9)


@pytest.mark.parametrize(
    "w1, w2, l1, l2, tension",
    [
        (2e-6, 1e-6, 1.0, 1.0, False),
        (2e-6, 1e-6, 1.1, 0.9, False),
        (2e-6, -1e-6, 1.0, 1.0, False),  # lifted end, bed regime
        (2e-6, -3e-3, 1.1, 0.9, False),  # inside the blend
        (2e-6, -2e-6, 1.0, 1.0, True),  # tension-carrying bed
        (-1e-6, 2e-6, 0.9, 1.1, False),  # the other end compressed
    ],
)
def test_face_forces_are_the_gradient_of_its_energy(w1, w2, l1, l2, tension):
    """The end forces are ∂U/∂w_i (central differences): normal contact of a face stays exactly
    conservative, so the energy ledger can book U."""
    h = 1e-12
    g1 = (_u(w1 + h, w2, l1, l2, tension) - _u(w1 - h, w2, l1, l2, tension)) / (2 * h)
    g2 = (_u(w1, w2 + h, l1, l2, tension) - _u(w1, w2 - h, l1, l2, tension)) / (2 * h)
    f1, f2 = _forces(w1, w2, l1, l2, tension)
    scale = abs(f1) + abs(f2)
    assert g1 == pytest.approx(f1, abs=1e-6 * scale)
    assert g2 == pytest.approx(f2, abs=1e-6 * scale)


def test_lifted_face_joins_the_bed_and_becomes_the_lumped_corner():
    """Continuous at w2 = 0 (bed) and at w2 = −h, where it is the narrow phase's lumped corner
    ½ L1 w1²; the tensile force of the blend at the open end is ~ L w1² / h, far below the
    contact force."""
    w1 = 2e-6
    for l1, l2 in ((1.0, 1.0), (1.2, 0.8)):
        assert _u(w1, 1e-15, l1, l2) == pytest.approx(_u(w1, -1e-15, l1, l2), rel=1e-8)
        assert _forces(w1, 1e-15, l1, l2)[0] == pytest.approx(
            _forces(w1, -1e-15, l1, l2)[0], rel=1e-8
        )
        assert _u(w1, -H, l1, l2) == pytest.approx(0.5 * l1 * w1 * w1, rel=1e-12)
        f1, f2 = _forces(w1, -H, l1, l2)
        assert f1 == pytest.approx(l1 * w1, rel=1e-12) and f2 == pytest.approx(0.0, abs=1e-20)
    worst = min(_forces(w1, -x * H)[1] for x in np.linspace(0.0, 1.0, 101))
    assert -worst < 1e-3 * w1 * L1


def _t3(start="equilibrium", duration=0.3, **solver):
    sys.path.insert(0, str(Path(__file__).resolve().parents[3] / "validation"))
    from v4_cases import single_block_scene

    sc = single_block_scene(35.0, 30.0, 2.0, 2.0)
    sc.solver = rockdem.Solver(method="dem", duration=duration, start=start, **solver)
    return sc


def test_t3_default_start_is_the_rigid_runout_and_the_ledger_closes():
    """Issue 12 (T3): 2 x 2 m block on 35 deg, phi = 30 deg, undamped, as a user writes it: the
    default start settles it, d(1 s) is within 0.1 % of g (sin ψ − cos ψ tan φ)/2 (measured
    +0.011 %), the ledger books the faces' spring beds to round-off, and the summary says how
    the run was started and what it cost."""
    res = rockdem.run(_t3(duration=1.0), progress=False)
    s = res.summary
    h = res.history["block"]
    a = math.radians(35.0)
    d = (h["x"][-1] - h["x"][0]) * math.cos(a) - (h["y"][-1] - h["y"][0]) * math.sin(a)
    exact = 0.5 * 9.81 * (math.sin(a) - math.cos(a) * math.tan(math.radians(30.0)))
    assert d == pytest.approx(exact, rel=1e-3)
    assert abs(s["energy"]["relative_residual"]) < 1e-9
    st = s["start"]
    assert st["start"] == "equilibrium" and st["converged"] and st["settled_blocks"] == 1
    assert st["steps"] > 0 and st["contact_updates"] > 0 and st["unbalanced_ratio"] < 1e-5
    assert 0 < st["max_displacement"] < 1e-3


def test_as_placed_start_is_the_sudden_load():
    """start = "as-placed" starts from zero contact force: the block falls into its contacts
    (the elastic energy at t = 0 is zero) and its runout carries the release transient."""
    placed = rockdem.run(_t3("as-placed"), progress=False).summary
    settled = rockdem.run(_t3(), progress=False).summary
    assert placed["start"] == {"start": "as-placed", "requested": "as-placed"}
    assert placed["energy"]["initial_elastic"] == 0.0
    assert settled["energy"]["initial_elastic"] > 0.0


def test_start_key_is_checked():
    with pytest.raises(SceneError, match="start"):
        rockdem.Solver(method="dem", duration=1.0, start="settled")
    text = """
[scene]
name = "s"
gravity = [0.0, -9.81]
[[material]]
name = "rock"
density = 2500.0
[[joint]]
name = "j"
law = "coulomb"
kn = 1e9
ks = 1e9
friction = 30.0
[[block]]
name = "base"
material = "rock"
fixed = true
vertices = [[0, -1], [4, -1], [4, 0], [0, 0]]
[[block]]
name = "b"
material = "rock"
vertices = [[1, 0], [2, 0], [2, 1], [1, 1]]
[solver]
method = "dem"
duration = 0.1
start = "as-placed"
"""
    assert scene_from_dict(tomllib.loads(text)).solver.start == "as-placed"
    with pytest.raises(SceneError, match="'start'"):
        scene_from_dict(tomllib.loads(text.replace('"as-placed"', '"rest"')))


def test_only_supported_blocks_are_settled():
    """A block resting on the base is settled; a block in the air (touching nothing) is held
    during the settle and starts as placed: it falls freely from its placed height."""
    base = block("base", rect(-2, -1, 8, 1), fixed=True)
    rest = block("rest", rect(0, 0, 1, 1))
    fly = block("fly", rect(3, 2, 1, 1))
    sc = scene([base, rest, fly], duration=0.2, joints=[coulomb()])
    solver = DemSolver(build_model(sc))
    info = solver.prepare_start()
    assert info["start"] == "equilibrium" and info["settled_blocks"] == 1
    assert info["held_blocks"] == 1
    fly_k = solver.model.blocks.names.index("fly")
    assert solver.pos[fly_k, 1] == pytest.approx(2.5, abs=1e-15)  # not moved by the settle
    assert solver.time == 0.0 and solver.steps == 0
    assert solver.advance(0.2) == codes.OK
    # Free fall from rest in the leapfrog (v(−Δt/2) = 0, first step Δt̄ = (Δt_prev + Δt)/2):
    # y_n − y_0 = −g Δt (n Δt̄ + Δt n (n − 1) / 2).
    n = solver.steps
    dt = 0.2 / n
    dt_bar = 0.5 * (solver.dt + dt)
    drop = -9.81 * dt * (n * dt_bar + dt * n * (n - 1) / 2)
    assert solver.pos[fly_k, 1] - 2.5 == pytest.approx(drop, rel=1e-9)


def test_a_mechanism_is_not_settled():
    """A tall column past its toppling limit (1 x 4 m tilted 20 deg on its corner, friction
    locked cannot hold it) has no equilibrium near its placed configuration: the settle gives
    up, the state is the placed one and the summary says why."""
    base = block("base", rect(-4, -1, 8, 1), fixed=True)
    col = block("col", rect(0, 0, 1, 4, angle_deg=20.0))
    sc = scene([base, col], duration=0.05, joints=[coulomb(friction=80.0)])
    solver = DemSolver(build_model(sc))
    placed = solver.pos.copy()
    info = solver.prepare_start()
    assert info["start"] == "as-placed" and "abandoned" in info["note"]
    np.testing.assert_array_equal(solver.pos, placed)
    assert solver.steps == 0 and solver.time == 0.0
