"""Convex decomposition of a cleaned polygon (triangulation + Hertel–Mehlhorn merging).

Conventions (vertices, tags, :data:`~rockdem.geometry.polygon.INTERNAL_EDGE`) are those of
:mod:`rockdem.geometry.polygon`. This module imports only numpy, shapely and
:mod:`rockdem.geometry.polygon`.
"""

from __future__ import annotations

import numpy as np
import shapely
from shapely.geometry import Polygon

from rockdem.geometry.polygon import (
    _COLLINEAR_RTOL,
    _PIECE_AREA_RTOL,
    INTERNAL_EDGE,
    _signed_area,
    clean_polygon,
    is_convex,
)


def _cdt_triangles(v: np.ndarray) -> list[tuple[int, int, int]] | None:
    """Constrained Delaunay triangles of ``v`` as CCW vertex-index triples.

    Returns None if shapely's triangulation does not use exactly the input vertices (then the
    caller falls back to ear clipping).
    """
    index = {(float(x), float(y)): k for k, (x, y) in enumerate(v)}
    tris = []
    for tri in shapely.get_parts(shapely.constrained_delaunay_triangles(Polygon(v))):
        coords = np.asarray(tri.exterior.coords)[:3]
        try:
            ids = [index[(float(x), float(y))] for x, y in coords]
        except KeyError:
            return None
        a, b, c = ids
        cross = (v[b, 0] - v[a, 0]) * (v[c, 1] - v[a, 1]) - (v[b, 1] - v[a, 1]) * (
            v[c, 0] - v[a, 0]
        )
        if cross == 0.0 or len(set(ids)) != 3:
            return None
        tris.append((a, b, c) if cross > 0.0 else (a, c, b))
    if len(tris) != len(v) - 2:
        return None
    return tris


def _ear_clip(v: np.ndarray) -> list[tuple[int, int, int]]:
    """Ear-clipping triangulation of a simple CCW polygon without collinear vertices, O(n²)."""

    def cross(o, a, b):
        return (v[a, 0] - v[o, 0]) * (v[b, 1] - v[o, 1]) - (v[a, 1] - v[o, 1]) * (v[b, 0] - v[o, 0])

    remaining = list(range(len(v)))
    tris: list[tuple[int, int, int]] = []
    guard = 0
    while len(remaining) > 3:
        m = len(remaining)
        found = False
        for i in range(m):
            a, b, c = remaining[i - 1], remaining[i], remaining[(i + 1) % m]
            if cross(a, b, c) <= 0.0:
                continue  # reflex or straight: not an ear
            # An ear contains no other remaining vertex (boundary included).
            blocked = False
            for p in remaining:
                if p in (a, b, c):
                    continue
                if cross(a, b, p) >= 0.0 and cross(b, c, p) >= 0.0 and cross(c, a, p) >= 0.0:
                    blocked = True
                    break
            if not blocked:
                tris.append((a, b, c))
                del remaining[i]
                found = True
                break
        guard += 1
        if not found or guard > 10 * len(v):
            raise RuntimeError("ear clipping found no ear; the polygon is not simple")
    tris.append(tuple(remaining))
    return tris


def _merge_triangles(v: np.ndarray, tris: list[tuple[int, int, int]]) -> list[list[int]]:
    """Hertel–Mehlhorn: remove diagonals while both sides stay convex.

    One pass suffices: a merge only widens the angles of the merged piece, so a diagonal whose
    removal would make a reflex angle never becomes removable later. Diagonals are tried longest
    first (ties by index) — long diagonals are the ones that cut thin, sliver-like pieces, and a
    fixed order keeps the output deterministic.
    """
    n = len(v)
    pieces: dict[int, list[int]] = {}
    owner: dict[tuple[int, int], int] = {}  # directed edge -> piece id
    for pid, tri in enumerate(tris):
        pieces[pid] = list(tri)
        for k in range(3):
            owner[(tri[k], tri[(k + 1) % 3])] = pid

    def turn_ok(p: int, q: int, r: int) -> bool:
        # Strict left turn only. A straight angle would be either two collinear edges with
        # different tags (not representable once cleaned) or two internal edges through a reflex
        # vertex, which clean_polygon would merge into one edge with that vertex in its middle: a
        # T-junction, after which internal edges would no longer pair up between pieces.
        e1 = v[q] - v[p]
        e2 = v[r] - v[q]
        c = e1[0] * e2[1] - e1[1] * e2[0]
        return bool(c > _COLLINEAR_RTOL * float(np.hypot(*e1) * np.hypot(*e2)))

    diagonals = sorted(
        {(min(a, b), max(a, b)) for (a, b) in owner if (b - a) % n not in (1, n - 1)},
        key=lambda d: (-float(np.hypot(*(v[d[1]] - v[d[0]]))), d),
    )
    for a, b in diagonals:
        if (a, b) not in owner or (b, a) not in owner:
            continue
        pid, qid = owner[(a, b)], owner[(b, a)]
        p, q = pieces[pid], pieces[qid]
        # Rotate P to start at b (it then ends at a) and Q to start at a (it then ends at b).
        ib = p.index(b)
        p_rot = p[ib:] + p[:ib]
        ia = q.index(a)
        q_rot = q[ia:] + q[:ia]
        # Merged ring: b, p..., a, q..., (back to b).
        if not turn_ok(p_rot[-2], a, q_rot[1]) or not turn_ok(q_rot[-2], b, p_rot[1]):
            continue
        merged = p_rot + q_rot[1:-1]
        del owner[(a, b)], owner[(b, a)]
        del pieces[qid]
        pieces[pid] = merged
        for k in range(len(merged)):
            owner[(merged[k], merged[(k + 1) % len(merged)])] = pid
    return [pieces[k] for k in sorted(pieces)]


def convex_pieces(vertices, tags, where: str) -> list[tuple[np.ndarray, np.ndarray]]:
    """Split a polygon into convex pieces that cover it exactly.

    A convex polygon is returned as the single piece ``[(vertices, tags)]`` (after
    :func:`clean_polygon`, which leaves a clean input unchanged). A concave polygon is triangulated
    (shapely constrained Delaunay, ear clipping as fallback) and triangles are merged across
    diagonals while the union stays convex (Hertel–Mehlhorn: at most 4× the minimum number of
    pieces). No vertex is added, so original edges are never split and each keeps its tag; the
    new edges between pieces get :data:`INTERNAL_EDGE`. Pieces are strictly convex and meet
    vertex to vertex: every internal edge is an edge of exactly two pieces, in opposite directions.

    Parameters
    ----------
    vertices : array_like, shape (n, 2)
        Polygon, m (cleaned here with :func:`clean_polygon`).
    tags : array_like of int, shape (n,) or None
        Tag of each edge; None means all :data:`NO_JOINT`.
    where : str
        Location prefixed to error messages.

    Returns
    -------
    list of (numpy.ndarray, numpy.ndarray)
        Each piece as (vertices (m, 2) float64 CCW without collinear vertices, tags (m,) int64).
        The piece areas sum to the input's area to 1e-12 relative.

    Raises
    ------
    SceneError
        If the input polygon is invalid (see :func:`clean_polygon`).
    """
    v, t = clean_polygon(vertices, where, tags)
    if is_convex(v):
        return [(v, t)]
    tris = _cdt_triangles(v)
    if tris is None:
        tris = _ear_clip(v)
    n = len(v)
    out = []
    for ring in _merge_triangles(v, tris):
        ring_tags = [
            int(t[i]) if j == (i + 1) % n else INTERNAL_EDGE
            for i, j in zip(ring, ring[1:] + ring[:1], strict=True)
        ]
        out.append(clean_polygon(v[ring], where, np.array(ring_tags, dtype=np.int64)))
    total = _signed_area(v)
    pieces_area = sum(_signed_area(pv) for pv, _ in out)
    if abs(pieces_area - total) > _PIECE_AREA_RTOL * abs(total):
        raise RuntimeError(
            f"{where}: convex pieces cover {pieces_area!r} m² but the polygon has {total!r} m²"
        )
    return out
