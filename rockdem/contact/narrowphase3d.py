"""Narrow phase in 3D: one common plane per candidate piece pair, its patch as sub-contacts.

Per pair (A = lower piece index, B = higher; pair code A · n_pieces + B):

1. the common plane (:mod:`rockdem.contact.sat3d`): the last axis of the pair when the
   re-search rule proves it within ``axis_tol`` of the best candidate, else the full
   separating-axis search; normal n from B to A, separation s (m);
2. s > tolerance: no contact; else the patch and its sub-contacts
   (:mod:`rockdem.contact.patch3d`), written as rows of the 3D contact arrays
   (:mod:`rockdem.core.layout3d`) sorted by (PAIR, VERTEX) — the sub-contact key — so that
   :func:`rockdem.contact.history.carry_history` carries the history unchanged.

Joint of a pair (the 2D rule on faces): the joint that made B's contacted face, else A's
contacted face (when the support feature is a face); else a joint-tagged face of B, then of A,
lying along the plane (its normal within asin 0.1 ≈ 5.7° of ±n, 2D's "edge along the contact");
a bonded face (intact rock, tag −3 − joint) counts as its joint's face (the bond itself is the
solver's business); else the material-pair table ``pair_joint`` (holding the default; −1: none).

Per-pair state (``pstate``, rows aligned with the pair list, carried across pair rebuilds by
pair code with :func:`carry_pair_state`): ``pf`` (P, 12) float64 — relative pose of B in A's
frame at the last full search (t_rel (3) m, q_rel (4)), G₀ (m), then this step's common plane:
separation s (m) and unit normal n (3) from B to A; ``pi`` (P, 4) int64 — valid flag, axis
kind, axis indices i, j.

``stats`` (4,) int64 counters (added to): full searches, last axis kept, pairs found apart
along their last axis, pairs in contact.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from rockdem.contact.broadphase3d import find_pairs3d, needs_rebuild3d, piece_boxes3d, piece_grid3d
from rockdem.contact.buffers3d import (
    ContactBuffer3D,
    PairBuffer3D,
    grid_scratch3d,
    pack_pieces3d,
    patch_scratch,
    world_arrays,
)
from rockdem.contact.patch3d import (
    EPS_REL,
    P_EDGES,
    P_VERTEX_A,
    P_VERTEX_B,
    area_shares,
    clip_features,
    face_plane,
    initial_tangent,
    pack_key,
    support_feature,
)
from rockdem.contact.sat3d import (
    axis_value,
    full_sat,
    keep_last_axis,
    relative_motion,
    relative_pose,
    world_geometry3d,
)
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
    CG3_FX,
    CG3_FY,
    CG3_FZ,
    CG3_GAP,
    CG3_NX,
    CG3_NY,
    CG3_NZ,
    CG3_PX,
    CG3_PY,
    CG3_PZ,
    KIND3_EDGE_EDGE,
    KIND3_VERTEX_FACE,
)

#: A tagged face "lies along" the plane when |n_f · n| ≥ this (2D: |edge · n| < 0.1).
COS_ALONG = float(np.sqrt(1.0 - 0.1**2))

#: Default re-search tolerance of the persisted axis, as a fraction of the contact tolerance.
AXIS_TOL_FRACTION = 0.01

PF_WIDTH = 12
PI_WIDTH = 4
PF_G0 = 7
PF_S = 8
PI_VALID, PI_KIND, PI_I, PI_J = 0, 1, 2, 3
STAT_FULL, STAT_KEPT, STAT_APART, STAT_CONTACT = 0, 1, 2, 3

__all__ = [
    "AXIS_TOL_FRACTION",
    "COS_ALONG",
    "ContactDetector3D",
    "carry_pair_state",
    "detect_contacts_3d",
    "initial_tangent",
]


@njit(cache=True)
def _pair_axis(k, pa, pb, pos, geo, world, cfg, pstate, stats):
    """Common-plane axis of pair row k: (s, nx, ny, nz, searched). Updates the pair state
    after a full search (reference pose and axis; G₀ is set by the caller)."""
    piece_block, size, radius = geo[0], geo[14], geo[15]
    pf, pi = pstate
    tol = cfg[0]
    axis_tol = cfg[1]
    ba = piece_block[pa]
    bb = piece_block[pb]
    if pi[k, PI_VALID] == 1:
        s, nx, ny, nz = axis_value(pi[k, PI_KIND], pi[k, PI_I], pi[k, PI_J], pa, pb, geo, world)
        if s > tol:
            stats[2] += 1
            return s, nx, ny, nz, False
        if s > -1e299:
            motion = relative_motion(pos, ba, bb, pf[k], radius[bb])
            if keep_last_axis(s, pf[k, PF_G0], motion, axis_tol):
                stats[1] += 1
                return s, nx, ny, nz, False
    stats[0] += 1
    s, nx, ny, nz, kind, i, j = full_sat(pa, pb, geo, world, size[pa] + size[pb])
    tx, ty, tz, qw, qx, qy, qz = relative_pose(pos, ba, bb)
    pf[k, 0] = tx
    pf[k, 1] = ty
    pf[k, 2] = tz
    pf[k, 3] = qw
    pf[k, 4] = qx
    pf[k, 5] = qy
    pf[k, 6] = qz
    pf[k, PF_G0] = 1e300
    pi[k, PI_VALID] = 1
    pi[k, PI_KIND] = kind
    pi[k, PI_I] = i
    pi[k, PI_J] = j
    return s, nx, ny, nz, True


@njit(cache=True, inline="always")
def _tag_joint(tag):
    """Joint of a face tag: the tag itself (>= 0), the joint of a bonded face (tag <= -3 is
    -3 - joint, :func:`rockdem.geometry.cutting3d.bonded_tag`), else -1 (no joint face)."""
    if tag >= 0:
        return tag
    if tag <= -3:
        return -3 - tag
    return -1


@njit(cache=True)
def _joint(fa, ma, fb, mb, nx, ny, nz, geo, world, mats):
    """Joint of the pair's patch (module doc). ``fa``, ``fb`` the support faces of A and B,
    ``ma``, ``mb`` their feature vertex counts, ``mats`` (material A, material B, pair_joint)."""
    face_joint = geo[11]
    fnw = world[1]
    jb = _tag_joint(face_joint[fb])
    ja = _tag_joint(face_joint[fa])
    if mb >= 3 and jb >= 0:
        return jb
    if ma >= 3 and ja >= 0:
        return ja
    for f, j in ((fb, jb), (fa, ja)):
        c = abs(fnw[f, 0] * nx + fnw[f, 1] * ny + fnw[f, 2] * nz)
        if j >= 0 and c >= COS_ALONG:
            return j
    mat_a, mat_b, pair_joint = mats
    return pair_joint[mat_a, mat_b]


@njit(cache=True)
def _patch(code, pa, pb, normal, geo, world, tables, tol, out, n, scratch):
    """Sub-contact rows of one pair from row ``n`` on; returns (new row count, smallest gap).

    ``normal`` = (nx, ny, nz) from B to A; ``tables`` = (block_material, pair_joint);
    ``out`` = (cint, cgeo); ``scratch`` = (poly_a, pid_a, poly_b, pid_b, pts, pint, order).
    """
    piece_block, size = geo[0], geo[14]
    block_material, pair_joint = tables
    cint, cgeo = out
    poly_a, pid_a, poly_b, pid_b, pts, pint, order = scratch
    nx, ny, nz = normal
    pcw = world[4]
    ox = pcw[pa, 0]
    oy = pcw[pa, 1]
    oz = pcw[pa, 2]
    t1x, t1y, t1z = initial_tangent(nx, ny, nz)
    t2x = ny * t1z - nz * t1y
    t2y = nz * t1x - nx * t1z
    t2z = nx * t1y - ny * t1x
    frame = (ox, oy, oz, nx, ny, nz, t1x, t1y, t1z, t2x, t2y, t2z)
    ma, fa = support_feature(pa, 0, frame, geo, world, tol, poly_a, pid_a)
    mb, fb = support_feature(pb, 1, frame, geo, world, tol, poly_b, pid_b)
    ell = min(size[pa], size[pb])
    eps = EPS_REL * (size[pa] + size[pb])
    plane_a = face_plane(fa, frame, world)
    plane_b = face_plane(fb, frame, world)
    npt = clip_features(
        (poly_a, pid_a), ma, (poly_b, pid_b), mb, plane_a, plane_b, eps, (pts, pint)
    )
    area_shares(pts, npt, order, ell, eps)
    ba = piece_block[pa]
    bb = piece_block[pb]
    joint = _joint(
        fa, ma, fb, mb, nx, ny, nz, geo, world,
        (block_material[ba], block_material[bb], pair_joint),
    )  # fmt: skip
    for i in range(npt):
        prov = pint[i, 0]
        if prov == P_VERTEX_A:
            pint[i, 3] = pack_key(KIND3_VERTEX_FACE, pint[i, 1], 0)
        elif prov == P_VERTEX_B:
            pint[i, 3] = pack_key(KIND3_VERTEX_FACE, pint[i, 2], 0)
        else:
            pint[i, 3] = pack_key(KIND3_EDGE_EDGE, pint[i, 1], pint[i, 2])
        order[i] = i
    for i in range(1, npt):
        key = order[i]
        j = i - 1
        while j >= 0 and pint[order[j], 3] > pint[key, 3]:
            order[j + 1] = order[j]
            j -= 1
        order[j + 1] = key
    gmin = 1e300
    capacity = cint.shape[0]
    for r in range(npt):
        i = order[r]
        prov = pint[i, 0]
        gap = pts[i, 2] - pts[i, 3]
        gmin = min(gmin, gap)
        if n < capacity:
            sg = -1.0 if prov == P_VERTEX_B else 1.0
            cint[n, CI_PAIR] = code
            cint[n, CI_VERTEX] = pint[i, 3]
            cint[n, CI_KIND] = KIND3_EDGE_EDGE if prov == P_EDGES else KIND3_VERTEX_FACE
            cint[n, CI_FEATURE] = pint[i, 2] if prov == P_EDGES else (fa if sg < 0 else fb)
            cint[n, CI_BLOCK_A] = bb if sg < 0 else ba
            cint[n, CI_BLOCK_B] = ba if sg < 0 else bb
            cint[n, CI_JOINT] = joint
            hm = 0.5 * (pts[i, 2] + pts[i, 3])
            cgeo[n, CG3_PX] = ox + pts[i, 0] * t1x + pts[i, 1] * t2x + hm * nx
            cgeo[n, CG3_PY] = oy + pts[i, 0] * t1y + pts[i, 1] * t2y + hm * ny
            cgeo[n, CG3_PZ] = oz + pts[i, 0] * t1z + pts[i, 1] * t2z + hm * nz
            cgeo[n, CG3_NX] = sg * nx
            cgeo[n, CG3_NY] = sg * ny
            cgeo[n, CG3_NZ] = sg * nz
            cgeo[n, CG3_GAP] = gap
            cgeo[n, CG3_AREA] = pts[i, 4]
            cgeo[n, CG3_FX] = 0.0
            cgeo[n, CG3_FY] = 0.0
            cgeo[n, CG3_FZ] = 0.0
        n += 1
    return n, gmin


@njit(cache=True)
def detect_contacts_3d(pairs, n_pairs, pos, geo, world, tables, cfg, pstate, out, scratch, stats):
    """Detect the sub-contacts of all candidate pairs.

    Parameters
    ----------
    pairs : (P, 2) int64
        Candidate (lo, hi) piece pairs sorted by pair code (:mod:`.broadphase3d`); first
        ``n_pairs`` valid.
    pos : (n_blocks, 7) float64
        Block centroids (m) and unit quaternions (w, x, y, z).
    geo, world : tuple
        Packed geometry (:func:`rockdem.contact.buffers3d.pack_pieces3d`) and the world
        geometry of this step (:func:`rockdem.contact.sat3d.world_geometry3d`).
    tables : tuple
        (block_material (n_blocks,) int64, pair_joint (n_mat, n_mat) int64).
    cfg : (2,) float64
        Contact tolerance (m): pairs with separation > tolerance have no contact and the
        support features take the vertices within it of the extreme; axis tolerance (m) of
        the re-search rule.
    pstate : tuple
        (pf (P, 12) float64, pi (P, 4) int64), the per-pair state (module doc), in/out.
    out : tuple
        (cint (C, N_CINT) int64, cgeo (C, N_CGEO3) float64), out.
    scratch : tuple
        Work arrays of :func:`rockdem.contact.buffers3d.patch_scratch`.
    stats : (4,) int64
        Counters (module doc), added to.

    Returns
    -------
    int
        Number of sub-contact rows; larger than the capacity when ``out`` overflowed (only the
        count is then meaningful; the pair state is still valid).
    """
    n_pieces = geo[0].shape[0]
    tol = cfg[0]
    pf = pstate[0]
    n = 0
    for k in range(n_pairs):
        pa = pairs[k, 0]
        pb = pairs[k, 1]
        s, nx, ny, nz, searched = _pair_axis(k, pa, pb, pos, geo, world, cfg, pstate, stats)
        pf[k, PF_S] = s
        pf[k, PF_S + 1] = nx
        pf[k, PF_S + 2] = ny
        pf[k, PF_S + 3] = nz
        if s > tol:
            continue
        stats[3] += 1
        code = pa * n_pieces + pb
        n, gmin = _patch(code, pa, pb, (nx, ny, nz), geo, world, tables, tol, out, n, scratch)
        if searched:
            # G₀: −penetration depth when overlapping; when apart, an upper bound of the
            # distance (every patch gap joins a point of A to a point of B).
            pf[k, PF_G0] = s if s <= 0.0 else max(s, gmin)
    return n


@njit(cache=True)
def carry_pair_state(n_old, codes_old, pstate_old, n_new, codes_new, pstate_new):
    """Copy the per-pair state of pairs present in both sorted pair lists (by pair code);
    new pairs start invalid (their first detection runs the full search).

    Returns the number of pairs carried.
    """
    pf_old, pi_old = pstate_old
    pf_new, pi_new = pstate_new
    i = 0
    kept = 0
    for j in range(n_new):
        c = codes_new[j]
        while i < n_old and codes_old[i] < c:
            i += 1
        if i < n_old and codes_old[i] == c:
            for col in range(pf_new.shape[1]):
                pf_new[j, col] = pf_old[i, col]
            for col in range(pi_new.shape[1]):
                pi_new[j, col] = pi_old[i, col]
            kept += 1
        else:
            for col in range(pi_new.shape[1]):
                pi_new[j, col] = 0
    return kept


class ContactDetector3D:
    """Python driver of one complete detection step (world update, Verlet-listed broad phase,
    narrow phase), with growing buffers; for checks, tests and benchmarks. A time-stepping
    solver calls the same kernels from its compiled step.

    Parameters
    ----------
    blocks : Blocks3D
    tolerance : float
        Contact tolerance (m).
    margin : float
        Verlet margin (m): the pair list is rebuilt when a block moved more than margin / 2.
    block_material : (n_blocks,) int64, optional ; pair_joint : (n_mat, n_mat) int64, optional
        Joint table (default: one material, joint 0).
    axis_tol : float, optional
        Re-search tolerance of the persisted axis (m); default ``AXIS_TOL_FRACTION`` ×
        tolerance.
    """

    def __init__(
        self, blocks, tolerance, margin, block_material=None, pair_joint=None, axis_tol=None
    ):

        self.geo = pack_pieces3d(blocks)
        self.world = world_arrays(self.geo)
        nb = len(self.geo[15])
        mat = np.zeros(nb, np.int64) if block_material is None else block_material
        pj = np.zeros((1, 1), np.int64) if pair_joint is None else pair_joint
        self.tables = (np.ascontiguousarray(mat, np.int64), np.ascontiguousarray(pj, np.int64))
        self.kind = np.ascontiguousarray(blocks.kind)
        self.piece_free = self.kind[self.geo[0]] == FREE
        tol_axis = AXIS_TOL_FRACTION * tolerance if axis_tol is None else axis_tol
        self.cfg = np.array([tolerance, tol_axis])
        self.half_margin = 0.5 * margin
        self.pad = np.full(len(self.geo[0]), tolerance + 0.5 * margin) + blocks.rounding
        pos0 = np.hstack([blocks.centroid, blocks.orientation])
        world_geometry3d(pos0, self.geo, self.world)
        self.is_large, self.cell = piece_grid3d(self.world[0], self.geo[1], self.pad)
        self.boxes = np.zeros((len(self.geo[0]), 6))
        self.grid = grid_scratch3d(8 * len(self.geo[0]))
        self.pairs = PairBuffer3D.empty(16)
        self.n_pairs = 0
        self.contacts = ContactBuffer3D.empty(16)
        self.scratch = patch_scratch(self.geo)
        self.stats = np.zeros(4, np.int64)
        self.ref_pos = None
        self.rebuilds = 0

    def rebuild_pairs(self, pos):
        """New candidate pairs at ``pos`` (world geometry already updated), with the per-pair
        state of the pairs that persist."""

        piece_boxes3d(self.world[0], self.geo[1], self.pad, self.boxes)
        new = PairBuffer3D.empty(self.pairs.capacity)
        while True:
            n = find_pairs3d(
                self.boxes, self.geo[0], self.piece_free, self.is_large, self.cell, new.pairs,
                new.codes, self.grid,
            )  # fmt: skip
            if n < 0:
                self.grid = grid_scratch3d(int(1.5 * -n))
            elif n > new.capacity:
                new = PairBuffer3D.empty(int(1.5 * n) + 16)
            else:
                break
        carry_pair_state(self.n_pairs, self.pairs.codes, self.pairs.state, n, new.codes, new.state)
        self.pairs, self.n_pairs = new, n
        self.ref_pos = pos.copy()
        self.rebuilds += 1

    def detect(self, pos) -> int:
        """Detect at block poses ``pos`` (nb, 7); returns the number of rows in
        ``self.contacts`` (grown as needed)."""

        pos = np.ascontiguousarray(pos, np.float64)
        world_geometry3d(pos, self.geo, self.world)
        radius = self.geo[15]
        if self.ref_pos is None or needs_rebuild3d(
            pos, self.ref_pos, radius, self.kind, self.half_margin
        ):
            self.rebuild_pairs(pos)
        while True:
            c = self.contacts
            n = detect_contacts_3d(
                self.pairs.pairs, self.n_pairs, pos, self.geo, self.world, self.tables,
                self.cfg, self.pairs.state, (c.cint, c.cgeo), self.scratch, self.stats,
            )  # fmt: skip
            if n <= c.capacity:
                return n
            self.contacts = ContactBuffer3D.empty(int(1.5 * n) + 16)
