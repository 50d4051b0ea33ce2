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

import math
from dataclasses import dataclass
from itertools import chain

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
    flat = np.fromiter(chain.from_iterable(faces), np.int64, int(offsets[-1]))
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
    nx, ny, nz = (float(c) for c in normal)
    # u = normal × (the axis least aligned with it), w = normal × u: (u, w, normal) is a
    # right-handed frame, so the angle from u towards w is counter-clockwise about normal.
    # Scalar arithmetic: this runs once per cut face, where np.cross's overhead dominated.
    k = min(range(3), key=lambda i: abs((nx, ny, nz)[i]))
    if k == 0:
        u = (0.0, nz, -ny)
    elif k == 1:
        u = (-nz, 0.0, nx)
    else:
        u = (ny, -nx, 0.0)
    norm = math.sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2])
    u = (u[0] / norm, u[1] / norm, u[2] / norm)
    w = (ny * u[2] - nz * u[1], nz * u[0] - nx * u[2], nx * u[1] - ny * u[0])
    r = points - points.mean(axis=0)
    return np.argsort(np.arctan2(r @ np.array(w), r @ np.array(u)), kind="stable")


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


def cross_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of (n, 3) arrays (np.cross's axis handling costs ~3× more)."""
    out = np.empty_like(a)
    out[:, 0] = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
    out[:, 1] = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
    out[:, 2] = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    return out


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
    v = np.einsum("ij,ij->i", a, cross_rows(b, c)) / 6.0
    s = a + b + c
    vol = np.bincount(tri_group, v, n_groups)
    first = np.stack([np.bincount(tri_group, v * s[:, i] / 4.0, n_groups) for i in range(3)], 1)
    second = np.empty((n_groups, 3, 3))
    w = v / 20.0
    for i in range(3):  # bincount per component: ~10× faster than np.add.at on (nt, 3, 3)
        for j in range(i, 3):
            comp = a[:, i] * a[:, j] + b[:, i] * b[:, j] + c[:, i] * c[:, j] + s[:, i] * s[:, j]
            second[:, i, j] = second[:, j, i] = np.bincount(tri_group, w * comp, n_groups)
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
    with np.errstate(divide="ignore", invalid="ignore"):  # zero volume: nan centroid
        d = first[0] / volume
    jc = second[0] - volume * np.outer(d, d)
    return volume, ref[0] + d, inertia_from_second_moment(jc)


_PLANAR_RTOL = 1e-9  # a vertex off its face plane by more than this × size: non-planar face
_CONVEX_RTOL = 1e-9  # a vertex outside a face plane by more than this × size: non-convex
_VOLUME_RTOL = 1e-12  # |volume| below this × size³ is "zero volume"


def _fault(where: str, what: str) -> SceneError:
    return SceneError(what, where=where)


def _check_indices(v: np.ndarray, faces, name: str) -> None:
    if v.ndim != 2 or v.shape[1] != 3 or len(v) < 4:
        raise _fault(name, f"vertices must be (n >= 4, 3), got shape {v.shape}")
    if not np.all(np.isfinite(v)):
        raise _fault(name, f"vertex {int(np.argmax(~np.isfinite(v).all(axis=1)))} is not finite")
    if len(faces) < 4:
        raise _fault(name, f"{len(faces)} faces, a closed polyhedron needs at least 4")
    for k, f in enumerate(faces):
        ids = np.asarray(f)
        if len(ids) < 3 or ids.dtype.kind not in "iu":
            raise _fault(name, f"face {k} {list(f)}: expected at least 3 integer vertex ids")
        if ids.min() < 0 or ids.max() >= len(v):
            raise _fault(name, f"face {k} {list(f)}: vertex ids must be in 0..{len(v) - 1}")
        if len(np.unique(ids)) != len(ids):
            raise _fault(name, f"face {k} {list(f)}: a vertex appears twice in the loop")


def _check_shell(faces, name: str) -> None:
    """Every undirected edge in exactly two faces, which run it in opposite directions."""
    directed: dict[tuple[int, int], int] = {}
    for k, f in enumerate(faces):
        for a, b in zip(f, list(f[1:]) + [f[0]], strict=True):
            e = (int(a), int(b))
            if e in directed:
                raise _fault(
                    name,
                    f"faces {directed[e]} and {k} both run edge {e[0]}→{e[1]} in the same "
                    "direction: inconsistent orientation (every loop must be counter-clockwise "
                    "seen from outside)",
                )
            directed[e] = k
    for (a, b), k in directed.items():
        if (b, a) not in directed:
            others = [j for (p, q), j in directed.items() if {p, q} == {a, b}]
            raise _fault(
                name,
                f"open shell: edge {min(a, b)}–{max(a, b)} (face {k}) is in {len(others)} "
                "face(s), expected exactly 2",
            )


def _check_planes(v, faces, name, size):
    normals, ds = [], []
    for k, f in enumerate(faces):
        p = v[list(f)]
        r = p - p.mean(axis=0)  # relative: no cancellation far from the origin
        area_vec = 0.5 * np.cross(r, np.roll(r, -1, axis=0)).sum(axis=0)
        norm = np.linalg.norm(area_vec)
        if norm <= (_VOLUME_RTOL * size) * size:
            raise _fault(name, f"face {k} {list(f)} has zero area")
        n = area_vec / norm
        off = (p - p.mean(axis=0)) @ n
        worst = int(np.argmax(np.abs(off)))
        if abs(off[worst]) > _PLANAR_RTOL * size:
            raise _fault(
                name,
                f"face {k} is not planar: vertex {f[worst]} is {abs(off[worst]):.3g} m off "
                f"the face's mean plane (limit {_PLANAR_RTOL * size:.3g} m = 1e-9 × block size)",
            )
        normals.append(n)
        ds.append(float(n @ p.mean(axis=0)))
    return np.array(normals), np.array(ds)


def validate_polyhedron(vertices, faces, name: str, piece: int | None = None) -> None:
    """Refuse a piece that is not a closed, outward-oriented, convex polyhedron.

    One :class:`SceneError` per fault, naming the block and what is wrong: bad shapes or ids,
    an edge not shared by exactly two faces (open shell) or run twice in the same direction
    (inconsistent orientation), a zero-area or non-planar face (a vertex more than 1e-9 × size
    off its plane), faces oriented inward (negative volume), zero volume, or a non-convex piece
    (a vertex more than 1e-9 × size outside a face plane). Size = bounding-box diagonal.

    Parameters
    ----------
    vertices : (m, 3) float64, m
    faces : list of list of int — loops counter-clockwise seen from outside
    name : str — block name for the messages
    piece : int, optional — piece index, named in the messages when given
    """
    name = f"block '{name}'" + ("" if piece is None else f" piece {piece}")
    v = np.asarray(vertices, np.float64)
    _check_indices(v, faces, name)
    _check_shell(faces, name)
    size = _size(v)
    normals, ds = _check_planes(v, faces, name, size)
    volume = polyhedron_mass_properties(v, faces)[0]
    if abs(volume) <= _VOLUME_RTOL * size**3:
        raise _fault(name, f"zero volume ({volume:.3g} m³)")
    if volume < 0.0:
        raise _fault(
            name,
            f"faces are oriented inward (volume {volume:.6g} m³): loops must be "
            "counter-clockwise seen from outside",
        )
    out = v @ normals.T - ds  # (m, nf): > 0 outside a face plane
    vi, fi = np.unravel_index(int(np.argmax(out)), out.shape)
    if out[vi, fi] > _CONVEX_RTOL * size:
        raise _fault(
            name,
            f"non-convex piece: vertex {vi} is {out[vi, fi]:.3g} m outside the plane of face "
            f"{fi}; give a concave block as several convex pieces",
        )


def block_from_pieces(name: str, pieces, tags=None, tol_rtol: float = 1e-9) -> PolyhedronGeometry:
    """A block (one rigid body) from one or more convex pieces, validated and tagged.

    Each piece is validated (:func:`validate_polyhedron`, named ``'<name>' piece k``). A face
    that coincides with a face of another piece of the block (same plane with opposite normals,
    same centroid and area to ``tol_rtol`` × block size) is tagged :data:`INTERNAL_FACE`. A
    concave block should be split so that pieces meet on whole faces: a face only partly
    covered by another piece keeps its tag (harmless for contacts — pieces of one block never
    interact — but drawn in outputs).

    Parameters
    ----------
    name : str
    pieces : list of (vertices (m, 3), faces list[list[int]])
    tags : list of (nf,) int64 per piece, optional (default :data:`NO_JOINT`)
    """
    where = f"block '{name}'"
    if len(pieces) == 0:
        raise _fault(where, "no pieces")
    out, rows = [], []
    for k, (v, faces) in enumerate(pieces):
        v = np.asarray(v, np.float64)
        validate_polyhedron(v, faces, name, piece=k)
        t = np.full(len(faces), NO_JOINT, np.int64) if tags is None else np.array(tags[k])
        if t.shape != (len(faces),):
            raise _fault(where, f"piece {k}: {len(faces)} faces but tags of shape {t.shape}")
        out.append((v, [list(map(int, f)) for f in faces], t.astype(np.int64)))
        for j, f in enumerate(faces):
            p = v[list(f)]
            r = p - p.mean(axis=0)
            area_vec = 0.5 * np.cross(r, np.roll(r, -1, axis=0)).sum(axis=0)
            area = np.linalg.norm(area_vec)
            rows.append((k, j, area_vec / area, p.mean(axis=0), area))
    size = _size(np.concatenate([p[0] for p in out]))
    tol = tol_rtol * size
    for a in range(len(rows)):
        for b in range(a + 1, len(rows)):
            ka, ja, na, ca, aa = rows[a]
            kb, jb, nb, cb, ab = rows[b]
            if ka == kb or na @ nb > -1.0 + 1e-9:
                continue
            if np.linalg.norm(ca - cb) < tol and abs(aa - ab) < tol * size:
                out[ka][2][ja] = INTERNAL_FACE
                out[kb][2][jb] = INTERNAL_FACE
    return PolyhedronGeometry(name, out)
