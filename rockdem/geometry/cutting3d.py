"""Cutting a convex 3D domain into polyhedral blocks by joint planes and joint sets.

A plane clips a convex polyhedron into two convex halves (:func:`clip_convex_polyhedron`). A
joint set (:class:`JointSet3D`) is a family of parallel planes given by dip, dip direction,
spacing (regular, or log-normally scattered with a seed) and a point of one plane; a single
plane is a :class:`JointPlane3D`. :func:`cut_domain3d` cuts a domain by all of them.

Face tags (``face_tags`` of every piece, ``Blocks3D.face_joint``):

* ``joint >= 0`` — the face lies on a plane of that joint (set);
* :data:`~rockdem.geometry.polyhedron.NO_JOINT` (-1) — a domain face;
* :data:`~rockdem.geometry.polyhedron.INTERNAL_FACE` (-2) — between pieces of one block;
* :func:`bonded_tag` (joint) = -3 - joint (<= -3) — **bonded**: the face lies on a plane of a
  joint of finite extent (a disc, ``radius``) but outside the disc, so it is intact rock that
  the model should bond (3DEC's "joined" faces). The joint is recovered by
  :func:`bonded_joint`. A face is on the joint when its centroid lies within the disc (the
  distance, in the plane, from the disc centre <= radius), else it is bonded: the joint's outline
  is resolved to the size of the faces on its plane (cut finer to resolve it better).

Conventions: x east, y north, z up; dip δ, dip direction α (clockwise from north), upward unit
normal n = (sin δ sin α, sin δ cos α, cos δ); angles in degrees.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from itertools import combinations

import numpy as np

from rockdem.core.errors import SceneError
from rockdem.geometry.polyhedron import (
    NO_JOINT,
    PolyhedronGeometry,
    order_face_loop,
    validate_polyhedron,
)

BONDED_BASE = -3
"""Bonded tags are ``BONDED_BASE - joint``: -3 for joint 0, -4 for joint 1, ..."""

_TOL_RTOL = 1e-10  # a vertex within this × domain size of a plane is on it
_ORDER_RTOL = 1e-9  # vertex means are rounded to this × domain size before sorting blocks


def bonded_tag(joint):
    """Tag of a bonded (intact) face on a plane of ``joint`` (>= 0): -3 - joint."""
    return BONDED_BASE - joint


def bonded_joint(tag):
    """Joint of a bonded tag (inverse of :func:`bonded_tag`); meaningful for tag <= -3."""
    return BONDED_BASE - tag


def is_bonded(tag):
    """True where ``tag`` marks a bonded face."""
    return np.asarray(tag) <= BONDED_BASE


def _sincos_deg(angle: float) -> tuple[float, float]:
    """(sin, cos) of an angle in degrees, exact at multiples of 90° (cos 90° is 6e-17 in
    floating point: a vertical joint would be slightly inclined and miss round coordinates)."""
    a = math.fmod(float(angle), 360.0)
    a += 360.0 if a < 0.0 else 0.0
    exact = {0.0: (0.0, 1.0), 90.0: (1.0, 0.0), 180.0: (0.0, -1.0), 270.0: (-1.0, 0.0)}
    if a in exact:
        return exact[a]
    r = math.radians(a)
    return math.sin(r), math.cos(r)


def joint_plane_normal(dip: float, dip_direction: float) -> np.ndarray:
    """Upward unit normal of a plane, n = (sin δ sin α, sin δ cos α, cos δ).

    Parameters
    ----------
    dip : float
        δ, degrees in [0, 90].
    dip_direction : float
        α, degrees clockwise from north (+y).

    Returns
    -------
    (3,) float64
    """
    if not (0.0 <= dip <= 90.0):
        raise SceneError(f"dip {dip}: expected degrees in [0, 90]")
    sd, cd = _sincos_deg(dip)
    sa, ca = _sincos_deg(dip_direction)
    return np.array([sd * sa, sd * ca, cd])


@dataclass(frozen=True)
class JointPlane3D:
    """One joint plane through ``point`` (3,) m, with dip/dip direction in degrees.

    ``radius`` (m): None for a persistent plane; else the joint is the disc of that radius
    centred at ``point`` and the rest of the plane is intact rock (bonded faces).
    """

    point: tuple
    dip: float
    dip_direction: float
    joint: int
    radius: float | None = None


@dataclass(frozen=True)
class JointSet3D:
    """A family of parallel joint planes.

    Attributes
    ----------
    dip, dip_direction : float
        Degrees (module conventions).
    spacing : float
        Mean normal spacing, m (> 0).
    origin : tuple of 3 float
        A point of one plane of the set, m.
    joint : int
        Tag of the faces made by the set (>= 0).
    spacing_scatter : float
        Coefficient of variation of the spacing (0: regular). Spacings are log-normal with mean
        ``spacing``, drawn from ``numpy.random.default_rng(seed)`` outward from the origin plane
        (first the planes above it, then those below), so a seed gives the same planes always.
    seed : int
    radius : float or None
        None: persistent planes. Else each plane's joint is a disc of this radius centred at the
        origin's projection on the plane; faces outside it are bonded.
    """

    dip: float
    dip_direction: float
    spacing: float
    origin: tuple
    joint: int
    spacing_scatter: float = 0.0
    seed: int = 0
    radius: float | None = None


_PROVISIONAL = -(2**40)
"""While cutting, faces of family k carry ``_PROVISIONAL - k`` (far from every real tag); the
final tags (joint, or bonded by the centroid of the FINAL face) are set once all cuts are
done (:func:`resolve_tags`), since later cuts split faces made earlier."""


@dataclass
class _Family:
    """Parallel planes n·x = offsets[k], all tagged ``joint``; finite discs when radius < inf."""

    normal: np.ndarray  # (3,)
    offsets: np.ndarray  # (k,) sorted, strictly inside the domain's range along normal
    joint: int
    radius: float
    centre: np.ndarray  # (3,) disc centre of the plane through it (shifted along n per plane)
    index: int  # position in the list of families (-1: a virtual family without planes)

    @property
    def provisional(self) -> int:
        return _PROVISIONAL - self.index


def clip_convex_polyhedron(vertices, faces, tags, normal, d, tag, tol):
    """Clip a convex polyhedron by the plane n·x = d into its two convex halves.

    Vertices with |n·x − d| <= tol are on the plane; an edge whose ends are strictly on opposite
    sides is split at x = a + λ (b − a), λ = s_a / (s_a − s_b), s = n·x − d (one point per edge,
    shared by both halves and both faces of the edge). Each half is closed by the section polygon,
    its points ordered by angle about their mean: counter-clockwise about +n for the lower half
    (whose outward normal there is +n), reversed for the upper. The new face is the LAST face of
    each half and is tagged ``tag``; other faces keep their tags.

    Parameters
    ----------
    vertices : (m, 3) float64, m ; faces : list of list of int (CCW seen from outside)
    tags : (nf,) int64 ; normal : (3,) unit ; d : float, m ; tag : int ; tol : float, m

    Returns
    -------
    below, above : (vertices, faces, tags) or None
        The parts with n·x <= d and n·x >= d; None when empty. An uncut polyhedron is returned
        as given on its side.
    """
    v = np.asarray(vertices, np.float64)
    normal = np.asarray(normal, np.float64)
    s = v @ normal - d
    side = np.where(s > tol, 1, np.where(s < -tol, -1, 0))
    whole = (v, faces, np.asarray(tags, np.int64))
    if not np.any(side > 0):
        return whole, None
    if not np.any(side < 0):
        return None, whole
    m = len(v)
    s_list, side_list = s.tolist(), side.tolist()  # Python scalars: fast in the loops below
    cut: dict[tuple[int, int], int] = {}
    new_points = []
    halves = ([], []), ([], [])  # (faces, tags) of the part below, above
    for f, t in zip(faces, tags, strict=True):
        lo, hi = [], []
        for k in range(len(f)):
            a, b = f[k], f[k + 1 - len(f)]
            sa, sb = side_list[a], side_list[b]
            if sa <= 0:
                lo.append(a)
            if sa >= 0:
                hi.append(a)
            if sa * sb < 0:
                key = (a, b) if a < b else (b, a)
                c = cut.get(key)
                if c is None:
                    lam = s_list[a] / (s_list[a] - s_list[b])
                    new_points.append(v[a] + lam * (v[b] - v[a]))
                    c = cut[key] = m + len(new_points) - 1
                lo.append(c)
                hi.append(c)
        for loop, half in ((lo, halves[0]), (hi, halves[1])):
            if len(loop) >= 3:
                half[0].append(loop)
                half[1].append(int(t))
    allv = np.vstack([v, np.array(new_points).reshape(-1, 3)])
    section = np.concatenate([np.flatnonzero(side == 0), np.arange(m, len(allv))])
    if len(section) < 3:  # touching within tolerance only: nothing to cut
        return (whole, None) if np.sum(side > 0) < np.sum(side < 0) else (None, whole)
    loop = section[order_face_loop(allv[section], normal)].tolist()
    out = []
    for half, new_face in ((halves[0], loop), (halves[1], loop[::-1])):
        hf, ht = half
        hf.append(new_face)
        ht.append(int(tag))
        used = list(dict.fromkeys(i for f in hf for i in f))
        remap = {old: k for k, old in enumerate(used)}
        out.append((allv[used], [[remap[i] for i in f] for f in hf], np.array(ht, np.int64)))
    return out[0], out[1]


def _range_along(vertices: np.ndarray, normal: np.ndarray) -> tuple[float, float]:
    p = vertices @ normal
    return float(p.min()), float(p.max())


def _family_count(js, lo: float, hi: float, tol: float) -> float:
    """Number of planes of ``js`` strictly inside (lo, hi), without generating them: exact
    for a plane or a regular set, range / spacing (the expectation) for a scattered set."""
    if isinstance(js, JointPlane3D):
        return 1.0
    if js.spacing_scatter > 0.0:
        return max((hi - lo) / js.spacing, 0.0)
    o = float(joint_plane_normal(js.dip, js.dip_direction) @ np.asarray(js.origin, float))
    first = math.floor((lo + tol - o) / js.spacing) + 1
    last = math.ceil((hi - tol - o) / js.spacing) - 1
    return float(max(last - first + 1, 0))


def estimate_block_count(counts) -> float:
    """Upper bound of the cells of an arrangement of plane families in a convex domain.

    With n_s parallel planes per family and families in general position, the cells number at
    most Σ over subsets S of at most three families of Π_{s∈S} n_s (exact, Π (n_s + 1), for
    three families cutting a box; the empty subset counts the uncut domain).
    """
    total = 0.0
    for r in range(min(3, len(counts)) + 1):
        for sub in combinations(counts, r):
            total += math.prod(sub)
    return total


def _check_set(js, k: int) -> None:
    if not isinstance(js, (JointSet3D, JointPlane3D)):
        raise SceneError(f"sets[{k}] is a {type(js).__name__}; expected JointSet3D/JointPlane3D")
    if int(js.joint) < 0:
        raise SceneError(f"sets[{k}].joint = {js.joint}: expected a joint index >= 0")
    if js.radius is not None and not (js.radius > 0.0):
        raise SceneError(f"sets[{k}].radius = {js.radius}: expected > 0 m or None (persistent)")
    if isinstance(js, JointSet3D):
        if not (js.spacing > 0.0 and math.isfinite(js.spacing)):
            raise SceneError(f"sets[{k}].spacing = {js.spacing}: expected a finite value > 0 m")
        if not (0.0 <= js.spacing_scatter < 10.0):
            raise SceneError(f"sets[{k}].spacing_scatter = {js.spacing_scatter}: expected [0, 10)")
    point = js.origin if isinstance(js, JointSet3D) else js.point
    if np.shape(point) != (3,) or not np.all(np.isfinite(point)):
        raise SceneError(f"sets[{k}]: the point/origin must be 3 finite coordinates, got {point}")


def _offsets(js, normal, point, lo: float, hi: float, tol: float) -> np.ndarray:
    """Plane offsets t (n·x = t) of a set through ``point`` (3,) strictly inside
    (lo + tol, hi − tol), sorted."""
    o = float(normal @ point)
    if isinstance(js, JointPlane3D):
        t = np.array([o])
    elif js.spacing_scatter == 0.0:
        k = np.arange(math.ceil((lo - o) / js.spacing), math.floor((hi - o) / js.spacing) + 1)
        t = o + k * js.spacing
    else:
        rng = np.random.default_rng(js.seed)
        s2 = math.log1p(js.spacing_scatter**2)
        mu, sig = math.log(js.spacing) - 0.5 * s2, math.sqrt(s2)
        sides = []
        for reach in (hi - o, o - lo):  # above the origin plane, then below
            steps = []
            total = 0.0
            while total < reach:
                chunk = rng.lognormal(mu, sig, 64 + int(2 * max(reach, 0.0) / js.spacing))
                steps.append(chunk)
                total += float(chunk.sum())
            sides.append(np.cumsum(np.concatenate(steps)) if steps else np.zeros(0))
        t = np.concatenate([o - sides[1][::-1], [o], o + sides[0]])
    t = t[(t > lo + tol) & (t < hi - tol)]
    keep = np.ones(len(t), bool)
    keep[1:] = np.diff(t) > tol  # planes closer than the tolerance are one plane
    return t[keep]


def _families(sets, dv: np.ndarray, tol: float, shift: np.ndarray) -> list[_Family]:
    """The families of planes, in coordinates x − shift (``dv`` is already shifted)."""
    fams = []
    for k, js in enumerate(sets):
        n = joint_plane_normal(js.dip, js.dip_direction)
        lo, hi = _range_along(dv, n)
        point = np.asarray(js.origin if isinstance(js, JointSet3D) else js.point, np.float64)
        point = point - shift
        radius = math.inf if js.radius is None else float(js.radius)
        offsets = _offsets(js, n, point, lo, hi, tol)
        fams.append(_Family(n, offsets, int(js.joint), radius, point, k))
    return fams


def face_tag_on_family(fam: _Family, centroid: np.ndarray) -> int:
    """Tag of a face of ``fam``'s planes with the given centroid: the joint, or bonded if the
    centroid is outside the disc of its plane (distance in the plane > radius)."""
    if math.isinf(fam.radius):
        return fam.joint
    r = centroid - fam.centre
    r_in_plane = r - (r @ fam.normal) * fam.normal
    return fam.joint if float(r_in_plane @ r_in_plane) <= fam.radius**2 else bonded_tag(fam.joint)


def split_by_family(pieces: list, fam: _Family, tol: float) -> list:
    """Cut every piece by the planes of one family (slab by slab, only the planes that cross
    the piece's extent along the normal); order: pieces in turn, each from low to high. New
    faces carry the family's provisional tag (:func:`resolve_tags` sets the final one)."""
    if not pieces or len(fam.offsets) == 0:
        return list(pieces)
    # extent of every piece along the normal at once; most pieces meet no plane of the family
    counts = np.fromiter((len(p[0]) for p in pieces), np.int64, len(pieces))
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    h = np.concatenate([p[0] for p in pieces]) @ fam.normal
    first = np.searchsorted(fam.offsets, np.minimum.reduceat(h, starts) + tol)
    stop = np.searchsorted(fam.offsets, np.maximum.reduceat(h, starts) - tol)
    out = []
    for piece, i0, i1 in zip(pieces, first.tolist(), stop.tolist(), strict=True):
        if i0 >= i1:
            out.append(piece)
            continue
        rest = piece
        for t in fam.offsets[i0:i1]:
            below, above = clip_convex_polyhedron(*rest, fam.normal, float(t), fam.provisional, tol)
            if below is not None:
                out.append(below)
            rest = above
            if rest is None:
                break
        if rest is not None:
            out.append(rest)
    return out


def cut_domain3d(
    domain,
    sets: list,
    max_blocks: int = 1_000_000,
    domain_tags=None,
    name_prefix: str = "b",
    tol_rtol: float = _TOL_RTOL,
) -> list[PolyhedronGeometry]:
    """Cut a convex domain into convex blocks by joint sets and joint planes.

    The block count is estimated first (:func:`estimate_block_count` of each family's plane
    count: exact for regular sets and planes, range / spacing for scattered sets) and the cut
    refused with a SceneError giving the estimate when it exceeds ``max_blocks``, before any
    cutting. The first three families with well-separated normals are cut at once by
    enumerating the cells of their slab indices (:mod:`rockdem.geometry.cutting3d_cells`); any
    further family is applied piece by piece (:func:`split_by_family`). Finite joints' tags are
    resolved at the end from the final faces (:func:`resolve_tags`). The arithmetic runs in
    coordinates centred on the domain.

    Parameters
    ----------
    domain : (vertices (m, 3), faces list[list[int]])
        A convex polyhedron, m, faces counter-clockwise seen from outside (validated).
    sets : list of JointSet3D / JointPlane3D
    max_blocks : int
    domain_tags : (nf,) int64, optional — tags of the domain faces (default -1)
    name_prefix : str — blocks are named prefix + index
    tol_rtol : float — on-plane tolerance, × domain size (bounding-box diagonal)

    Returns
    -------
    list of PolyhedronGeometry (one convex piece each), sorted by the mean of their vertices
    (z, then y, then x, rounded to 1e-9 × domain size), so names are stable across runs.
    """
    # lazy: cutting3d_cells builds on this module's clip and family types
    from rockdem.geometry.cutting3d_cells import cut_by_cells, pick_cell_families

    dv = np.asarray(domain[0], np.float64)
    faces = [list(map(int, f)) for f in domain[1]]
    validate_polyhedron(dv, faces, "domain")
    tags = np.full(len(faces), NO_JOINT, np.int64) if domain_tags is None else domain_tags
    tags = np.asarray(tags, np.int64)
    if tags.shape != (len(faces),):
        raise SceneError(f"domain_tags: shape {tags.shape}, expected ({len(faces)},)")
    for k, js in enumerate(sets):
        _check_set(js, k)
    size = float(np.linalg.norm(dv.max(axis=0) - dv.min(axis=0)))
    tol = tol_rtol * size
    counts = []
    for js in sets:
        lo, hi = _range_along(dv, joint_plane_normal(js.dip, js.dip_direction))
        counts.append(_family_count(js, lo, hi, tol))
    estimate = estimate_block_count(counts)
    if estimate > max_blocks:
        raise SceneError(
            f"cutting would make about {estimate:.3g} blocks (plane counts per set "
            f"{[round(c) for c in counts]}), more than max_blocks = {max_blocks}: increase "
            "the spacings or max_blocks"
        )
    # Cut in coordinates centred on the domain (far from the origin, e.g. UTM, the clip's
    # arithmetic would otherwise lose the digits the block sizes need). The shift is a multiple
    # of a power of two >= the domain size, so x - shift is exact for the domain's vertices.
    grid = 2.0 ** math.ceil(math.log2(size))
    shift = np.round(dv.mean(axis=0) / grid) * grid
    local = dv - shift
    fams = _families(sets, local, tol, shift)
    first, rest = pick_cell_families(fams)
    if first:
        pieces = cut_by_cells((local, faces, tags), first, tol, size)
    else:
        pieces = [(local, faces, tags)]
    for fam in rest:
        pieces = split_by_family(pieces, fam, tol)
    pieces = [(v + shift, f, t) for v, f, t in resolve_tags(pieces, fams)]
    return _sorted_geometries(pieces, name_prefix, _ORDER_RTOL * size)


def resolve_tags(pieces: list, fams: list[_Family]) -> list:
    """Replace provisional face tags by the final ones: the family's joint, or for a finite
    joint :func:`face_tag_on_family` of the face's centroid (vectorised over persistent ones)."""
    if not pieces or not fams:
        return pieces
    lens = np.fromiter((len(p[2]) for p in pieces), np.int64, len(pieces))
    ends = np.cumsum(lens)
    tags = np.concatenate([p[2] for p in pieces])
    fam_of = _PROVISIONAL - tags
    mask = (fam_of >= 0) & (fam_of < len(fams))
    if not np.any(mask):
        return pieces
    joints = np.array([f.joint for f in fams], np.int64)
    finite = np.array([not math.isinf(f.radius) for f in fams])
    idx = np.flatnonzero(mask)
    tags[idx] = joints[fam_of[idx]]
    piece_of = np.searchsorted(ends, idx, side="right")
    on_finite = finite[fam_of[idx]]
    for i, p in zip(idx[on_finite].tolist(), piece_of[on_finite].tolist(), strict=True):
        v, faces, _ = pieces[p]
        local = i - (ends[p] - lens[p])
        tags[i] = face_tag_on_family(fams[fam_of[i]], v[faces[local]].mean(axis=0))
    split = np.split(tags, ends[:-1])
    return [(p[0], p[1], t) for p, t in zip(pieces, split, strict=True)]


def _sorted_geometries(pieces: list, prefix: str, q: float) -> list[PolyhedronGeometry]:
    if not pieces:
        return []
    counts = np.fromiter((len(p[0]) for p in pieces), np.int64, len(pieces))
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    allv = np.concatenate([p[0] for p in pieces])
    means = np.add.reduceat(allv, starts, axis=0) / counts[:, None]
    key = np.round(means / q)
    order = np.lexsort((key[:, 0], key[:, 1], key[:, 2]))
    return [PolyhedronGeometry(f"{prefix}{k}", [pieces[i]]) for k, i in enumerate(order.tolist())]
