"""Tests of rockdem.geometry.polyhedron: hulls, mass properties, validation."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from rockdem.core.errors import SceneError
from rockdem.geometry.polyhedron import (
    box_polyhedron,
    polyhedron_from_points,
    polyhedron_mass_properties,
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
