"""Tests of rockdem.geometry.cutting3d: clipping, joint planes and sets, domain cutting."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from rockdem.core.codes import FREE
from rockdem.core.errors import SceneError
from rockdem.geometry.blocks3d import assemble_blocks3d
from rockdem.geometry.cutting3d import (
    JointPlane3D,
    JointSet3D,
    _families,
    bonded_joint,
    bonded_tag,
    clip_convex_polyhedron,
    cut_domain3d,
    is_bonded,
    joint_plane_normal,
    split_by_family,
)
from rockdem.geometry.polyhedron import (
    NO_JOINT,
    box_polyhedron,
    polyhedron_from_points,
    polyhedron_mass_properties,
    validate_polyhedron,
)

CUBE10 = box_polyhedron([0, 0, 0], [10, 10, 10])
ORTHO = [
    JointSet3D(0.0, 0.0, 2.5, (0, 0, 0), 0),  # horizontal
    JointSet3D(90.0, 90.0, 2.5, (0, 0, 0), 1),  # vertical, normal east
    JointSet3D(90.0, 0.0, 2.5, (0, 0, 0), 2),  # vertical, normal north
]


def _volume(piece):
    return polyhedron_mass_properties(piece[0], piece[1])[0]


def _face_planes(v, f):
    p = v[f]
    r = p - p.mean(axis=0)
    n = np.cross(r, np.roll(r, -1, axis=0)).sum(axis=0)
    return n / np.linalg.norm(n), p


def _check_all_valid(geoms):
    for g in geoms:
        v, f, t = g.pieces[0]
        assert len(t) == len(f)
        validate_polyhedron(v, f, g.name)


# ------------------------------------------------------------------ clipping


def test_clip_cube_hexagonal_section():
    v, f = box_polyhedron([0, 0, 0], [1, 1, 1])
    tags = np.full(6, NO_JOINT)
    n = np.ones(3) / math.sqrt(3.0)
    below, above = clip_convex_polyhedron(v, f, tags, n, 1.5 / math.sqrt(3.0), 7, 1e-12)
    for part, outward in ((below, n), (above, -n)):
        validate_polyhedron(part[0], part[1], "half")
        assert _volume(part) == pytest.approx(0.5, rel=1e-14)
        assert part[2][-1] == 7 and np.all(part[2][:-1] == NO_JOINT)
        nf, pts = _face_planes(part[0], part[1][-1])
        np.testing.assert_allclose(nf, outward, atol=1e-15)
        assert len(pts) == 6
        area = polyhedron_mass_properties  # noqa: F841 (area from Newell below)
        r = pts - pts.mean(axis=0)
        hex_area = 0.5 * np.linalg.norm(np.cross(r, np.roll(r, -1, axis=0)).sum(axis=0))
        assert hex_area == pytest.approx(3.0 * math.sqrt(3.0) / 4.0, rel=1e-14)


def test_clip_through_vertices_and_misses():
    v, f = box_polyhedron([0, 0, 0], [1, 1, 1])
    tags = np.full(6, NO_JOINT)
    n = np.array([1.0, -1.0, 0.0]) / math.sqrt(2.0)  # the diagonal plane x = y
    below, above = clip_convex_polyhedron(v, f, tags, n, 0.0, 3, 1e-12)
    for part in (below, above):
        validate_polyhedron(part[0], part[1], "prism")
        assert len(part[0]) == 6 and len(part[1]) == 5
        assert _volume(part) == pytest.approx(0.5, rel=1e-14)
    lo, hi = clip_convex_polyhedron(v, f, tags, np.array([0, 0, 1.0]), 2.0, 3, 1e-12)
    assert hi is None and lo[0] is v
    lo, hi = clip_convex_polyhedron(v, f, tags, np.array([0, 0, 1.0]), 1.0 + 1e-13, 3, 1e-12)
    assert hi is None  # touching a face within the tolerance cuts nothing


def test_clip_random_hulls_conserves_volume_and_centroid():
    """Random convex hulls by random planes: both halves are valid convex polyhedra whose
    volumes and first moments add up to the whole's (1e-12 relative)."""
    rng = np.random.default_rng(2024)
    for _ in range(25):
        v, f = polyhedron_from_points(rng.normal(size=(rng.integers(6, 30), 3)))
        vol, cen, _ = polyhedron_mass_properties(v, f)
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        d = float(n @ cen + rng.uniform(-0.3, 0.3))
        below, above = clip_convex_polyhedron(v, f, np.zeros(len(f), np.int64), n, d, 5, 1e-12)
        parts = [p for p in (below, above) if p is not None]
        moments = np.zeros(3)
        total = 0.0
        for p in parts:
            validate_polyhedron(p[0], p[1], "half")
            pv, pc, _ = polyhedron_mass_properties(p[0], p[1])
            total += pv
            moments += pv * pc
        assert total == pytest.approx(vol, rel=1e-12)
        np.testing.assert_allclose(moments, vol * cen, atol=1e-12 * vol * 3.0)
        for p, sign in ((below, 1.0), (above, -1.0)):  # each half on its side of the plane
            assert np.all(sign * (p[0] @ n - d) <= 1e-12)


# ------------------------------------------------------------------ orientation


def test_joint_plane_normal_convention():
    np.testing.assert_array_equal(joint_plane_normal(0, 123), [0, 0, 1])
    np.testing.assert_array_equal(joint_plane_normal(90, 90), [1, 0, 0])
    np.testing.assert_array_equal(joint_plane_normal(90, 180), [0, -1, 0])
    d, a = math.radians(35), math.radians(120)
    n = joint_plane_normal(35, 120)
    np.testing.assert_allclose(
        n, [math.sin(d) * math.sin(a), math.sin(d) * math.cos(a), math.cos(d)]
    )
    dip_vec = np.array([math.cos(d) * math.sin(a), math.cos(d) * math.cos(a), -math.sin(d)])
    assert n @ dip_vec == pytest.approx(0.0, abs=1e-16)
    assert np.linalg.norm(n) == pytest.approx(1.0, abs=3e-16)
    # the dip vector is the steepest descent: no horizontal line of the plane descends
    strike = np.cross(n, dip_vec)
    assert strike[2] == pytest.approx(0.0, abs=1e-16)
    with pytest.raises(SceneError, match="dip 95"):
        joint_plane_normal(95, 0)


# ------------------------------------------------------------------ domains


def test_cube_three_orthogonal_sets_64_blocks():
    geoms = cut_domain3d(CUBE10, ORTHO)
    assert len(geoms) == 64
    _check_all_valid(geoms)
    for g in geoms:
        v, f, t = g.pieces[0]
        assert _volume(g.pieces[0]) == pytest.approx(15.625, rel=1e-14)
        for face, tag in zip(f, t, strict=True):
            n, p = _face_planes(v, face)
            axis = int(np.argmax(np.abs(n)))
            coord = p[0, axis]
            if tag == NO_JOINT:
                assert coord in (0.0, 10.0)
            else:
                assert tag == {2: 0, 0: 1, 1: 2}[axis] and coord in (2.5, 5.0, 7.5)
    # stable names: sorted by (z, y, x) of the vertex mean
    means = np.array([g.pieces[0][0].mean(axis=0) for g in geoms])
    np.testing.assert_allclose(means[0], [1.25, 1.25, 1.25])
    np.testing.assert_allclose(means[1], [3.75, 1.25, 1.25])
    assert geoms[5].name == "b5"


def _oblique_sets():
    return [
        JointSet3D(35.0, 120.0, 1.5, (1.0, 2.0, 3.0), 0),
        JointSet3D(80.0, 10.0, 2.0, (0.3, 0.0, 0.0), 1),
        JointSet3D(60.0, 250.0, 3.0, (0.0, 0.7, 0.0), 2),
        JointSet3D(20.0, 300.0, 4.0, (0.0, 0.0, 0.1), 3),  # 4th set: cut piece by piece
    ]


def test_oblique_set_faces_on_its_planes_and_volume_conserved():
    sets = _oblique_sets()
    geoms = cut_domain3d(CUBE10, sets)
    _check_all_valid(geoms)
    total = sum(_volume(g.pieces[0]) for g in geoms)
    assert total == pytest.approx(1000.0, rel=1e-12)
    tol = 1e-9 * math.sqrt(300.0)
    seen = set()
    for g in geoms:
        v, f, t = g.pieces[0]
        for face, tag in zip(f, t, strict=True):
            _, p = _face_planes(v, face)
            if tag == NO_JOINT:  # on the cube's boundary
                assert np.all(
                    np.isclose(p, 0.0, atol=tol) | np.isclose(p, 10.0, atol=tol), axis=0
                ).any()
                continue
            js = sets[tag]
            n = joint_plane_normal(js.dip, js.dip_direction)
            k = (p @ n - n @ np.array(js.origin)) / js.spacing
            assert np.abs(k - np.round(k)).max() * js.spacing < tol  # on a plane of its set
            assert np.ptp(np.round(k)) == 0  # all vertices on the same plane
            seen.add(int(tag))
    assert seen == {0, 1, 2, 3}


def test_cells_and_piece_by_piece_cutting_agree():
    """The cell enumeration (3 sets at once) and slab-by-slab clipping give the same blocks."""
    sets = _oblique_sets()[:3]
    geoms = cut_domain3d(CUBE10, sets)
    dv = CUBE10[0].astype(float)
    pieces = [(dv, CUBE10[1], np.full(6, NO_JOINT))]
    for fam in _families(sets, dv, 1e-10 * math.sqrt(300.0), np.zeros(3)):
        pieces = split_by_family(pieces, fam, 1e-10 * math.sqrt(300.0))
    assert len(pieces) == len(geoms)
    key = lambda ps: sorted((round(_volume(p), 9), tuple(np.round(p[0].mean(0), 9))) for p in ps)  # noqa: E731
    assert key(pieces) == key([g.pieces[0] for g in geoms])


def test_hull_domain_volume_conserved_and_assembles():
    rng = np.random.default_rng(11)
    domain = polyhedron_from_points(rng.normal(scale=4.0, size=(30, 3)))
    vol = polyhedron_mass_properties(*domain)[0]
    geoms = cut_domain3d(domain, ORTHO[:2] + [JointSet3D(50, 200, 1.7, (0, 0, 0), 2)])
    _check_all_valid(geoms)
    n = len(geoms)
    blocks = assemble_blocks3d(
        geoms, np.full(n, 2000.0), np.zeros(n, np.int64), np.full(n, FREE, np.int8), 0.0
    )
    assert blocks.volume.sum() == pytest.approx(vol, rel=1e-12)
    assert np.all(blocks.volume > 0)


def test_single_set_and_single_plane():
    geoms = cut_domain3d(CUBE10, [JointSet3D(0.0, 0.0, 3.0, (0, 0, 1.0), 4)])
    assert sorted(round(_volume(g.pieces[0]), 12) for g in geoms) == [100.0, 300.0, 300.0, 300.0]
    geoms = cut_domain3d(CUBE10, [JointPlane3D((5.0, 5.0, 5.0), 45.0, 0.0, 0)])
    assert [round(_volume(g.pieces[0]), 12) for g in geoms] == [500.0, 500.0]
    assert len(cut_domain3d(CUBE10, [])) == 1


def test_scattered_spacing_deterministic_and_mean():
    js = JointSet3D(0.0, 0.0, 0.1, (0, 0, 5.0), 0, spacing_scatter=0.5, seed=7)
    a = cut_domain3d(box_polyhedron([0, 0, 0], [1, 1, 100]), [js])
    b = cut_domain3d(box_polyhedron([0, 0, 0], [1, 1, 100]), [js])
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x.pieces[0][0], y.pieces[0][0])
        np.testing.assert_array_equal(x.pieces[0][2], y.pieces[0][2])
        assert x.pieces[0][1] == y.pieces[0][1]
    other = cut_domain3d(
        box_polyhedron([0, 0, 0], [1, 1, 100]), [JointSet3D(0, 0, 0.1, (0, 0, 5.0), 0, 0.5, seed=8)]
    )
    assert len(other) != len(a) or any(
        not np.array_equal(x.pieces[0][0], y.pieces[0][0]) for x, y in zip(a, other, strict=True)
    )
    # inner slabs (not touching the domain's ends) of a 200 m column, ~2000 of them:
    # mean 0.1 m within 4 σ/√n (σ = 0.05 m), coefficient of variation 0.5 within 0.05
    column = cut_domain3d(box_polyhedron([0, 0, 0], [1, 1, 200]), [js])
    thick = np.array([np.ptp(g.pieces[0][0][:, 2]) for g in column])[1:-1]
    assert len(thick) > 1800
    assert abs(thick.mean() - 0.1) < 4 * 0.05 / math.sqrt(len(thick))
    assert abs(thick.std() / thick.mean() - 0.5) < 0.05


def test_finite_disc_joint_faces_bonded_outside():
    disc = JointPlane3D((5.0, 5.0, 5.0), 0.0, 0.0, 3, radius=3.0)
    grid = [JointSet3D(90.0, 90.0, 2.0, (0, 0, 0), 1), JointSet3D(90.0, 0.0, 2.0, (0, 0, 0), 2)]
    geoms = cut_domain3d(CUBE10, [disc, *grid])
    assert len(geoms) == 50
    on_plane = {3: 0, bonded_tag(3): 0}
    for g in geoms:
        v, f, t = g.pieces[0]
        for face, tag in zip(f, t, strict=True):
            p = v[face]
            if np.all(p[:, 2] == 5.0):
                c = p.mean(axis=0)
                inside = (c[0] - 5.0) ** 2 + (c[1] - 5.0) ** 2 <= 9.0
                assert tag == (3 if inside else bonded_tag(3))
                on_plane[int(tag)] += 1
            else:
                assert not is_bonded(tag) and tag != 3
    # 25 squares 2 m × 2 m centred at (5 + dx, 5 + dy), dx, dy in {0, ±2, ±4}: inside r = 3 m
    # are dx² + dy² <= 9, i.e. |dx|, |dy| <= 2 (9 squares); each face is counted twice (2 sides)
    assert on_plane == {3: 18, bonded_tag(3): 32}
    assert bonded_joint(bonded_tag(3)) == 3 and bonded_tag(0) == -3


def test_finite_set_in_cells_path_tags_by_face_centroid():
    finite = JointSet3D(0.0, 0.0, 2.5, (0, 0, 0), 0, radius=4.0)
    geoms = cut_domain3d(CUBE10, [finite, *ORTHO[1:]])
    assert len(geoms) == 64
    for g in geoms:
        v, f, t = g.pieces[0]
        for face, tag in zip(f, t, strict=True):
            p = v[face]
            if np.ptp(p[:, 2]) == 0 and p[0, 2] in (2.5, 5.0, 7.5):
                c = p.mean(axis=0)
                inside = (c[0] - 0.0) ** 2 + (c[1] - 0.0) ** 2 <= 16.0  # disc centred on the
                assert tag == (0 if inside else bonded_tag(0))  # origin's projection


def test_refusal_before_cutting():
    tiny = [JointSet3D(js.dip, js.dip_direction, 0.001, js.origin, js.joint) for js in ORTHO]
    t0 = time.perf_counter()
    with pytest.raises(SceneError, match=r"about 1e\+12 blocks.*max_blocks = 1000000"):
        cut_domain3d(CUBE10, tiny)
    assert time.perf_counter() - t0 < 1.0
    with pytest.raises(SceneError, match="about 64 blocks"):
        cut_domain3d(CUBE10, ORTHO, max_blocks=63)
    assert len(cut_domain3d(CUBE10, ORTHO, max_blocks=64)) == 64


def test_bad_input_named():
    v, f = CUBE10
    with pytest.raises(SceneError, match="block 'domain': faces are oriented inward"):
        cut_domain3d((v, [x[::-1] for x in f]), ORTHO)
    with pytest.raises(SceneError, match=r"sets\[1\].spacing = 0"):
        cut_domain3d(CUBE10, [ORTHO[0], JointSet3D(0, 0, 0.0, (0, 0, 0), 1)])
    with pytest.raises(SceneError, match=r"sets\[0\] is a tuple"):
        cut_domain3d(CUBE10, [(0, 0, 1.0)])
    with pytest.raises(SceneError, match=r"sets\[0\].radius"):
        cut_domain3d(CUBE10, [JointPlane3D((0, 0, 1.0), 0, 0, 0, radius=-1.0)])


def _check_tags(geoms, sets, domain, tol):
    """Every face's tag agrees with where it lies: a domain face (-1), a plane of its set
    (joint), inside that plane's disc (joint) or outside it (bonded)."""
    dv, dfaces = domain
    dplanes = [_face_planes(np.asarray(dv, float), f) for f in dfaces]
    dplanes = [(n, float(n @ p[0])) for n, p in dplanes]
    counts = {}
    for g in geoms:
        v, f, t = g.pieces[0]
        for face, tag in zip(f, t, strict=True):
            _, p = _face_planes(v, face)
            tag = int(tag)
            counts[tag] = counts.get(tag, 0) + 1
            if tag == NO_JOINT:
                assert any(np.abs(p @ n - d).max() < tol for n, d in dplanes)
                continue
            js = sets[bonded_joint(tag) if is_bonded(tag) else tag]
            n = joint_plane_normal(js.dip, js.dip_direction)
            point = np.array(js.origin if isinstance(js, JointSet3D) else js.point, float)
            h = p @ n - n @ point
            if isinstance(js, JointSet3D) and js.spacing_scatter == 0:
                h = h - js.spacing * np.round(h / js.spacing)
            assert np.abs(h).max() < tol or isinstance(js, JointSet3D) and js.spacing_scatter
            if js.radius is not None:
                r = p.mean(axis=0) - point
                r -= (r @ n) * n
                assert (r @ r <= js.radius**2) == (not is_bonded(tag))
            else:
                assert not is_bonded(tag)
    return counts


def test_finite_set_on_hull_domain_tags_resolved_after_clipping():
    rng = np.random.default_rng(5)
    domain = polyhedron_from_points(rng.uniform(-5, 5, size=(25, 3)))
    sets = [
        JointSet3D(30.0, 40.0, 1.3, (0.2, 0.1, 0.0), 0, radius=3.0),
        JointSet3D(75.0, 160.0, 1.1, (0.0, 0.0, 0.0), 1),
        JointSet3D(70.0, 280.0, 1.7, (0.0, 0.0, 0.0), 2, radius=2.5),
        JointPlane3D((0.5, 0.5, 0.5), 10.0, 200.0, 3, radius=2.0),  # piece by piece
    ]
    geoms = cut_domain3d(domain, sets)
    _check_all_valid(geoms)
    vol = polyhedron_mass_properties(*domain)[0]
    assert sum(_volume(g.pieces[0]) for g in geoms) == pytest.approx(vol, rel=1e-12)
    counts = _check_tags(geoms, sets, domain, 1e-9 * 17.3)
    for j in (0, 2, 3):  # finite joints: both kinds of face occur
        assert counts.get(j, 0) > 0 and counts.get(bonded_tag(j), 0) > 0
    assert counts.get(bonded_tag(1), 0) == 0


def test_tags_of_oblique_and_orthogonal_cuts():
    _check_tags(cut_domain3d(CUBE10, _oblique_sets()), _oblique_sets(), CUBE10, 1e-9 * 17.3)
    _check_tags(cut_domain3d(CUBE10, ORTHO), ORTHO, CUBE10, 1e-12)


def test_cut_invariant_under_rotation_about_the_vertical():
    """Rotating domain, set origins and dip directions by φ about z gives the same blocks."""
    phi = 27.0
    c, s = math.cos(math.radians(phi)), math.sin(math.radians(phi))
    rot = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])  # clockwise seen from above
    sets = _oblique_sets()[:3]
    turned = [
        JointSet3D(js.dip, js.dip_direction + phi, js.spacing, tuple(rot @ js.origin), js.joint)
        for js in sets
    ]
    np.testing.assert_allclose(
        joint_plane_normal(35.0, 120.0 + phi), rot @ joint_plane_normal(35.0, 120.0), atol=1e-15
    )
    a = cut_domain3d(CUBE10, sets)
    b = cut_domain3d((CUBE10[0] @ rot.T, CUBE10[1]), turned)
    assert len(a) == len(b)

    def key(geoms, r):
        out = []
        for g in geoms:
            v, f, t = g.pieces[0]
            vol, cen, _ = polyhedron_mass_properties(v, f)
            out.append((round(vol, 9), *np.round(r.T @ cen, 9), tuple(sorted(t.tolist()))))
        return sorted(out)

    assert key(a, np.eye(3)) == key(b, rot)


def test_far_from_origin_same_blocks_as_near():
    """A domain at UTM-like coordinates gives the blocks of the same domain near the origin,
    translated (cut in domain-centred coordinates)."""
    shift = np.array([512_345.0, 5_123_456.0, 1_234.0])
    sets = _oblique_sets()[:3]
    moved = [
        JointSet3D(js.dip, js.dip_direction, js.spacing, tuple(shift + js.origin), js.joint)
        for js in sets
    ]
    a = cut_domain3d(CUBE10, sets)
    b = cut_domain3d((CUBE10[0] + shift, CUBE10[1]), moved)
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        assert x.pieces[0][1] == y.pieces[0][1]
        np.testing.assert_array_equal(x.pieces[0][2], y.pieces[0][2])
        # within the float spacing of the far coordinates (ulp(5e6 m) = 9e-10 m)
        np.testing.assert_allclose(y.pieces[0][0] - shift, x.pieces[0][0], rtol=0, atol=2e-9)
