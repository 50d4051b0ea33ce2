"""Mass properties, perimeter moments and corner-rounding erosion of polygons.

Exact closed forms for simple polygons (open rings, m; see :mod:`rockdem.geometry.polygon` for
the conventions). This module imports only numpy and :mod:`rockdem.geometry.polygon`.
"""

from __future__ import annotations

import numpy as np

from rockdem.geometry.polygon import _as_xy, _bbox_diagonal, is_convex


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
