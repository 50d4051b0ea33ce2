"""Tests of rockdem.geometry.blocks3d (assembly, principal frames) against closed forms."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from rockdem.core.codes import FREE
from rockdem.core.errors import SceneError
from rockdem.geometry.blocks3d import assemble_blocks3d
from rockdem.geometry.polyhedron import (
    INTERNAL_FACE,
    NO_JOINT,
    PolyhedronGeometry,
    box_polyhedron,
    polyhedron_from_points,
    polyhedron_mass_properties,
)


def _geom(name, vertices, faces, tags=None):
    tags = np.full(len(faces), NO_JOINT, np.int64) if tags is None else tags
    return PolyhedronGeometry(name, [(np.asarray(vertices, float), faces, tags)])


def _assemble(geoms, rho=2500.0):
    n = len(geoms)
    return assemble_blocks3d(
        geoms, np.full(n, rho), np.zeros(n, np.int64), np.full(n, FREE, np.int8), 0.0
    )


def _rotation(q):
    return Rotation.from_quat([q[1], q[2], q[3], q[0]]).as_matrix()


def test_box_volume_centroid_principal_moments():
    a, b, c, rho = 2.0, 3.0, 5.0, 2600.0
    lo = np.array([1.0, -2.0, 0.5])
    blocks = _assemble([_geom("box", *box_polyhedron(lo, lo + [a, b, c]))], rho)
    m = rho * a * b * c
    assert blocks.volume[0] == pytest.approx(a * b * c, rel=1e-14)
    assert blocks.mass[0] == pytest.approx(m, rel=1e-14)
    np.testing.assert_allclose(blocks.centroid[0], lo + 0.5 * np.array([a, b, c]), atol=1e-14)
    # axis-aligned box: principal frame = world axes (q = identity), moments m(b²+c²)/12 ...
    expected = m / 12.0 * np.array([b * b + c * c, a * a + c * c, a * a + b * b])
    np.testing.assert_allclose(blocks.inertia[0], np.sort(expected), rtol=1e-13)
    R = _rotation(blocks.orientation[0])
    body_moments = np.diag(R.T @ np.diag(expected) @ R)
    np.testing.assert_allclose(body_moments, blocks.inertia[0], rtol=1e-12)
    assert blocks.radius[0] == pytest.approx(0.5 * np.sqrt(a * a + b * b + c * c), rel=1e-14)
    assert (blocks.dim, blocks.n_rot, blocks.n_dof, blocks.n_blocks) == (3, 3, 6, 1)


def test_unit_cube_identity_frame_faces_edges():
    blocks = _assemble([_geom("cube", *box_polyhedron([0, 0, 0], [1, 1, 1]))], 1.0)
    np.testing.assert_allclose(blocks.orientation[0], [1, 0, 0, 0], atol=1e-15)
    np.testing.assert_allclose(blocks.inertia[0], np.full(3, 1.0 / 6.0), rtol=1e-14)
    np.testing.assert_allclose(blocks.face_area, 1.0, rtol=1e-14)
    np.testing.assert_allclose(blocks.face_d, 0.5, rtol=1e-14)
    np.testing.assert_allclose(np.abs(blocks.face_normal).sum(axis=1), 1.0, rtol=1e-14)
    # every face normal points away from the centroid, and all vertices are on its inner side
    for f in range(6):
        assert np.all(blocks.vertices @ blocks.face_normal[f] <= blocks.face_d[f] + 1e-15)
    assert len(blocks.edges) == 12 and np.all(blocks.edges[:, 0] < blocks.edges[:, 1])
    # edge_faces: face 0 runs v0 -> v1, face 1 runs v1 -> v0
    fvo, fv = blocks.face_vertex_offsets, blocks.face_vertices
    for (v0, v1), (f0, f1) in zip(blocks.edges, blocks.edge_faces, strict=True):
        for f, (s, t) in ((f0, (v0, v1)), (f1, (v1, v0))):
            loop = list(fv[fvo[f] : fvo[f + 1]])
            i = loop.index(s)
            assert loop[(i + 1) % len(loop)] == t


def test_tetrahedron_inertia_tensor_analytic():
    """Corner tetrahedron (0, e1·a, e2·b, e3·c): closed-form tensor about its centroid."""
    a, b, c, rho = 1.0, 2.0, 3.0, 1000.0
    pts = np.array([[0, 0, 0], [a, 0, 0], [0, b, 0], [0, 0, c]], float)
    v, faces = polyhedron_from_points(pts)
    blocks = _assemble([_geom("tet", v, faces)], rho)
    vol = a * b * c / 6.0
    m = rho * vol
    # about the origin: ∫x² dV = V a²/10, ∫xy dV = V a b/20 (Tonon 2004); centroid (a, b, c)/4
    lengths = np.array([a, b, c])
    j0 = vol * (np.outer(lengths, lengths) / 20.0 + np.diag(lengths**2) / 20.0)
    cen = lengths / 4.0
    jc = j0 - vol * np.outer(cen, cen)
    tensor = rho * (np.trace(jc) * np.eye(3) - jc)
    assert blocks.volume[0] == pytest.approx(vol, rel=1e-14)
    assert blocks.mass[0] == pytest.approx(m, rel=1e-14)
    np.testing.assert_allclose(blocks.centroid[0], cen, atol=1e-15)
    np.testing.assert_allclose(blocks.inertia[0], np.linalg.eigvalsh(tensor), rtol=1e-12)
    R = _rotation(blocks.orientation[0])
    np.testing.assert_allclose(R @ np.diag(blocks.inertia[0]) @ R.T, tensor, atol=1e-12 * m)


def test_rotated_translated_box_same_moments_consistent_quaternion():
    a, b, c, rho = 1.0, 2.0, 4.0, 2700.0
    v0, faces = box_polyhedron([0, 0, 0], [a, b, c])
    rot = Rotation.from_euler("zyx", [37.0, -21.0, 63.0], degrees=True).as_matrix()
    shift = np.array([1234.5, -987.25, 42.0])
    world = v0 @ rot.T + shift
    blocks = _assemble([_geom("r", v0, faces), _geom("m", world, faces)], rho)
    np.testing.assert_allclose(blocks.inertia[1], blocks.inertia[0], rtol=1e-12)
    assert blocks.volume[1] == pytest.approx(a * b * c, rel=1e-12)
    np.testing.assert_allclose(blocks.centroid[1], shift + rot @ [a / 2, b / 2, c / 2], atol=1e-11)
    for k, w in enumerate((v0, world)):
        q = blocks.orientation[k]
        assert np.linalg.norm(q) == pytest.approx(1.0, abs=1e-15) and q[0] >= 0.0
        body = blocks.vertices[blocks.vertex_offsets[k] : blocks.vertex_offsets[k + 1]]
        back = body @ _rotation(q).T + blocks.centroid[k]
        np.testing.assert_allclose(back, w, rtol=0, atol=1e-12)
    # the body frame is principal: the box's edges are along the body axes
    body = blocks.vertices[8:16]
    np.testing.assert_allclose(np.sort(np.abs(body).max(axis=0)), [a / 2, b / 2, c / 2], rtol=1e-12)


def test_two_piece_block_mass_properties_and_internal_tags():
    """An L-shaped block as two boxes: the mass properties of the union."""
    v1, f1 = box_polyhedron([0, 0, 0], [2, 1, 1])
    v2, f2 = box_polyhedron([0, 0, 1], [1, 1, 2])
    t1 = np.full(6, NO_JOINT)
    t1[5] = INTERNAL_FACE  # the two pieces meet on part of the top face (tag only)
    t2 = np.full(6, NO_JOINT)
    t2[4] = INTERNAL_FACE
    g = PolyhedronGeometry("L", [(v1, f1, t1), (v2, f2, t2)])
    blocks = _assemble([g], 1.0)
    assert blocks.n_pieces == 2 and list(blocks.piece_offsets) == [0, 2]
    assert blocks.volume[0] == pytest.approx(3.0, rel=1e-14)
    np.testing.assert_allclose(
        blocks.centroid[0], [(2 * 1 + 1 * 0.5) / 3, 0.5, (2 * 0.5 + 1.5) / 3]
    )
    assert list(blocks.face_joint).count(INTERNAL_FACE) == 2
    assert list(blocks.edge_offsets) == [0, 12, 24]


def test_inward_faces_refused_with_block_name():
    v, faces = box_polyhedron([0, 0, 0], [1, 1, 1])
    with pytest.raises(SceneError, match="block 'bad'.*volume"):
        _assemble([_geom("bad", v, [f[::-1] for f in faces])])


def test_assembled_cut_blocks_euler_formula_tags_and_planes():
    from rockdem.geometry.cutting3d import JointSet3D, cut_domain3d

    sets = [JointSet3D(35.0, 120.0, 1.5, (1, 2, 3), 0), JointSet3D(80.0, 10.0, 2.0, (0, 0, 0), 1)]
    geoms = cut_domain3d(box_polyhedron([0, 0, 0], [6, 5, 4]), sets)
    blocks = _assemble(geoms, 2000.0)
    assert blocks.volume.sum() == pytest.approx(120.0, rel=1e-12)
    nv = np.diff(blocks.vertex_offsets)
    nf = np.diff(blocks.face_offsets)
    ne = np.diff(blocks.edge_offsets)
    np.testing.assert_array_equal(nv - ne + nf, 2)  # Euler: V − E + F = 2 per convex piece
    np.testing.assert_array_equal(
        blocks.face_joint, np.concatenate([g.pieces[0][2] for g in geoms])
    )
    # every face's vertices on its plane (body frame), every vertex inside every face plane
    fvo, fv = blocks.face_vertex_offsets, blocks.face_vertices
    for p in range(blocks.n_pieces):
        verts = blocks.vertices[blocks.vertex_offsets[p] : blocks.vertex_offsets[p + 1]]
        for f in range(blocks.face_offsets[p], blocks.face_offsets[p + 1]):
            on = blocks.vertices[fv[fvo[f] : fvo[f + 1]]] @ blocks.face_normal[f] - blocks.face_d[f]
            assert np.abs(on).max() < 1e-12
            assert np.all(verts @ blocks.face_normal[f] - blocks.face_d[f] < 1e-12)
    # edges: both faces of an edge belong to the edge's piece
    piece_of_face = np.repeat(np.arange(blocks.n_pieces), nf)
    piece_of_edge = np.repeat(np.arange(blocks.n_pieces), ne)
    np.testing.assert_array_equal(piece_of_face[blocks.edge_faces[:, 0]], piece_of_edge)
    np.testing.assert_array_equal(piece_of_face[blocks.edge_faces[:, 1]], piece_of_edge)
    # the body frame is principal: the body inertia tensor is diagonal
    b = int(np.argmax(blocks.volume))
    v = blocks.vertices[blocks.vertex_offsets[b] : blocks.vertex_offsets[b + 1]]
    faces = [
        list(fv[fvo[f] : fvo[f + 1]] - blocks.vertex_offsets[b])
        for f in range(blocks.face_offsets[b], blocks.face_offsets[b + 1])
    ]
    vol, cen, tensor = polyhedron_mass_properties(v, faces)
    np.testing.assert_allclose(cen, 0.0, atol=1e-13)
    np.testing.assert_allclose(
        2000.0 * tensor, np.diag(blocks.inertia[b]), atol=1e-11 * blocks.inertia[b].max()
    )
