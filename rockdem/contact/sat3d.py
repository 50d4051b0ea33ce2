"""3D world geometry and the separating-axis search of the common plane of two convex pieces.

World geometry (:func:`world_geometry3d`, once per step): x_world = c + R(q) x_body for the
vertices, n_world = R(q) n_body and d_world = n_world · c + d_body for the face planes, the
unique edge directions rotated, and each piece's vertex mean (the origin of its projections,
which keeps the arithmetic local far from the world origin).

Separation of pieces A and B along a unit axis u (both signs tested at the cost of one):

    s(+u) = min_A u·x − max_B u·x,   s(−u) = min_B u·x − max_A u·x,

s > 0 a gap, s < 0 an overlap; the sign with the larger s is kept, so the normal n = ±u points
from B to A. The common plane is the candidate axis of largest s (max separation, or minimum
penetration) over the face normals of A, of B and the cross products of their edge
directions; for overlapping convex polyhedra this is exactly the minimum-penetration depth
(the candidates include every face normal of the Minkowski difference A − B). Faces and edges
are deduplicated up to sign per piece at packing time (a box has 3 face axes and 3 edge
directions, 15 candidates per box pair instead of 12 + 144). Edge pairs with
|e_a × e_b| < SIN_SKIP are skipped: their axis is numerically undefined, and skipping a facet
that thin changes the penetration depth by at most SIN_SKIP × the edge length.

Persisted axis (:func:`keep_last_axis`). Let G = max over ALL unit u of s(u): the signed
distance between the pieces (distance if apart, −penetration depth if overlapping). G is
1-Lipschitz in the Hausdorff distance of the Minkowski difference, which in the frame of
block A moves by at most D = |Δt_rel| + θ_rel · R_B (relative translation of B's centroid in
A's frame, relative rotation angle, B's radius) since the last full search. The SAT value F
over the candidates satisfies F ≤ G ≤ G₀ + D, where G₀ is G at the last full search: G₀ = F₀
when the pieces overlapped, and when they were apart G₀ ≤ the smallest gap of the patch points
found (each is the length of a segment joining a point of A to a point of B). Hence keeping
the last axis while

    s_last(t) ≥ G₀ + D(t) − axis_tol

never misses a better candidate by more than ``axis_tol``; otherwise the full search runs
again and becomes the new reference. A pair whose last axis separates by more than the
contact tolerance is out of contact whatever F is (F ≥ s_last) and needs no search either.
"""

from __future__ import annotations

import math

from numba import njit

#: Edge pairs whose unit directions have |e_a × e_b| below this are not tested (see module).
SIN_SKIP = 1e-6
#: An edge–edge axis replaces the best face axis only if better by more than this fraction of
#: the pair's size (m/m): parallel edges and faces give the same axis, the face is kept.
EDGE_PREFERENCE = 1e-9

#: Axis kinds of the persisted pair state.
AXIS_FACE_A = 0
AXIS_FACE_B = 1
AXIS_EDGES = 2


@njit(cache=True, inline="always")
def rotation_matrix(qw, qx, qy, qz):
    """R(q) of a unit quaternion (w, x, y, z), body → world, as 9 floats row by row."""
    return (
        1.0 - 2.0 * (qy * qy + qz * qz),
        2.0 * (qx * qy - qw * qz),
        2.0 * (qx * qz + qw * qy),
        2.0 * (qx * qy + qw * qz),
        1.0 - 2.0 * (qx * qx + qz * qz),
        2.0 * (qy * qz - qw * qx),
        2.0 * (qx * qz - qw * qy),
        2.0 * (qy * qz + qw * qx),
        1.0 - 2.0 * (qx * qx + qy * qy),
    )


@njit(cache=True)
def world_geometry3d(pos, geo, world):
    """World vertices, face planes, edge directions and piece centres from the block poses.

    Parameters
    ----------
    pos : (n_blocks, 7) float64
        Centroid (m) and unit quaternion (w, x, y, z) body → world of every block.
    geo : tuple
        The packed piece geometry (:func:`rockdem.contact.buffers3d.pack_pieces3d`).
    world : tuple, out
        ``(vertices (nv, 3), face_normal (nf, 3), face_d (nf,), edge_dir (nd, 3),
        piece_centre (np, 3))`` world frame, m; n·x = d on a face.
    """
    piece_block, vertex_offsets, vbody, face_offsets = geo[0], geo[1], geo[2], geo[3]
    nbody, dbody, dir_offsets, dir_body = geo[7], geo[8], geo[12], geo[13]
    vw, fnw, fdw, dirw, pcw = world
    for p in range(piece_block.shape[0]):
        b = piece_block[p]
        cx = pos[b, 0]
        cy = pos[b, 1]
        cz = pos[b, 2]
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = rotation_matrix(
            pos[b, 3], pos[b, 4], pos[b, 5], pos[b, 6]
        )
        sx = 0.0
        sy = 0.0
        sz = 0.0
        for v in range(vertex_offsets[p], vertex_offsets[p + 1]):
            x = vbody[v, 0]
            y = vbody[v, 1]
            z = vbody[v, 2]
            wx = cx + r00 * x + r01 * y + r02 * z
            wy = cy + r10 * x + r11 * y + r12 * z
            wz = cz + r20 * x + r21 * y + r22 * z
            vw[v, 0] = wx
            vw[v, 1] = wy
            vw[v, 2] = wz
            sx += wx
            sy += wy
            sz += wz
        inv = 1.0 / (vertex_offsets[p + 1] - vertex_offsets[p])
        pcw[p, 0] = sx * inv
        pcw[p, 1] = sy * inv
        pcw[p, 2] = sz * inv
        for f in range(face_offsets[p], face_offsets[p + 1]):
            x = nbody[f, 0]
            y = nbody[f, 1]
            z = nbody[f, 2]
            nx = r00 * x + r01 * y + r02 * z
            ny = r10 * x + r11 * y + r12 * z
            nz = r20 * x + r21 * y + r22 * z
            fnw[f, 0] = nx
            fnw[f, 1] = ny
            fnw[f, 2] = nz
            fdw[f] = dbody[f] + nx * cx + ny * cy + nz * cz
        for k in range(dir_offsets[p], dir_offsets[p + 1]):
            x = dir_body[k, 0]
            y = dir_body[k, 1]
            z = dir_body[k, 2]
            dirw[k, 0] = r00 * x + r01 * y + r02 * z
            dirw[k, 1] = r10 * x + r11 * y + r12 * z
            dirw[k, 2] = r20 * x + r21 * y + r22 * z


@njit(cache=True)
def separation(ux, uy, uz, vw, a0, a1, b0, b1, ox, oy, oz):
    """Best separation of vertex ranges A = [a0, a1) and B = [b0, b1) along ±u.

    Returns (s, sign): s (m) as in the module doc, sign = +1 if n = +u points from B to A,
    −1 if n = −u. Projections are taken relative to (ox, oy, oz) (any point; results do not
    depend on it but round-off does).
    """
    amin = 1e300
    amax = -1e300
    for v in range(a0, a1):
        h = ux * (vw[v, 0] - ox) + uy * (vw[v, 1] - oy) + uz * (vw[v, 2] - oz)
        amin = min(amin, h)
        amax = max(amax, h)
    bmin = 1e300
    bmax = -1e300
    for v in range(b0, b1):
        h = ux * (vw[v, 0] - ox) + uy * (vw[v, 1] - oy) + uz * (vw[v, 2] - oz)
        bmin = min(bmin, h)
        bmax = max(bmax, h)
    sp = amin - bmax
    sm = bmin - amax
    if sp >= sm:
        return sp, 1.0
    return sm, -1.0


@njit(cache=True, inline="always")
def edge_axis(dirw, ia, ib):
    """Unit cross product of edge directions ia (of A) and ib (of B); (0, 0, 0, sin φ) when
    they are within SIN_SKIP of parallel."""
    ax = dirw[ia, 0]
    ay = dirw[ia, 1]
    az = dirw[ia, 2]
    bx = dirw[ib, 0]
    by = dirw[ib, 1]
    bz = dirw[ib, 2]
    wx = ay * bz - az * by
    wy = az * bx - ax * bz
    wz = ax * by - ay * bx
    s = math.sqrt(wx * wx + wy * wy + wz * wz)
    if s < SIN_SKIP:
        return 0.0, 0.0, 0.0, s
    return wx / s, wy / s, wz / s, s


@njit(cache=True)
def axis_value(kind, i, j, pa, pb, geo, world):
    """Separation (s, nx, ny, nz) along a persisted axis: kind AXIS_FACE_A / AXIS_FACE_B with
    i the global face-axis index, or AXIS_EDGES with i, j the edge directions of A and B.
    n from B to A; s = −1e300 when an edge axis has become degenerate."""
    vertex_offsets, axis_face = geo[1], geo[10]
    vw, fnw, _, dirw, pcw = world
    if kind == AXIS_EDGES:
        ux, uy, uz, sn = edge_axis(dirw, i, j)
        if sn < SIN_SKIP:
            return -1e300, 0.0, 0.0, 1.0
    else:
        f = axis_face[i]
        ux = fnw[f, 0]
        uy = fnw[f, 1]
        uz = fnw[f, 2]
    s, sg = separation(
        ux, uy, uz, vw, vertex_offsets[pa], vertex_offsets[pa + 1], vertex_offsets[pb],
        vertex_offsets[pb + 1], pcw[pa, 0], pcw[pa, 1], pcw[pa, 2],
    )  # fmt: skip
    return s, sg * ux, sg * uy, sg * uz


@njit(cache=True)
def full_sat(pa, pb, geo, world, size):
    """The best candidate axis of pieces pa (A) and pb (B) (see the module doc).

    Returns
    -------
    (s, nx, ny, nz, kind, i, j)
        Separation (m), unit normal from B to A, and the axis identity for the pair state.
    """
    vertex_offsets, axis_offsets, axis_face, dir_offsets = geo[1], geo[9], geo[10], geo[12]
    vw, fnw, _, dirw, pcw = world
    a0 = vertex_offsets[pa]
    a1 = vertex_offsets[pa + 1]
    b0 = vertex_offsets[pb]
    b1 = vertex_offsets[pb + 1]
    ox = pcw[pa, 0]
    oy = pcw[pa, 1]
    oz = pcw[pa, 2]
    best = -1e300
    bnx = 0.0
    bny = 0.0
    bnz = 1.0
    bkind = AXIS_FACE_A
    bi = -1
    bj = -1
    for side in range(2):
        p = pa if side == 0 else pb
        for k in range(axis_offsets[p], axis_offsets[p + 1]):
            f = axis_face[k]
            ux = fnw[f, 0]
            uy = fnw[f, 1]
            uz = fnw[f, 2]
            s, sg = separation(ux, uy, uz, vw, a0, a1, b0, b1, ox, oy, oz)
            if s > best:
                best = s
                bnx = sg * ux
                bny = sg * uy
                bnz = sg * uz
                bkind = AXIS_FACE_A if side == 0 else AXIS_FACE_B
                bi = k
    margin = EDGE_PREFERENCE * size
    for ia in range(dir_offsets[pa], dir_offsets[pa + 1]):
        for ib in range(dir_offsets[pb], dir_offsets[pb + 1]):
            ux, uy, uz, sn = edge_axis(dirw, ia, ib)
            if sn < SIN_SKIP:
                continue
            s, sg = separation(ux, uy, uz, vw, a0, a1, b0, b1, ox, oy, oz)
            if s > best + margin:
                best = s
                bnx = sg * ux
                bny = sg * uy
                bnz = sg * uz
                bkind = AXIS_EDGES
                bi = ia
                bj = ib
    return best, bnx, bny, bnz, bkind, bi, bj


@njit(cache=True, inline="always")
def keep_last_axis(s_last, g_ref, motion, axis_tol):
    """The re-search rule of the module doc: True when the last axis is provably within
    ``axis_tol`` (m) of the best candidate, i.e. s_last ≥ G₀ + D − axis_tol.

    ``s_last`` (m) separation along the last axis now, ``g_ref`` G₀ (m) at the last full
    search, ``motion`` D (m) the relative motion since then (:func:`relative_motion`).
    """
    return s_last >= g_ref + motion - axis_tol


@njit(cache=True, inline="always")
def relative_pose(pos, ba, bb):
    """Pose of block bb in the body frame of block ba: (t_rel (3), q_rel (4)) with
    t_rel = R_Aᵀ (c_B − c_A) and q_rel = conj(q_A) ⊗ q_B."""
    aw = pos[ba, 3]
    ax = -pos[ba, 4]
    ay = -pos[ba, 5]
    az = -pos[ba, 6]
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = rotation_matrix(aw, ax, ay, az)
    dx = pos[bb, 0] - pos[ba, 0]
    dy = pos[bb, 1] - pos[ba, 1]
    dz = pos[bb, 2] - pos[ba, 2]
    tx = r00 * dx + r01 * dy + r02 * dz
    ty = r10 * dx + r11 * dy + r12 * dz
    tz = r20 * dx + r21 * dy + r22 * dz
    bw = pos[bb, 3]
    bx = pos[bb, 4]
    by = pos[bb, 5]
    bz = pos[bb, 6]
    qw = aw * bw - ax * bx - ay * by - az * bz
    qx = aw * bx + ax * bw + ay * bz - az * by
    qy = aw * by - ax * bz + ay * bw + az * bx
    qz = aw * bz + ax * by - ay * bx + az * bw
    return tx, ty, tz, qw, qx, qy, qz


@njit(cache=True)
def relative_motion(pos, ba, bb, ref, radius_b):
    """Bound D (m) on the motion of B's points in A's frame since the reference pose ``ref``
    = (t_rel (3), q_rel (4)) of a pair-state row: |Δt_rel| + θ_rel · R_B (module doc)."""
    tx, ty, tz, qw, qx, qy, qz = relative_pose(pos, ba, bb)
    dx = tx - ref[0]
    dy = ty - ref[1]
    dz = tz - ref[2]
    # δq = conj(q_ref) ⊗ q_rel; θ = 2 atan2(|vec δq|, |w δq|) is accurate for small angles.
    rw = ref[3]
    rx = -ref[4]
    ry = -ref[5]
    rz = -ref[6]
    ew = rw * qw - rx * qx - ry * qy - rz * qz
    ex = rw * qx + rx * qw + ry * qz - rz * qy
    ey = rw * qy - rx * qz + ry * qw + rz * qx
    ez = rw * qz + rx * qy - ry * qx + rz * qw
    theta = 2.0 * math.atan2(math.sqrt(ex * ex + ey * ey + ez * ez), abs(ew))
    return math.sqrt(dx * dx + dy * dy + dz * dz) + theta * radius_b
