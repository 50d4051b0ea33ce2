"""Cutting a 2D domain into blocks by joint lines and joint traces.

A joint set in a 2D section is a family of parallel, persistent (infinite) lines. The domain is
cut by all lines at once; every resulting face becomes a block, and each block edge that lies on
a joint line is tagged with that line's joint id (see :mod:`rockdem.geometry.polygon` for the
tag convention).

Non-persistent joints (:func:`jointset_traces`): each line of a set is broken into traces of
length ``trace_length`` separated by rock bridges of length ``gap``, with a random phase per line;
spacings and angles may scatter about their means (seeded, reproducible). A trace is a finite
segment (:attr:`JointLine.extent`). **Geometry rule:** a trace cuts only where it separates
rock completely — where it runs, alone or together with other traces, from one side of a block
to the other. A trace, or the end part of one, that stops inside intact rock (at a rock bridge)
does not cut: the block stays whole and that dangling part of the joint is not represented
(the rock bridge keeps the block intact). The faces are exactly those of the polygonization of
the noded domain boundary and traces, dangles discarded, so every block is a simple polygon
(split into convex pieces later, like any block) and the result does not depend on the order of
the traces.

This module imports only numpy, shapely and :mod:`rockdem.core.errors` (via ``polygon``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import LineString, Polygon

from rockdem.core.errors import SceneError
from rockdem.geometry.polygon import (
    NO_JOINT,
    _bbox_diagonal,
    _signed_area,
    clean_polygon,
)
from rockdem.geometry.properties import polygon_mass_properties

_ON_LINE_RTOL = 1e-9  # an edge lies on a line if both ends are within this × domain size
_SLIVER_RTOL = 1e-10  # faces smaller than this × domain area are dropped
_ORDER_RTOL = 1e-9  # centroids are rounded to this × domain size before sorting
_MAX_LINES = 100_000  # a joint set producing more lines than this is surely a unit error


def _direction(angle_deg: float) -> tuple[float, float]:
    """Unit direction (cos, sin) of an angle in degrees, exact at multiples of 90°.

    ``math.cos(math.radians(90))`` is 6e-17, not 0: a "vertical" joint would then be very slightly
    inclined and its intersections with horizontal joints would not land on round coordinates.
    """
    a = math.fmod(angle_deg, 360.0)
    if a < 0.0:
        a += 360.0
    exact = {0.0: (1.0, 0.0), 90.0: (0.0, 1.0), 180.0: (-1.0, 0.0), 270.0: (0.0, -1.0)}
    if a in exact:
        return exact[a]
    r = math.radians(a)
    return math.cos(r), math.sin(r)


@dataclass(frozen=True)
class JointLine:
    """One persistent joint trace in the section.

    Attributes
    ----------
    point : tuple of float
        A point ``(x, y)`` on the line, m.
    angle : float
        Direction of the line, degrees counter-clockwise from +x (the apparent dip in the
        section). The line is undirected: ``angle`` and ``angle + 180`` are the same line.
    joint : int
        Tag given to block edges created on this line (>= 0), usually the joint set's index.
    """

    point: tuple[float, float]
    angle: float
    joint: int
    #: (t0, t1): a finite trace from point + t0·direction to point + t1·direction (m, t0 < t1);
    #: None: the persistent (infinite) line.
    extent: tuple[float, float] | None = None

    def __post_init__(self):
        # Normalise so that equal lines compare and hash equal regardless of the input types
        # (lists from TOML, numpy scalars).
        try:
            px, py = (float(c) for c in self.point)
        except (TypeError, ValueError):
            raise ValueError(
                f"JointLine.point is {self.point!r}; expected two numbers (x, y) in m"
            ) from None
        angle = float(self.angle)
        if not (math.isfinite(px) and math.isfinite(py) and math.isfinite(angle)):
            raise ValueError(
                f"JointLine point {self.point!r} / angle {self.angle!r} is not finite; "
                "expected finite numbers"
            )
        if isinstance(self.joint, bool) or int(self.joint) != self.joint or self.joint < 0:
            raise ValueError(f"JointLine.joint is {self.joint!r}; expected an integer >= 0")
        object.__setattr__(self, "point", (px, py))
        object.__setattr__(self, "angle", angle)
        object.__setattr__(self, "joint", int(self.joint))
        if self.extent is not None:
            t0, t1 = (float(t) for t in self.extent)
            if not (math.isfinite(t0) and math.isfinite(t1) and t0 < t1):
                raise ValueError(f"JointLine.extent is {self.extent!r}; expected (t0 < t1) in m")
            object.__setattr__(self, "extent", (t0, t1))

    @property
    def direction(self) -> np.ndarray:
        """Unit direction vector of the line, shape (2,)."""
        return np.array(_direction(self.angle))

    @property
    def normal(self) -> np.ndarray:
        """Unit normal of the line (direction rotated by +90°), shape (2,)."""
        c, s = _direction(self.angle)
        return np.array([-s, c])


def jointset_lines(domain_vertices, angle, spacing, origin, joint) -> list[JointLine]:
    """Lines of one persistent joint set that cross a domain.

    The set is the lines through ``origin + k · spacing · n̂`` with direction ``angle``, for every
    integer ``k`` (negative too), ``n̂`` the unit normal (direction rotated by +90°). Only lines
    that cross the domain's interior are returned (a line touching only a vertex or running
    along an edge, within 1e-9 × domain size, is left out).

    Parameters
    ----------
    domain_vertices : array_like, shape (n, 2)
        Domain outline, m (any simple polygon; only its vertices are used).
    angle : float
        Direction of the joints, degrees counter-clockwise from +x.
    spacing : float
        Normal distance between consecutive joints, m (> 0).
    origin : array_like, shape (2,)
        A point on one joint of the set, m.
    joint : int
        Joint id given to every line (>= 0).

    Returns
    -------
    list of JointLine
        In increasing ``k``.

    Raises
    ------
    ValueError
        If ``spacing`` is not a finite positive number, ``angle`` or ``origin`` is not finite,
        or the set would have more than 100 000 lines across the domain.
    """
    v = np.asarray(domain_vertices, dtype=np.float64)
    if v.ndim != 2 or v.shape[1] != 2 or len(v) < 3:
        raise ValueError(f"domain_vertices has shape {v.shape}; expected (n >= 3, 2)")
    spacing = float(spacing)
    if not math.isfinite(spacing) or spacing <= 0.0:
        raise ValueError(f"joint spacing is {spacing!r} m; expected a finite value > 0")
    angle = float(angle)
    if not math.isfinite(angle):
        raise ValueError(f"joint angle is {angle!r}; expected a finite angle in degrees")
    o = np.asarray(origin, dtype=np.float64)
    if o.shape != (2,) or not np.isfinite(o).all():
        raise ValueError(f"joint set origin is {origin!r}; expected a finite point (x, y) in m")
    c, s = _direction(angle)
    normal = np.array([-s, c])
    offsets = (v - o) @ normal  # signed normal distance of each vertex from the k = 0 line
    tol = _ON_LINE_RTOL * _bbox_diagonal(v)
    lo, hi = float(offsets.min()), float(offsets.max())
    k_min = math.ceil((lo + tol) / spacing)
    k_max = math.floor((hi - tol) / spacing)
    if k_max - k_min + 1 > _MAX_LINES:
        raise ValueError(
            f"joint spacing {spacing:.6g} m gives {k_max - k_min + 1} lines across a domain "
            f"{hi - lo:.6g} m wide; expected at most {_MAX_LINES} (check the units)"
        )
    lines = []
    for k in range(k_min, k_max + 1):
        if not (lo + tol < k * spacing < hi - tol):
            continue  # rounding at the ends of the range
        p = o + (k * spacing) * normal
        lines.append(JointLine(point=(float(p[0]), float(p[1])), angle=angle, joint=int(joint)))
    return lines


def _lognormal_spacings(rng, mean: float, sd: float, n: int) -> np.ndarray:
    """``n`` spacings, log-normal with the given mean and standard deviation (m; all > 0)."""
    if sd == 0.0:
        return np.full(n, mean)
    s2 = math.log1p((sd / mean) ** 2)
    return rng.lognormal(math.log(mean) - 0.5 * s2, math.sqrt(s2), n)


def jointset_traces(
    domain_vertices,
    angle,
    spacing,
    origin,
    joint,
    *,
    trace_length=None,
    gap=0.0,
    trace_offset=None,
    spacing_scatter=0.0,
    angle_scatter=0.0,
    seed=0,
) -> list[JointLine]:
    """Lines or traces of a joint set with trace length, rock bridges and seeded scatter.

    Offsets along the normal n̂ (direction turned by +90°) from ``origin``: ``k · spacing``
    (exactly as :func:`jointset_lines`) when ``spacing_scatter`` is 0, else cumulative sums of
    independent log-normal spacings of mean ``spacing`` and standard deviation
    ``spacing_scatter`` (always > 0; the line through ``origin`` is kept), drawn outward from
    ``origin`` — first the lines on the +n̂ side, then those on the −n̂ side — until the domain
    is crossed. Each line's angle is ``angle + N(0, angle_scatter²)`` (deg), turned about its
    point on the mean normal through ``origin``. With ``trace_length`` L and ``gap`` G each line
    becomes traces [φ + j (L + G), φ + j (L + G) + L] along it (distances from the line's point
    along its direction, every integer j), φ = ``trace_offset`` when given, else uniform in
    [0, L + G) per line; without ``trace_length``, lines stay persistent. ``spacing = None``:
    one line through ``origin``, or with ``trace_length`` one single trace from
    ``origin + trace_offset · direction`` (default offset 0) of length L (a finite joint, e.g.
    a tension crack from the sliding plane up to the surface).

    Random numbers come from ``numpy.random.default_rng(seed)`` in a fixed order (spacings,
    then angles, then phases), so a seed always gives the same joints for the same domain.

    Parameters
    ----------
    domain_vertices : array_like, shape (n, 2)
        Domain outline, m.
    angle : float
        Mean direction, degrees counter-clockwise from +x.
    spacing : float or None
        Mean normal spacing, m.
    origin : array_like, shape (2,)
        A point on one line of the set, m.
    joint : int
        Joint id of every line.
    trace_length, gap : float, optional
        Trace length and rock-bridge length along each line, m.
    trace_offset : float, optional
        Start of the trace pattern along each line, m (default: random phase).
    spacing_scatter : float, optional
        Standard deviation of the spacings, m.
    angle_scatter : float, optional
        Standard deviation of the angles, degrees.
    seed : int, optional

    Returns
    -------
    list of JointLine
        Lines (``extent`` None) or traces, ordered by line offset then along each line.

    Raises
    ------
    ValueError
        Non-finite or non-positive values, or more than 100 000 lines or traces.
    """
    v = np.asarray(domain_vertices, dtype=np.float64)
    if v.ndim != 2 or v.shape[1] != 2 or len(v) < 3:
        raise ValueError(f"domain_vertices has shape {v.shape}; expected (n >= 3, 2)")
    o = np.asarray(origin, dtype=np.float64)
    if o.shape != (2,) or not np.isfinite(o).all():
        raise ValueError(f"joint set origin is {origin!r}; expected a finite point (x, y) in m")
    for name, value in (("gap", gap), ("spacing_scatter", spacing_scatter)):
        if not (math.isfinite(value) and value >= 0.0):
            raise ValueError(f"joint {name} is {value!r}; expected a finite value >= 0")
    if not (math.isfinite(angle_scatter) and angle_scatter >= 0.0):
        raise ValueError(f"joint angle_scatter is {angle_scatter!r}; expected >= 0 degrees")
    if trace_length is not None and not (math.isfinite(trace_length) and trace_length > 0.0):
        raise ValueError(f"joint trace_length is {trace_length!r} m; expected > 0")
    rng = np.random.default_rng(seed)
    c, s = _direction(angle)
    normal = np.array([-s, c])
    if spacing is None:
        points = [(float(o[0]), float(o[1]))]
    elif spacing_scatter == 0.0:
        points = [ln.point for ln in jointset_lines(v, angle, spacing, o, 0)]
    else:
        spacing = float(spacing)
        if not (math.isfinite(spacing) and spacing > 0.0):
            raise ValueError(f"joint spacing is {spacing!r} m; expected a finite value > 0")
        points = _scattered_points(rng, v, o, normal, spacing, spacing_scatter)
    n = len(points)
    angles = angle + (rng.normal(0.0, angle_scatter, n) if angle_scatter > 0 else np.zeros(n))
    period = None if trace_length is None else float(trace_length) + float(gap)
    if period is None:
        phases = None
    elif trace_offset is not None or spacing is None:
        phases = np.full(n, float(trace_offset or 0.0))
    else:
        phases = rng.uniform(0.0, period, n)
    return _lines_or_traces(v, points, angles, phases, period, spacing, trace_length, gap, joint)


def _scattered_points(rng, v, o, normal, spacing: float, spacing_scatter: float) -> list:
    """Points on the mean normal through ``o`` of the lines of a set with log-normal spacings
    (mean ``spacing``, standard deviation ``spacing_scatter``, m), drawn outward from ``o`` —
    the +n̂ side first, then the −n̂ side — until the domain ``v`` (n, 2) is crossed; the line
    through ``o`` is kept. Returns [(x, y), ...] in increasing offset (m)."""
    ext = (v - o) @ normal
    tol = _ON_LINE_RTOL * _bbox_diagonal(v)
    lo, hi = float(ext.min()) + tol, float(ext.max()) - tol
    sides = []
    for bound, sign in ((hi, 1.0), (-lo, -1.0)):
        found, total = [], 0.0
        while total < bound:
            if len(found) > _MAX_LINES:
                raise ValueError(
                    f"joint spacing {spacing:.6g} m gives more than {_MAX_LINES} lines "
                    "(check the units)"
                )
            batch = _lognormal_spacings(rng, spacing, spacing_scatter, 64)
            for step in batch:
                total += float(step)
                if total >= bound:
                    break
                found.append(sign * total)
        sides.append(found)
    offsets = np.array([*reversed(sides[1]), 0.0, *sides[0]])
    offsets = offsets[(offsets > lo) & (offsets < hi)]
    return [(float(q[0]), float(q[1])) for q in o + offsets[:, None] * normal]


def _lines_or_traces(
    v, points, angles, phases, period, spacing, trace_length, gap, joint
) -> list[JointLine]:
    """The joint lines through ``points`` at ``angles`` (deg) — persistent when ``period``
    (trace length + gap, m) is None, else cut into traces of ``trace_length`` (m) starting at
    ``phases`` (m) along each line, only those crossing the domain ``v`` (n, 2); with
    ``spacing`` None the one finite joint of the set (see :func:`jointset_traces`)."""
    out: list[JointLine] = []
    for k, point in enumerate(points):
        p = np.array(point)
        a = float(angles[k])
        if period is None:
            out.append(JointLine(point=point, angle=a, joint=int(joint)))
            continue
        if spacing is None:  # one finite joint
            t0 = float(phases[k])
            out.append(
                JointLine(point=point, angle=a, joint=int(joint), extent=(t0, t0 + trace_length))
            )
            continue
        d = np.array(_direction(a))
        along = (v - p) @ d
        t_lo, t_hi = float(along.min()), float(along.max())
        j0 = math.floor((t_lo - phases[k]) / period) - 1
        j1 = math.ceil((t_hi - phases[k]) / period) + 1
        if len(out) + (j1 - j0) > _MAX_LINES:
            raise ValueError(
                f"trace_length {trace_length:g} m and gap {gap:g} m give more than "
                f"{_MAX_LINES} traces (check the units)"
            )
        for j in range(j0, j1 + 1):
            t0 = phases[k] + j * period
            t1 = t0 + float(trace_length)
            if t1 <= t_lo or t0 >= t_hi:
                continue
            out.append(JointLine(point=point, angle=a, joint=int(joint), extent=(t0, t1)))
    return out


def _line_tags(v: np.ndarray, points: np.ndarray, normals: np.ndarray, joints, tol: float):
    """Tag of each edge of ``v`` (m, 2): the joint of the first line both its ends lie on."""
    tags = np.full(len(v), NO_JOINT, dtype=np.int64)
    if len(points) == 0:
        return tags
    # dist[i, j]: normal distance of vertex i from line j.
    dist = np.abs(np.einsum("ijk,jk->ij", v[:, None, :] - points[None, :, :], normals))
    on = dist <= tol
    both = on & np.roll(on, -1, axis=0)  # edge i runs from vertex i to vertex i+1
    hit = both.any(axis=1)
    first = np.argmax(both, axis=1)
    tags[hit] = np.asarray(joints, dtype=np.int64)[first[hit]]
    return tags


def cut_domain(
    domain_vertices, lines: list[JointLine], where: str
) -> list[tuple[np.ndarray, np.ndarray]]:
    """Cut a domain into pieces by persistent joint lines.

    The domain is cleaned (:func:`clean_polygon`; it may be concave) and cut by all lines at
    once: the domain boundary and the lines are noded together by shapely and polygonised, so
    neighbouring pieces share their vertex coordinates exactly. Each face is cleaned again (which
    removes points that lie on a straight edge). Faces with an area below 1e-10 × the domain area
    (slivers from lines grazing a vertex) are dropped; their area is then missing from the sum.

    Tags: an edge lies on a line if both of its ends are within 1e-9 × domain size (bounding-box
    diagonal) of it; it gets the ``joint`` of the first such line in ``lines``, else
    :data:`~rockdem.geometry.polygon.NO_JOINT`. A domain boundary edge that happens to lie on a
    given line is tagged with that joint too.

    Parameters
    ----------
    domain_vertices : array_like, shape (n, 2)
        Domain outline, m.
    lines : list of JointLine
        Joint lines; a line that misses the domain is harmless.
    where : str
        Location prefixed to error messages.

    Returns
    -------
    list of (numpy.ndarray, numpy.ndarray)
        Each piece as (vertices (m, 2) float64 CCW, tags (m,) int64). Pieces may be concave if the
        domain is (split them with :func:`~rockdem.geometry.convex.convex_pieces`). Pieces are
        sorted by centroid, y then x, rounded to 1e-9 × domain size, and each ring starts at its
        lowest (then leftmost) vertex, so names assigned in order are stable across runs and
        platforms.

    Raises
    ------
    SceneError
        If the domain is invalid or ``lines`` holds something other than :class:`JointLine`.
    """
    dv, _ = clean_polygon(domain_vertices, where)
    for i, line in enumerate(lines):
        if not isinstance(line, JointLine):
            raise SceneError(f"lines[{i}] is a {type(line).__name__}; expected a JointLine", where)
    size = _bbox_diagonal(dv)
    domain_area = _signed_area(dv)
    domain = Polygon(dv)

    if lines:
        points = np.array([ln.point for ln in lines], dtype=np.float64)
        dirs = np.array([ln.direction for ln in lines])
        normals = np.array([ln.normal for ln in lines])
        joints = [ln.joint for ln in lines]
    else:
        points = np.zeros((0, 2))
        dirs = normals = np.zeros((0, 2))
        joints = []

    # Each line becomes a segment that reaches past the domain's bounding box on both sides:
    # from its point, a half-length of (distance to the box centre + box diagonal) is enough.
    centre = 0.5 * (dv.min(axis=0) + dv.max(axis=0))
    segments = []
    for line, p, d in zip(lines, points, dirs, strict=True):
        if line.extent is not None:
            # A finite trace: polygonize drops the parts that do not close a face (dangles).
            segments.append(LineString([p + line.extent[0] * d, p + line.extent[1] * d]))
            continue
        half = float(np.hypot(*(p - centre))) + size
        segments.append(LineString([p - half * d, p + half * d]))

    if segments:
        # One global noding (unary_union) of boundary and lines: every intersection point is
        # computed once, so adjacent pieces get bit-identical shared vertices.
        noded = shapely.unary_union([domain.exterior, *segments])
        faces = list(shapely.get_parts(shapely.polygonize(shapely.get_parts(noded))))
    else:
        faces = [domain]

    tol = _ON_LINE_RTOL * size
    q = _ORDER_RTOL * size
    keyed = []
    for face in faces:
        if face.area < _SLIVER_RTOL * abs(domain_area):
            continue
        # Faces outside a concave domain (closed by lines across a notch) are not pieces.
        if not domain.contains(face.representative_point()):
            continue
        if len(face.interiors) != 0:
            raise RuntimeError(f"{where}: cutting produced a piece with a hole")
        pv, _ = clean_polygon(np.asarray(face.exterior.coords), where)
        pt = _line_tags(pv, points, normals, joints, tol)
        # Start the ring at its lowest, then leftmost, vertex (rounded like the centroids) so the
        # output does not depend on where GEOS happens to start its rings.
        ky = np.round(pv[:, 1] / q)
        kx = np.round(pv[:, 0] / q)
        start = int(np.lexsort((kx, ky))[0])
        pv = np.roll(pv, -start, axis=0)
        pt = np.roll(pt, -start)
        _, c, _ = polygon_mass_properties(pv)
        keyed.append(((round(c[1] / q), round(c[0] / q)), pv, pt))
    keyed.sort(key=lambda item: item[0])
    return [(pv, pt) for _, pv, pt in keyed]
