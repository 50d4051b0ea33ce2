"""Two-dimensional polygon geometry: parsing, cleaning and validation of a block outline.

Conventions used throughout :mod:`rockdem.geometry`:

* ``vertices`` is a float64 array of shape ``(n, 2)`` in metres, counter-clockwise (CCW), stored
  as an *open* ring (the last vertex is not a copy of the first).
* Edge ``k`` goes from vertex ``k`` to vertex ``(k + 1) % n``.
* ``tags`` is an int64 array of shape ``(n,)``; ``tags[k]`` says where edge ``k`` came from:
  :data:`NO_JOINT` (domain boundary or user-drawn), :data:`INTERNAL_EDGE` (created by splitting a
  concave block into convex pieces; it never touches another block) or a joint id ``>= 0``.

Convex decomposition is in :mod:`rockdem.geometry.convex`; mass properties, perimeter moments
and corner-rounding erosion in :mod:`rockdem.geometry.properties`. This module imports only
numpy, shapely and :mod:`rockdem.core.errors`.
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
