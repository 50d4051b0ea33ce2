"""INTERIM 3D contact detection of the dem3d driver: vertex–face sub-contacts, all piece pairs.

Stands in for the contact helper's broad phase and common-plane narrow phase
(rockdem/contact/broadphase3d.py, narrowphase3d.py, branch h3d-contact) until they are merged;
it writes rows in the same layout (:mod:`rockdem.core.layout3d`), so the step does not change
when it is replaced. What it does, and does not:

* world geometry: vertices x = c + R(q) x_body, face planes n_w = R n_b, d_w = d_b + n_w·c;
* every pair of pieces of different blocks, at least one free, whose bounding spheres (+
  tolerance) meet — O(N²) pairs, for the small test models only;
* each vertex of either piece whose largest signed distance to the other piece's face planes
  is below the tolerance (inside the other convex piece, padded) is a KIND3_VERTEX_FACE
  sub-contact against that face (the owner of the vertex is A; normal = the face's outward
  normal, B → A; gap = the signed distance; point = the vertex moved half the gap onto the
  face);
* area share of a vertex: the faces of A at the vertex whose normal is within 10° of −n
  (face-to-face contact) each contribute their area / their vertex count (a face resting on a
  face gives exactly its area, shared by its corners); a vertex without such a face (a corner
  or edge point contact) gets :data:`POINT_AREA_FRACTION` of the smallest such share of its
  faces. NO edge–edge contacts (an edge resting across another edge is missed).
* joint: the tag of B's face if it is a joint (>= 0), else the material-pair table.
"""

from __future__ import annotations

import math

from numba import njit

from rockdem.core.codes import FREE
from rockdem.core.layout import (
    CI_BLOCK_A,
    CI_BLOCK_B,
    CI_FEATURE,
    CI_JOINT,
    CI_KIND,
    CI_PAIR,
    CI_VERTEX,
)
from rockdem.core.layout3d import (
    CG3_AREA,
    CG3_GAP,
    CG3_NX,
    CG3_NY,
    CG3_NZ,
    CG3_PX,
    CG3_PY,
    CG3_PZ,
    KEY_FEATURE_BITS,
    KIND3_VERTEX_FACE,
)
from rockdem.solvers.dem3d.rigid import rotate

#: Faces of A within this angle of −n make a vertex's area share (face-to-face contact).
FACE_ANGLE_COS = math.cos(math.radians(10.0))
#: Area share of a point contact, as a fraction of the smallest face share at the vertex.
POINT_AREA_FRACTION = 0.1


def pack_geometry(b) -> tuple:
    """The Blocks3D arrays the interim detection reads (piece_block, vertex_offsets, vertices,
    face_offsets, face_vertex_offsets, face_vertices, face_normal, face_d, face_joint,
    face_area, material, kind)."""
    return (
        b.piece_block, b.vertex_offsets, b.vertices, b.face_offsets, b.face_vertex_offsets,
        b.face_vertices, b.face_normal, b.face_d, b.face_joint, b.face_area, b.material,
        b.kind.astype(b.piece_block.dtype),
    )  # fmt: skip


@njit(cache=True)
def world_geometry(pos, geo, vworld, nworld, dworld):
    """World vertices (nv, 3), face normals (nf, 3) and plane offsets (nf,) at ``pos``."""
    piece_block, voff, vbody, foff, _fvo, _fv, fnormal, fd = geo[:8]
    for p in range(piece_block.shape[0]):
        b = piece_block[p]
        q = (pos[b, 3], pos[b, 4], pos[b, 5], pos[b, 6])
        for k in range(voff[p], voff[p + 1]):
            x, y, z = rotate(q[0], q[1], q[2], q[3], vbody[k, 0], vbody[k, 1], vbody[k, 2])
            vworld[k, 0] = pos[b, 0] + x
            vworld[k, 1] = pos[b, 1] + y
            vworld[k, 2] = pos[b, 2] + z
        for f in range(foff[p], foff[p + 1]):
            x, y, z = rotate(q[0], q[1], q[2], q[3], fnormal[f, 0], fnormal[f, 1], fnormal[f, 2])
            nworld[f, 0] = x
            nworld[f, 1] = y
            nworld[f, 2] = z
            dworld[f] = fd[f] + x * pos[b, 0] + y * pos[b, 1] + z * pos[b, 2]


@njit(cache=True)
def _vertex_area(geo, pa, v, nx, ny, nz):
    """Area share (m²) of vertex v of piece pa in a contact of normal n (B → A)."""
    foff, fvo, fv, fnormal_w, farea = geo[3], geo[4], geo[5], geo[12], geo[9]
    share = 0.0
    smallest = math.inf
    for f in range(foff[pa], foff[pa + 1]):
        at = False
        for k in range(fvo[f], fvo[f + 1]):
            if fv[k] == v:
                at = True
        if not at:
            continue
        s = farea[f] / (fvo[f + 1] - fvo[f])
        smallest = min(smallest, s)
        if -(fnormal_w[f, 0] * nx + fnormal_w[f, 1] * ny + fnormal_w[f, 2] * nz) > FACE_ANGLE_COS:
            share += s
    return share if share > 0.0 else POINT_AREA_FRACTION * smallest


@njit(cache=True)
def _vertices_against(geo, pa, pb, n_pieces, vworld, dworld, tol, pair_joint, out, nc):
    """Rows for the vertices of piece pa inside piece pb (padded by tol), from row nc."""
    piece_block, voff, _vb, foff = geo[0], geo[1], geo[2], geo[3]
    fjoint, material, nworld = geo[8], geo[10], geo[12]
    cint, cgeo = out
    cap = cint.shape[0]
    ba = piece_block[pa]
    bb = piece_block[pb]
    code = min(pa, pb) * n_pieces + max(pa, pb)
    for v in range(voff[pa], voff[pa + 1]):
        best = -math.inf
        face = -1
        for f in range(foff[pb], foff[pb + 1]):
            s = (
                nworld[f, 0] * vworld[v, 0]
                + nworld[f, 1] * vworld[v, 1]
                + nworld[f, 2] * vworld[v, 2]
                - dworld[f]
            )
            if s > best:
                best = s
                face = f
        if best > tol:
            continue
        if nc < cap:
            nx, ny, nz = nworld[face, 0], nworld[face, 1], nworld[face, 2]
            j = fjoint[face] if fjoint[face] >= 0 else pair_joint[material[ba], material[bb]]
            cint[nc, CI_PAIR] = code
            cint[nc, CI_VERTEX] = (KIND3_VERTEX_FACE << (2 * KEY_FEATURE_BITS)) | (
                v << KEY_FEATURE_BITS
            )
            cint[nc, CI_FEATURE] = face
            cint[nc, CI_KIND] = KIND3_VERTEX_FACE
            cint[nc, CI_BLOCK_A] = ba
            cint[nc, CI_BLOCK_B] = bb
            cint[nc, CI_JOINT] = j
            cgeo[nc, CG3_PX] = vworld[v, 0] - 0.5 * best * nx
            cgeo[nc, CG3_PY] = vworld[v, 1] - 0.5 * best * ny
            cgeo[nc, CG3_PZ] = vworld[v, 2] - 0.5 * best * nz
            cgeo[nc, CG3_NX] = nx
            cgeo[nc, CG3_NY] = ny
            cgeo[nc, CG3_NZ] = nz
            cgeo[nc, CG3_GAP] = best
            cgeo[nc, CG3_AREA] = _vertex_area(geo, pa, v, nx, ny, nz)
        nc += 1
    return nc


@njit(cache=True)
def detect_interim(pos, geo, radius, vworld, dworld, tol, pair_joint, out):
    """All sub-contacts at the world geometry (``geo`` with the world normals appended as its
    13th member), rows sorted by (PAIR, VERTEX); returns the row count (> capacity: the
    buffer is too small, rows beyond it were not written)."""
    piece_block, kind = geo[0], geo[11]
    n_pieces = piece_block.shape[0]
    nc = 0
    for pa in range(n_pieces):
        ba = piece_block[pa]
        for pb in range(pa + 1, n_pieces):
            bb = piece_block[pb]
            if ba == bb or (kind[ba] != FREE and kind[bb] != FREE):
                continue
            dx = pos[ba, 0] - pos[bb, 0]
            dy = pos[ba, 1] - pos[bb, 1]
            dz = pos[ba, 2] - pos[bb, 2]
            if math.sqrt(dx * dx + dy * dy + dz * dz) > radius[ba] + radius[bb] + tol:
                continue
            # Lower piece first: its global vertex ids, hence keys, are the smaller ones.
            nc = _vertices_against(geo, pa, pb, n_pieces, vworld, dworld, tol, pair_joint, out, nc)
            nc = _vertices_against(geo, pb, pa, n_pieces, vworld, dworld, tol, pair_joint, out, nc)
    return nc
