"""Tests of rockdem.geometry.polyhedron: hulls, mass properties, validation."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from rockdem.core.errors import SceneError
from rockdem.geometry.polyhedron import (
    INTERNAL_FACE,
    NO_JOINT,
    block_from_pieces,
    box_polyhedron,
    polyhedron_from_points,
    polyhedron_mass_properties,
    validate_polyhedron,
)


def _loop_normal(v, loop):
    p = v[loop]
    return 0.5 * np.cross(p, np.roll(p, -1, axis=0)).sum(axis=0)


def test_hull_of_cube_merges_coplanar_triangles_and_drops_non_corners():
    v0, _ = box_polyhedron([0, 0, 0], [2, 2, 2])
    extra = np.array([[1, 1, 1], [1, 0, 0], [1, 1, 0], [0.5, 2, 2]], float)  # in, edge, face
    v, faces = polyhedron_from_points(np.vstack([extra, v0]))
    assert len(v) == 8 and len(faces) == 6 and all(len(f) == 4 for f in faces)
    np.testing.assert_array_equal(v, v0)  # corners in order of first appearance
    centre = v.mean(axis=0)
    for f in faces:  # counter-clockwise seen from outside: loop normal points away from centre
        n = _loop_normal(v, f)
        assert np.linalg.norm(n) == pytest.approx(4.0, rel=1e-14)
        assert np.dot(n, v[f].mean(axis=0) - centre) > 0


def test_hull_refuses_flat_points():
    with pytest.raises(SceneError, match="no volume"):
        polyhedron_from_points([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]])
    with pytest.raises(SceneError, match="at least 4"):
        polyhedron_from_points([[0, 0, 0], [1, 0, 0], [0, 1, 0]])


def test_mass_properties_box_far_from_origin_and_rotation_invariance():
    a, b, c = 3.0, 1.0, 2.0
    lo = np.array([5e5, 4e6, 1e3])
    v, faces = box_polyhedron(lo, lo + [a, b, c])
    vol, cen, inertia = polyhedron_mass_properties(v, faces)
    assert vol == pytest.approx(a * b * c, rel=1e-12)
    np.testing.assert_allclose(cen, lo + [a / 2, b / 2, c / 2], rtol=1e-15)
    expected = vol / 12.0 * np.diag([b * b + c * c, a * a + c * c, a * a + b * b])
    np.testing.assert_allclose(inertia, expected, atol=1e-9 * expected.max())
    # rotated near the origin (far away, a rotated vertex is rounded to ulp(4e6 m) = 5e-10 m,
    # which alone changes the volume by ~1e-9 relative: the input's precision, not the method's)
    rot = Rotation.from_rotvec([0.3, -1.1, 0.7]).as_matrix()
    vol2, cen2, inertia2 = polyhedron_mass_properties((v - lo + [7, -3, 1]) @ rot.T, faces)
    assert vol2 == pytest.approx(vol, rel=1e-13)
    np.testing.assert_allclose(cen2, rot @ (cen - lo + [7, -3, 1]), rtol=1e-13)
    np.testing.assert_allclose(inertia2, rot @ expected @ rot.T, atol=1e-13 * expected.max())


def test_mass_properties_regular_octahedron():
    """Octahedron |x|+|y|+|z| <= 1: V = 4/3, isotropic ∫x² dV = 2/15, I = 4/15 per axis."""
    pts = np.vstack([np.eye(3), -np.eye(3)])
    v, faces = polyhedron_from_points(pts)
    assert len(faces) == 8
    vol, cen, inertia = polyhedron_mass_properties(v, faces)
    assert vol == pytest.approx(4.0 / 3.0, rel=1e-14)
    np.testing.assert_allclose(cen, 0.0, atol=1e-15)
    np.testing.assert_allclose(inertia, 4.0 / 15.0 * np.eye(3), atol=1e-14)


def _oriented(v, loops, outward):
    """Loops reversed where needed so that each one's Newell normal points along ``outward``."""
    return [
        f if _loop_normal(v, f) @ o > 0 else f[::-1] for f, o in zip(loops, outward, strict=True)
    ]


def test_validate_accepts_boxes_hulls_and_rotated_pieces():
    v, faces = box_polyhedron([0, 0, 0], [1, 2, 3])
    validate_polyhedron(v, faces, "box")
    rot = Rotation.from_rotvec([0.4, 0.2, -1.3]).as_matrix()
    validate_polyhedron(v @ rot.T + [3e5, 5e6, 100.0], faces, "far")
    rng = np.random.default_rng(3)
    validate_polyhedron(*polyhedron_from_points(rng.normal(size=(40, 3))), "hull")


def test_validate_non_planar_face():
    v, faces = box_polyhedron([0, 0, 0], [1, 1, 1])
    v[7, 2] += 1e-6  # 1e-6 m off with size 1.7 m: above the 1.7e-9 m limit
    with pytest.raises(SceneError, match=r"block 'np': face \d is not planar: vertex \d is"):
        validate_polyhedron(v, faces, "np")
    v[7, 2] -= 1e-6 - 1e-10  # 1e-10 m: below the limit, accepted
    validate_polyhedron(v, faces, "np")


def test_validate_open_shell_and_inconsistent_orientation():
    v, faces = box_polyhedron([0, 0, 0], [1, 1, 1])
    with pytest.raises(SceneError, match="block 'open': open shell: edge .* 1 face"):
        validate_polyhedron(v, faces[:5], "open")
    flipped = [f[::-1] if k == 2 else f for k, f in enumerate(faces)]
    with pytest.raises(SceneError, match="block 'f'.*same direction: inconsistent orientation"):
        validate_polyhedron(v, flipped, "f")
    extra = faces + [[0, 1, 3]]  # an edge in three faces
    with pytest.raises(SceneError, match="block 'x'"):
        validate_polyhedron(v, extra, "x")


def test_validate_inward_zero_volume_bad_ids():
    v, faces = box_polyhedron([0, 0, 0], [1, 1, 1])
    with pytest.raises(SceneError, match="block 'in': faces are oriented inward"):
        validate_polyhedron(v, [f[::-1] for f in faces], "in")
    flat = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], float)
    tet = [[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]]
    with pytest.raises(SceneError, match="block 'z': zero volume"):
        validate_polyhedron(flat, tet, "z")
    with pytest.raises(SceneError, match=r"block 'i': face 0 \[0, 4, 6, 9\]: vertex ids"):
        validate_polyhedron(v, [[0, 4, 6, 9]] + faces[1:], "i")


def test_validate_non_convex_piece():
    """A box with a V-shaped valley for a roof: planar faces, closed, positive volume."""
    v = np.array(
        [[0, 0, 0], [2, 0, 0], [2, 1, 0], [0, 1, 0], [0, 0, 2], [2, 0, 2], [2, 1, 2], [0, 1, 2],
         [1, 0, 1], [1, 1, 1]],
        float,
    )  # fmt: skip
    loops = [[0, 1, 2, 3], [0, 1, 5, 8, 4], [3, 2, 6, 9, 7], [0, 3, 7, 4], [1, 2, 6, 5],
             [4, 8, 9, 7], [8, 5, 6, 9]]  # fmt: skip
    out = [(0, 0, -1), (0, -1, 0), (0, 1, 0), (-1, 0, 0), (1, 0, 0), (1, 0, 1), (-1, 0, 1)]
    faces = _oriented(v, loops, np.array(out, float))
    assert polyhedron_mass_properties(v, faces)[0] == pytest.approx(3.0, rel=1e-14)
    with pytest.raises(SceneError, match="block 'valley': non-convex piece: vertex"):
        validate_polyhedron(v, faces, "valley")


def test_block_from_pieces_tags_shared_faces_internal():
    lower = box_polyhedron([0, 0, 0], [1, 1, 1])
    upper = box_polyhedron([0, 0, 1], [1, 1, 2])
    side = box_polyhedron([1, 0, 0], [3, 1, 1])  # meets 'lower' on a whole face too
    g = block_from_pieces("stack", [lower, upper, side])
    tags = [list(t) for _, _, t in g.pieces]
    # box faces: -x, +x, -y, +y, -z, +z
    assert tags[0] == [NO_JOINT, INTERNAL_FACE, NO_JOINT, NO_JOINT, NO_JOINT, INTERNAL_FACE]
    assert tags[1] == [NO_JOINT] * 4 + [INTERNAL_FACE, NO_JOINT]
    assert tags[2] == [INTERNAL_FACE] + [NO_JOINT] * 5
    # partial contact (a 2 × 1 face under a 1 × 1 one): not tagged
    g2 = block_from_pieces("L", [box_polyhedron([0, 0, 0], [2, 1, 1]), upper])
    assert all(np.all(t == NO_JOINT) for _, _, t in g2.pieces)


def test_block_from_pieces_names_the_faulty_piece():
    v, faces = box_polyhedron([0, 0, 1], [1, 1, 2])
    with pytest.raises(SceneError, match="block 'b' piece 1: faces are oriented inward"):
        block_from_pieces(
            "b", [box_polyhedron([0, 0, 0], [1, 1, 1]), (v, [f[::-1] for f in faces])]
        )
