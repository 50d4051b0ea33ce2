"""The contact patch of two convex pieces on their common plane, and its sub-contacts.

Given the common-plane normal n (from B to A, :mod:`rockdem.contact.sat3d`):

1. Support features: the vertices of A within ``tolerance`` of A's extreme along −n, and of B
   along +n. One vertex → a point; two → the edge joining them; three or more → the piece's
   face most aligned with ∓n (its vertex loop, so every side is an edge of the piece).
2. Both features are projected on the plane (orthonormal basis t₁ = initial tangent of n,
   t₂ = n × t₁, origin at A's vertex mean) and intersected (convex clipping):
   * a vertex of A inside B's projection → vertex–face sub-contact (vertex of A),
   * a vertex of B inside A's projection → vertex–face sub-contact owned by B (the row's
     blocks are swapped and its normal is −n: the vertex's piece is always "A" of its row),
   * an edge of A crossing an edge of B (interior of both) → edge–edge sub-contact.
   Points within ``EPS_REL`` × size of a point already found are the same point (coincident
   vertices of equal faces give one point, the first found: A's vertex, then B's, then the
   crossing). This one rule covers vertex–face, edge–face, edge–edge crossing (a point),
   edge–edge parallel (the overlap segment's two ends), and face–face partial or nested.
3. Gap at a point q = h_A(q) − h_B(q): the heights along n of A's and B's support features
   above q (the face plane, the edge line or the vertex), negative when they overlap. The
   sub-contact point is midway between the two surfaces.
4. Area shares. A patch polygon of area A (points in angular order q_i, centroid c): the fan
   from c lumped to its vertices, T_i = area(c, q_i, q_{i+1}),

       a_i = (T_{i-1} + T_i) / 3 + (A / 3) λ_i,

   with λ the Wachspress coordinates of c (positive, Σ λ_i q_i = c). Then Σ a_i = A and
   Σ a_i q_i = A c: a uniform pressure gives the exact resultant and the exact moment, and
   every share is positive (a moment of the right sign for any pressure distribution).
   Degenerate patches get the documented area of :data:`POINT_AREA` and :data:`LINE_WIDTH`
   (ℓ = the smaller piece size √(mean face area)): a segment of length L (edge–face, parallel
   edges) A = max(L · LINE_WIDTH · ℓ, POINT_AREA · ℓ²), shared by 1D lumping along it (exact
   first moment); a point (vertex–face, crossing edges) A = POINT_AREA · ℓ². A polygon below
   that area is scaled up to it.
"""

from __future__ import annotations

import math

from numba import njit

from rockdem.core.layout3d import KEY_FEATURE_BITS, KIND3_EDGE_EDGE, KIND3_VERTEX_FACE

#: Coincidence and inside tolerance of the projected features (× pair size).
EPS_REL = 1e-9
#: Area of a point patch (× ℓ²) and width of a segment patch (× ℓ), ℓ the smaller piece size.
POINT_AREA = 0.01
LINE_WIDTH = 0.1

#: Point provenance in the patch scratch.
P_VERTEX_A = 0
P_VERTEX_B = 1
P_EDGES = 2


@njit(cache=True, inline="always")
def initial_tangent(nx, ny, nz):
    """First tangent t₁ of a contact basis for unit normal n: the world axis least aligned
    with n, projected on the plane and normalised (deterministic; ties go to x, then y)."""
    ax = abs(nx)
    ay = abs(ny)
    az = abs(nz)
    if ax <= ay and ax <= az:
        ex, ey, ez = 1.0, 0.0, 0.0
        dot = nx
    elif ay <= az:
        ex, ey, ez = 0.0, 1.0, 0.0
        dot = ny
    else:
        ex, ey, ez = 0.0, 0.0, 1.0
        dot = nz
    tx = ex - dot * nx
    ty = ey - dot * ny
    tz = ez - dot * nz
    s = 1.0 / math.sqrt(tx * tx + ty * ty + tz * tz)
    return tx * s, ty * s, tz * s


@njit(cache=True, inline="always")
def pack_key(kind, feature_a, feature_b):
    """:func:`rockdem.core.layout3d.subcontact_key` in compiled code."""
    return (kind << (2 * KEY_FEATURE_BITS)) | (feature_a << KEY_FEATURE_BITS) | feature_b


@njit(cache=True)
def support_face(p, sign, nx, ny, nz, geo, fnw):
    """Face of piece p whose world normal is most aligned with sign · n; of faces tied to
    1e-9 (the two slopes at a symmetric ridge), the first, so that round-off cannot choose."""
    face_offsets = geo[3]
    best = -2.0
    for f in range(face_offsets[p], face_offsets[p + 1]):
        best = max(best, sign * (fnw[f, 0] * nx + fnw[f, 1] * ny + fnw[f, 2] * nz))
    for f in range(face_offsets[p], face_offsets[p + 1]):
        if sign * (fnw[f, 0] * nx + fnw[f, 1] * ny + fnw[f, 2] * nz) >= best - 1e-9:
            return f
    return face_offsets[p]


@njit(cache=True)
def _find_edge(p, v0, v1, geo):
    """Edge id of piece p joining vertices v0, v1 (−1 if they are not an edge)."""
    edge_offsets, edges = geo[16], geo[17]
    for e in range(edge_offsets[p], edge_offsets[p + 1]):
        if (edges[e, 0] == v0 and edges[e, 1] == v1) or (edges[e, 0] == v1 and edges[e, 1] == v0):
            return e
    return -1


@njit(cache=True)
def support_feature(p, side, frame, geo, world, tol, poly, pid):
    """Project the support feature of piece p on the plane; return its vertex count m.

    Parameters
    ----------
    p : int ; side : int
        The piece, and 0 for A (support along −n, loop reversed to run CCW about n) or 1 for B.
    frame : tuple
        (ox, oy, oz, nx, ny, nz, t1x, t1y, t1z, t2x, t2y, t2z): origin and basis (world, m).
    tol : float
        Vertices within ``tol`` (m) of the extreme belong to the support.
    poly : (M, 3) float64, out
        q₁, q₂ (m, plane coordinates) and height h = n·(x − o) of the feature's vertices.
    pid : (M, 2) int64, out
        Vertex id, and the edge id from this vertex to the next (−1: none).

    Returns
    -------
    (m, face)
        1 point, 2 segment, ≥ 3 polygon (CCW about n); ``face`` the piece's face most aligned
        with the feature's outward direction (∓n).
    """
    ox, oy, oz, nx, ny, nz, t1x, t1y, t1z, t2x, t2y, t2z = frame
    vertex_offsets, fvo, fverts, face_edge = geo[1], geo[4], geo[5], geo[6]
    vw, fnw = world[0], world[1]
    sign = -1.0 if side == 0 else 1.0
    ext = -1e300
    for v in range(vertex_offsets[p], vertex_offsets[p + 1]):
        h = sign * (nx * (vw[v, 0] - ox) + ny * (vw[v, 1] - oy) + nz * (vw[v, 2] - oz))
        ext = max(ext, h)
    count = 0
    first = -1
    second = -1
    for v in range(vertex_offsets[p], vertex_offsets[p + 1]):
        h = sign * (nx * (vw[v, 0] - ox) + ny * (vw[v, 1] - oy) + nz * (vw[v, 2] - oz))
        if h >= ext - tol:
            if count == 0:
                first = v
            elif count == 1:
                second = v
            count += 1
    face = support_face(p, sign, nx, ny, nz, geo, fnw)
    m = 0
    if count == 1:
        pid[0, 0] = first
        pid[0, 1] = -1
        m = 1
    elif count == 2:
        e = _find_edge(p, first, second, geo)
        if e >= 0:
            pid[0, 0] = first
            pid[0, 1] = e
            pid[1, 0] = second
            pid[1, 1] = e
            m = 2
    if m == 0:
        # Face loop (CCW from outside); A's face is seen from −n, so reverse it for A.
        f0 = fvo[face]
        nf = fvo[face + 1] - f0
        m = nf
        for k in range(nf):
            if side == 1:
                pid[k, 0] = fverts[f0 + k]
                pid[k, 1] = face_edge[f0 + k]
            else:
                j = nf - 1 - k
                pid[k, 0] = fverts[f0 + j]
                pid[k, 1] = face_edge[f0 + (j - 1 if j > 0 else nf - 1)]
    for k in range(m):
        v = pid[k, 0]
        dx = vw[v, 0] - ox
        dy = vw[v, 1] - oy
        dz = vw[v, 2] - oz
        poly[k, 0] = t1x * dx + t1y * dy + t1z * dz
        poly[k, 1] = t2x * dx + t2y * dy + t2z * dz
        poly[k, 2] = nx * dx + ny * dy + nz * dz
    return m, face


@njit(cache=True)
def contains(poly, m, qx, qy, eps):
    """Whether plane point q lies in the projected feature ``poly[:m]`` (within eps, m)."""
    if m == 1:
        return math.hypot(qx - poly[0, 0], qy - poly[0, 1]) <= eps
    if m == 2:
        ex = poly[1, 0] - poly[0, 0]
        ey = poly[1, 1] - poly[0, 1]
        le2 = ex * ex + ey * ey
        u = ((qx - poly[0, 0]) * ex + (qy - poly[0, 1]) * ey) / le2
        u = min(max(u, 0.0), 1.0)
        return math.hypot(qx - poly[0, 0] - u * ex, qy - poly[0, 1] - u * ey) <= eps
    for k in range(m):
        j = k + 1 if k + 1 < m else 0
        ex = poly[j, 0] - poly[k, 0]
        ey = poly[j, 1] - poly[k, 1]
        if (ex * (qy - poly[k, 1]) - ey * (qx - poly[k, 0])) < -eps * math.hypot(ex, ey):
            return False
    return True


@njit(cache=True)
def height(poly, m, qx, qy, plane):
    """Height along n (m) of the projected feature at plane point q: the vertex, the edge's
    line (by its projected parameter), or the face plane ``plane`` = (a, b, c) with
    h = a + b q₁ + c q₂."""
    if m == 1:
        return poly[0, 2]
    if m == 2:
        ex = poly[1, 0] - poly[0, 0]
        ey = poly[1, 1] - poly[0, 1]
        u = ((qx - poly[0, 0]) * ex + (qy - poly[0, 1]) * ey) / (ex * ex + ey * ey)
        u = min(max(u, 0.0), 1.0)
        return poly[0, 2] + u * (poly[1, 2] - poly[0, 2])
    return plane[0] + plane[1] * qx + plane[2] * qy


@njit(cache=True)
def face_plane(f, frame, world):
    """(a, b, c) with height h = a + b q₁ + c q₂ on face f's plane in the pair frame."""
    ox, oy, oz, nx, ny, nz, t1x, t1y, t1z, t2x, t2y, t2z = frame
    fnw, fdw = world[1], world[2]
    fx = fnw[f, 0]
    fy = fnw[f, 1]
    fz = fnw[f, 2]
    fn = fx * nx + fy * ny + fz * nz
    if abs(fn) < 1e-12:
        fn = 1e-12
    a = (fdw[f] - fx * ox - fy * oy - fz * oz) / fn
    return a, -(fx * t1x + fy * t1y + fz * t1z) / fn, -(fx * t2x + fy * t2y + fz * t2z) / fn


@njit(cache=True)
def _near_point(pts, npt, qx, qy, eps):
    for i in range(npt):
        if math.hypot(pts[i, 0] - qx, pts[i, 1] - qy) <= eps:
            return True
    return False


@njit(cache=True)
def _add(pts, pint, npt, q, h, kind, fa, fb):
    """Record patch point (q₁, q₂), heights (h_A, h_B), provenance; returns the new count."""
    if npt < pts.shape[0]:
        pts[npt, 0] = q[0]
        pts[npt, 1] = q[1]
        pts[npt, 2] = h[0]
        pts[npt, 3] = h[1]
        pint[npt, 0] = kind
        pint[npt, 1] = fa
        pint[npt, 2] = fb
        return npt + 1
    return npt


@njit(cache=True)
def clip_features(fa, ma, fb, mb, plane_a, plane_b, eps, scratch):
    """Intersection of the projected features of A (``fa[:ma]``) and B (``fb[:mb]``).

    ``fa``, ``fb`` are the (poly, pid) of :func:`support_feature`; ``plane_a``, ``plane_b``
    their face planes (used when m ≥ 3). Writes the points into ``scratch`` (pts, pint):
    pts[i] = (q₁, q₂, h_A, h_B, area share), pint[i] = (provenance P_*, feature of A,
    feature of B, key). Returns the number of points.
    """
    pa, ia = fa
    pb, ib = fb
    pts, pint = scratch[0], scratch[1]
    npt = 0
    for k in range(ma):
        if contains(pb, mb, pa[k, 0], pa[k, 1], eps):
            hb = height(pb, mb, pa[k, 0], pa[k, 1], plane_b)
            q = (pa[k, 0], pa[k, 1])
            npt = _add(pts, pint, npt, q, (pa[k, 2], hb), P_VERTEX_A, ia[k, 0], -1)
    # B's vertices in A's projection (also on A's edge: the ends of a parallel-edge overlap,
    # or where A's edge leaves B's face exactly through B's corner).
    for k in range(mb):
        if contains(pa, ma, pb[k, 0], pb[k, 1], eps) and not _near_point(
            pts, npt, pb[k, 0], pb[k, 1], eps
        ):
            ha = height(pa, ma, pb[k, 0], pb[k, 1], plane_a)
            q = (pb[k, 0], pb[k, 1])
            npt = _add(pts, pint, npt, q, (ha, pb[k, 2]), P_VERTEX_B, -1, ib[k, 0])
    na = ma if ma >= 3 else (1 if ma == 2 else 0)
    nb = mb if mb >= 3 else (1 if mb == 2 else 0)
    for i in range(na):
        i1 = i + 1 if i + 1 < ma else 0
        ax = pa[i, 0]
        ay = pa[i, 1]
        ux = pa[i1, 0] - ax
        uy = pa[i1, 1] - ay
        la = math.hypot(ux, uy)
        for j in range(nb):
            j1 = j + 1 if j + 1 < mb else 0
            bx = pb[j, 0]
            by = pb[j, 1]
            vx = pb[j1, 0] - bx
            vy = pb[j1, 1] - by
            lb = math.hypot(vx, vy)
            den = ux * vy - uy * vx
            if abs(den) <= 1e-12 * la * lb:
                continue  # parallel in projection: the ends above cover the overlap
            s = ((bx - ax) * vy - (by - ay) * vx) / den
            t = ((bx - ax) * uy - (by - ay) * ux) / den
            if s * la <= eps or (1.0 - s) * la <= eps or t * lb <= eps or (1.0 - t) * lb <= eps:
                continue
            qx = ax + s * ux
            qy = ay + s * uy
            if _near_point(pts, npt, qx, qy, eps):
                continue
            ha = pa[i, 2] + s * (pa[i1, 2] - pa[i, 2])
            hb = pb[j, 2] + t * (pb[j1, 2] - pb[j, 2])
            npt = _add(pts, pint, npt, (qx, qy), (ha, hb), P_EDGES, ia[i, 1], ib[j, 1])
    return npt


@njit(cache=True)
def area_shares(pts, npt, order, ell, eps):
    """Area share (m²) of every patch point into pts[:, 4] (module doc, step 4).

    ``order`` (M,) int64 is work space; ``ell`` (m) the smaller piece size. Returns the patch
    area (m²).
    """
    if npt == 0:
        return 0.0
    a_point = POINT_AREA * ell * ell
    if npt == 1:
        pts[0, 4] = a_point
        return a_point
    cx = 0.0
    cy = 0.0
    for i in range(npt):
        cx += pts[i, 0]
        cy += pts[i, 1]
    cx /= npt
    cy /= npt
    # Angular order about the mean (insertion sort of a handful of points).
    for i in range(npt):
        pts[i, 5] = math.atan2(pts[i, 1] - cy, pts[i, 0] - cx)
        order[i] = i
    for i in range(1, npt):
        k = order[i]
        j = i - 1
        while j >= 0 and pts[order[j], 5] > pts[k, 5]:
            order[j + 1] = order[j]
            j -= 1
        order[j + 1] = k
    area = 0.0
    gx = 0.0
    gy = 0.0
    for i in range(npt):
        p = order[i]
        q = order[i + 1 if i + 1 < npt else 0]
        cr = pts[p, 0] * pts[q, 1] - pts[q, 0] * pts[p, 1]
        area += 0.5 * cr
        gx += (pts[p, 0] + pts[q, 0]) * cr / 6.0
        gy += (pts[p, 1] + pts[q, 1]) * cr / 6.0
    # Longest extent: the segment of a degenerate (collinear) patch.
    length = 0.0
    i0 = 0
    i1 = 1
    for i in range(npt):
        for j in range(i + 1, npt):
            d = math.hypot(pts[i, 0] - pts[j, 0], pts[i, 1] - pts[j, 1])
            if d > length:
                length = d
                i0 = i
                i1 = j
    a_line = max(length * LINE_WIDTH * ell, a_point)
    if npt >= 3 and area > a_line:
        _wachspress_shares(pts, npt, order, area, gx / area, gy / area)
        return area
    if npt >= 3 and area > eps * length:
        _wachspress_shares(pts, npt, order, area, gx / area, gy / area)
        for i in range(npt):
            pts[i, 4] *= a_line / area
        return a_line
    # A segment: each point gets half of its neighbouring intervals along the line.
    ux = (pts[i1, 0] - pts[i0, 0]) / length
    uy = (pts[i1, 1] - pts[i0, 1]) / length
    for i in range(npt):
        pts[i, 5] = (pts[i, 0] - pts[i0, 0]) * ux + (pts[i, 1] - pts[i0, 1]) * uy
        order[i] = i
    for i in range(1, npt):
        k = order[i]
        j = i - 1
        while j >= 0 and pts[order[j], 5] > pts[k, 5]:
            order[j + 1] = order[j]
            j -= 1
        order[j + 1] = k
    for i in range(npt):
        lo = pts[order[i], 5] - pts[order[i - 1], 5] if i > 0 else 0.0
        hi = pts[order[i + 1], 5] - pts[order[i], 5] if i + 1 < npt else 0.0
        pts[order[i], 4] = 0.5 * (lo + hi) * a_line / length
    return a_line


@njit(cache=True)
def _wachspress_shares(pts, npt, order, area, cx, cy):
    """a_i = (T_{i-1} + T_i)/3 + (A/3) λ_i (module doc) for the polygon pts[order[:npt]]."""
    wsum = 0.0
    for i in range(npt):
        p = order[i - 1 if i > 0 else npt - 1]
        q = order[i]
        r = order[i + 1 if i + 1 < npt else 0]
        t_prev = _tri(cx, cy, pts[p, 0], pts[p, 1], pts[q, 0], pts[q, 1])
        t_next = _tri(cx, cy, pts[q, 0], pts[q, 1], pts[r, 0], pts[r, 1])
        corner = _tri(pts[p, 0], pts[p, 1], pts[q, 0], pts[q, 1], pts[r, 0], pts[r, 1])
        w = max(corner, 0.0) / max(t_prev * t_next, 1e-300)
        pts[q, 5] = w
        wsum += w
        pts[q, 4] = (t_prev + t_next) / 3.0
    for i in range(npt):
        pts[i, 4] += area / 3.0 * pts[i, 5] / wsum


@njit(cache=True, inline="always")
def _tri(ax, ay, bx, by, cx, cy):
    return 0.5 * ((bx - ax) * (cy - ay) - (cx - ax) * (by - ay))


__all__ = [
    "EPS_REL",
    "KIND3_EDGE_EDGE",
    "KIND3_VERTEX_FACE",
    "LINE_WIDTH",
    "POINT_AREA",
    "area_shares",
    "clip_features",
    "initial_tangent",
    "support_feature",
]
