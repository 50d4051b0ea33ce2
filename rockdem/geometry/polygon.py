"""Two-dimensional polygon geometry: validation, convex decomposition, mass properties, erosion.

Conventions used throughout :mod:`rockdem.geometry`:

* ``vertices`` is a float64 array of shape ``(n, 2)`` in metres, counter-clockwise (CCW), stored
  as an *open* ring (the last vertex is not a copy of the first).
* Edge ``k`` goes from vertex ``k`` to vertex ``(k + 1) % n``.
* ``tags`` is an int64 array of shape ``(n,)``; ``tags[k]`` says where edge ``k`` came from:
  :data:`NO_JOINT` (domain boundary or user-drawn), :data:`INTERNAL_EDGE` (created by splitting a
  concave block into convex pieces; it never touches another block) or a joint id ``>= 0``.

This module imports only numpy, shapely and :mod:`rockdem.core.errors`.
"""

from __future__ import annotations

import numbers
import re

import numpy as np
import shapely
from shapely.geometry import Polygon

from rockdem.core.errors import SceneError

NO_JOINT = -1
"""Tag of an edge that comes from no joint: domain boundary or a user-drawn block edge."""

INTERNAL_EDGE = -2
"""Tag of an edge between two convex pieces of the same rigid block (never a contact)."""

# Tolerances are relative to the polygon's bounding-box diagonal L (or L² for areas), so that the
# same polygon drawn in millimetres or kilometres is treated identically.
_DUPLICATE_RTOL = 1e-12  # consecutive vertices closer than this × L are one vertex
_COLLINEAR_RTOL = 1e-9  # |sin| of the turn angle below which a vertex is straight
_AREA_RTOL = 1e-12  # |area| below this × L² is "zero area"
_PIECE_AREA_RTOL = 1e-12  # convex pieces must sum to the input area to this relative precision

MAX_COORDINATE = 1e9
"""Largest |x|, |y| of a vertex, m (25 × the Earth's circumference: UTM and geocentric
coordinates fit with room to spare; anything larger is a unit error, and squares of lengths such
as areas, moments and energies stay far from float64 overflow)."""

MIN_DIGITS = 1e6
"""A polygon must be at least this many float64 spacings (ulp) of its largest coordinate across:
its own geometry then keeps six significant digits. A 5 cm block at UTM northing 5e6 m has
7e7 ulp (fine); a 0.1 m block at 1e12 m has 1e3 ulp (its corners are rounded to 0.1 mm)."""


# --------------------------------------------------------------------------------------------
# small helpers
# --------------------------------------------------------------------------------------------


def _as_xy(vertices) -> np.ndarray:
    """Convert to a float64 (n, 2) array without user-facing checks (internal callers)."""
    v = np.asarray(vertices, dtype=np.float64)
    if v.ndim != 2 or v.shape[1] != 2 or v.shape[0] < 3:
        raise ValueError(f"vertices must have shape (n >= 3, 2); found shape {v.shape}")
    return v


def _bbox_diagonal(v: np.ndarray) -> float:
    """Length of the bounding-box diagonal of ``v`` (n, 2), m."""
    ext = v.max(axis=0) - v.min(axis=0)
    return float(np.hypot(ext[0], ext[1]))


def _signed_area(v: np.ndarray) -> float:
    """Shoelace signed area of ``v`` (n, 2) (positive if CCW), m².

    Coordinates are shifted to the first vertex first: this removes the cancellation error that
    the raw shoelace sum suffers when the polygon is far from the origin.
    """
    d = v - v[0]
    x, y = d[:, 0], d[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def signed_area(vertices) -> float:
    """Signed area of a polygon.

    Parameters
    ----------
    vertices : array_like, shape (n, 2)
        Open ring, m.

    Returns
    -------
    float
        Area in m², positive if the ring is counter-clockwise, negative if clockwise.
    """
    return _signed_area(_as_xy(vertices))


def _fmt_point(p) -> str:
    return f"({float(p[0]):.6g}, {float(p[1]):.6g})"


def _find_non_number(vertices):
    """Return ``(i, j, value)`` of the first coordinate that is not a real number, or None."""
    try:
        for i in range(len(vertices)):
            row = vertices[i]
            for j in range(len(row)):
                val = row[j]
                if isinstance(val, bool | np.bool_) or not isinstance(val, numbers.Real):
                    return i, j, val
    except TypeError:
        return None
    return None


def _parse_vertices(vertices, where: str) -> np.ndarray:
    """Turn user input into a finite float64 (n, 2) array or raise :class:`SceneError`."""
    try:
        raw = np.asarray(vertices)
    except ValueError:
        # numpy >= 1.24 refuses ragged nested sequences.
        lengths = []
        try:
            lengths = [len(row) for row in vertices]
        except TypeError:
            pass
        raise SceneError(
            f"vertices is a ragged sequence (row lengths {lengths}); "
            "expected n rows of 2 coordinates [x, y] in m",
            where,
        ) from None
    if raw.ndim != 2 or raw.shape[1] != 2:
        found = f"a {type(vertices).__name__}" if raw.ndim == 0 else f"shape {raw.shape}"
        raise SceneError(
            f"vertices has {found}; expected an (n, 2) array of [x, y] coordinates in m", where
        )
    if raw.dtype.kind not in "iuf":
        bad = _find_non_number(vertices)
        if bad is not None:
            i, j, val = bad
            raise SceneError(
                f"vertices[{i}][{j}] is {val!r} ({type(val).__name__}); expected a number (m)",
                where,
            )
        raise SceneError(
            f"vertices has element type {raw.dtype}; expected numbers (m)",
            where,
        )
    with np.errstate(over="ignore"):
        v = raw.astype(np.float64)
    finite = np.isfinite(v).all(axis=1)
    if not finite.all():
        i = int(np.flatnonzero(~finite)[0])
        raise SceneError(
            f"vertices[{i}] = {_fmt_point(v[i])} is not finite; expected finite coordinates (m)",
            where,
        )
    far = np.abs(v).max(axis=1) > MAX_COORDINATE
    if far.any():
        i = int(np.flatnonzero(far)[0])
        raise SceneError(
            f"vertices[{i}] = {_fmt_point(v[i])} is too far from the origin; expected "
            f"|x|, |y| <= {MAX_COORDINATE:g} m (check the units)",
            where,
        )
    return v


def _parse_tags(tags, n: int, where: str) -> np.ndarray:
    """Turn user tags into an int64 (n,) array or raise :class:`SceneError`."""
    if tags is None:
        return np.full(n, NO_JOINT, dtype=np.int64)
    t = np.asarray(tags)
    if t.shape != (n,):
        raise SceneError(f"tags has shape {t.shape}; expected ({n},), one tag per edge", where)
    if t.dtype.kind == "f" and np.all(np.isfinite(t)) and np.all(t == np.round(t)):
        t = t.astype(np.int64)
    if t.dtype.kind not in "iu":
        raise SceneError(f"tags has element type {t.dtype}; expected integers", where)
    t = t.astype(np.int64)
    if np.any(t < INTERNAL_EDGE):
        k = int(np.flatnonzero(t < INTERNAL_EDGE)[0])
        raise SceneError(
            f"tags[{k}] = {int(t[k])}; expected -2 (internal), -1 (no joint) or a joint id >= 0",
            where,
        )
    return t


def _point_segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from point ``p`` (2,) to each segment ``a[k]``-``b[k]`` (k, 2), m."""
    ab = b - a
    ap = p - a
    len2 = np.einsum("ij,ij->i", ab, ab)
    t = np.clip(np.einsum("ij,ij->i", ap, ab) / np.where(len2 > 0.0, len2, 1.0), 0.0, 1.0)
    closest = a + t[:, None] * ab
    return np.hypot(*(p - closest).T)


def _self_intersection_message(v: np.ndarray, orig: np.ndarray, reason: str, scale: float) -> str:
    """Describe why ``v`` is not a simple ring, naming the crossing edges when cheap.

    ``orig[k]`` is the index in the user's input of cleaned vertex ``k``, so that the edges named
    in the message are the ones the user wrote.
    """
    m = re.search(r"\[([^\]]+)\]", reason)
    if m is None:
        return f"polygon is not a simple ring (shapely: {reason}); vertices must form a simple ring"
    try:
        p = np.array([float(s) for s in m.group(1).split()[:2]])
    except ValueError:
        return f"polygon is not a simple ring (shapely: {reason}); vertices must form a simple ring"
    n = len(v)
    dist = _point_segment_distance(p, v, np.roll(v, -1, axis=0))
    near = np.flatnonzero(dist <= max(1e-9 * scale, 1e-300))
    if near.size < 2:
        near = np.argsort(dist, kind="stable")[:2]
    # Prefer two edges that do not share a vertex: adjacent edges always meet at their common
    # vertex, which is not the defect the user needs to see.
    pair = None
    for ii, a in enumerate(near):
        for b in near[ii + 1 :]:
            if (b - a) % n not in (1, n - 1):
                pair = (int(a), int(b))
                break
        if pair is not None:
            break
    if pair is None:
        pair = (int(near[0]), int(near[1]))
        verb = "overlap"
    else:
        verb = "cross"
    e1, e2 = (int(orig[k]) for k in pair)
    return (
        f"polygon is self-intersecting (edges {e1} and {e2} {verb} near {_fmt_point(p)}); "
        "edges count from 0: edge k runs from vertex k (counted from 0 in the list as written) "
        "to the next vertex; vertices must form a simple ring"
    )


def _collinear_mask(v: np.ndarray) -> np.ndarray:
    """True for vertex k if edges k-1 and k point the same way within the collinear tolerance.

    Antiparallel edges (a zero-width spike) are not flagged: removing the spike vertex would
    silently change the user's outline, and shapely reports a spike as self-intersecting.
    """
    e_out = np.roll(v, -1, axis=0) - v
    e_in = np.roll(e_out, 1, axis=0)
    cross = e_in[:, 0] * e_out[:, 1] - e_in[:, 1] * e_out[:, 0]
    dot = np.einsum("ij,ij->i", e_in, e_out)
    norms = np.hypot(*e_in.T) * np.hypot(*e_out.T)
    return (np.abs(cross) <= _COLLINEAR_RTOL * norms) & (dot > 0.0)


# --------------------------------------------------------------------------------------------
# validation
# --------------------------------------------------------------------------------------------


def clean_polygon(vertices, where: str, tags=None) -> tuple[np.ndarray, np.ndarray]:
    """Validate and normalise one polygon.

    Steps, in order: drop a closing vertex equal to the first and consecutive duplicates
    (distance <= 1e-12 × L, L the bounding-box diagonal); refuse fewer than 3 distinct vertices,
    all-collinear vertices, a ring that is not simple and an area below 1e-12 × L²; drop
    collinear vertices (adjacent edges parallel and same direction within |sin θ| <= 1e-9),
    the merged edge keeping the first edge's tag; reverse to counter-clockwise if needed, each tag
    following its edge.

    Parameters
    ----------
    vertices : array_like, shape (n, 2)
        Polygon outline, m, open or closed ring, either orientation (e.g. nested lists from TOML).
    where : str
        Location prefixed to error messages, e.g. ``"slope.toml: [[block]] 'b3'.vertices"``.
    tags : array_like of int, shape (n,), optional
        Tag of each input edge (edge k from vertex k to k+1); default all :data:`NO_JOINT`.

    Returns
    -------
    vertices : numpy.ndarray, shape (m, 2), float64
        Counter-clockwise open ring without duplicate or collinear vertices, m.
    tags : numpy.ndarray, shape (m,), int64
        Tag of each remaining edge.

    Raises
    ------
    SceneError
        Non-numeric or non-finite coordinates, wrong shape, fewer than 3 distinct vertices, zero
        area or a self-intersecting ring. The message starts with ``where``.
    """
    v = _parse_vertices(vertices, where)
    t = _parse_tags(tags, len(v), where)
    orig = np.arange(len(v))
    if len(v) == 0:
        raise SceneError("polygon has 0 vertices; expected at least 3 distinct vertices", where)
    scale = _bbox_diagonal(v)

    # Duplicates: an edge of (near) zero length is dropped together with its start vertex, so the
    # previous edge now ends where the zero-length edge ended. This also removes the closing
    # vertex of a closed ring (its edge back to vertex 0 has zero length).
    dup_tol = _DUPLICATE_RTOL * scale
    while len(v) > 1:
        lengths = np.hypot(*(np.roll(v, -1, axis=0) - v).T)
        keep = lengths > dup_tol
        if keep.all():
            break
        if not keep.any():
            keep[0] = True
        v, t, orig = v[keep], t[keep], orig[keep]
    if len(v) < 3 or scale == 0.0:
        n_distinct = 1 if scale == 0.0 else len(v)
        raise SceneError(
            f"polygon has {n_distinct} distinct vertices; expected at least 3 distinct vertices",
            where,
        )
    ulp = float(np.spacing(np.abs(v).max()))
    if scale < MIN_DIGITS * ulp:
        raise SceneError(
            f"polygon of size {scale:.3g} m at {_fmt_point(v[0])} is too small for its distance "
            f"from the origin: float64 resolves {ulp:.3g} m there, so its shape would keep fewer "
            f"than 6 significant digits; expected a size >= {MIN_DIGITS * ulp:.3g} m, or "
            "coordinates relative to a nearer origin",
            where,
        )

    # All vertices on one line: the ring is also "not simple" for shapely, but "zero area" is
    # the message that tells the user what is wrong.
    centred = v - v.mean(axis=0)
    _, _, vt = np.linalg.svd(centred, full_matrices=False)
    off_line = np.abs(centred @ vt[1])
    if off_line.max() <= _AREA_RTOL * scale:
        raise SceneError(
            f"polygon has zero area (all {len(v)} distinct vertices lie on one line); "
            "expected a polygon with positive area",
            where,
        )

    reason = shapely.is_valid_reason(Polygon(v))
    if reason != "Valid Geometry":
        raise SceneError(_self_intersection_message(v, orig, reason, scale), where)

    area = _signed_area(v)
    threshold = _AREA_RTOL * scale * scale
    if abs(area) < threshold:
        raise SceneError(
            f"polygon area {abs(area):.3g} m² is below 1e-12 × bbox_diagonal² = {threshold:.3g} m²;"
            " expected a polygon with positive area",
            where,
        )

    # Collinear vertices: removing vertex k merges edges k-1 and k into one edge that starts at
    # vertex k-1 and therefore keeps tag k-1 (the first edge's tag). Loop because tolerance-level
    # removals can expose another nearly straight vertex.
    removed = False
    while len(v) > 3:
        straight = _collinear_mask(v)
        if not straight.any():
            break
        if straight.sum() > len(v) - 3:
            break  # cannot happen for positive area; guard against an infinite loop
        v, t, orig = v[~straight], t[~straight], orig[~straight]
        removed = True
    if removed and not shapely.is_valid(Polygon(v)):
        # Straightening within tolerance made two nearly touching edges cross.
        reason = shapely.is_valid_reason(Polygon(v))
        raise SceneError(_self_intersection_message(v, orig, reason, scale), where)

    if area < 0.0:
        # Reversed ring [v0, v(n-1), ..., v1]: its edge j runs along original edge n-1-j, so the
        # tags are simply reversed.
        v = np.roll(v[::-1], 1, axis=0)
        t = t[::-1]
    return np.ascontiguousarray(v, dtype=np.float64), np.ascontiguousarray(t, dtype=np.int64)


def is_convex(vertices) -> bool:
    """Whether a counter-clockwise polygon is convex.

    Collinear vertices (|sin θ| <= 1e-9 between adjacent edges) count as convex.

    Parameters
    ----------
    vertices : array_like, shape (n, 2)
        Counter-clockwise open ring, m.

    Returns
    -------
    bool
        True if every turn is a left turn (or straight) and the ring winds exactly once.
    """
    v = _as_xy(vertices)
    e_out = np.roll(v, -1, axis=0) - v
    e_in = np.roll(e_out, 1, axis=0)
    cross = e_in[:, 0] * e_out[:, 1] - e_in[:, 1] * e_out[:, 0]
    norms = np.hypot(*e_in.T) * np.hypot(*e_out.T)
    if np.any(cross < -_COLLINEAR_RTOL * norms):
        return False
    # All left turns is not enough on its own: a pentagram turns left everywhere but winds twice.
    turning = np.arctan2(cross, np.einsum("ij,ij->i", e_in, e_out)).sum()
    return bool(abs(turning - 2.0 * np.pi) < 1e-6)


# --------------------------------------------------------------------------------------------
# convex decomposition
# --------------------------------------------------------------------------------------------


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


# --------------------------------------------------------------------------------------------
# mass properties and erosion
# --------------------------------------------------------------------------------------------


def polygon_mass_properties(vertices) -> tuple[float, np.ndarray, float]:
    """Area, centroid and polar second moment of area of a simple polygon.

    Exact closed forms (Green's theorem over the edges), evaluated in coordinates relative to the
    first vertex to avoid cancellation far from the origin. The result does not depend on the
    orientation: a clockwise ring gives the same positive area and moment.

    Parameters
    ----------
    vertices : array_like, shape (n, 2)
        Simple polygon, open ring, m (counter-clockwise by convention).

    Returns
    -------
    area : float
        Area, m² (> 0).
    centroid : numpy.ndarray, shape (2,)
        Centroid, m.
    polar_moment : float
        ``J = ∫ |r − c|² dA`` about the centroid ``c``, m⁴ (multiply by density for the mass
        moment of inertia per unit thickness).
    """
    v = _as_xy(vertices)
    ref = v[0]
    d = v - ref
    x0, y0 = d[:, 0], d[:, 1]
    x1, y1 = np.roll(x0, -1), np.roll(y0, -1)
    w = x0 * y1 - x1 * y0  # twice the signed area of the triangle (ref, v_k, v_k+1)
    a2 = float(np.sum(w))
    if a2 == 0.0:
        raise ValueError("polygon has zero area; mass properties are undefined")
    area = 0.5 * a2
    cx = float(np.sum((x0 + x1) * w)) / (3.0 * a2)
    cy = float(np.sum((y0 + y1) * w)) / (3.0 * a2)
    ixx = float(np.sum((y0 * y0 + y0 * y1 + y1 * y1) * w)) / 12.0  # ∫ y² dA about ref
    iyy = float(np.sum((x0 * x0 + x0 * x1 + x1 * x1) * w)) / 12.0  # ∫ x² dA about ref
    # Parallel-axis theorem from the reference vertex to the centroid (signs cancel for CW rings).
    j = (ixx + iyy) - area * (cx * cx + cy * cy)
    return abs(area), np.array([cx + ref[0], cy + ref[1]]), abs(j)


def perimeter_moments(vertices) -> tuple[float, float]:
    """Perimeter and second moment of the perimeter about the polygon's (area) centroid.

    For a segment from ``a`` to ``b`` (relative to the centroid) of length ``l``,
    ``∫ |r|² dl = l (|a|² + a·b + |b|²) / 3`` exactly.

    Parameters
    ----------
    vertices : array_like, shape (n, 2)
        Simple polygon, open ring, m.

    Returns
    -------
    perimeter : float
        Total edge length, m.
    moment : float
        ``∮ |r − c|² dl`` with ``c`` the area centroid, m³.
    """
    v = _as_xy(vertices)
    _, c, _ = polygon_mass_properties(v)
    a = v - c
    b = np.roll(a, -1, axis=0)
    lengths = np.hypot(*(b - a).T)
    sq = np.einsum("ij,ij->i", a, a) + np.einsum("ij,ij->i", a, b) + np.einsum("ij,ij->i", b, b)
    return float(lengths.sum()), float(np.sum(lengths * sq) / 3.0)


def erode_convex_polygon(vertices, distance) -> np.ndarray:
    """Move every edge of a convex polygon inward, parallel to itself, by ``distance``.

    Vertex k moves to ``v + d (m1 + m2) / (1 + m1·m2)``, with ``m1``, ``m2`` the inward unit
    normals of its two edges: the unique point at distance ``d`` from both edge lines.

    Parameters
    ----------
    vertices : array_like, shape (n, 2)
        Convex counter-clockwise polygon without collinear vertices, m.
    distance : float
        Inward offset d >= 0, m (e.g. the corner-rounding radius).

    Returns
    -------
    numpy.ndarray, shape (n, 2)
        The core polygon, same vertex count and order as the input, m.

    Raises
    ------
    ValueError
        If ``distance`` is negative or not finite, the input is not convex, or the offset is so
        large that an edge vanishes or turns around (the core would lose an edge or invert).
    """
    v = _as_xy(vertices)
    d = float(distance)
    if not np.isfinite(d) or d < 0.0:
        raise ValueError(f"erosion distance is {distance!r}; expected a finite value >= 0 m")
    if not is_convex(v):
        raise ValueError("erode_convex_polygon needs a convex counter-clockwise polygon")
    if d == 0.0:
        return v.copy()
    e = np.roll(v, -1, axis=0) - v  # edge k: v[k] -> v[k+1]
    lengths = np.hypot(*e.T)
    inward = np.column_stack((-e[:, 1], e[:, 0])) / lengths[:, None]  # left normal of a CCW edge
    m2 = inward  # edge k starts at vertex k
    m1 = np.roll(inward, 1, axis=0)  # edge k-1 ends at vertex k
    denom = 1.0 + np.einsum("ij,ij->i", m1, m2)
    core = v + d * (m1 + m2) / denom[:, None]
    e_core = np.roll(core, -1, axis=0) - core
    # Signed length of each core edge along its original direction: <= 0 means the edge vanished
    # or turned around; a tiny positive value is a lost edge too.
    along = np.einsum("ij,ij->i", e_core, e) / lengths
    tol = 1e-12 * _bbox_diagonal(v)
    if np.any(along <= tol):
        k = int(np.argmin(along))
        raise ValueError(
            f"erosion distance {d:.6g} m is too large: edge {k} (length {lengths[k]:.6g} m) would "
            f"have length {along[k]:.6g} m in the core; expected a smaller distance"
        )
    return core


def min_edge_length(vertices) -> float:
    """Length of the shortest edge, m.

    Parameters
    ----------
    vertices : array_like, shape (n, 2)
        Open ring, m.
    """
    v = _as_xy(vertices)
    return float(np.hypot(*(np.roll(v, -1, axis=0) - v).T).min())
