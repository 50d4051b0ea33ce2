"""Tests of rockdem.geometry.polygon, .convex, .properties and .cutting against closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest
from shapely.geometry import Point, Polygon

from rockdem.core.errors import SceneError
from rockdem.geometry import convex as convex_mod
from rockdem.geometry import polygon as poly_mod
from rockdem.geometry.convex import convex_pieces
from rockdem.geometry.cutting import JointLine, cut_domain, jointset_lines
from rockdem.geometry.polygon import (
    INTERNAL_EDGE,
    NO_JOINT,
    clean_polygon,
    is_convex,
    signed_area,
)
from rockdem.geometry.properties import (
    erode_convex_polygon,
    min_edge_length,
    perimeter_moments,
    polygon_mass_properties,
)

WHERE = "case.toml: [[block]] 'b1'.vertices"

L_SHAPE = [(0.0, 0.0), (2.0, 0.0), (2.0, 1.0), (1.0, 1.0), (1.0, 2.0), (0.0, 2.0)]
COMB = [
    (0.0, 0.0),
    (5.0, 0.0),
    (5.0, 3.0),
    (4.0, 3.0),
    (4.0, 1.0),
    (3.0, 1.0),
    (3.0, 3.0),
    (2.0, 3.0),
    (2.0, 1.0),
    (1.0, 1.0),
    (1.0, 3.0),
    (0.0, 3.0),
]
# Slope profile: toe on the right, a bench at y = 10 (the reflex corner (25, 10)), crest at y = 20.
SLOPE = [(0.0, 0.0), (40.0, 0.0), (40.0, 10.0), (25.0, 10.0), (15.0, 20.0), (0.0, 20.0)]
SQUARE10 = [(0.0, 0.0), (10.0, 0.0), (10.0, 10.0), (0.0, 10.0)]


def rel(a, b):
    return abs(a - b) / abs(b)


def edges(v):
    return [(v[k], v[(k + 1) % len(v)]) for k in range(len(v))]


# --------------------------------------------------------------------------------------------
# mass properties
# --------------------------------------------------------------------------------------------


def test_mass_properties_rectangle():
    w, h, x0, y0 = 3.0, 2.0, 5.0, -7.0
    v = [(x0, y0), (x0 + w, y0), (x0 + w, y0 + h), (x0, y0 + h)]
    area, c, j = polygon_mass_properties(v)
    assert rel(area, w * h) < 1e-12
    np.testing.assert_allclose(c, [x0 + w / 2, y0 + h / 2], rtol=1e-12, atol=0)
    assert rel(j, w * h * (w * w + h * h) / 12.0) < 1e-12


def test_mass_properties_triangle():
    a, b = 4.0, 3.0
    area, c, j = polygon_mass_properties([(0.0, 0.0), (a, 0.0), (0.0, b)])
    assert rel(area, a * b / 2) < 1e-12
    np.testing.assert_allclose(c, [a / 3, b / 3], rtol=1e-12, atol=0)
    # Ix_c = a b³ / 36, Iy_c = b a³ / 36 for a right triangle.
    assert rel(j, a * b * (a * a + b * b) / 36.0) < 1e-12


def test_mass_properties_rotated_square_far_from_origin():
    s, theta, centre = 2.0, math.radians(27.0), np.array([100.0, -50.0])
    half = np.array([(-1, -1), (1, -1), (1, 1), (-1, 1)], dtype=float) * s / 2
    rot = np.array([[math.cos(theta), -math.sin(theta)], [math.sin(theta), math.cos(theta)]])
    v = half @ rot.T + centre
    area, c, j = polygon_mass_properties(v)
    assert rel(area, s * s) < 1e-12
    np.testing.assert_allclose(c, centre, rtol=1e-12, atol=0)
    assert rel(j, s**4 / 6.0) < 1e-12
    # Orientation does not matter.
    area_cw, c_cw, j_cw = polygon_mass_properties(v[::-1])
    assert rel(area_cw, area) < 1e-12 and rel(j_cw, j) < 1e-12
    np.testing.assert_allclose(c_cw, c, rtol=1e-12, atol=0)
    assert signed_area(v) > 0 > signed_area(v[::-1])


def test_perimeter_moments_square_and_min_edge():
    s = 3.0
    v = [(1.0, 1.0), (1.0 + s, 1.0), (1.0 + s, 1.0 + s), (1.0, 1.0 + s)]
    per, mom = perimeter_moments(v)
    assert rel(per, 4 * s) < 1e-12
    # Each side: ∫ (s²/4 + t²) dt over [-s/2, s/2] = s³/3 ... /4 + s³/12 = s³/3; four sides.
    assert rel(mom, 4 * s**3 / 3) < 1e-12
    assert min_edge_length([(0, 0), (4, 0), (4, 0.5), (0, 3)]) == 0.5


# --------------------------------------------------------------------------------------------
# clean_polygon
# --------------------------------------------------------------------------------------------


def test_clean_keeps_clean_ccw_polygon():
    v, t = clean_polygon(L_SHAPE, WHERE)
    assert v.dtype == np.float64 and t.dtype == np.int64
    np.testing.assert_array_equal(v, np.array(L_SHAPE))
    np.testing.assert_array_equal(t, np.full(6, NO_JOINT))


def test_clean_reverses_clockwise_and_tags_follow_edges():
    cw = [(0.0, 0.0), (0.0, 1.0), (2.0, 1.0), (2.0, 0.0)]  # clockwise
    tags = [10, 11, 12, 13]  # 10 is the left side (0,0)-(0,1), 11 the top, ...
    v, t = clean_polygon(cw, WHERE, tags)
    assert signed_area(v) > 0
    expected = {
        frozenset([(0.0, 0.0), (0.0, 1.0)]): 10,
        frozenset([(0.0, 1.0), (2.0, 1.0)]): 11,
        frozenset([(2.0, 1.0), (2.0, 0.0)]): 12,
        frozenset([(2.0, 0.0), (0.0, 0.0)]): 13,
    }
    for k, (a, b) in enumerate(edges(v)):
        assert expected[frozenset([tuple(a), tuple(b)])] == t[k]
    np.testing.assert_array_equal(v[0], [0.0, 0.0])


def test_clean_drops_closing_duplicate_and_collinear_vertices():
    ring = [(0, 0), (1, 0), (1, 0), (2, 0), (2, 2), (0, 2), (0, 0)]
    tags = [5, 9, 6, 7, 8, 3, 4]
    v, t = clean_polygon(ring, WHERE, tags)
    np.testing.assert_array_equal(v, [(0, 0), (2, 0), (2, 2), (0, 2)])
    # Edge (0,0)-(1,0) (tag 5) absorbed (1,0)-(2,0): the merged edge keeps the first tag.
    np.testing.assert_array_equal(t, [5, 7, 8, 3])


@pytest.mark.parametrize(
    ("vertices", "fragment"),
    [
        ([(0, 0), (1, 0)], "2 distinct vertices"),
        ([(0, 0), (1, 0), (1, 0), (0, 0)], "2 distinct vertices"),
        ([(0, 0), (1, 0), (3, 0)], "zero area"),
        ([(0, 0), (1, 0), (0.5, 1e-13)], "zero area"),
        (
            [(0, 0), (1, 1), (1, 0), (0, 1)],
            "self-intersecting (edges 0 and 2 cross near (0.5, 0.5))",
        ),
        ([(0, 0), (1, 0), (float("nan"), 1)], "vertices[2] = (nan, 1) is not finite"),
        ([(0, 0), (1, math.inf), (0, 1)], "not finite"),
        ([(0, 0), (1, "a"), (0, 1)], "vertices[1][1] is 'a' (str); expected a number"),
        ("abc", "expected an (n, 2) array"),
        ([(0, 0, 0), (1, 0, 0), (0, 1, 0)], "shape (3, 3)"),
        ([(0, 0), (1, 0, 2), (0, 1)], "ragged"),
    ],
)
def test_clean_refusals_name_where_and_value(vertices, fragment):
    with pytest.raises(SceneError) as info:
        clean_polygon(vertices, WHERE)
    msg = str(info.value)
    assert msg.startswith(WHERE + ": ")
    assert fragment in msg


def test_clean_rejects_bad_tags():
    with pytest.raises(SceneError, match=r"tags has shape \(2,\); expected \(3,\)"):
        clean_polygon([(0, 0), (1, 0), (0, 1)], WHERE, [1, 2])
    with pytest.raises(SceneError, match=r"tags\[1\] = -5"):
        clean_polygon([(0, 0), (1, 0), (0, 1)], WHERE, [1, -5, 2])


def test_is_convex():
    assert is_convex([(0, 0), (2, 0), (2, 1), (0, 1)])
    assert is_convex([(0, 0), (1, 0), (2, 0), (2, 1), (0, 1)])  # collinear vertex allowed
    assert not is_convex(L_SHAPE)
    star = [(math.cos(a), math.sin(a)) for a in np.radians(90 + 144 * np.arange(5))]
    assert not is_convex(star)  # turns left everywhere but winds twice


# --------------------------------------------------------------------------------------------
# convex_pieces
# --------------------------------------------------------------------------------------------


def check_pieces(vertices, tags, pieces):
    """Exact cover, convexity, tags of original and internal edges."""
    v = np.asarray(vertices, dtype=float)
    total, _, _ = polygon_mass_properties(v)
    assert rel(sum(polygon_mass_properties(pv)[0] for pv, _ in pieces), total) < 1e-12
    original = {
        frozenset([tuple(a), tuple(b)]): tags[k] for k, (a, b) in enumerate(edges(v.tolist()))
    }
    outline = Polygon(v)
    internal = []
    for pv, pt in pieces:
        assert signed_area(pv) > 0 and is_convex(pv)
        assert not poly_mod._collinear_mask(pv).any()
        for k, (a, b) in enumerate(edges(pv.tolist())):
            key = frozenset([tuple(a), tuple(b)])
            if key in original:
                assert pt[k] == original[key]
            else:
                assert pt[k] == INTERNAL_EDGE
                mid = Point((a[0] + b[0]) / 2, (a[1] + b[1]) / 2)
                assert outline.contains(mid) and outline.exterior.distance(mid) > 1e-9
                internal.append((tuple(a), tuple(b)))
    # Every internal edge is shared, in opposite directions, by exactly two pieces.
    assert sorted(internal) == sorted((b, a) for a, b in internal)
    assert len(set(internal)) == len(internal)


def test_convex_pieces_of_convex_polygon_is_unchanged():
    v = np.array([(0.0, 0.0), (2.0, 0.0), (2.0, 1.0), (0.0, 1.0)])
    t = np.array([3, -1, 4, 5])
    ((pv, pt),) = convex_pieces(v, t, WHERE)
    np.testing.assert_array_equal(pv, v)
    np.testing.assert_array_equal(pt, t)


def test_convex_pieces_l_shape():
    tags = [0, 1, 2, 3, 4, 5]
    pieces = convex_pieces(L_SHAPE, tags, WHERE)
    assert len(pieces) == 2  # one reflex corner: two convex pieces suffice
    check_pieces(L_SHAPE, tags, pieces)


def test_convex_pieces_comb():
    tags = list(range(12))
    pieces = convex_pieces(COMB, tags, WHERE)
    assert len(pieces) <= 2 * 4 + 1  # Hertel–Mehlhorn bound with 4 reflex corners
    check_pieces(COMB, tags, pieces)


@pytest.mark.parametrize("shape", [L_SHAPE, COMB, SLOPE])
def test_convex_pieces_ear_clipping_fallback(shape, monkeypatch):
    monkeypatch.setattr(convex_mod, "_cdt_triangles", lambda v: None)
    tags = list(range(len(shape)))
    check_pieces(shape, tags, convex_pieces(shape, tags, WHERE))


def test_convex_pieces_clockwise_input_and_determinism():
    tags = list(range(12))
    cw = COMB[::-1]
    cw_tags = tags[-2::-1] + [tags[-1]]  # edge k of the reversed list is original edge n-2-k
    a = convex_pieces(cw, cw_tags, WHERE)
    check_pieces(COMB, tags, a)
    b = convex_pieces(cw, cw_tags, WHERE)
    assert len(a) == len(b)
    for (va, ta), (vb, tb) in zip(a, b, strict=True):
        np.testing.assert_array_equal(va, vb)
        np.testing.assert_array_equal(ta, tb)


# --------------------------------------------------------------------------------------------
# erosion
# --------------------------------------------------------------------------------------------


def check_offsets(v, core, d):
    v = np.asarray(v, dtype=float)
    assert core.shape == v.shape
    for k in range(len(v)):
        e = v[(k + 1) % len(v)] - v[k]
        inward = np.array([-e[1], e[0]]) / np.hypot(*e)
        for p in (core[k], core[(k + 1) % len(v)]):
            assert abs((p - v[k]) @ inward - d) < 1e-12 * max(1.0, d)
        ec = core[(k + 1) % len(v)] - core[k]
        assert ec @ e > 0 and abs(ec[0] * e[1] - ec[1] * e[0]) < 1e-12 * np.hypot(*e) ** 2


def test_erode_square():
    v = [(0.0, 0.0), (2.0, 0.0), (2.0, 2.0), (0.0, 2.0)]
    core = erode_convex_polygon(v, 0.1)
    np.testing.assert_allclose(core, [(0.1, 0.1), (1.9, 0.1), (1.9, 1.9), (0.1, 1.9)], atol=1e-15)
    check_offsets(v, core, 0.1)
    with pytest.raises(ValueError, match="too large"):
        erode_convex_polygon(v, 1.0)  # the core would collapse to a point
    with pytest.raises(ValueError, match="too large"):
        erode_convex_polygon(v, 1.5)
    with pytest.raises(ValueError):
        erode_convex_polygon(v, -0.1)
    with pytest.raises(ValueError, match="convex"):
        erode_convex_polygon(L_SHAPE, 0.1)


def test_erode_triangle():
    v = [(0.0, 0.0), (4.0, 0.0), (1.0, 3.0)]
    core = erode_convex_polygon(v, 0.2)
    check_offsets(v, core, 0.2)
    # The core is similar to the triangle about the incentre, scaled by (r - d) / r.
    a, c, _ = polygon_mass_properties(v)
    r = a / (perimeter_moments(v)[0] / 2)  # inradius = area / semi-perimeter
    assert rel(polygon_mass_properties(core)[0], a * ((r - 0.2) / r) ** 2) < 1e-12
    with pytest.raises(ValueError, match="too large"):
        erode_convex_polygon(v, 1.01 * r)


# --------------------------------------------------------------------------------------------
# cutting
# --------------------------------------------------------------------------------------------


def on_line(a, b, line: JointLine, tol=1e-9):
    n = line.normal
    p = np.array(line.point)
    return abs((a - p) @ n) < tol and abs((b - p) @ n) < tol


def test_jointset_lines():
    lines = jointset_lines(SQUARE10, 0.0, 2.0, (0.0, 0.0), 3)
    assert [ln.point for ln in lines] == [(0.0, 2.0), (0.0, 4.0), (0.0, 6.0), (0.0, 8.0)]
    assert all(ln.joint == 3 and ln.angle == 0.0 for ln in lines)
    # Origin outside the domain: negative k too, still increasing k.
    lines = jointset_lines(SQUARE10, 0.0, 3.0, (0.0, 20.0), 0)
    assert [ln.point[1] for ln in lines] == [2.0, 5.0, 8.0]
    with pytest.raises(ValueError, match="spacing"):
        jointset_lines(SQUARE10, 0.0, 0.0, (0.0, 0.0), 0)
    with pytest.raises(ValueError, match="spacing"):
        jointset_lines(SQUARE10, 0.0, -1.0, (0.0, 0.0), 0)
    with pytest.raises(ValueError):
        JointLine(point=(0.0, 0.0), angle=0.0, joint=-1)


def test_cut_square_by_one_set():
    lines = jointset_lines(SQUARE10, 0.0, 2.0, (0.0, 0.0), 7)
    pieces = cut_domain(SQUARE10, lines, WHERE)
    assert len(pieces) == 5
    for i, (v, t) in enumerate(pieces):
        assert rel(polygon_mass_properties(v)[0], 20.0) < 1e-12
        np.testing.assert_array_equal(v, [(0, 2 * i), (10, 2 * i), (10, 2 * i + 2), (0, 2 * i + 2)])
        bottom = NO_JOINT if i == 0 else 7
        top = NO_JOINT if i == 4 else 7
        np.testing.assert_array_equal(t, [bottom, NO_JOINT, top, NO_JOINT])


def test_cut_square_by_two_crossing_sets():
    lines = jointset_lines(SQUARE10, 0.0, 2.5, (0.0, 0.0), 0) + jointset_lines(
        SQUARE10, 90.0, 2.5, (0.0, 0.0), 1
    )
    pieces = cut_domain(SQUARE10, lines, WHERE)
    assert len(pieces) == 16
    for idx, (v, t) in enumerate(pieces):
        row, col = divmod(idx, 4)  # sorted by centroid y, then x
        x0, y0 = 2.5 * col, 2.5 * row
        np.testing.assert_array_equal(
            v, [(x0, y0), (x0 + 2.5, y0), (x0 + 2.5, y0 + 2.5), (x0, y0 + 2.5)]
        )
        expected = [
            0 if row > 0 else NO_JOINT,  # bottom
            1 if col < 3 else NO_JOINT,  # right
            0 if row < 3 else NO_JOINT,  # top
            1 if col > 0 else NO_JOINT,  # left
        ]
        np.testing.assert_array_equal(t, expected)


def test_cut_concave_slope_by_inclined_set():
    lines = jointset_lines(SLOPE, 60.0, 3.0, (1.0, 0.0), 2) + [
        JointLine(point=(0.0, 14.0), angle=-5.0, joint=4)
    ]
    pieces = cut_domain(SLOPE, lines, WHERE)
    domain_area = polygon_mass_properties(SLOPE)[0]
    assert rel(sum(polygon_mass_properties(v)[0] for v, _ in pieces), domain_area) < 1e-12
    assert len(pieces) > len(lines)
    n_tagged = 0
    for v, t in pieces:
        assert signed_area(v) > 0
        assert not poly_mod._collinear_mask(v).any()
        for k, (a, b) in enumerate(edges(v)):
            hits = [ln.joint for ln in lines if on_line(a, b, ln)]
            assert t[k] == (hits[0] if hits else NO_JOINT)
            n_tagged += bool(hits)
    assert n_tagged > 2 * len(lines)
    # A concave piece remains concave and can be split: every piece still covers exactly.
    for v, t in pieces:
        check_pieces(v, t, convex_pieces(v, t, WHERE))


def test_cut_without_lines_and_with_missing_line():
    ((v, t),) = cut_domain(SQUARE10, [], WHERE)
    np.testing.assert_array_equal(v, SQUARE10)
    np.testing.assert_array_equal(t, [NO_JOINT] * 4)
    far = JointLine(point=(0.0, 50.0), angle=0.0, joint=0)
    assert len(cut_domain(SQUARE10, [far], WHERE)) == 1
    with pytest.raises(SceneError, match="expected a JointLine"):
        cut_domain(SQUARE10, [(0.0, 0.0, 0.0)], WHERE)


def test_cut_is_deterministic():
    lines = jointset_lines(SLOPE, 60.0, 3.0, (1.0, 0.0), 0) + jointset_lines(
        SLOPE, -20.0, 4.0, (0.0, 3.0), 1
    )
    a = cut_domain(SLOPE, lines, WHERE)
    b = cut_domain(np.array(SLOPE[::-1]), list(lines), WHERE)  # other orientation, same domain
    assert len(a) == len(b)
    for (va, ta), (vb, tb) in zip(a, b, strict=True):
        np.testing.assert_array_equal(va, vb)
        np.testing.assert_array_equal(ta, tb)
