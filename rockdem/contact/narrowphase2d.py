"""Narrow phase in 2D: corner–edge and corner–corner contacts between rounded convex pieces.

Each piece is its *core* polygon (the piece eroded by its rounding radius r) dilated by a disc
of radius r — UDEC's corner rounding. For a corner x of piece A and the core of piece B:

* closest feature of B's core to x: an edge (x projects inside it, or x is inside the core) or a
  corner (x lies in the corner's normal cone);
* gap = distance(x, core B) − r_A − r_B (negative when the rounded pieces overlap);
* normal n (unit, from B to A): the edge's outward normal (corner–edge), or the line joining the
  two arc centres (corner–corner), so the normal is unique and continuous as a corner rounds
  another;
* contact point: midway between the two rounded surfaces along n.

Every corner of A is tested against B and every corner of B against A; a corner–corner contact
found from both sides is kept once (from the lower piece). An edge-to-edge (face) contact thus
appears as two corner–edge contacts at the ends of the overlap.

Contact length (what a contact's stresses are multiplied by; m per unit thickness): each contact
takes half of the part of each of its two adjacent edges of A that lies on the contacted surface
— within the band of thickness h = r_A + r_B off B's surface and within the extent of B's edge.
Two parallel touching edges therefore share their overlap length equally between the two end
contacts, and an isolated corner gets a length of order h, continuous in the angle between the
faces (no jump when a face contact lifts to a corner contact).

Contacts are emitted when gap < tolerance; rows are written sorted by (pair, corner). A
contact of a dilating joint law (:func:`detect_contacts_2d_kept`) is also kept, with its
history, while its gap is below tolerance + its accumulated dilation u_dil: its walls stand
apart by the dilation while the joint is still compressed (σn is a function of overlap + u_dil),
so the user need not raise the tolerance above the dilation expected.
"""

from __future__ import annotations

import math

from numba import njit

from rockdem.core.layout import (
    CG_FX,
    CG_FY,
    CG_GAP,
    CG_LEN,
    CG_NX,
    CG_NY,
    CG_PX,
    CG_PY,
    CI_BLOCK_A,
    CI_BLOCK_B,
    CI_FEATURE,
    CI_JOINT,
    CI_KIND,
    CI_PAIR,
    CI_VERTEX,
    KIND_CORNER,
    KIND_EDGE,
)
from rockdem.laws.dispatch import dilation_opening, may_dilate

_BIG = 1e300
_END_TOL = 1e-9


@njit(cache=True, inline="always")
def closest_feature(px, py, core, s0, s1, reach):
    """Closest feature of the convex CCW polygon ``core[s0:s1]`` to point (px, py).

    Returns
    -------
    dist : float
        Signed distance (m): negative inside the polygon. ``> reach`` means "too far" (the
        other outputs are then undefined).
    kind : int
        KIND_EDGE or KIND_CORNER.
    feature : int
        Global index of the edge's first vertex, or of the corner.
    nx, ny : float
        Unit normal from the feature towards the point.
    fx, fy : float
        Foot: closest point on the polygon boundary.
    """
    n = s1 - s0
    smax = -_BIG
    emax = 0
    for k in range(n):
        a = s0 + k
        b = a + 1 if k + 1 < n else s0
        ex = core[b, 0] - core[a, 0]
        ey = core[b, 1] - core[a, 1]
        le = math.sqrt(ex * ex + ey * ey)
        s = (ey * (px - core[a, 0]) - ex * (py - core[a, 1])) / le
        if s > smax:
            smax = s
            emax = k
    if smax > reach:
        return smax, KIND_EDGE, -1, 0.0, 0.0, 0.0, 0.0
    if smax <= 0.0:
        a = s0 + emax
        b = a + 1 if emax + 1 < n else s0
        ex = core[b, 0] - core[a, 0]
        ey = core[b, 1] - core[a, 1]
        le = math.sqrt(ex * ex + ey * ey)
        nx = ey / le
        ny = -ex / le
        return smax, KIND_EDGE, a, nx, ny, px - smax * nx, py - smax * ny
    best = _BIG
    kind = KIND_EDGE
    feat = -1
    bnx = 0.0
    bny = 0.0
    bfx = 0.0
    bfy = 0.0
    for k in range(n):
        a = s0 + k
        b = a + 1 if k + 1 < n else s0
        ax = core[a, 0]
        ay = core[a, 1]
        ex = core[b, 0] - ax
        ey = core[b, 1] - ay
        le2 = ex * ex + ey * ey
        le = math.sqrt(le2)
        s = (ey * (px - ax) - ex * (py - ay)) / le
        if s <= 0.0:
            continue
        u = ((px - ax) * ex + (py - ay) * ey) / le2
        # A point in front of an edge's very end is a corner contact: the tolerance makes the
        # classification immune to round-off, so that rigidly moved copies of one assembly
        # give the same contacts (two exactly coincident corners stay one corner–corner
        # contact instead of flipping to two corner–edge contacts).
        if u <= _END_TOL or u >= 1.0 - _END_TOL:
            q = a if u <= _END_TOL else b
            dx = px - core[q, 0]
            dy = py - core[q, 1]
            d = math.sqrt(dx * dx + dy * dy)
            if d < best:
                best = d
                kind = KIND_CORNER
                feat = q
                bnx = dx / d
                bny = dy / d
                bfx = core[q, 0]
                bfy = core[q, 1]
        elif s < best or (s <= best and kind == KIND_CORNER):
            best = s
            kind = KIND_EDGE
            feat = a
            bnx = ey / le
            bny = -ex / le
            bfx = px - s * bnx
            bfy = py - s * bny
    return best, kind, feat, bnx, bny, bfx, bfy


@njit(cache=True, inline="always")
def _along_edge(px, py, qx, qy, nx, ny, kind, edge, foot, band, walls):
    """Half the length of A's edge p→q lying on the contacted surface (see module doc).

    For a corner–edge contact the part is limited by the band of thickness ``band`` off B's
    surface and by the extent of B's edge ``edge`` = (ex0, ey0, ex1, ey1) from the foot
    ``foot`` = (fx, fy). For a corner–corner contact it is limited by the band and by the
    projection of B's adjacent edges ``walls`` = (w1x, w1y, w2x, w2y) (vectors from B's corner)
    that run the same way as A's edge. All in m, world frame; n = (nx, ny) the contact normal.
    """
    ex0, ey0, ex1, ey1 = edge
    fx, fy = foot
    w1x, w1y, w2x, w2y = walls
    ux = qx - px
    uy = qy - py
    la = math.sqrt(ux * ux + uy * uy)
    ux /= la
    uy /= la
    s = la
    un = ux * nx + uy * ny
    if un > 1e-12:
        s = min(s, band / un)
    if kind == KIND_EDGE:
        tx = ex1 - ex0
        ty = ey1 - ey0
        le = math.sqrt(tx * tx + ty * ty)
        tx /= le
        ty /= le
        ut = ux * tx + uy * ty
        pos = (fx - ex0) * tx + (fy - ey0) * ty
        if ut > 1e-12:
            s = min(s, max(le - pos, 0.0) / ut)
        elif ut < -1e-12:
            s = min(s, max(pos, 0.0) / -ut)
    else:
        reach = 0.0
        for wx, wy in ((w1x, w1y), (w2x, w2y)):
            proj = wx * ux + wy * uy
            if proj > reach:
                reach = proj
        if un <= 1e-12 or reach > 0.0:
            s = min(s, max(reach, band))
    return 0.5 * s


@njit(cache=True, inline="always")
def _contact_length(core, kind, feat, b_range, v_prev, v_next, p, normal, foot, band):
    """Contact length (m) of A's corner ``p`` = (px, py) against B's feature ``feat``: half the
    part of each of A's two adjacent edges (to core vertices ``v_prev``, ``v_next``) on the
    contacted surface (:func:`_along_edge`), at least half the band ``band`` = r_A + r_B.

    ``b_range`` = (b0, b1): B's core vertex range; ``normal`` = (nx, ny); ``foot`` = (fx, fy)
    the closest point of B's core.
    """
    b0, b1 = b_range
    px, py = p
    nx, ny = normal
    if kind == KIND_EDGE:
        e1 = feat + 1 if feat + 1 < b1 else b0
        edge = (core[feat, 0], core[feat, 1], core[e1, 0], core[e1, 1])
        walls = (0.0, 0.0, 0.0, 0.0)
    else:
        edge = (0.0, 0.0, 0.0, 0.0)
        q_prev = feat - 1 if feat > b0 else b1 - 1
        q_next = feat + 1 if feat + 1 < b1 else b0
        walls = (
            core[q_prev, 0] - core[feat, 0],
            core[q_prev, 1] - core[feat, 1],
            core[q_next, 0] - core[feat, 0],
            core[q_next, 1] - core[feat, 1],
        )
    length = _along_edge(
        px, py, core[v_prev, 0], core[v_prev, 1], nx, ny, kind, edge, foot, band, walls
    ) + _along_edge(px, py, core[v_next, 0], core[v_next, 1], nx, ny, kind, edge, foot, band, walls)
    if length < 0.5 * band:
        length = 0.5 * band
    return length


@njit(cache=True, inline="always")
def _emit(n, capacity, cint, cgeo, key, geo):
    """Write contact row ``n`` if it fits the capacity; returns n + 1 (the count, which exceeds
    the capacity on overflow). ``key`` = (pair, vertex, kind, feature, block_a, block_b, joint)
    int64; ``geo`` = (px, py, nx, ny, gap, length) (m); the force columns start at zero."""
    pair, vertex, kind, feature, blk_a, blk_b, joint = key
    px, py, nx, ny, gap, length = geo
    if n < capacity:
        cint[n, CI_PAIR] = pair
        cint[n, CI_VERTEX] = vertex
        cint[n, CI_FEATURE] = feature
        cint[n, CI_KIND] = kind
        cint[n, CI_BLOCK_A] = blk_a
        cint[n, CI_BLOCK_B] = blk_b
        cint[n, CI_JOINT] = joint
        cgeo[n, CG_PX] = px
        cgeo[n, CG_PY] = py
        cgeo[n, CG_NX] = nx
        cgeo[n, CG_NY] = ny
        cgeo[n, CG_GAP] = gap
        cgeo[n, CG_LEN] = length
        cgeo[n, CG_FX] = 0.0
        cgeo[n, CG_FY] = 0.0
    return n + 1


@njit(cache=True, inline="always")
def _joint_of(
    edge_joint, kind, feature, b0, b1, v, v_prev, v_next, core, nx, ny, mat_a, mat_b, pair_joint
):
    """Joint governing a contact: B's contacted edge's joint; for a corner–corner contact, a
    joint that tagged an edge of A at its corner and an edge of B at its corner; else a
    joint-tagged edge of A lying along the contact; else the material-pair table (which holds
    the default)."""
    if kind == KIND_EDGE and edge_joint[feature] >= 0:
        return edge_joint[feature]
    if kind == KIND_CORNER:
        # Two blocks cut apart by one joint meet corner to corner at the ends of that joint's
        # face when their rounding radii differ (the thinner block's core corner lies beyond
        # the thicker block's core edge). The normal then joins the two arc centres and is
        # tilted from the face, so the "edge along the contact" test below misses it; the
        # tag both corners share is the joint that made the face.
        q_prev = feature - 1 if feature > b0 else b1 - 1
        for tb in (edge_joint[q_prev], edge_joint[feature]):
            if tb >= 0 and (tb == edge_joint[v_prev] or tb == edge_joint[v]):
                return tb
    for e0, e1, tag_edge in ((v_prev, v, v_prev), (v, v_next, v)):
        tag = edge_joint[tag_edge]
        if tag >= 0:
            ux = core[e1, 0] - core[e0, 0]
            uy = core[e1, 1] - core[e0, 1]
            lu = math.sqrt(ux * ux + uy * uy)
            if abs(ux * nx + uy * ny) < 0.1 * lu:
                return tag
    return pair_joint[mat_a, mat_b]


@njit(cache=True)
def detect_contacts_2d(
    pairs, n_pairs, core, vertex_offsets, piece_block, rounding, edge_joint, block_material,
    pair_joint, tolerance, cint, cgeo,
):  # fmt: skip
    """Detect all contacts of the candidate pairs (see :func:`_detect`; ``pieces`` there is
    (vertex_offsets, piece_block, rounding, edge_joint, block_material, pair_joint))."""
    pieces = (vertex_offsets, piece_block, rounding, edge_joint, block_material, pair_joint)
    # No previous contacts: the history arrays of ``previous`` are placeholders, never read.
    return _detect(
        pairs, n_pairs, core, pieces, tolerance, cint, cgeo, (0, cint, cgeo, edge_joint, cgeo)
    )


@njit(cache=True)
def detect_contacts_2d_kept(pairs, n_pairs, core, pieces, tolerance, cint, cgeo, previous):
    """Detect all contacts, keeping the previous contacts of dilating joints while their gap is
    below tolerance + their dilation (see :func:`_detect`)."""
    return _detect(pairs, n_pairs, core, pieces, tolerance, cint, cgeo, previous)


@njit(cache=True, inline="always")
def _detect(pairs, n_pairs, core, pieces, tolerance, cint, cgeo, previous):
    """Detect all contacts of the candidate pairs.

    Parameters
    ----------
    pairs : (P, 2) int64
        Candidate (lo, hi) piece pairs sorted by pair code; first ``n_pairs`` valid.
    core : (n_vertices, 2) float64
        World coordinates of the pieces' core vertices (m).
    pieces : tuple
        The pieces and their joints, never written:

        - ``vertex_offsets`` (n_pieces + 1,) int64: rows of each piece in ``core``;
        - ``piece_block`` (n_pieces,) int64: block of each piece;
        - ``rounding`` (n_pieces,) float64: rounding radius of each piece (m);
        - ``edge_joint`` (n_vertices,) int64: joint tag of each edge;
        - ``block_material`` (n_blocks,) int64;
        - ``pair_joint`` (n_materials, n_materials) int64: joint of each material pair (the
          default joint where none is given; -1: no law).
    tolerance : float
        Contacts are kept while gap < tolerance (m).
    cint, cgeo : contact arrays, out (see :mod:`rockdem.core.layout`)
    previous : tuple
        ``(n_old, cint_old, chist_old, joint_law, params)``: the previous contacts (int,
        (C, N_CINT) int64, (C, N_CHIST) float64, sorted by pair, corner; ``n_old`` = 0: none)
        and the joints' laws, (n_joints,) int64 and (n_joints, PARAM_WIDTH) float64. When a
        joint of the scene may dilate (:func:`rockdem.laws.dispatch.may_dilate`), a previous
        contact is kept while its gap < tolerance + its dilation u_dil
        (:func:`~rockdem.laws.dispatch.dilation_opening`).

    Returns
    -------
    int
        Number of contacts; larger than the capacity when the buffers overflowed.
    """
    vertex_offsets, piece_block, rounding, edge_joint, block_material, pair_joint = pieces
    n_old, cint_old, chist_old, joint_law, params = previous
    n_pieces = piece_block.shape[0]
    capacity = cint.shape[0]
    n = 0
    # Largest dilation among the previous contacts (0 unless a joint may dilate: a scene
    # without dilation pays one comparison per joint).
    keep_max = 0.0
    if n_old > 0:
        dilating = False
        for j in range(joint_law.shape[0]):
            if may_dilate(joint_law[j], params[j]):
                dilating = True
        if dilating:
            for i in range(n_old):
                jo = cint_old[i, CI_JOINT]
                if jo >= 0 and may_dilate(joint_law[jo], params[jo]):
                    u = dilation_opening(joint_law[jo], chist_old, i)
                    if u > keep_max:
                        keep_max = u
    i_old = 0
    for k in range(n_pairs):
        lo = pairs[k, 0]
        hi = pairs[k, 1]
        code = lo * n_pieces + hi
        for side in range(2):
            pa = lo if side == 0 else hi
            pb = hi if side == 0 else lo
            ra = rounding[pa]
            rb = rounding[pb]
            reach = ra + rb + tolerance + keep_max
            a0 = vertex_offsets[pa]
            a1 = vertex_offsets[pa + 1]
            b0 = vertex_offsets[pb]
            b1 = vertex_offsets[pb + 1]
            blk_a = piece_block[pa]
            blk_b = piece_block[pb]
            for v in range(a0, a1):
                px = core[v, 0]
                py = core[v, 1]
                dist, kind, feat, nx, ny, fx, fy = closest_feature(px, py, core, b0, b1, reach)
                gap = dist - ra - rb
                if gap >= tolerance:
                    if keep_max == 0.0:
                        continue
                    # A previous contact (same pair and corner: keys are visited in order)
                    # whose dilation still holds its walls apart is kept.
                    while i_old < n_old and (
                        cint_old[i_old, CI_PAIR] < code
                        or (cint_old[i_old, CI_PAIR] == code and cint_old[i_old, CI_VERTEX] < v)
                    ):
                        i_old += 1
                    if not (
                        i_old < n_old
                        and cint_old[i_old, CI_PAIR] == code
                        and cint_old[i_old, CI_VERTEX] == v
                    ):
                        continue
                    jo = cint_old[i_old, CI_JOINT]
                    if (
                        jo < 0
                        or not may_dilate(joint_law[jo], params[jo])
                        or gap >= tolerance + dilation_opening(joint_law[jo], chist_old, i_old)
                    ):
                        continue
                if kind == KIND_CORNER and side == 1:
                    # Keep a mutual corner–corner contact once, from the lower piece.
                    d2, k2, f2, _, _, _, _ = closest_feature(
                        core[feat, 0], core[feat, 1], core, a0, a1, reach
                    )
                    if k2 == KIND_CORNER and f2 == v:
                        continue
                v_prev = v - 1 if v > a0 else a1 - 1
                v_next = v + 1 if v + 1 < a1 else a0
                length = _contact_length(
                    core,
                    kind,
                    feat,
                    (b0, b1),
                    v_prev,
                    v_next,
                    (px, py),
                    (nx, ny),
                    (fx, fy),
                    ra + rb,
                )
                joint = _joint_of(
                    edge_joint,
                    kind,
                    feat,
                    b0,
                    b1,
                    v,
                    v_prev,
                    v_next,
                    core,
                    nx,
                    ny,
                    block_material[blk_a],
                    block_material[blk_b],
                    pair_joint,
                )
                # Midpoint between the rounded surfaces of A (x - ra n) and B (foot + rb n).
                cx = 0.5 * (px - ra * nx + fx + rb * nx)
                cy = 0.5 * (py - ra * ny + fy + rb * ny)
                n = _emit(
                    n,
                    capacity,
                    cint,
                    cgeo,
                    (code, v, kind, feat, blk_a, blk_b, joint),
                    (cx, cy, nx, ny, gap, length),
                )
    return n
