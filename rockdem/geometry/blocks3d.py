"""Blocks3D: the reference configuration of 3D polyhedral blocks, struct-of-arrays in CSR.

Layout (the 2D :class:`rockdem.geometry.blocks.Blocks` with a face level inside each piece):

    block b  -> pieces    piece_offsets[b] : piece_offsets[b + 1]
    piece p  -> vertices  vertex_offsets[p] : vertex_offsets[p + 1]   (convex, body frame)
    piece p  -> faces     face_offsets[p] : face_offsets[p + 1]
    face f   -> vertices  face_vertices[face_vertex_offsets[f] : face_vertex_offsets[f + 1]]
                          (GLOBAL vertex ids, counter-clockwise seen from outside)
    piece p  -> edges     edge_offsets[p] : edge_offsets[p + 1]

The body frame of a block is its **principal frame** with the origin at the block centroid, so
Euler's equations see a diagonal inertia: x_world = c + R(q) x_body, q = ``orientation`` at
t = 0 (unit quaternion (w, x, y, z), body → world). Everything here is built once, in numpy,
before a run (vectorised over all blocks: 1e5 blocks assemble in about a second).
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import chain

import numpy as np
from scipy.spatial.transform import Rotation

from rockdem.core.errors import SceneError
from rockdem.core.layout3d import DIM3, N_DOF3, N_ROT3
from rockdem.geometry.polyhedron import (
    PolyhedronGeometry,
    cross_rows,
    fan_triangles,
    inertia_from_second_moment,
    volume_moments,
)

# Off-diagonal inertia terms below this × trace are rounding noise: zeroing them keeps the
# principal frame of an axis-aligned cube or box exactly the world axes (eigh of a noisy
# isotropic tensor would return an arbitrary, input-dependent basis).
_INERTIA_NOISE_RTOL = 1e-13


@dataclass
class Blocks3D:
    """Reference geometry and mass properties of all 3D blocks.

    Attributes
    ----------
    names : list of str, (n_blocks,)
    piece_offsets : (n_blocks + 1,) int64 ; piece_block : (n_pieces,) int64
    vertex_offsets : (n_pieces + 1,) int64
    vertices : (n_vertices, 3) float64
        Body (principal) frame, origin at the block centroid (m).
    face_offsets : (n_pieces + 1,) int64
    face_vertex_offsets : (n_faces + 1,) int64 ; face_vertices : (n_face_vertices,) int64
        Global vertex ids, each loop counter-clockwise seen from outside.
    face_normal : (n_faces, 3) float64
        Outward unit normal, body frame.
    face_d : (n_faces,) float64
        Plane offset, n·x = d for x on the face, body frame (m).
    face_joint : (n_faces,) int64
        Joint that made the face (>= 0), -1 none, -2 internal face between pieces of one block,
        <= -3 bonded (intact rock; see :mod:`rockdem.geometry.cutting3d`).
    face_area : (n_faces,) m²
    edge_offsets : (n_pieces + 1,) int64
    edges : (n_edges, 2) int64
        Global vertex ids of every undirected edge of a piece, once, ``v0 < v1``.
    edge_faces : (n_edges, 2) int64
        The faces sharing the edge: column 0 the face whose loop runs v0 → v1, column 1 the face
        whose loop runs v1 → v0.
    rounding : (n_pieces,) float64, m
    centroid : (n_blocks, 3) float64
        Initial world centroid (m).
    orientation : (n_blocks, 4) float64
        Initial unit quaternion (w, x, y, z), principal frame → world, w >= 0.
    volume : (n_blocks,) m³ ; mass : (n_blocks,) kg
    inertia : (n_blocks, 3) kg·m²
        Principal moments about the body axes x, y, z (ascending).
    material : (n_blocks,) int64 ; kind : (n_blocks,) int8 (FREE / FIXED / DRIVEN)
    radius : (n_blocks,) m
        Largest distance of a vertex from the centroid.
    """

    names: list
    piece_offsets: np.ndarray
    piece_block: np.ndarray
    vertex_offsets: np.ndarray
    vertices: np.ndarray
    face_offsets: np.ndarray
    face_vertex_offsets: np.ndarray
    face_vertices: np.ndarray
    face_normal: np.ndarray
    face_d: np.ndarray
    face_joint: np.ndarray
    face_area: np.ndarray
    edge_offsets: np.ndarray
    edges: np.ndarray
    edge_faces: np.ndarray
    rounding: np.ndarray
    centroid: np.ndarray
    orientation: np.ndarray
    volume: np.ndarray
    mass: np.ndarray
    inertia: np.ndarray
    material: np.ndarray
    kind: np.ndarray
    radius: np.ndarray

    @property
    def n_blocks(self) -> int:
        return len(self.names)

    @property
    def n_pieces(self) -> int:
        return len(self.piece_block)

    @property
    def dim(self) -> int:
        """Spatial dimension (3)."""
        return DIM3

    @property
    def n_rot(self) -> int:
        """Rotational degrees of freedom per block (3)."""
        return N_ROT3

    @property
    def n_dof(self) -> int:
        """Degrees of freedom per block: 3 translations then 3 rotations."""
        return N_DOF3

    def index(self, name: str) -> int:
        """Index of the block called ``name``."""
        return self.names.index(name)


def _flatten(geoms: list[PolyhedronGeometry]):
    """Concatenate every piece: world vertices, face CSR with global ids, tags, owners."""
    piece_block, n_vert, n_face, verts, tags, sizes, flat = [], [], [], [], [], [], []
    for b, g in enumerate(geoms):
        for v, faces, t in g.pieces:
            piece_block.append(b)
            n_vert.append(len(v))
            n_face.append(len(faces))
            verts.append(np.asarray(v, np.float64))
            tags.append(np.asarray(t, np.int64))
            sizes.extend(len(f) for f in faces)
            flat.extend(faces)
    vertex_offsets = np.zeros(len(n_vert) + 1, np.int64)
    np.cumsum(n_vert, out=vertex_offsets[1:])
    face_offsets = np.zeros(len(n_face) + 1, np.int64)
    np.cumsum(n_face, out=face_offsets[1:])
    fvo = np.zeros(len(sizes) + 1, np.int64)
    np.cumsum(sizes, out=fvo[1:])
    local = np.fromiter(chain.from_iterable(flat), np.int64, int(fvo[-1]))
    face_piece = np.repeat(np.arange(len(n_face)), n_face)
    fv = local + vertex_offsets[:-1][np.repeat(face_piece, sizes)]
    return (
        np.asarray(piece_block, np.int64),
        vertex_offsets,
        np.concatenate(verts),
        face_offsets,
        fvo,
        fv,
        np.concatenate(tags),
        face_piece,
    )


def _principal_frames(inertia: np.ndarray):
    """Principal moments (ascending) and right-handed axes of (n, 3, 3) inertia tensors.

    Sign rule (deterministic): each of the first two axes has its largest-magnitude component
    positive (the first such component on a tie); the third is their cross product.
    """
    scale = np.trace(inertia, axis1=1, axis2=2)[:, None, None]
    clean = np.where(np.abs(inertia) < _INERTIA_NOISE_RTOL * scale, 0.0, inertia)
    clean[:, [0, 1, 2], [0, 1, 2]] = inertia[:, [0, 1, 2], [0, 1, 2]]
    moments, axes = np.linalg.eigh(clean)  # axes[:, :, k] is the k-th eigenvector
    for k in (0, 1):
        e = axes[:, :, k]
        big = np.argmax(np.abs(e), axis=1)
        sign = np.sign(e[np.arange(len(e)), big])
        axes[:, :, k] = e * sign[:, None]
    axes[:, :, 2] = np.cross(axes[:, :, 0], axes[:, :, 1])
    return moments, axes


def _edges(face_vertex_offsets, face_vertices, vertex_offsets, piece_of_vertex):
    """Undirected edges of every piece with their two faces, and the piece offsets.

    Raises SceneError when an edge is not shared by exactly two faces running it in opposite
    directions (the shell must be validated before assembly; this is the last guard).
    """
    sizes = np.diff(face_vertex_offsets)
    face = np.repeat(np.arange(len(sizes)), sizes)
    nxt = np.arange(len(face_vertices)) + 1
    last = face_vertex_offsets[1:] - 1
    nxt[last] = face_vertex_offsets[:-1]
    a, b = face_vertices, face_vertices[nxt]
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    key = lo * len(piece_of_vertex) + hi
    order = np.lexsort((a > b, key))  # per key: the v0 -> v1 direction first
    key, a, face = key[order], a[order], face[order]
    lo, hi = lo[order], hi[order]
    ok = len(key) % 2 == 0
    if ok:
        k0, k1 = key[0::2], key[1::2]
        ok = (
            bool(np.all(k0 == k1))
            and bool(np.all(a[0::2] == lo[0::2]))
            and bool(np.all(a[1::2] == hi[1::2]))
        )
        ok = ok and (len(k0) < 2 or bool(np.all(k0[1:] != k0[:-1])))
    if not ok:
        raise SceneError(
            "assemble_blocks3d: a piece is not a closed, consistently oriented shell "
            "(run validate_polyhedron on the input)"
        )
    edges = np.stack([lo[0::2], hi[0::2]], axis=1)
    edge_faces = np.stack([face[0::2], face[1::2]], axis=1)
    n_pieces = len(vertex_offsets) - 1
    counts = np.bincount(piece_of_vertex[edges[:, 0]], minlength=n_pieces)
    edge_offsets = np.zeros(n_pieces + 1, np.int64)
    np.cumsum(counts, out=edge_offsets[1:])
    return edge_offsets, edges, edge_faces


def _face_planes(vertices, face_vertex_offsets, face_vertices):
    """Outward unit normal, offset d (n·x = d) and area of every face (Newell's method)."""
    sizes = np.diff(face_vertex_offsets)
    nxt = np.arange(len(face_vertices)) + 1
    nxt[face_vertex_offsets[1:] - 1] = face_vertex_offsets[:-1]
    p, q = vertices[face_vertices], vertices[face_vertices[nxt]]
    starts = face_vertex_offsets[:-1]
    area_vec = 0.5 * np.add.reduceat(cross_rows(p, q), starts, axis=0)
    area = np.linalg.norm(area_vec, axis=1)
    normal = area_vec / area[:, None]
    mean = np.add.reduceat(p, starts, axis=0) / sizes[:, None]
    return normal, np.einsum("ij,ij->i", normal, mean), area


def assemble_blocks3d(
    geoms: list[PolyhedronGeometry],
    density: np.ndarray,
    material: np.ndarray,
    kind: np.ndarray,
    rounding: float,
) -> Blocks3D:
    """Build :class:`Blocks3D` from validated polyhedral block geometries (vectorised).

    Mass properties by the divergence theorem over all pieces of a block (reference point: the
    mean of the block's vertices), inertia I = ρ (tr(J) E − J) about the centroid, diagonalised
    by ``numpy.linalg.eigh``; the body frame is the principal frame (:func:`_principal_frames`
    fixes the axes' signs, right-handed). Body vertices are R(q)ᵀ (x − c) with R(q) rebuilt from
    the stored quaternion, so that c + R(q) x_body reproduces the input to rounding.

    Parameters
    ----------
    geoms : list of PolyhedronGeometry, (n_blocks,)
        Pieces validated (:func:`rockdem.geometry.polyhedron.validate_polyhedron`).
    density : (n_blocks,) float64, kg/m³
    material : (n_blocks,) int64
    kind : (n_blocks,) int8
    rounding : float
        Rounding radius of every piece (m; 0 allowed).
    """
    nb = len(geoms)
    if nb == 0:
        raise SceneError("assemble_blocks3d: no blocks")
    pb, vo, world, fo, fvo, fv, tags, face_piece = _flatten(geoms)
    piece_of_vertex = np.repeat(np.arange(len(pb)), np.diff(vo))
    block_of_vertex = pb[piece_of_vertex]
    n_per_block = np.bincount(block_of_vertex, minlength=nb)
    ref = np.zeros((nb, 3))
    np.add.at(ref, block_of_vertex, world)
    ref /= n_per_block[:, None]
    tri_face, tri = fan_triangles(fvo, fv)
    tri_block = pb[face_piece[tri_face]]
    vol, first, second = volume_moments(world, tri, tri_block, ref, nb)
    if np.any(~(vol > 0.0)):
        b = int(np.argmax(~(vol > 0.0)))
        raise SceneError(
            f"block '{geoms[b].name}': volume {vol[b]:.6g} m³, expected > 0 "
            "(faces must be counter-clockwise seen from outside)"
        )
    shift = first / vol[:, None]
    centroid = ref + shift
    jc = second - vol[:, None, None] * shift[:, :, None] * shift[:, None, :]
    density = np.asarray(density, np.float64).reshape(nb)
    moments, axes = _principal_frames(inertia_from_second_moment(jc) * density[:, None, None])
    xyzw = Rotation.from_matrix(axes).as_quat()
    q = np.concatenate([xyzw[:, 3:], xyzw[:, :3]], axis=1)
    q *= np.where(q[:, :1] < 0.0, -1.0, 1.0)
    q /= np.linalg.norm(q, axis=1)[:, None]
    rot = Rotation.from_quat(np.concatenate([q[:, 1:], q[:, :1]], axis=1)).as_matrix()
    rel = world - centroid[block_of_vertex]
    body = np.einsum("nji,nj->ni", rot[block_of_vertex], rel)  # Rᵀ (x − c)
    normal, d, area = _face_planes(body, fvo, fv)
    edge_offsets, edges, edge_faces = _edges(fvo, fv, vo, piece_of_vertex)
    radius = np.zeros(nb)
    np.maximum.at(radius, block_of_vertex, np.linalg.norm(body, axis=1))
    piece_offsets = np.zeros(nb + 1, np.int64)
    np.cumsum(np.bincount(pb, minlength=nb), out=piece_offsets[1:])
    return Blocks3D(
        names=[g.name for g in geoms],
        piece_offsets=piece_offsets,
        piece_block=pb,
        vertex_offsets=vo,
        vertices=body,
        face_offsets=fo,
        face_vertex_offsets=fvo,
        face_vertices=fv,
        face_normal=normal,
        face_d=d,
        face_joint=tags,
        face_area=area,
        edge_offsets=edge_offsets,
        edges=edges,
        edge_faces=edge_faces,
        rounding=np.full(len(pb), float(rounding)),
        centroid=centroid,
        orientation=q,
        volume=vol,
        mass=density * vol,
        inertia=moments,
        material=np.asarray(material, np.int64).reshape(nb),
        kind=np.asarray(kind, np.int8).reshape(nb),
        radius=radius,
    )
