"""A free DDA block spinning 10 revolutions keeps its area (1e-9) and its spin (0.1 %): the
exact-rotation post-correction is on by default; without it the area grows by (1 + r0²) per
step, as in Shi's original update."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[3] / "validation"))

from dda_common import block, rect, scene  # noqa: E402

from rockdem.model.model import build_model  # noqa: E402
from rockdem.solvers.dda.driver import DdaSolver  # noqa: E402

OMEGA = 2 * math.pi  # one revolution per second


def spin(revolutions=10, **solver):
    sc = scene(
        [block("b", rect(3.0, -1.0, 2.0, 1.0, angle_deg=17.0), omega=OMEGA)],
        gravity=None, duration=revolutions / (OMEGA / (2 * math.pi)), **solver,
    )  # fmt: skip
    s = DdaSolver(build_model(sc))
    assert s.advance(sc.solver.duration) == 0
    return s


def test_ten_revolutions_keep_area_and_spin():
    s = spin()
    area = s.extra_columns()["area_ratio"][0]
    assert abs(area - 1.0) < 1e-9
    assert s.vmid[0, 2] == pytest.approx(OMEGA, rel=1e-3)
    assert s.pos[0, 2] == pytest.approx(10 * 2 * math.pi, rel=1e-9)
    # The centroid stays put and the block is unstressed.
    assert abs(s.pos[0, 0] - s.pos0[0, 0]) < 1e-9 and abs(s.pos[0, 1] - s.pos0[0, 1]) < 1e-9
    col = s.extra_columns()
    assert max(abs(col[k][0]) for k in ("sxx", "syy", "sxy")) < 1e-3  # Pa
    # Rotation per step is limited by g2 (0.05 of the radius at the vertices).
    assert s.ledger()["dt_max_used"] * OMEGA <= 0.05 * 1.0001


def test_outline_stays_congruent():
    s = spin(revolutions=2.25)
    out = s.world_outline()
    edges = [math.dist(out[k], out[(k + 1) % 4]) for k in range(4)]
    assert edges == pytest.approx([2.0, 1.0, 2.0, 1.0], rel=1e-12)


def test_linear_rotation_update_grows_the_area():
    """Shi's linear update F ← (I + G) F multiplies the area by 1 + r0² per step."""
    s = spin(revolutions=1, exact_rotation=False)
    r0 = s.ledger()["dt_mean"] * OMEGA
    expected = (1 + r0 * r0) ** s.steps
    assert s.extra_columns()["area_ratio"][0] == pytest.approx(expected, rel=1e-3)
    assert expected > 1.1
