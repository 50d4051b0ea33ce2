"""The speed–accuracy study's reference and bookkeeping (validation/tradeoff.py).

The topple reference is a rigid column rotating about its corner; DEM and DDA with a small corner
rounding must follow it (the default rounding's effect is what the study measures, not tested).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "validation"))

import tradeoff  # noqa: E402

import rockdem  # noqa: E402

pytestmark = pytest.mark.validation


def test_topple_reference_conserves_energy():
    """At the reference time the rigid column has turned to TOP_TARGET; energy check of the
    ODE solution: ½ I_p ω² = m g r (cos α0 − cos α) (per unit mass)."""
    from scipy.integrate import solve_ivp

    t_ref = tradeoff.topple_reference()
    w, h, g = tradeoff.TOP_W, tradeoff.TOP_H, tradeoff.G
    r = 0.5 * math.hypot(w, h)
    ip = (w * w + h * h) / 3.0
    a0 = math.radians(tradeoff.TOP_TILT)
    sol = solve_ivp(
        lambda _t, y: [y[1], g * r / ip * math.sin(y[0])],
        (0.0, t_ref),
        [a0, 0.0],
        rtol=1e-12,
        atol=1e-14,
    )
    alpha, omega = sol.y[:, -1]
    assert math.degrees(alpha) == pytest.approx(tradeoff.TOP_TARGET, abs=1e-6)
    assert 0.5 * ip * omega**2 == pytest.approx(g * r * (math.cos(a0) - math.cos(alpha)), rel=1e-8)


@pytest.mark.parametrize("method", ["dem", "dda"])
def test_toppling_column_follows_rigid_rotation(method):
    """A column on its corner with a sharp corner (d = 0.5 mm) turns as the rigid solution:
    the rotation at the reference time is within 1 % of 30° (measured: DEM +0.60 %,
    DDA +0.80 %)."""
    t_ref = tradeoff.topple_reference()
    scene = tradeoff.topple_scene(method, t_ref, contact={"rounding": 5e-4})
    res = rockdem.run(scene, progress=False)
    assert res.summary["status"] == "completed"
    assert tradeoff.topple_measure(res) == pytest.approx(tradeoff.TOP_TARGET, rel=0.01)


def _trial(wall, error, name="x"):
    return tradeoff.Trial("c", "dem", name, 0.0, False, 1.0, 1.0 + error, wall, 1)


def test_pareto_front_and_knee():
    pts = [_trial(1.0, 1e-1), _trial(2.0, 1e-3), _trial(8.0, 5e-4), _trial(3.0, 1e-2)]
    front = tradeoff.pareto_front(pts)
    assert [t.wall for t in front] == [1.0, 2.0, 8.0]  # (3 s, 1e-2) is dominated by (2 s, 1e-3)
    assert tradeoff.knee(front).wall == 2.0
