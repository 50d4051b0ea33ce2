"""3D narrow phase: every contact type against hand-computed patches, rigid-motion and
block-order invariance, determinism, the joint rule, and the persisted-axis rule against a
brute-force separating-axis search."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from shapely.geometry import Polygon

from rockdem.contact.narrowphase3d import ContactDetector3D
from rockdem.contact.patch3d import LINE_WIDTH, POINT_AREA
from rockdem.core.layout import CI_BLOCK_A, CI_BLOCK_B, CI_JOINT, CI_KIND, CI_VERTEX
from rockdem.core.layout3d import (
    CG3_AREA,
    CG3_GAP,
    CG3_NX,
    CG3_NZ,
    CG3_PX,
    CG3_PZ,
    KIND3_EDGE_EDGE,
    KIND3_VERTEX_FACE,
    subcontact_key,
)
from rockdem.geometry.blocks3d import assemble_blocks3d
from rockdem.geometry.polyhedron import (
    PolyhedronGeometry,
    box_polyhedron,
    polyhedron_from_points,
)

TOL = 2e-3
DELTA = 1e-3  # overlap of the hand-built configurations (m)


def blocks_of(polys, tags=None, kind=None):
    """Blocks3D of one-piece blocks given as (vertices world (m, 3), faces)."""
    geoms = []
    for i, (v, faces) in enumerate(polys):
        t = np.full(len(faces), -1, np.int64) if tags is None else np.asarray(tags[i], np.int64)
        geoms.append(PolyhedronGeometry(f"b{i}", [(np.asarray(v, float), faces, t)]))
    nb = len(polys)
    k = np.zeros(nb, np.int8) if kind is None else np.asarray(kind, np.int8)
    return assemble_blocks3d(geoms, np.full(nb, 2500.0), np.zeros(nb, np.int64), k, 0.0)


def poses(blocks):
    return np.hstack([blocks.centroid, blocks.orientation])


def detect(blocks, pos=None, **kw):
    d = ContactDetector3D(blocks, TOL, 0.01, **kw)
    n = d.detect(poses(blocks) if pos is None else pos)
    return d.contacts.cint[:n].copy(), d.contacts.cgeo[:n].copy(), d


def wedge(x0, x1, apex_up=True, along="x", z=0.0):
    """Triangular prism of height 1 and base width 2 with its ridge on the line z (apex up) or
    its ridge at z with the base above (apex down), ridge along x or y from x0 to x1."""
    s = -1.0 if apex_up else 1.0
    pts = []
    for a in (x0, x1):
        pts += [(a, 0.0, z), (a, -1.0, z + s), (a, 1.0, z + s)]
    pts = np.array(pts)
    if along == "y":
        pts = pts[:, [1, 0, 2]]
    return polyhedron_from_points(pts)


def wedge_size(length):
    """√(mean face area) of a wedge of ridge length ``length``: 2 ends of 1 m², two slopes of
    √2 · length, the base 2 · length."""
    return np.sqrt((1.0 + 1.0 + 2 * length * np.sqrt(2.0) + 2.0 * length) / 5.0)


def random_rigid(rng):
    return Rotation.random(random_state=rng), rng.uniform(-20.0, 20.0, 3)


def moved(pos, rot, t):
    out = pos.copy()
    out[:, :3] = rot.apply(pos[:, :3]) + t
    q = (rot * Rotation.from_quat(pos[:, [4, 5, 6, 3]])).as_quat()
    out[:, 3] = q[:, 3]
    out[:, 4:] = q[:, :3]
    return out


def test_vertex_face():
    """A cube standing on a corner (body diagonal vertical) with its lowest vertex DELTA into a
    large base: one vertex–face row owned by the cube, normal +z from the base to the cube."""
    v, f = box_polyhedron((-0.5, -0.5, -0.5), (0.5, 0.5, 0.5))
    rot, _ = Rotation.align_vectors([[0, 0, -1]], [[1, 1, 1]])
    cube = rot.apply(v)
    cube += [0.3, 0.2, -DELTA - cube[:, 2].min()]
    base = box_polyhedron((-2, -2, -1), (2, 2, 0))
    b = blocks_of([base, (cube, f)])
    cint, cgeo, _ = detect(b)
    assert len(cint) == 1
    low = int(np.argmin(cube[:, 2]))
    assert cint[0, CI_VERTEX] == subcontact_key(KIND3_VERTEX_FACE, 8 + low, 0)
    assert cint[0, CI_KIND] == KIND3_VERTEX_FACE
    assert (cint[0, CI_BLOCK_A], cint[0, CI_BLOCK_B]) == (1, 0)
    np.testing.assert_allclose(cgeo[0, CG3_NX : CG3_NZ + 1], [0, 0, 1], atol=1e-14)
    np.testing.assert_allclose(cgeo[0, CG3_GAP], -DELTA, rtol=1e-10)
    np.testing.assert_allclose(cgeo[0, CG3_PX : CG3_PZ + 1], [0.3, 0.2, -DELTA / 2], atol=1e-12)
    np.testing.assert_allclose(cgeo[0, CG3_AREA], POINT_AREA * 1.0, rtol=1e-12)  # ℓ = 1 m


def test_edge_edge_crossing():
    """Ridge along x (apex up) under a ridge along y (apex down), DELTA apart: one edge–edge
    row at the crossing, normal −z (from the upper piece B to the lower piece A)."""
    lower = wedge(-1.0, 1.0, apex_up=True)
    upper = wedge(-1.0, 1.0, apex_up=False, along="y", z=-DELTA)
    b = blocks_of([lower, upper])
    cint, cgeo, _ = detect(b)
    assert len(cint) == 1
    assert cint[0, CI_KIND] == KIND3_EDGE_EDGE
    assert (cint[0, CI_BLOCK_A], cint[0, CI_BLOCK_B]) == (0, 1)
    np.testing.assert_allclose(cgeo[0, CG3_NX : CG3_NZ + 1], [0, 0, -1], atol=1e-14)
    np.testing.assert_allclose(cgeo[0, CG3_GAP], -DELTA, rtol=1e-10)
    np.testing.assert_allclose(cgeo[0, CG3_PX : CG3_PZ + 1], [0, 0, -DELTA / 2], atol=1e-12)
    np.testing.assert_allclose(cgeo[0, CG3_AREA], POINT_AREA * wedge_size(2.0) ** 2, rtol=1e-12)


def test_edge_edge_parallel():
    """Two collinear ridges DELTA apart (within the tolerance) on 0.5 ≤ x ≤ 1: the two ends of
    the overlap, each half of the segment area L · LINE_WIDTH · ℓ. (Overlapping, 90° ridges
    would separate sideways, along their parallel slopes: that is a face–face contact.)"""
    lower = wedge(-1.0, 1.0, apex_up=True)
    upper = wedge(0.5, 2.5, apex_up=False, z=DELTA)
    b = blocks_of([lower, upper])
    cint, cgeo, _ = detect(b)
    assert len(cint) == 2
    order = np.argsort(cgeo[:, CG3_PX])
    np.testing.assert_allclose(cgeo[order, CG3_PX], [0.5, 1.0], atol=1e-12)
    np.testing.assert_allclose(cgeo[:, CG3_PZ], DELTA / 2, atol=1e-12)
    np.testing.assert_allclose(cgeo[:, CG3_GAP], DELTA, rtol=1e-10)
    np.testing.assert_allclose(cgeo[:, CG3_AREA], 0.5 * 0.5 * LINE_WIDTH * wedge_size(2.0))
    assert set(cint[:, CI_KIND]) == {KIND3_VERTEX_FACE}
    # The end at x = 1 is A's vertex (normal −z), the end at x = 0.5 is B's (rows swapped, +z).
    np.testing.assert_allclose(cgeo[order, CG3_NZ], [1.0, -1.0], atol=1e-14)


def test_edge_face_clipped():
    """A ridge (apex down) lying DELTA into a base's top face, half over the base's edge x = 2:
    one vertex–face row at the ridge's inner end and one edge–edge row where it leaves the face."""
    base = box_polyhedron((-2, -2, -1), (2, 2, 0))
    upper = wedge(1.5, 3.5, apex_up=False, z=-DELTA)
    b = blocks_of([base, upper])
    cint, cgeo, _ = detect(b)
    assert len(cint) == 2
    order = np.argsort(cgeo[:, CG3_PX])
    np.testing.assert_allclose(cgeo[order, CG3_PX], [1.5, 2.0], atol=1e-12)
    assert list(cint[order, CI_KIND]) == [KIND3_VERTEX_FACE, KIND3_EDGE_EDGE]
    np.testing.assert_allclose(cgeo[:, CG3_GAP], -DELTA, rtol=1e-10)
    ell = min(wedge_size(2.0), np.sqrt(8.0))
    np.testing.assert_allclose(cgeo[:, CG3_AREA], 0.5 * 0.5 * LINE_WIDTH * ell, rtol=1e-12)
    np.testing.assert_allclose(cgeo[:, CG3_PZ], -DELTA / 2, atol=1e-12)


def _check_patch(cgeo, area, centroid):
    a = cgeo[:, CG3_AREA]
    assert np.all(a > 0)
    np.testing.assert_allclose(a.sum(), area, rtol=1e-12)
    # Uniform pressure: the shares' first moment is the patch's (exact moment).
    np.testing.assert_allclose(a @ cgeo[:, CG3_PX : CG3_PX + 2] / a.sum(), centroid, atol=1e-12)


def test_face_face_partial_overlap():
    """Unit cubes offset by (0.5, 0.25) in plan: the 0.5 × 0.75 rectangle, four corners (one
    vertex of A, one of B, two edge crossings) of a quarter of the area each."""
    a = box_polyhedron((0, 0, 0), (1, 1, 1))
    b_ = box_polyhedron((0.5, 0.25, 1 - DELTA), (1.5, 1.25, 2 - DELTA))
    cint, cgeo, _ = detect(blocks_of([a, b_]))
    assert len(cint) == 4
    kinds = sorted(cint[:, CI_KIND])
    assert kinds == [KIND3_VERTEX_FACE, KIND3_VERTEX_FACE, KIND3_EDGE_EDGE, KIND3_EDGE_EDGE]
    np.testing.assert_allclose(cgeo[:, CG3_GAP], -DELTA, rtol=1e-10)
    np.testing.assert_allclose(cgeo[:, CG3_AREA], 0.375 / 4, rtol=1e-12)
    _check_patch(cgeo, 0.375, [0.75, 0.625])
    owner_b = cint[:, CI_BLOCK_A] == 1
    np.testing.assert_allclose(cgeo[owner_b, CG3_NZ], 1.0)
    np.testing.assert_allclose(cgeo[~owner_b, CG3_NZ], -1.0)


def test_face_face_rotated_overlap_against_shapely():
    """A square turned 30° about z over a cube's top: the patch area and centroid of shapely's
    intersection, exact resultant and moment of a uniform pressure."""
    a = box_polyhedron((0, 0, 0), (1, 1, 1))
    v, f = box_polyhedron((-0.5, -0.5, 0), (0.5, 0.5, 1))
    rot = Rotation.from_euler("z", 30, degrees=True)
    top = rot.apply(v) + [0.9, 0.8, 1 - DELTA]
    cint, cgeo, _ = detect(blocks_of([a, (top, f)]))
    ref = Polygon([(0, 0), (1, 0), (1, 1), (0, 1)]).intersection(Polygon(top[[0, 1, 3, 2], :2]))
    _check_patch(cgeo, ref.area, [ref.centroid.x, ref.centroid.y])
    assert len(cint) == len(ref.exterior.coords) - 1
    np.testing.assert_allclose(cgeo[:, CG3_GAP], -DELTA, rtol=1e-10)


def test_face_face_nested():
    """A small box standing DELTA into a cube's top face: B's four corners, area 0.3 × 0.5."""
    a = box_polyhedron((0, 0, 0), (1, 1, 1))
    small = box_polyhedron((0.3, 0.2, 1 - DELTA), (0.6, 0.7, 1.5))
    cint, cgeo, _ = detect(blocks_of([a, small]))
    assert len(cint) == 4
    assert np.all(cint[:, CI_BLOCK_A] == 1)
    np.testing.assert_allclose(cgeo[:, CG3_AREA], 0.15 / 4, rtol=1e-12)
    np.testing.assert_allclose(cgeo[:, CG3_NZ], 1.0)
    np.testing.assert_allclose(cgeo[:, CG3_GAP], -DELTA, rtol=1e-10)
    _check_patch(cgeo, 0.15, [0.45, 0.45])


def test_separated_and_within_tolerance():
    a = box_polyhedron((0, 0, 0), (1, 1, 1))
    far = box_polyhedron((0.2, 0.2, 1.01), (0.8, 0.8, 2))
    cint, _, _ = detect(blocks_of([a, far]))
    assert len(cint) == 0
    near = box_polyhedron((0.2, 0.2, 1.001), (0.8, 0.8, 2))
    cint, cgeo, _ = detect(blocks_of([a, near]))
    assert len(cint) == 4
    np.testing.assert_allclose(cgeo[:, CG3_GAP], 0.001, rtol=1e-9)


def _configs():
    """The hand-built pairs, plus two random convex polyhedra overlapping."""
    v, f = box_polyhedron((-0.5, -0.5, -0.5), (0.5, 0.5, 0.5))
    rot, _ = Rotation.align_vectors([[0, 0, -1]], [[1, 1, 1]])
    cube = rot.apply(v)
    cube += [0.3, 0.2, -DELTA - cube[:, 2].min()]
    rng = np.random.default_rng(5)
    p1 = polyhedron_from_points(rng.normal(size=(12, 3)))
    p2 = polyhedron_from_points(rng.normal(size=(12, 3)) + [1.6, 0.3, 0.2])
    return {
        "vertex_face": [box_polyhedron((-2, -2, -1), (2, 2, 0)), (cube, f)],
        "edge_cross": [wedge(-1, 1), wedge(-1, 1, apex_up=False, along="y", z=-DELTA)],
        "edge_parallel": [wedge(-1, 1), wedge(0.5, 2.5, apex_up=False, z=DELTA)],
        "edge_face": [box_polyhedron((-2, -2, -1), (2, 2, 0)), wedge(1.5, 3.5, False, z=-DELTA)],
        "face_partial": [
            box_polyhedron((0, 0, 0), (1, 1, 1)),
            box_polyhedron((0.5, 0.25, 1 - DELTA), (1.5, 1.25, 2 - DELTA)),
        ],
        "face_nested": [
            box_polyhedron((0, 0, 0), (1, 1, 1)),
            box_polyhedron((0.3, 0.2, 1 - DELTA), (0.6, 0.7, 1.5)),
        ],
        "random": [p1, p2],
    }


@pytest.mark.parametrize("name", list(_configs()))
def test_rigid_motion_invariance(name):
    """The same rows after a random rigid motion of the pair (rotation, translation up to 20 m):
    areas to 1e-12 relative; gaps, normals (rotated) and points (moved) to 1e-12 × the 1 m size.
    A gap is a difference of world coordinates: at 20 m a coordinate carries 3.6e-15 m of
    round-off, 4e-12 of a 1 mm gap, so a gap cannot be compared to 1e-12 of itself."""
    b = blocks_of(_configs()[name])
    cint, cgeo, _ = detect(b)
    assert len(cint) > 0
    rng = np.random.default_rng(hash(name) % 2**32)
    for _ in range(3):
        rot, t = random_rigid(rng)
        c2, g2, _ = detect(b, moved(poses(b), rot, t))
        np.testing.assert_array_equal(c2, cint)
        np.testing.assert_allclose(g2[:, CG3_GAP], cgeo[:, CG3_GAP], rtol=0, atol=1e-12)
        np.testing.assert_allclose(g2[:, CG3_AREA], cgeo[:, CG3_AREA], rtol=1e-12)
        np.testing.assert_allclose(
            g2[:, CG3_NX : CG3_NZ + 1], rot.apply(cgeo[:, CG3_NX : CG3_NZ + 1]), atol=1e-12
        )
        np.testing.assert_allclose(
            g2[:, CG3_PX : CG3_PZ + 1], rot.apply(cgeo[:, CG3_PX : CG3_PZ + 1]) + t, atol=1e-12
        )


def _physical(blocks, cint, cgeo):
    """Rows as (point, normal from block 'b0' to 'b1', gap, area), sorted by point."""
    rows = []
    for k in range(len(cint)):
        sign = 1.0 if blocks.names[cint[k, CI_BLOCK_B]] == "b0" else -1.0
        n = sign * cgeo[k, CG3_NX : CG3_NZ + 1]
        rows.append([*cgeo[k, CG3_PX : CG3_PZ + 1], *n, cgeo[k, CG3_GAP], cgeo[k, CG3_AREA]])
    rows = np.array(rows)
    return rows[np.lexsort(np.round(rows[:, 2::-1], 9).T)]


@pytest.mark.parametrize("name", list(_configs()))
def test_block_order_does_not_change_the_contact(name):
    polys = _configs()[name]
    b = blocks_of(polys)
    swapped = blocks_of(polys[::-1])
    swapped.names = ["b1", "b0"]
    r1 = _physical(b, *detect(b)[:2])
    r2 = _physical(swapped, *detect(swapped)[:2])
    np.testing.assert_allclose(r2, r1, rtol=1e-12, atol=1e-12)


def test_deterministic():
    b = blocks_of(_configs()["random"])
    c1, g1, _ = detect(b)
    c2, g2, _ = detect(b)
    assert np.array_equal(c1, c2) and np.array_equal(g1, g2)


def test_joint_from_face_tags_then_material_pair():
    """A tagged contacted face of B wins, then a tagged face of A, then the pair table."""
    base = box_polyhedron((-2, -2, -1), (2, 2, 0))
    top = box_polyhedron((0, 0, -DELTA), (1, 1, 1))
    pj = np.array([[7]])
    untagged = np.full(6, -1)
    base_tags = untagged.copy()
    base_tags[5] = 3  # +z face of the base (box faces -x, +x, -y, +y, -z, +z)
    top_tags = untagged.copy()
    top_tags[4] = 4  # -z face of the top block
    for tags, joint in (
        ([untagged, untagged], 7),
        ([base_tags, untagged], 3),
        ([untagged, top_tags], 4),
        ([base_tags, top_tags], 4),  # base is A (lower index): B's contacted face first
        ([untagged, np.array([9, -1, -1, -1, -1, -1])], 7),  # a tagged side face: not along
        ([untagged, np.array([-1, -1, -1, -1, -5, -1])], 2),  # bonded face of joint 2
    ):
        b = blocks_of([base, top], tags=tags)
        cint, _, _ = detect(b, pair_joint=pj)
        assert len(cint) == 4 and np.all(cint[:, CI_JOINT] == joint), (tags, cint[:, CI_JOINT])


# --- the common plane: brute force and the persisted-axis rule ------------------------------


def brute_sat(blocks, pos, pa=0, pb=1):
    """Best separation over every face normal of A and B and every edge-pair cross product
    (no deduplication), both signs, by numpy: the reference of the separating-axis search."""
    world = []
    for p in (pa, pb):
        b = blocks.piece_block[p]
        rot = Rotation.from_quat(pos[b, [4, 5, 6, 3]])
        v = blocks.vertices[blocks.vertex_offsets[p] : blocks.vertex_offsets[p + 1]]
        f = blocks.face_normal[blocks.face_offsets[p] : blocks.face_offsets[p + 1]]
        e = blocks.edges[blocks.edge_offsets[p] : blocks.edge_offsets[p + 1]]
        d = blocks.vertices[e[:, 1]] - blocks.vertices[e[:, 0]]
        world.append((rot.apply(v) + pos[b, :3], rot.apply(f), rot.apply(d)))
    (va, fa, da), (vb, fb, db) = world
    da /= np.linalg.norm(da, axis=1)[:, None]
    db /= np.linalg.norm(db, axis=1)[:, None]
    cross = np.cross(da[:, None, :], db[None, :, :]).reshape(-1, 3)
    sn = np.linalg.norm(cross, axis=1)
    cross = cross[sn >= 1e-6] / sn[sn >= 1e-6, None]
    axes = np.vstack([fa, fb, cross])
    ha = va @ axes.T
    hb = vb @ axes.T
    s = np.maximum(ha.min(0) - hb.max(0), hb.min(0) - ha.max(0))
    return s.max()


def _random_pair(seed, offset=1.4):
    rng = np.random.default_rng(seed)
    p1 = polyhedron_from_points(rng.normal(size=(10, 3)))
    p2 = polyhedron_from_points(rng.normal(size=(10, 3)) * [1.0, 0.6, 1.2] + [offset, 0, 0])
    return blocks_of([p1, p2])


@pytest.mark.parametrize("seed", range(8))
def test_full_search_is_the_brute_force_maximum(seed):
    """First detection (a full search) of random rotated pairs, overlapping or apart: the
    separation is the brute-force maximum over all candidate axes to 1e-12 m."""
    rng = np.random.default_rng(100 + seed)
    b = _random_pair(seed, offset=rng.uniform(0.5, 3.0))
    pos = moved(poses(b), *random_rigid(rng))
    pos[1, 3:] = Rotation.random(random_state=rng).as_quat()[[3, 0, 1, 2]]
    d = ContactDetector3D(b, 10.0, 0.0)
    d.detect(pos)
    assert d.stats[0] == 1
    np.testing.assert_allclose(d.pairs.pf[0, 8], brute_sat(b, pos), rtol=0, atol=1e-12)


@pytest.mark.parametrize("seed", range(3))
def test_persisted_axis_never_misses_by_more_than_the_axis_tolerance(seed):
    """A random pair tumbling slowly through 400 steps: the separation used is always a true
    axis value (≤ the brute-force best) and never more than ``axis_tol`` below the best, the
    full search runs in a minority of steps, and keeping the first axis forever would miss by
    more than the tolerance (so the check can fail)."""
    rng = np.random.default_rng(seed)
    b = _random_pair(seed, offset=1.2)
    pos = poses(b)
    axis_tol = 1e-3
    d = ContactDetector3D(b, 0.5, 1e6, axis_tol=axis_tol)
    d.detect(pos)
    n0 = d.pairs.pf[0, 9:12].copy()
    worst_naive = 0.0
    spin = Rotation.from_rotvec(rng.normal(size=3) * 5e-5)
    for _ in range(400):
        pos[1, :3] += rng.normal(size=3) * 2e-5
        q = (spin * Rotation.from_quat(pos[1, [4, 5, 6, 3]])).as_quat()
        pos[1, 3:] = q[[3, 0, 1, 2]]
        d.detect(pos)
        used = d.pairs.pf[0, 8]
        best = brute_sat(b, pos)
        assert used <= best + 1e-12
        assert best - used <= axis_tol + 1e-12
        w = _world_vertices(b, pos)
        naive = max((w[0] @ n0).min() - (w[1] @ n0).max(), (w[1] @ n0).min() - (w[0] @ n0).max())
        worst_naive = max(worst_naive, best - naive)
    full, kept = d.stats[0], d.stats[1]
    assert full + kept == 401 and kept > full
    assert worst_naive > axis_tol


def _world_vertices(b, pos):
    out = []
    for p in range(2):
        rot = Rotation.from_quat(pos[p, [4, 5, 6, 3]])
        v = b.vertices[b.vertex_offsets[p] : b.vertex_offsets[p + 1]]
        out.append(rot.apply(v) + pos[p, :3])
    return out


def test_pair_state_survives_pair_rebuilds():
    """A detector rebuilding its pair list every step (tiny margin, the state carried by pair
    code) gives bit for bit the contacts of one that never rebuilds."""
    rng = np.random.default_rng(3)
    polys = [box_polyhedron((0, 0, 0), (1, 1, 1))]
    polys += [box_polyhedron((x, 0.1, 1 - DELTA), (x + 0.45, 0.9, 1.6)) for x in (0.0, 0.5)]
    b = blocks_of(polys)
    pos = poses(b)
    tight = ContactDetector3D(b, TOL, 1e-9)
    loose = ContactDetector3D(b, TOL, 1.0)
    for _ in range(20):
        pos[1:, :3] += rng.normal(size=(2, 3)) * 1e-5
        n1 = tight.detect(pos)
        n2 = loose.detect(pos)
        assert n1 == n2 == 8
        assert np.array_equal(tight.contacts.cgeo[:n1], loose.contacts.cgeo[:n2])
        assert np.array_equal(tight.contacts.cint[:n1], loose.contacts.cint[:n2])
    assert tight.rebuilds == 20 and loose.rebuilds == 1
