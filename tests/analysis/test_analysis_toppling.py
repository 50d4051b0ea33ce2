"""Goodman–Bray toppling and the single-block chart (rockdem.analysis.toppling).

VALIDATION.md V4: the Hoek & Bray / Wyllie & Mah example is in limit equilibrium at φ = 38.15°
with blocks 1–3 sliding, 4–13 toppling and 14–16 stable. The published equations evaluated
exactly with the published inputs give φ_crit = 38.1339°; the published 38.15° is matched to
±0.02° (the book's own toe force at 38.15° is −15.8 kN/m, 0.33 % of the largest interblock
force, i.e. the rounding of a hand calculation). The exact value is pinned separately so that a
change of the algorithm cannot hide inside that tolerance. T1–T3: the single-block chart.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from shapely.geometry import Polygon

from rockdem.analysis import (
    AnalysisError,
    ToppleGeometry,
    block_polygons,
    classify_block,
    critical_friction_angle,
    goodman_bray,
    goodman_bray_example,
    step_constants,
    stepped_heights,
    toe_force,
)

PUBLISHED_PHI = 38.15
PUBLISHED_TOL = 0.02  # degrees, see the module doc
EXACT_PHI = 38.133922  # the published equations evaluated exactly (regression pin)
PATTERN = [("slide", 1, 3), ("topple", 4, 13), ("stable", 14, 16)]


@pytest.fixture(scope="module")
def geom():
    return goodman_bray_example()


def test_example_heights(geom):
    assert geom.heights == pytest.approx(
        [4, 8, 12, 16, 20, 24, 28, 32, 36, 40, 33.8, 27.6, 21.4, 15.2, 9.0, 2.8]
    )
    M, L = geom.lever_arms()
    # Hoek & Bray: below the crest M = y, L = y − a1; at the crest M = y − a2, L = y − a1;
    # above it M = y − a2, L = y (a1 = 5.0, a2 = 5.2)
    y = geom.heights
    for n in range(1, 17):
        i = n - 1
        m_hb = y[i] if n < 10 else y[i] - 5.2
        l_hb = y[i] - 5.0 if n <= 10 else y[i]
        if n < 16:
            assert M[i] == pytest.approx(m_hb), n
        assert L[i] == pytest.approx(l_hb), n


def test_critical_friction_and_mode_pattern(geom):
    crit = critical_friction_angle(geom)
    assert abs(crit.friction_angle - PUBLISHED_PHI) <= PUBLISHED_TOL
    assert crit.friction_angle == pytest.approx(EXACT_PHI, abs=1e-5)
    assert crit.mode_ranges() == PATTERN
    assert abs(crit.mechanism.toe_force) < 1e-3  # N/m
    assert crit.mechanism.base_holds  # no toppling block slides on its base


def test_table_at_published_angle(geom):
    r = goodman_bray(geom, PUBLISHED_PHI)
    # the published angle is on the stable side by a hair: toe force −15.8 kN/m
    assert r.toe_force / 1e3 == pytest.approx(-15.76, abs=0.01)
    p_max = max(row.p_below for row in r.rows)
    assert abs(r.toe_force) / p_max < 0.005
    assert r.mode_ranges() == [("stable", 1, 1)] + [("slide", 2, 3)] + PATTERN[1:]
    # governing = max of the two for the failing blocks, 0 for stable ones
    for row in r.rows:
        if row.mode == "topple":
            assert row.p_below == row.p_topple >= row.p_slide
        elif row.mode == "slide" and not math.isnan(row.p_topple):
            assert row.p_below == row.p_slide
        elif row.mode == "stable":
            assert row.p_below == 0.0
    # the force passed down is the force received by the next block
    for lower, upper in zip(r.rows, r.rows[1:], strict=False):
        assert lower.p_above == upper.p_below
    # sliding rows mobilise exactly tan φ on their base
    for row in r.rows:
        if row.mode == "slide":
            assert row.shear / row.normal == pytest.approx(math.tan(math.radians(PUBLISHED_PHI)))
    text = r.table()
    assert "P_0 (toe force)" in text and text.count("\n") == 18


def test_toe_force_monotonic_in_phi(geom):
    phis = np.linspace(20.0, 44.9, 250)
    p0 = [toe_force(geom, p) for p in phis]
    assert all(a >= b for a, b in zip(p0, p0[1:], strict=False))
    assert p0[0] > 0 > p0[-1]


def test_unit_weight_only_scales(geom):
    g2 = ToppleGeometry(geom.heights, geom.width, geom.base_angle, geom.step, unit_weight=10e3)
    assert toe_force(g2, 37.0) == pytest.approx(toe_force(geom, 37.0) * 10 / 25)
    assert critical_friction_angle(g2).friction_angle == pytest.approx(EXACT_PHI, abs=1e-6)


def test_separate_side_friction(geom):
    same = toe_force(geom, 38.0)
    assert toe_force(geom, 38.0, 38.0) == same
    # more side friction helps toppling and sliding columns
    assert toe_force(geom, 38.0, 40.0) < same < toe_force(geom, 38.0, 30.0)
    crit = critical_friction_angle(geom, side_friction_angle=30.0)
    assert crit.friction_angle > EXACT_PHI
    assert toe_force(geom, crit.friction_angle + 1e-6, 30.0) <= 0.0


def test_jammed_blocks_cannot_slide(geom):
    r = goodman_bray(geom, 46.0)
    assert all(row.p_slide == -math.inf for row in r.rows)
    assert r.toe_force <= 0.0


def test_single_stable_column_needs_no_friction_refusal():
    squat = ToppleGeometry([1.0, 1.0], 10.0, 0.0, 0.0)
    with pytest.raises(AnalysisError, match="without friction"):
        critical_friction_angle(squat)


def test_slope_that_always_topples_refused():
    # a tall column on a base with zero side friction topples at any base friction
    tall = ToppleGeometry([30.0, 40.0], 5.0, 20.0, 1.0)
    with pytest.raises(AnalysisError, match="no friction angle"):
        critical_friction_angle(tall, side_friction_angle=0.0)


@pytest.mark.parametrize(
    "psi, phi, b, h, mode",
    [
        (20, 30, 1, 2, "stable"),  # T1
        (20, 30, 1, 4, "topple"),  # T2
        (35, 30, 2, 2, "slide"),  # T3
        (35, 30, 1, 4, "slide_and_topple"),
        (30, 30, 2, 1, "stable"),  # ψ = φ: limiting, not sliding
    ],
)
def test_single_block_chart(psi, phi, b, h, mode):
    assert classify_block(psi, phi, b, h) == mode


def test_step_constants_and_heights():
    a1, a2, b = step_constants(10.0, 56.6, 4.0, 30.0, 35.8)
    assert a1 == pytest.approx(10 * math.tan(math.radians(26.6)))
    assert b == pytest.approx(1.0157, abs=1e-4)
    assert a1 == pytest.approx(5.0, abs=0.01)
    assert stepped_heights(3, 2, 5.0, 1.0, 1.0) == pytest.approx((4.0, 8.0, 6.0))
    with pytest.raises(AnalysisError, match="block 4"):
        stepped_heights(4, 2, 5.0, 5.2, 1.0)


def test_block_polygons(geom):
    bp = block_polygons(geom)
    assert len(bp.blocks) == 16
    e1 = np.array([math.cos(math.radians(30)), math.sin(math.radians(30))])
    e2 = np.array([-e1[1], e1[0]])
    for n, (verts, y) in enumerate(zip(bp.blocks, geom.heights, strict=True), 1):
        P = 10.0 * (n - 1) * e1 + (n - 1) * e2
        expect = [P, P + 10 * e1, P + 10 * e1 + y * e2, P + y * e2]
        assert np.allclose(verts, expect)
        poly = Polygon(verts)
        assert poly.area == pytest.approx(10.0 * y)
        assert poly.exterior.is_ccw
    base = Polygon(bp.base)
    assert base.is_valid and base.exterior.is_ccw
    blocks = [Polygon(v) for v in bp.blocks]
    for i, a in enumerate(blocks):
        assert base.intersection(a).area < 1e-9  # bases sit on the staircase, no overlap
        assert a.distance(base) < 1e-9
        if i:
            assert blocks[i - 1].intersection(a).area < 1e-9
            # neighbours share a side over M_{n-1} − b
            shared = blocks[i - 1].exterior.intersection(a.buffer(1e-7)).length
            assert shared == pytest.approx(geom.lever_arms()[0][i - 1] - geom.step, abs=1e-5)
    bp2 = block_polygons(geom, toe_extension=5.0)
    b2 = Polygon(bp2.base)
    assert b2.is_valid and b2.area > base.area
    assert b2.contains(Polygon(bp.base).buffer(-1e-6))
    bp3 = block_polygons(geom, toe_extension=5.0, base_depth=3.0)
    assert min(y for _, y in bp3.base) == pytest.approx(-5.0 * 0.5 - 3.0)


@pytest.mark.parametrize(
    "kw, match",
    [
        (dict(heights=[]), "empty"),
        (dict(heights=[4.0, -1.0]), "block 2"),
        (dict(heights=[0.5, 4.0]), "block 1 height"),
        (dict(width=0.0), "width"),
        (dict(base_angle=90.0), "base_angle"),
        (dict(step=-1.0), "step"),
        (dict(heights="abc"), "heights"),
    ],
)
def test_bad_geometry_refused(kw, match):
    base = dict(heights=[4.0, 8.0], width=10.0, base_angle=30.0, step=1.0)
    with pytest.raises(AnalysisError, match=match):
        ToppleGeometry(**{**base, **kw})


def test_bad_friction_refused(geom):
    with pytest.raises(AnalysisError, match="friction_angle"):
        goodman_bray(geom, 95.0)
    with pytest.raises(AnalysisError, match="side_friction_angle"):
        goodman_bray(geom, 30.0, -1.0)
    with pytest.raises(AnalysisError, match="ToppleGeometry"):
        goodman_bray([4.0, 8.0], 30.0)
    with pytest.raises(AnalysisError, match="width"):
        classify_block(20, 30, 0, 1)
