"""Broad phase in 3D: candidate piece pairs from a uniform hash grid over enlarged boxes.

The 2D broad phase (:mod:`rockdem.contact.broadphase`) in one more dimension. Each piece's
axis-aligned box (world vertices ± pad, pad = rounding + tolerance + margin/2) is inserted in
the grid cells it overlaps; the cell size is the largest box side of the "ordinary" pieces, so
each spans at most 2 × 2 × 2 cells. Pieces much larger than the median (a fixed base) stay out
of the grid and are tested against every box directly, which keeps the cost O(N) for an
assembly with a few large boundary blocks. A pair found in several shared cells is reported
once, by the cell holding the lower corner of the boxes' intersection. Pairs of two non-free
blocks and pairs within one block are never candidates.

The list is rebuilt when some block has moved (translation + rotation angle × radius) more
than half the margin since the last rebuild (:func:`needs_rebuild3d`, the Verlet-list
argument). Pairs come out sorted by pair code lo · n_pieces + hi. The kernels allocate
nothing: the hash buckets and the sort work in the caller's ``scratch``
(:func:`rockdem.contact.buffers3d.grid_scratch3d`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from rockdem.core.codes import FIXED

#: A piece whose box side exceeds this multiple of the median side skips the grid (as 2D).
LARGE_PIECE_FACTOR = 8.0


def piece_grid3d(vertices_world: np.ndarray, vertex_offsets: np.ndarray, pad) -> tuple:
    """Which pieces stay out of the grid, and the cell size.

    Parameters
    ----------
    vertices_world : (nv, 3) float64 (m) ; vertex_offsets : (np + 1,) int64
    pad : float or (np,) float64
        Box padding (m).

    Returns
    -------
    is_large : (np,) bool ; cell : float (m)
    """
    off = vertex_offsets
    radius = np.array(
        [
            np.max(np.linalg.norm(vertices_world[s:e] - vertices_world[s:e].mean(0), axis=1))
            for s, e in zip(off[:-1], off[1:], strict=True)
        ]
    )
    side = 2.0 * (radius + pad)
    is_large = side > LARGE_PIECE_FACTOR * np.median(side)
    cell = float(np.max(side[~is_large])) if np.any(~is_large) else 1.0
    return is_large, cell


@njit(cache=True)
def piece_boxes3d(vertices_world, vertex_offsets, pad, boxes):
    """Axis-aligned boxes (xmin, ymin, zmin, xmax, ymax, zmax) of the pieces, enlarged by
    ``pad`` (np,) m, into ``boxes`` (np, 6)."""
    for p in range(vertex_offsets.shape[0] - 1):
        s0 = vertex_offsets[p]
        for c in range(3):
            boxes[p, c] = vertices_world[s0, c]
            boxes[p, c + 3] = vertices_world[s0, c]
        for k in range(s0 + 1, vertex_offsets[p + 1]):
            for c in range(3):
                x = vertices_world[k, c]
                if x < boxes[p, c]:
                    boxes[p, c] = x
                elif x > boxes[p, c + 3]:
                    boxes[p, c + 3] = x
        for c in range(3):
            boxes[p, c] -= pad[p]
            boxes[p, c + 3] += pad[p]


@njit(cache=True, inline="always")
def _overlap(boxes, a, b):
    return (
        boxes[a, 0] <= boxes[b, 3]
        and boxes[b, 0] <= boxes[a, 3]
        and boxes[a, 1] <= boxes[b, 4]
        and boxes[b, 1] <= boxes[a, 4]
        and boxes[a, 2] <= boxes[b, 5]
        and boxes[b, 2] <= boxes[a, 5]
    )


@njit(cache=True, inline="always")
def _push(codes, n, a, b, n_pieces):
    if n < codes.shape[0]:
        codes[n] = min(a, b) * n_pieces + max(a, b)
    return n + 1


@njit(cache=True)
def _grid_entries(boxes, is_large, inv, entries):
    """(cell x, y, z, piece) of every gridded piece and cell it touches; returns the count."""
    n = 0
    for p in range(boxes.shape[0]):
        if is_large[p]:
            continue
        i0 = int(np.floor(boxes[p, 0] * inv))
        i1 = int(np.floor(boxes[p, 3] * inv))
        j0 = int(np.floor(boxes[p, 1] * inv))
        j1 = int(np.floor(boxes[p, 4] * inv))
        k0 = int(np.floor(boxes[p, 2] * inv))
        k1 = int(np.floor(boxes[p, 5] * inv))
        for i in range(i0, i1 + 1):
            for j in range(j0, j1 + 1):
                for k in range(k0, k1 + 1):
                    if n < entries.shape[0]:
                        entries[n, 0] = i
                        entries[n, 1] = j
                        entries[n, 2] = k
                        entries[n, 3] = p
                    n += 1
    return n


@njit(cache=True)
def find_pairs3d(boxes, piece_block, piece_free, is_large, cell, pairs, codes, scratch):
    """Candidate pairs of pieces whose boxes overlap.

    Parameters
    ----------
    boxes : (np, 6) float64
    piece_block : (np,) int64
    piece_free : (np,) bool
        Whether the piece's block is free (pairs of two non-free pieces are skipped).
    is_large : (np,) bool
        Pieces kept out of the grid.
    cell : float
        Grid cell size (m), at least the largest box side of the gridded pieces.
    pairs : (P, 2) int64, out ; codes : (P,) int64, out
        (lo, hi) piece indices and codes lo · np + hi, sorted by code.
    scratch : tuple
        (entries (S, 4) int64, work (10 S + 2,) int64), :func:`.buffers3d.grid_scratch3d`.

    Returns
    -------
    int
        Number of pairs; larger than P when ``pairs`` overflowed (only the count is then
        meaningful); −(entries needed) when ``scratch`` is too small.
    """
    entries, work = scratch
    n_pieces = boxes.shape[0]
    inv = 1.0 / cell
    n_entries = _grid_entries(boxes, is_large, inv, entries)
    if n_entries > entries.shape[0]:
        return -n_entries
    # Counting sort of the entries by hashed cell, in the work array:
    # start (n_buckets + 1) | fill (n_buckets) | order (n_entries) | hashes (n_entries).
    n_buckets = 1
    while n_buckets < 2 * n_entries:
        n_buckets *= 2
    mask = n_buckets - 1
    o_fill = n_buckets + 1
    o_order = o_fill + n_buckets
    o_hash = o_order + n_entries
    for k in range(n_buckets + 1):
        work[k] = 0
    for e in range(n_entries):
        h = (
            (entries[e, 0] * 73856093) ^ (entries[e, 1] * 19349663) ^ (entries[e, 2] * 83492791)
        ) & mask
        work[o_hash + e] = h
        work[h + 1] += 1
    for k in range(n_buckets):
        work[k + 1] += work[k]
        work[o_fill + k] = work[k]
    for e in range(n_entries):
        h = work[o_hash + e]
        work[o_order + work[o_fill + h]] = e
        work[o_fill + h] += 1
    n = 0
    for k in range(n_buckets):
        for u in range(work[k], work[k + 1]):
            eu = work[o_order + u]
            pa = entries[eu, 3]
            for w in range(u + 1, work[k + 1]):
                ew = work[o_order + w]
                if (
                    entries[ew, 0] != entries[eu, 0]
                    or entries[ew, 1] != entries[eu, 1]
                    or entries[ew, 2] != entries[eu, 2]
                ):
                    continue  # hash collision: different cells
                pb = entries[ew, 3]
                if piece_block[pa] == piece_block[pb] or not (piece_free[pa] or piece_free[pb]):
                    continue
                if not _overlap(boxes, pa, pb):
                    continue
                # Report the pair only from the cell holding the intersection's lower corner.
                if (
                    int(np.floor(max(boxes[pa, 0], boxes[pb, 0]) * inv)) != entries[eu, 0]
                    or int(np.floor(max(boxes[pa, 1], boxes[pb, 1]) * inv)) != entries[eu, 1]
                    or int(np.floor(max(boxes[pa, 2], boxes[pb, 2]) * inv)) != entries[eu, 2]
                ):
                    continue
                n = _push(codes, n, pa, pb, n_pieces)
    for p in range(n_pieces):
        if not is_large[p]:
            continue
        for q in range(n_pieces):
            if q == p or (is_large[q] and q < p):
                continue
            if piece_block[p] == piece_block[q] or not (piece_free[p] or piece_free[q]):
                continue
            if _overlap(boxes, p, q):
                n = _push(codes, n, p, q, n_pieces)
    if n <= codes.shape[0]:
        codes[:n].sort()
        for k in range(n):
            pairs[k, 0] = codes[k] // n_pieces
            pairs[k, 1] = codes[k] % n_pieces
    return n


@njit(cache=True)
def needs_rebuild3d(pos, ref_pos, radius, kind, half_margin):
    """True when a non-fixed block moved more than half the margin since the last rebuild:
    |Δc| + θ · radius > margin / 2, θ the rotation angle between the two quaternions.

    ``pos``, ``ref_pos`` (nb, 7) [x, y, z, qw, qx, qy, qz]; ``radius`` (nb,) m; ``kind`` (nb,).
    """
    for b in range(pos.shape[0]):
        if kind[b] == FIXED:
            continue
        dx = pos[b, 0] - ref_pos[b, 0]
        dy = pos[b, 1] - ref_pos[b, 1]
        dz = pos[b, 2] - ref_pos[b, 2]
        dot = (
            pos[b, 3] * ref_pos[b, 3]
            + pos[b, 4] * ref_pos[b, 4]
            + pos[b, 5] * ref_pos[b, 5]
            + pos[b, 6] * ref_pos[b, 6]
        )
        # The chord |q − ±q_ref| between unit quaternions is 2 sin(θ/4), θ the rotation
        # angle (accurate for small θ, unlike acos of the dot product).
        sg = 1.0 if dot >= 0.0 else -1.0
        sq = 0.0
        for c in range(3, 7):
            d = pos[b, c] - sg * ref_pos[b, c]
            sq += d * d
        theta = 4.0 * math.asin(min(0.5 * math.sqrt(sq), 1.0))
        if math.sqrt(dx * dx + dy * dy + dz * dz) + theta * radius[b] > half_margin:
            return True
    return False
