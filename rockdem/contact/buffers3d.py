"""Arrays of 3D contact detection: the packed piece geometry, the world geometry, fixed-capacity
pair and contact buffers and the work spaces. Built once in Python (numpy); the kernels never
allocate or resize, they report the size they needed and the driver grows the buffer (as 2D,
:mod:`rockdem.contact.buffers`).

The packed geometry ``geo`` is a tuple (indices are fixed; the kernels read members by index):

==  ======================  ==============  ============================================
 0  piece_block             (np,) int64     block of each piece
 1  vertex_offsets          (np+1,) int64   CSR of the vertices of each piece
 2  vertices                (nv, 3) f8      body frame (m)
 3  face_offsets            (np+1,) int64   faces of each piece
 4  face_vertex_offsets     (nf+1,) int64   CSR of each face's vertex loop
 5  face_vertices           (nfv,) int64    global vertex ids, CCW seen from outside
 6  face_edge               (nfv,) int64    edge from this loop vertex to the next
 7  face_normal             (nf, 3) f8      outward unit normal, body frame
 8  face_d                  (nf,) f8        n·x = d, body frame (m)
 9  axis_offsets            (np+1,) int64   CSR of each piece's face axes
10  axis_face               (na,) int64     one face per face-normal direction (up to sign)
11  face_joint              (nf,) int64     joint tag of each face (−1 none, −2 internal)
12  dir_offsets             (np+1,) int64   CSR of each piece's edge directions
13  dir_body                (nd, 3) f8      unit edge directions, unique up to sign
14  piece_size              (np,) f8        √(mean face area) of the piece (m)
15  radius                  (nb,) f8        largest vertex distance from the block centroid (m)
16  edge_offsets            (np+1,) int64   CSR of each piece's edges
17  edges                   (ne, 2) int64   global vertex ids
==  ======================  ==============  ============================================
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rockdem.core.errors import SceneError
from rockdem.core.layout import N_CFLAG, N_CINT
from rockdem.core.layout3d import N_CGEO3, N_CHIST3

#: Two unit directions are the same axis when |a × b| is below this.
PARALLEL_TOL = 1e-9


def _unique_directions(dirs: np.ndarray) -> np.ndarray:
    """Indices of the first of each set of parallel (or anti-parallel) unit directions."""
    # All pairwise |a × b|² at once (a piece has ~20 directions): one numpy call per piece
    # instead of one per pair (the model build of a 1e4-block wall spent 13 s here).
    cross = np.cross(dirs[:, None, :], dirs[None, :, :])
    parallel = np.einsum("ijk,ijk->ij", cross, cross) <= PARALLEL_TOL * PARALLEL_TOL
    keep: list[int] = []
    for i in range(len(dirs)):
        if not parallel[i, keep].any():
            keep.append(i)
    return np.array(keep, np.int64)


def _face_edges(blocks) -> np.ndarray:
    """Edge id of every face-loop side (from the loop vertex to the next)."""
    lookup = {}
    for e, (v0, v1) in enumerate(blocks.edges):
        lookup[(int(v0), int(v1))] = e
        lookup[(int(v1), int(v0))] = e
    fvo, fv = blocks.face_vertex_offsets, blocks.face_vertices
    out = np.empty(len(fv), np.int64)
    for f in range(len(fvo) - 1):
        loop = fv[fvo[f] : fvo[f + 1]]
        for k in range(len(loop)):
            out[fvo[f] + k] = lookup[(int(loop[k]), int(loop[(k + 1) % len(loop)]))]
    return out


def pack_pieces3d(blocks) -> tuple:
    """The packed geometry tuple (module table) of a Blocks3D (SPEC_3D layout; any object with
    those attributes). Runs once; pure numpy."""
    npc = len(blocks.piece_block)
    axis_offsets = [0]
    axis_face: list[int] = []
    dir_offsets = [0]
    dir_body: list[np.ndarray] = []
    size = np.empty(npc)
    v = blocks.vertices
    for p in range(npc):
        f0, f1 = blocks.face_offsets[p], blocks.face_offsets[p + 1]
        axis_face.extend(f0 + _unique_directions(blocks.face_normal[f0:f1]))
        axis_offsets.append(len(axis_face))
        e = blocks.edges[blocks.edge_offsets[p] : blocks.edge_offsets[p + 1]]
        d = v[e[:, 1]] - v[e[:, 0]]
        length = np.linalg.norm(d, axis=1)
        if len(e) == 0 or not np.all(length > 0.0):
            name = blocks.names[blocks.piece_block[p]]
            raise SceneError(f"block '{name}': piece {p} has no edges or an edge of zero length")
        d /= length[:, None]
        dir_body.extend(d[_unique_directions(d)])
        dir_offsets.append(len(dir_body))
        size[p] = np.sqrt(np.mean(blocks.face_area[f0:f1]))
    i64 = np.int64
    return (
        np.ascontiguousarray(blocks.piece_block, i64),
        np.ascontiguousarray(blocks.vertex_offsets, i64),
        np.ascontiguousarray(blocks.vertices, np.float64),
        np.ascontiguousarray(blocks.face_offsets, i64),
        np.ascontiguousarray(blocks.face_vertex_offsets, i64),
        np.ascontiguousarray(blocks.face_vertices, i64),
        _face_edges(blocks),
        np.ascontiguousarray(blocks.face_normal, np.float64),
        np.ascontiguousarray(blocks.face_d, np.float64),
        np.array(axis_offsets, i64),
        np.array(axis_face, i64),
        np.ascontiguousarray(blocks.face_joint, i64),
        np.array(dir_offsets, i64),
        np.array(dir_body, np.float64).reshape(-1, 3),
        size,
        np.ascontiguousarray(blocks.radius, np.float64),
        np.ascontiguousarray(blocks.edge_offsets, i64),
        np.ascontiguousarray(blocks.edges, i64),
    )


def world_arrays(geo: tuple) -> tuple:
    """Preallocated world geometry (vertices (nv, 3), face normals (nf, 3), face d (nf,),
    edge directions (nd, 3), piece centres (np, 3)), written by ``world_geometry3d``."""
    return (
        np.zeros_like(geo[2]),
        np.zeros_like(geo[7]),
        np.zeros_like(geo[8]),
        np.zeros_like(geo[13]),
        np.zeros((len(geo[0]), 3)),
    )


def patch_scratch(geo: tuple) -> tuple:
    """Work arrays of one pair's patch: (poly_a, pid_a, poly_b, pid_b, pts, pint, order),
    sized by the largest face (a patch has at most as many points as its two features have
    vertices, plus their crossings)."""
    fvo = geo[4]
    m = int(np.max(np.diff(fvo))) + 2
    p = 4 * m + 8
    return (
        np.zeros((m, 4)),
        np.zeros((m, 2), np.int64),
        np.zeros((m, 4)),
        np.zeros((m, 2), np.int64),
        np.zeros((p, 6)),
        np.zeros((p, 5), np.int64),
        np.zeros(p, np.int64),
    )


@dataclass
class ContactBuffer3D:
    """One set of 3D contact arrays (:mod:`rockdem.core.layout3d`)."""

    cint: np.ndarray
    cgeo: np.ndarray
    chist: np.ndarray
    cflag: np.ndarray

    @classmethod
    def empty(cls, capacity: int) -> ContactBuffer3D:
        return cls(
            cint=np.zeros((capacity, N_CINT), np.int64),
            cgeo=np.zeros((capacity, N_CGEO3)),
            chist=np.zeros((capacity, N_CHIST3)),
            cflag=np.zeros((capacity, N_CFLAG), np.int8),
        )

    @property
    def capacity(self) -> int:
        return self.cint.shape[0]

    def grown(self, needed: int, n_valid: int) -> ContactBuffer3D:
        """A larger buffer (1.5 × needed) holding a copy of the first ``n_valid`` rows."""
        new = ContactBuffer3D.empty(max(int(1.5 * needed) + 16, self.capacity))
        for name in ("cint", "cgeo", "chist", "cflag"):
            getattr(new, name)[:n_valid] = getattr(self, name)[:n_valid]
        return new


@dataclass
class PairBuffer3D:
    """Candidate pairs (P, 2), their codes (P,) and the per-pair state (pf (P, 12), pi (P, 4))
    of :mod:`rockdem.contact.narrowphase3d`."""

    pairs: np.ndarray
    codes: np.ndarray
    pf: np.ndarray
    pi: np.ndarray

    @classmethod
    def empty(cls, capacity: int) -> PairBuffer3D:
        return cls(
            pairs=np.zeros((capacity, 2), np.int64),
            codes=np.zeros(capacity, np.int64),
            pf=np.zeros((capacity, 12)),
            pi=np.zeros((capacity, 4), np.int64),
        )

    @property
    def capacity(self) -> int:
        return self.pairs.shape[0]

    @property
    def state(self) -> tuple:
        return self.pf, self.pi


def grid_scratch3d(n_entries: int) -> tuple:
    """Broad-phase work space for ``n_entries`` (cell, piece) entries: (entries (S, 4) int64,
    work (10 S + 2,) int64)."""
    s = max(int(n_entries), 16)
    return np.zeros((s, 4), np.int64), np.zeros(10 * s + 2, np.int64)
