"""3D world geometry and broad phase: rotation of the piece geometry, the hash grid against
brute force, buffer overflow reporting, the Verlet rebuild rule."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from rockdem.contact.broadphase3d import (
    find_pairs3d,
    needs_rebuild3d,
    piece_boxes3d,
    piece_grid3d,
)
from rockdem.contact.buffers3d import grid_scratch3d, pack_pieces3d, world_arrays
from rockdem.contact.sat3d import world_geometry3d
from rockdem.core.codes import FIXED, FREE
from rockdem.geometry.blocks3d import assemble_blocks3d
from rockdem.geometry.polyhedron import PolyhedronGeometry, box_polyhedron


def _geom(name, boxes):
    pieces = []
    for lo, hi in boxes:
        v, f = box_polyhedron(lo, hi)
        pieces.append((v, f, np.full(6, -1, np.int64)))
    return PolyhedronGeometry(name, pieces)


def _scene(rng, n=300):
    """n random boxes (sizes 0.1–0.5 m) in a 6 m cube, a large fixed base and a large fixed
    wall (out of the grid), one two-piece block, some fixed small blocks."""
    geoms = [_geom("base", [((-1, -1, -1.0), (7, 7, 0.05))])]
    geoms.append(_geom("wall", [((-1, -1, 0), (0.05, 7, 7))]))
    geoms.append(_geom("pair", [((2, 2, 2), (2.3, 2.3, 2.3)), ((2.3, 2, 2), (2.6, 2.3, 2.3))]))
    for i in range(n):
        lo = rng.uniform(0, 6, 3)
        geoms.append(_geom(f"b{i}", [(lo, lo + rng.uniform(0.1, 0.5, 3))]))
    kind = np.full(len(geoms), FREE, np.int8)
    kind[:2] = FIXED
    kind[3:30] = FIXED
    nb = len(geoms)
    return assemble_blocks3d(geoms, np.full(nb, 2500.0), np.zeros(nb, np.int64), kind, 0.0)


def _random_poses(b, rng):
    pos = np.hstack([b.centroid, b.orientation])
    rot = Rotation.random(len(pos), random_state=rng)
    pos[:, 3:] = rot.as_quat()[:, [3, 0, 1, 2]]
    return pos


def test_world_geometry_is_the_rigid_motion_of_the_body_geometry():
    rng = np.random.default_rng(1)
    b = _scene(rng, n=20)
    geo = pack_pieces3d(b)
    world = world_arrays(geo)
    pos = _random_poses(b, rng)
    world_geometry3d(pos, geo, world)
    vw, fnw, fdw, dirw, pcw = world
    rot = Rotation.from_quat(pos[:, [4, 5, 6, 3]])
    vb = b.piece_block[np.repeat(np.arange(len(b.piece_block)), np.diff(b.vertex_offsets))]
    expect = np.einsum("bij,bj->bi", rot.as_matrix()[vb], b.vertices) + pos[vb, :3]
    np.testing.assert_allclose(vw, expect, atol=1e-13)
    # Every face vertex lies on its world plane, the normal points away from the piece centre.
    for f in range(len(fdw)):
        loop = b.face_vertices[b.face_vertex_offsets[f] : b.face_vertex_offsets[f + 1]]
        np.testing.assert_allclose(vw[loop] @ fnw[f], fdw[f], atol=1e-12)
    fp = np.repeat(np.arange(len(b.piece_block)), np.diff(b.face_offsets))
    assert np.all(np.einsum("fi,fi->f", fnw, vw[b.face_vertices[b.face_vertex_offsets[:-1]]]
                            - pcw[fp]) > 0)  # fmt: skip
    np.testing.assert_allclose(np.linalg.norm(dirw, axis=1), 1.0, atol=1e-14)
    assert dirw.shape[0] == 3 * len(b.piece_block)  # a box has 3 edge directions


def _brute_pairs(boxes, piece_block, free):
    lo, hi = boxes[:, :3], boxes[:, 3:]
    ov = np.all((lo[:, None, :] <= hi[None, :, :]) & (lo[None, :, :] <= hi[:, None, :]), axis=2)
    i, j = np.nonzero(np.triu(ov, 1))
    keep = (piece_block[i] != piece_block[j]) & (free[i] | free[j])
    return i[keep] * len(boxes) + j[keep]


def test_hash_grid_finds_exactly_the_overlapping_boxes():
    rng = np.random.default_rng(7)
    b = _scene(rng)
    geo = pack_pieces3d(b)
    world = world_arrays(geo)
    world_geometry3d(_random_poses(b, rng), geo, world)
    npc = len(b.piece_block)
    pad = np.full(npc, 0.01)
    boxes = np.zeros((npc, 6))
    piece_boxes3d(world[0], b.vertex_offsets, pad, boxes)
    is_large, cell = piece_grid3d(world[0], b.vertex_offsets, pad)
    assert is_large[0] and is_large[1] and not np.any(is_large[2:])
    free = b.kind[b.piece_block] == FREE
    pairs = np.zeros((5000, 2), np.int64)
    codes = np.zeros(5000, np.int64)
    n = find_pairs3d(boxes, b.piece_block, free, is_large, cell, pairs, codes, grid_scratch3d(4000))
    expect = _brute_pairs(boxes, b.piece_block, free)
    assert n == len(expect) > 100
    np.testing.assert_array_equal(codes[:n], expect)  # sorted by code
    np.testing.assert_array_equal(pairs[:n, 0] * npc + pairs[:n, 1], expect)
    assert np.all(pairs[:n, 0] < pairs[:n, 1])
    # Overflow: the count of pairs, or minus the entries needed, and nothing else.
    small = np.zeros((10, 2), np.int64)
    assert find_pairs3d(
        boxes, b.piece_block, free, is_large, cell, small, np.zeros(10, np.int64),
        grid_scratch3d(4000),
    ) == n  # fmt: skip
    m = find_pairs3d(boxes, b.piece_block, free, is_large, cell, pairs, codes, grid_scratch3d(16))
    assert m < -16
    assert find_pairs3d(
        boxes, b.piece_block, free, is_large, cell, pairs, codes, grid_scratch3d(-m)
    ) == n  # fmt: skip


def test_rebuild_rule_translation_and_rotation():
    """|Δc| + θ r against margin / 2; fixed blocks never trigger."""
    ref = np.array([[0, 0, 0, 1.0, 0, 0, 0], [5, 0, 0, 1.0, 0, 0, 0]])
    radius = np.array([2.0, 2.0])
    kind = np.array([FREE, FIXED], np.int8)
    half = 0.005
    pos = ref.copy()
    pos[0, :3] = [0.003, 0.0, 0.0039]  # |Δc| = 0.00492
    assert not needs_rebuild3d(pos, ref, radius, kind, half)
    pos[0, 2] = 0.0041  # |Δc| = 0.00508
    assert needs_rebuild3d(pos, ref, radius, kind, half)
    for theta, expect in ((0.99 * half / 2.0, False), (1.01 * half / 2.0, True)):
        pos = ref.copy()
        q = Rotation.from_rotvec([0.3, -0.4, 0.866] / np.linalg.norm([0.3, -0.4, 0.866]) * theta)
        pos[0, 3:] = q.as_quat()[[3, 0, 1, 2]]
        assert needs_rebuild3d(pos, ref, radius, kind, half) == expect
        pos[0, 3:] *= -1.0  # the same rotation
        assert needs_rebuild3d(pos, ref, radius, kind, half) == expect
    pos = ref.copy()
    pos[1, :3] += 1.0  # a fixed block moved: ignored
    assert not needs_rebuild3d(pos, ref, radius, kind, half)
