"""V1 3D (VALIDATION.md): a 1 m cube on a fixed plane dipping 30°, Coulomb friction.

φ < dip: the cube slides down the dip vector (cos δ sin α, cos δ cos α, −sin δ) with
d(t) = ½ g (sin δ − cos δ tan φ) t² (rigid blocks); checked at 1 s and 2 s within 1 %, the
direction within 0.1°, for dip directions 090°, 120°, 215° (not only axis-aligned ones).
φ > dip: the cube stays; creep < 1 mm over 5 s.

By default the run starts from the equilibrium of the placed cube (``[solver] start =
"equilibrium"``, :mod:`rockdem.solvers.dem3d.start`): the sliding cube then follows the rigid
solution to round-off (measured 2e-14 … 5e-13 relative, the direction exact: a constant force
and the velocity-Verlet start), the sticking one moves 1e-9 m in 5 s.

Started as placed (zero contact force) the normal springs ring between zero and twice the static
force. Sliding is insensitive to that (measured 0.1–0.3 %), but a block that should stick slips
a little in every cycle at low normal force and creeps (measured 61 mm toward 090° and 162 mm
toward 215° in 5 s: the strict xfail below). Normal contact damping of 5 % of critical removes
the ringing in a few periods; the sticking block then moves 0.1 mm (all in the first 0.5 s).
"""

import math

import numpy as np
import pytest
from model3d import box, coulomb, model3d, rotation

import rockdem
from rockdem.core import codes
from rockdem.solvers.dem3d.driver import Dem3dSolver

G = 9.81
DIP = 30.0


def _incline(dip_direction, friction, normal_damping, duration, start="equilibrium"):
    """The fixed plate (12 × 12 × 1 m, top face through the origin) and the cube on it, both
    turned by the dip about the strike; returns the solver and the dip vector."""
    d, a = math.radians(DIP), math.radians(dip_direction)
    normal = np.array([math.sin(d) * math.sin(a), math.sin(d) * math.cos(a), math.cos(d)])
    turn = rotation(np.cross([0.0, 0.0, 1.0], normal), DIP)
    blocks = [
        box("plane", (-6, -6, -1), (6, 6, 0), fixed=True, rot=turn),
        box("cube", (-0.5, -0.5, 0), (0.5, 0.5, 1), rot=turn),
    ]
    model = model3d(
        blocks, joints=[coulomb(friction=friction)], duration=duration,
        contact=rockdem.Contact(normal_damping=normal_damping),
    )  # fmt: skip
    dip_vector = np.array([math.cos(d) * math.sin(a), math.cos(d) * math.cos(a), -math.sin(d)])
    solver = Dem3dSolver(model)
    if start == "equilibrium":
        assert solver.prepare_start()["start"] == "equilibrium"
    return solver, dip_vector


@pytest.mark.parametrize("start", ["equilibrium", "as-placed"])
@pytest.mark.parametrize("dip_direction", [90.0, 120.0, 215.0])
def test_cube_slides_down_the_dip(dip_direction, start):
    phi = 20.0
    s, dip_vector = _incline(dip_direction, phi, 0.0, 2.0, start)
    c0 = s.pos[1, :3].copy()
    acc = G * (
        math.sin(math.radians(DIP)) - math.cos(math.radians(DIP)) * math.tan(math.radians(phi))
    )
    for t in (1.0, 2.0):
        assert s.advance(t) == codes.OK
        d = s.pos[1, :3] - c0
        dist = float(np.linalg.norm(d))
        assert abs(dist / (0.5 * acc * t * t) - 1.0) < 0.01, (t, dist)
        angle = math.degrees(math.acos(min(1.0, float(d @ dip_vector) / dist)))
        assert angle < 0.1, (t, angle)
    assert abs(s.energy()["relative_residual"]) < 1e-3


@pytest.mark.parametrize("start, normal_damping", [("equilibrium", 0.0), ("as-placed", 0.05)])
@pytest.mark.parametrize("dip_direction", [90.0, 215.0])
def test_cube_stays_when_friction_exceeds_the_dip(dip_direction, start, normal_damping):
    s, _ = _incline(dip_direction, 40.0, normal_damping, 5.0, start)
    c0 = s.pos[1, :3].copy()
    assert s.advance(5.0) == codes.OK
    assert float(np.linalg.norm(s.pos[1, :3] - c0)) < 1e-3


@pytest.mark.xfail(strict=True, reason="as-placed start without damping: ringing normal springs "
                   "let a sticking block creep")  # fmt: skip
def test_cube_stays_as_placed_without_damping():
    s, _ = _incline(215.0, 40.0, 0.0, 5.0, "as-placed")
    c0 = s.pos[1, :3].copy()
    assert s.advance(5.0) == codes.OK
    assert float(np.linalg.norm(s.pos[1, :3] - c0)) < 1e-3
