"""Convex polyhedra: the 3D block geometry before assembly, hulls, mass properties.

A polyhedron here is ``(vertices (m, 3) float64, faces list[list[int]])``: each face a loop of
local vertex ids, counter-clockwise seen from outside (so the right-hand normal of the loop
points outward). A block (:class:`PolyhedronGeometry`) is one or more convex pieces, each with
one integer tag per face: the joint that made the face (>= 0), :data:`NO_JOINT` (-1, an
explicit block or domain face), :data:`INTERNAL_FACE` (-2, a face between two pieces of the
same block, never a contact) or a bonded tag (:mod:`rockdem.geometry.cutting3d`).

:func:`validate_polyhedron` checks a piece (planar faces, closed and consistently oriented
shell, positive volume, convexity). This module imports only numpy and scipy.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import ConvexHull, QhullError

from rockdem.core.errors import SceneError

NO_JOINT = -1
"""Tag of a face that comes from no joint: a domain face or a user-drawn block face."""

INTERNAL_FACE = -2
"""Tag of a face between two convex pieces of the same rigid block (never a contact)."""

_COPLANAR_RTOL = 1e-9  # hull triangles whose planes agree to this × size are one face


@dataclass(frozen=True)
class PolyhedronGeometry:
    """One block before assembly: its name and convex pieces, in world coordinates.

    Attributes
    ----------
    name : str
    pieces : list of (vertices (m, 3) float64 m, faces list[list[int]], face_tags (nf,) int64)
        Convex pieces of one rigid body. ``faces`` are loops of local vertex ids,
        counter-clockwise seen from outside; ``face_tags`` as in the module docstring.
    """

    name: str
    pieces: list


def faces_to_csr(faces) -> tuple[np.ndarray, np.ndarray]:
    """Face loops as CSR: ``offsets (nf + 1,) int64`` and ``flat (nfv,) int64`` vertex ids."""
    sizes = np.fromiter((len(f) for f in faces), np.int64, len(faces))
    offsets = np.zeros(len(faces) + 1, np.int64)
    np.cumsum(sizes, out=offsets[1:])
    flat = np.fromiter((i for f in faces for i in f), np.int64, int(offsets[-1]))
    return offsets, flat


def box_polyhedron(lo, hi) -> tuple[np.ndarray, list[list[int]]]:
    """The axis-aligned box ``lo <= x <= hi`` (m) as a polyhedron.

    Vertex ``i`` has bits (x, y, z) = (i & 1, i >> 1 & 1, i >> 2 & 1): 0 low, 1 high. Faces in
    the order -x, +x, -y, +y, -z, +z, counter-clockwise seen from outside.
    """
    lo = np.asarray(lo, np.float64).reshape(3)
    hi = np.asarray(hi, np.float64).reshape(3)
    if not np.all(hi > lo):
        raise SceneError(f"box: hi {hi.tolist()} must exceed lo {lo.tolist()} on every axis")
    bits = np.array([[i & 1, (i >> 1) & 1, (i >> 2) & 1] for i in range(8)], np.float64)
    vertices = lo + bits * (hi - lo)
    return vertices, [list(f) for f in BOX_FACES]


#: Face loops of the 8-vertex box / parallelepiped of :func:`box_polyhedron` (vertex bits
#: (a, b, c) = low/high along the three edge directions, right-handed), -1 face first per axis.
BOX_FACES = np.array(
    [[0, 4, 6, 2], [1, 3, 7, 5], [0, 1, 5, 4], [2, 6, 7, 3], [0, 2, 3, 1], [4, 5, 7, 6]],
    np.int64,
)


def _size(vertices: np.ndarray) -> float:
    """Bounding-box diagonal (m): the length scale of relative tolerances."""
    return float(np.linalg.norm(vertices.max(axis=0) - vertices.min(axis=0)))


def order_face_loop(points: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """Order of planar points of a convex face counter-clockwise about ``normal``.

    Parameters
    ----------
    points : (k, 3) float64
        Vertices of a convex planar polygon, any order (m).
    normal : (3,) float64
        Unit normal; the result is counter-clockwise seen from the side it points to.

    Returns
    -------
    (k,) int64 : permutation, sorted by the angle about the points' mean.
    """
    u = np.cross(normal, [1.0, 0.0, 0.0])
    if np.dot(u, u) < 0.1:
        u = np.cross(normal, [0.0, 1.0, 0.0])
    u /= np.linalg.norm(u)
    w = np.cross(normal, u)  # (u, w, normal) right-handed: angle from u towards w is CCW
    r = points - points.mean(axis=0)
    return np.argsort(np.arctan2(r @ w, r @ u), kind="stable")


def polyhedron_from_points(points) -> tuple[np.ndarray, list[list[int]]]:
    """Convex hull of points as a polyhedron with polygon faces.

    ``scipy.spatial.ConvexHull`` (Qhull) gives triangles; neighbouring triangles whose planes
    agree to 1e-9 × size are merged into one polygon face. Hull points on a face edge or inside a
    face (in fewer than three faces) are dropped, so every vertex is a true corner.

    Parameters
    ----------
    points : array_like, (n, 3)
        m; at least 4 points not all in one plane.

    Returns
    -------
    vertices : (m, 3) float64
        The corners, in the order of their first appearance in ``points``.
    faces : list of list of int
        Loops of vertex ids, counter-clockwise seen from outside.
    """
    p = np.asarray(points, np.float64)
    if p.ndim != 2 or p.shape[1] != 3 or len(p) < 4 or not np.all(np.isfinite(p)):
        raise SceneError(f"hull: expected at least 4 finite points (n, 3), got shape {p.shape}")
    try:
        hull = ConvexHull(p)
    except QhullError as exc:
        raise SceneError(
            "hull: the points span no volume (all in one plane or on one line)"
        ) from exc
    tol = _COPLANAR_RTOL * _size(p)
    eq = hull.equations  # (nt, 4): unit outward normal, offset (n·x + off = 0)
    nb = hull.neighbors  # (nt, 3)
    tri = np.repeat(np.arange(len(eq)), 3)
    other = nb.ravel()
    same = (np.abs(eq[tri, :3] - eq[other, :3]).max(axis=1) < _COPLANAR_RTOL) & (
        np.abs(eq[tri, 3] - eq[other, 3]) < tol
    )
    graph = coo_matrix((np.ones(same.sum()), (tri[same], other[same])), shape=(len(eq),) * 2)
    n_faces, label = connected_components(graph, directed=False)
    # vertices of each merged face; keep those in >= 3 faces (true corners)
    face_of = np.repeat(label, 3)
    vert = hull.simplices.ravel()
    pairs = np.unique(face_of * len(p) + vert)
    pf, pv = pairs // len(p), pairs % len(p)
    n_faces_at = np.bincount(pv, minlength=len(p))
    keep_pair = n_faces_at[pv] >= 3
    pf, pv = pf[keep_pair], pv[keep_pair]
    corners = np.unique(pv)
    new_id = np.full(len(p), -1, np.int64)
    new_id[corners] = np.arange(len(corners))
    normal = np.zeros((n_faces, 3))
    normal[label] = eq[:, :3]
    faces = []
    for f in range(n_faces):
        ids = pv[pf == f]
        order = order_face_loop(p[ids], normal[f])
        faces.append(new_id[ids[order]].tolist())
    return p[corners].copy(), faces


def fan_triangles(face_vertex_offsets: np.ndarray, face_vertices: np.ndarray):
    """Fan triangulation of every face loop (valid for convex faces).

    Returns
    -------
    tri_face : (nt,) int64 — the face of each triangle
    tri : (nt, 3) int64 — vertex ids (v0, v_i, v_i+1) of the loop, same orientation as the face
    """
    start = face_vertex_offsets[:-1]
    counts = np.diff(face_vertex_offsets) - 2
    tri_face = np.repeat(np.arange(len(counts)), counts)
    first = np.zeros(len(counts) + 1, np.int64)
    np.cumsum(counts, out=first[1:])
    i = np.arange(len(tri_face)) - first[tri_face] + 1
    s = start[tri_face]
    tri = np.stack([face_vertices[s], face_vertices[s + i], face_vertices[s + i + 1]], axis=1)
    return tri_face, tri


def volume_moments(vertices, tri, tri_group, ref, n_groups):
    """Volume, first and second moments of closed triangulated shells, grouped.

    Each outward triangle (a, b, c) and the reference point p of its group span a tetrahedron
    of signed volume V = det(a − p, b − p, c − p) / 6 (divergence theorem); summing over a
    closed shell gives the solid's integrals exactly:

        ∫ dV = Σ V,   ∫ r dV = Σ V (a' + b' + c') / 4,
        ∫ r rᵀ dV = Σ V / 20 (a'a'ᵀ + b'b'ᵀ + c'c'ᵀ + s sᵀ),  s = a' + b' + c',

    with r = x − p and a' = a − p (Tonon 2004). ``ref`` should lie near each group's centroid so
    that nothing cancels.

    Parameters
    ----------
    vertices : (nv, 3) float64, m
    tri : (nt, 3) int64 ; tri_group : (nt,) int64 group of each triangle
    ref : (n_groups, 3) float64, m
    n_groups : int

    Returns
    -------
    vol : (n_groups,) m³ ; first : (n_groups, 3) m⁴ ; second : (n_groups, 3, 3) m⁵ (about ref)
    """
    p = ref[tri_group]
    a = vertices[tri[:, 0]] - p
    b = vertices[tri[:, 1]] - p
    c = vertices[tri[:, 2]] - p
    v = np.einsum("ij,ij->i", a, np.cross(b, c)) / 6.0
    s = a + b + c
    outer = (
        a[:, :, None] * a[:, None, :]
        + b[:, :, None] * b[:, None, :]
        + c[:, :, None] * c[:, None, :]
        + s[:, :, None] * s[:, None, :]
    )
    vol = np.bincount(tri_group, v, n_groups)
    first = np.zeros((n_groups, 3))
    second = np.zeros((n_groups, 3, 3))
    np.add.at(first, tri_group, (v / 4.0)[:, None] * s)
    np.add.at(second, tri_group, (v / 20.0)[:, None, None] * outer)
    return vol, first, second


def inertia_from_second_moment(second: np.ndarray) -> np.ndarray:
    """Inertia tensor per unit density, I = tr(J) E − J, from J = ∫ r rᵀ dV (..., 3, 3)."""
    tr = np.trace(second, axis1=-2, axis2=-1)
    return tr[..., None, None] * np.eye(3) - second


def polyhedron_mass_properties(vertices, faces) -> tuple[float, np.ndarray, np.ndarray]:
    """Volume, centroid and inertia tensor (per unit density) of a closed polyhedron.

    Divergence theorem over the fan-triangulated faces (:func:`volume_moments`), with the
    reference point at the mean of the vertices; then the parallel-axis shift to the centroid:
    J_c = J_p − V d dᵀ, d = c − p; I = tr(J_c) E − J_c.

    Parameters
    ----------
    vertices : (m, 3) float64, m
    faces : list of list of int — loops counter-clockwise seen from outside

    Returns
    -------
    volume : float, m³ (negative if the faces are oriented inward)
    centroid : (3,) float64, m
    inertia : (3, 3) float64, m⁵ — ∫ (|r|² E − r rᵀ) dV about the centroid (× density = kg·m²)
    """
    v = np.asarray(vertices, np.float64)
    offsets, flat = faces_to_csr(faces)
    _, tri = fan_triangles(offsets, flat)
    ref = v.mean(axis=0)[None, :]
    vol, first, second = volume_moments(v, tri, np.zeros(len(tri), np.int64), ref, 1)
    volume = float(vol[0])
    d = first[0] / volume
    jc = second[0] - volume * np.outer(d, d)
    return volume, ref[0] + d, inertia_from_second_moment(jc)
