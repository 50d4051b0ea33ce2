"""Meshing a region polygon into cells (future RBSM blocks) and finding shared faces.

A *cell mesh* covers a region polygon with convex-or-concave cells that become ordinary rigid
blocks of the model (``[[mesh]]`` in a scene). Every cell keeps a **reference point** ("site"):

* ``voronoi``: the generating Voronoi site. The segment between the sites of two neighbouring
  cells is perpendicular to their shared face and bisected by it, which is what makes a
  Voronoi spring network elastically uniform (Bolander & Saito 1998): under a uniform strain
  imposed through the sites, every face sees the same strain.
* ``quad``: the centre of the grid cell (the connector of two neighbours is again perpendicular
  to their face).
* ``triangle``: the centroid of the triangle (Kawai's choice; a circumcentre lies on the
  hypotenuse of a right triangle and would give a zero lever arm). Triangle networks are not
  elastically uniform.

Cells cut by the region boundary keep their site when it lies inside the cut cell, else they
use the cut cell's centroid. The site is used for the bond stiffness only (``h1``, ``h2`` =
distances of the two sites to the face line, see :mod:`rockdem.interactions.bonds`); the rigid
kinematics of a block stay centroid-based, which is exact: the displacement of a rigid body at a
face point does not depend on which point of the body is used as reference.

Sites of the Voronoi mesh are drawn by random sequential adsorption ("dart throwing") with a
minimum spacing ``min_spacing × size`` from ``numpy.random.default_rng(seed)``: a stream of
uniform candidates in the region is accepted in order when no earlier accepted site lies within
the spacing, until ``round(area / size²)`` sites are accepted. The sequential rule is evaluated
exactly but in vectorised rounds (a candidate is accepted once all its earlier neighbours are
decided rejected), so the result equals the sequential algorithm and is reproducible for a seed.

Cells smaller than ``merge_fraction`` × the nominal cell area (slivers cut by a region
boundary) are merged into the neighbour with which they share the longest face.

This module uses numpy, scipy.spatial (Voronoi, cKDTree) and shapely; it is run once at model
build, never in a time step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import Polygon

from rockdem.core.errors import SceneError
from rockdem.geometry.polygon import _bbox_diagonal, clean_polygon

CELL_KINDS = ("voronoi", "quad", "triangle")
#: Largest accepted min_spacing / size: random sequential adsorption jams at a disc coverage of
#: 0.547, i.e. at most ~0.70 A / r² sites; the target A / size² needs r < 0.83 size.
MAX_MIN_SPACING = 0.8
#: Most cells one [[mesh]] may generate (a smaller size is surely a units mistake).
MAX_CELLS = 2_000_000


@dataclass
class CellMesh:
    """Cells of one region.

    Attributes
    ----------
    polygons : list of numpy.ndarray
        Cell outlines, each (m, 2) float64, counter-clockwise, cleaned (open ring).
    sites : (n, 2) float64
        Reference point of each cell (m).
    kind : str
        ``voronoi``, ``quad`` or ``triangle``.
    nominal_area : float
        Target area of one cell (m²).
    merged : int
        Number of sliver cells merged into a neighbour.
    """

    polygons: list
    sites: np.ndarray
    kind: str
    nominal_area: float
    merged: int = 0

    @property
    def n_cells(self) -> int:
        return len(self.polygons)


# --------------------------------------------------------------------------------- sites
def _greedy_in_order(n: int, pairs: np.ndarray) -> np.ndarray:
    """Accepted flags of sequential dart throwing over candidates 0..n-1 in index order.

    ``pairs`` (m, 2) holds candidate pairs (i < j) closer than the spacing. Candidate j is
    accepted iff every earlier neighbour i is rejected; evaluated in vectorised rounds.
    """
    state = np.zeros(n, np.int8)  # 0 undecided, 1 accepted, -1 rejected
    i, j = pairs[:, 0], pairs[:, 1]
    while True:
        und = state == 0
        if not und.any():
            return state == 1
        blocked = np.zeros(n, bool)
        blocked[j[state[i] == 0]] = True
        rejected = np.zeros(n, bool)
        rejected[j[state[i] == 1]] = True
        state[und & rejected] = -1
        state[und & ~rejected & ~blocked] = 1


def poisson_disc_sites(region: Polygon, n_sites: int, spacing: float, seed: int) -> np.ndarray:
    """``n_sites`` points in ``region`` at mutual distances >= ``spacing`` (m), reproducibly.

    Raises
    ------
    ValueError
        If the region cannot hold that many sites at that spacing.
    """
    from scipy.spatial import cKDTree

    rng = np.random.default_rng(seed)
    x0, y0, x1, y1 = region.bounds
    fill = region.area / ((x1 - x0) * (y1 - y0))
    pts = np.zeros((0, 2))
    for factor in (6, 24, 96):
        n_cand = int(math.ceil(factor * n_sites / fill)) + 16
        extra = rng.random((n_cand - len(pts) if n_cand > len(pts) else 0, 2))
        cand = np.column_stack([x0 + extra[:, 0] * (x1 - x0), y0 + extra[:, 1] * (y1 - y0)])
        cand = cand[shapely.contains_xy(region, cand[:, 0], cand[:, 1])]
        pts = np.vstack([pts, cand])
        pairs = cKDTree(pts).query_pairs(spacing, output_type="ndarray")
        accepted = np.flatnonzero(_greedy_in_order(len(pts), pairs))
        if len(accepted) >= n_sites:
            return pts[accepted[:n_sites]]
    raise ValueError(
        f"only {len(accepted)} of {n_sites} sites fit at a minimum spacing of {spacing:.4g} m; "
        "lower min_spacing"
    )


# --------------------------------------------------------------------------------- cells
def _parts(geom) -> list:
    """Polygon parts of a shapely geometry (clip results may be collections)."""
    return [g for g in shapely.get_parts(geom) if g.geom_type == "Polygon" and not g.is_empty]


def _clip(cells, sites: np.ndarray, region: Polygon, min_area: float):
    """Clip cells to the region; split multipart results; choose each part's reference point."""
    clipped = shapely.intersection(cells, region)
    polys, out_sites = [], []
    for geom, s in zip(clipped, sites, strict=True):
        parts = [p for p in _parts(geom) if p.area > min_area]
        for p in parts:
            inside = shapely.contains_xy(p, s[0], s[1])
            c = np.array(p.centroid.coords[0])
            polys.append(p)
            out_sites.append(s if inside else c)
    return polys, np.asarray(out_sites, float).reshape(-1, 2)


def _voronoi(region: Polygon, size: float, seed: int, min_spacing: float):
    from scipy.spatial import Voronoi

    n = max(1, int(round(region.area / size**2)))
    sites = poisson_disc_sites(region, n, min_spacing * size, seed)
    x0, y0, x1, y1 = region.bounds
    centre = np.array([0.5 * (x0 + x1), 0.5 * (y0 + y1)])
    diag = math.hypot(x1 - x0, y1 - y0)
    a = np.linspace(0.0, 2.0 * np.pi, 16, endpoint=False)
    far = centre + 4.0 * diag * np.column_stack([np.cos(a), np.sin(a)])
    vor = Voronoi(np.vstack([sites, far]))
    cells = []
    for k in range(n):
        reg = vor.regions[vor.point_region[k]]
        if -1 in reg or len(reg) < 3:  # cannot happen: the far ring encloses every site
            raise RuntimeError("unbounded Voronoi cell of an inner site")
        cells.append(Polygon(vor.vertices[reg]))
    return np.asarray(cells, dtype=object), sites, region.area / n


def _grid(region: Polygon, size: float, kind: str):
    x0, y0, x1, y1 = region.bounds
    nx = max(1, int(round((x1 - x0) / size)))
    ny = max(1, int(round((y1 - y0) / size)))
    if nx * ny * (2 if kind == "triangle" else 1) > MAX_CELLS:
        raise ValueError(f"size {size:g} m gives more than {MAX_CELLS} cells")
    xs = x0 + (x1 - x0) * np.arange(nx + 1) / nx
    ys = y0 + (y1 - y0) * np.arange(ny + 1) / ny
    xs[-1], ys[-1] = x1, y1
    i, j = np.meshgrid(np.arange(nx), np.arange(ny))
    i, j = i.ravel(), j.ravel()  # row-major: bottom row first, left to right
    p00 = np.column_stack([xs[i], ys[j]])
    p10 = np.column_stack([xs[i + 1], ys[j]])
    p11 = np.column_stack([xs[i + 1], ys[j + 1]])
    p01 = np.column_stack([xs[i], ys[j + 1]])
    dx, dy = (x1 - x0) / nx, (y1 - y0) / ny
    if kind == "quad":
        rings = np.stack([p00, p10, p11, p01], axis=1)
        sites = 0.5 * (p00 + p11)
        return shapely.polygons(rings), sites, dx * dy
    # Two triangles per rectangle; the diagonal alternates like a chequerboard so that the
    # mesh has no preferred diagonal direction.
    flip = (i + j) % 2 == 1
    t1 = np.where(flip[:, None, None], np.stack([p00, p10, p01], 1), np.stack([p00, p10, p11], 1))
    t2 = np.where(flip[:, None, None], np.stack([p10, p11, p01], 1), np.stack([p00, p11, p01], 1))
    rings = np.empty((2 * len(i), 3, 2))
    rings[0::2], rings[1::2] = t1, t2
    return shapely.polygons(rings), rings.mean(axis=1), 0.5 * dx * dy


def _merge_slivers(polys, sites, threshold: float, tol: float):
    """Merge cells below ``threshold`` area into the neighbour sharing the longest face."""
    areas = np.array([p.area for p in polys])
    small = np.flatnonzero(areas < threshold)
    if len(small) == 0:
        return polys, sites, 0
    outlines = [np.asarray(p.exterior.coords)[:-1] for p in polys]
    offsets = np.concatenate([[0], np.cumsum([len(o) for o in outlines])])
    faces = shared_faces(np.concatenate(outlines), offsets, tol)
    parent = np.arange(len(polys))

    def root(k):
        while parent[k] != k:
            parent[k] = parent[parent[k]]
            k = parent[k]
        return k

    merged = 0
    for s in small[np.argsort(areas[small], kind="stable")]:
        touch = (faces.block[:, 0] == s) | (faces.block[:, 1] == s)
        if not touch.any():
            continue
        k = np.flatnonzero(touch)[np.argmax(faces.length[touch])]
        other = faces.block[k, 1] if faces.block[k, 0] == s else faces.block[k, 0]
        ra, rb = root(s), root(other)
        if ra != rb:
            parent[ra] = rb
            merged += 1
    roots = np.array([root(k) for k in range(len(polys))])
    out_p, out_s = [], []
    for r in np.unique(roots):
        members = np.flatnonzero(roots == r)
        keep = members[np.argmax(areas[members])]
        geom = shapely.union_all([polys[m] for m in members]) if len(members) > 1 else polys[r]
        for p in _parts(geom):
            out_p.append(p)
            out_s.append(sites[keep])
    return out_p, np.asarray(out_s), merged


def _fast_ring(v: np.ndarray, diag: float) -> np.ndarray | None:
    """Counter-clockwise ring without duplicate or collinear vertices (clean_polygon's result
    for the valid rings shapely returns), or None when the ring needs the full check."""
    d = np.roll(v, -1, axis=0) - v
    keep = np.hypot(d[:, 0], d[:, 1]) > 1e-12 * diag
    v = v[keep]
    if len(v) < 3:
        return None
    e_out = np.roll(v, -1, axis=0) - v
    e_in = np.roll(e_out, 1, axis=0)
    cross = e_in[:, 0] * e_out[:, 1] - e_in[:, 1] * e_out[:, 0]
    norms = np.hypot(e_in[:, 0], e_in[:, 1]) * np.hypot(e_out[:, 0], e_out[:, 1])
    dot = np.einsum("ij,ij->i", e_in, e_out)
    straight = (np.abs(cross) <= 1e-9 * norms) & (dot > 0.0)
    v = v[~straight]
    if len(v) < 3:
        return None
    x = v[:, 0] - v[0, 0]
    y = v[:, 1] - v[0, 1]
    area = 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
    if abs(area) <= 1e-12 * diag * diag:
        return None
    if area < 0.0:
        v = np.roll(v[::-1], 1, axis=0)
    return np.ascontiguousarray(v)


def _convex(v: np.ndarray) -> bool:
    e_out = np.roll(v, -1, axis=0) - v
    e_in = np.roll(e_out, 1, axis=0)
    cross = e_in[:, 0] * e_out[:, 1] - e_in[:, 1] * e_out[:, 0]
    norms = np.hypot(e_in[:, 0], e_in[:, 1]) * np.hypot(e_out[:, 0], e_out[:, 1])
    return bool(np.all(cross > 1e-9 * norms))


def mesh_region(
    vertices,
    kind: str,
    size: float,
    *,
    seed: int = 0,
    min_spacing: float = 0.6,
    merge_fraction: float = 0.1,
    where: str = "[[mesh]]",
) -> CellMesh:
    """Cells covering a region polygon.

    Parameters
    ----------
    vertices : array_like, shape (n, 2)
        Region outline (m); any simple polygon, may be concave.
    kind : str
        ``"voronoi"``, ``"quad"`` or ``"triangle"``.
    size : float
        Cell size (m): Voronoi cells have a mean area size² (``round(area / size²)`` sites);
        the grid of quads (and of the rectangles split into two triangles) spans the region's
        bounding box with the whole number of columns and rows closest to width / size and
        height / size, so a rectangle is meshed exactly with no cut cell.
    seed : int
        Random seed of the Voronoi sites.
    min_spacing : float
        Minimum distance between Voronoi sites as a fraction of ``size`` (0 < f <= 0.8).
    merge_fraction : float
        Cells smaller than this fraction of the nominal cell area are merged into a
        neighbour (0 disables merging).
    where : str
        Location prefixed to error messages.

    Returns
    -------
    CellMesh
        Cells ordered as generated (Voronoi: by site acceptance; grids: bottom row first, left to
        right), deterministic for given inputs.
    """
    if kind not in CELL_KINDS:
        raise SceneError(f"cell kind {kind!r}; expected one of {', '.join(CELL_KINDS)}", where)
    v, _ = clean_polygon(vertices, f"{where}.region")
    region = Polygon(v)
    diag = _bbox_diagonal(v)
    n_est = region.area / size**2 * (2 if kind == "triangle" else 1)
    if not n_est <= MAX_CELLS:
        raise SceneError(
            f"size {size:g} m gives ~{n_est:.3g} cells; expected at most {MAX_CELLS} "
            "(check the units)",
            where,
        )
    try:
        if kind == "voronoi":
            cells, sites, nominal = _voronoi(region, size, seed, min_spacing)
        else:
            cells, sites, nominal = _grid(region, size, kind)
    except ValueError as err:
        raise SceneError(str(err), where) from None
    polys, sites = _clip(cells, sites, region, 1e-12 * diag * diag)
    merged = 0
    if merge_fraction > 0.0:
        polys, sites, merged = _merge_slivers(polys, sites, merge_fraction * nominal, 1e-9 * diag)
    out = []
    for k, p in enumerate(polys):
        ring = _fast_ring(np.asarray(p.exterior.coords)[:-1], diag)
        if ring is None:  # something unusual: the full check explains it
            ring, _ = clean_polygon(np.asarray(p.exterior.coords), f"{where} cell {k + 1}")
        out.append(ring)
    return CellMesh(
        polygons=out, sites=np.asarray(sites, float), kind=kind, nominal_area=nominal, merged=merged
    )


# --------------------------------------------------------------------------------- faces
@dataclass
class Faces:
    """Shared faces between blocks (collinear, opposite, overlapping outline edges).

    block : (n, 2) int64 — blocks a < b ; p0, p1 : (n, 2) float64 — face ends (m), in the
    direction of block a's counter-clockwise outline ; length : (n,) m ; normal : (n, 2) unit
    normal from a to b.
    """

    block: np.ndarray
    p0: np.ndarray
    p1: np.ndarray
    length: np.ndarray
    normal: np.ndarray

    @property
    def n(self) -> int:
        return len(self.length)


def shared_faces(vertices: np.ndarray, offsets: np.ndarray, tol: float) -> Faces:
    """Faces shared by the outlines of different blocks.

    Two edges form a face when they belong to different outlines, run in opposite directions
    (angle within 1e-6 rad), lie on one line (ends within ``tol`` of the other edge's line) and
    overlap by more than ``tol``. The face is the overlap, so T-junctions and partly shared edges
    are found too.

    Parameters
    ----------
    vertices : (n_vertices, 2) float64
        All outlines (world, m), counter-clockwise, open rings, concatenated.
    offsets : (n_blocks + 1,) int64
        Outline k is vertices[offsets[k]:offsets[k + 1]].
    tol : float
        Distance tolerance (m).

    Returns
    -------
    Faces
        Sorted by (a, b, position along a's outline).
    """
    vertices = np.asarray(vertices, float)
    offsets = np.asarray(offsets, np.int64)
    counts = np.diff(offsets)
    owner = np.repeat(np.arange(len(counts)), counts)
    nxt = np.arange(len(vertices)) + 1
    nxt[offsets[1:] - 1] = offsets[:-1]
    p = vertices
    q = vertices[nxt]
    lines = shapely.linestrings(np.stack([p, q], axis=1))
    tree = shapely.STRtree(lines)
    ia, ib = tree.query(lines, predicate="dwithin", distance=tol)
    keep = (ia < ib) & (owner[ia] != owner[ib])
    ia, ib = ia[keep], ib[keep]
    d = q - p
    length = np.hypot(d[:, 0], d[:, 1])
    u = d / length[:, None]
    anti = np.einsum("ij,ij->i", u[ia], u[ib]) < -math.cos(1e-6)
    ia, ib = ia[anti], ib[anti]
    # Ends of edge b must lie on the line of edge a.
    nrm = np.column_stack([u[:, 1], -u[:, 0]])  # outward normal of a CCW edge
    da = np.abs(np.einsum("ij,ij->i", p[ib] - p[ia], nrm[ia]))
    db = np.abs(np.einsum("ij,ij->i", q[ib] - p[ia], nrm[ia]))
    on = (da <= tol) & (db <= tol)
    ia, ib = ia[on], ib[on]
    sa = np.einsum("ij,ij->i", p[ib] - p[ia], u[ia])
    sb = np.einsum("ij,ij->i", q[ib] - p[ia], u[ia])
    s0 = np.maximum(0.0, np.minimum(sa, sb))
    s1 = np.minimum(length[ia], np.maximum(sa, sb))
    ok = s1 - s0 > tol
    ia, ib, s0, s1 = ia[ok], ib[ok], s0[ok], s1[ok]
    # Orient every face from the lower block index a to the higher b.
    swap = owner[ia] > owner[ib]
    e_a = np.where(swap, ib, ia)
    p0 = p[ia] + s0[:, None] * u[ia]
    p1 = p[ia] + s1[:, None] * u[ia]
    # Along block a's own edge direction: for a swapped face a's edge runs the other way.
    p0, p1 = np.where(swap[:, None], p1, p0), np.where(swap[:, None], p0, p1)
    blocks = np.column_stack([owner[e_a], np.where(swap, owner[ia], owner[ib])])
    order = np.lexsort((e_a, blocks[:, 1], blocks[:, 0]))
    blocks, p0, p1, e_a = blocks[order], p0[order], p1[order], e_a[order]
    return Faces(
        block=blocks.astype(np.int64),
        p0=p0,
        p1=p1,
        length=np.hypot(*(p1 - p0).T),
        normal=nrm[e_a],
    )


def mesh_geometries(meshes, existing_names: set) -> tuple[list, list, list, np.ndarray]:
    """Block geometries of every ``[[mesh]]``: cells named ``{name}{k}`` (k = 1, 2, ...).

    Parameters
    ----------
    meshes : list of rockdem.scene.scene.Mesh
    existing_names : set of str
        Names already used by other blocks (a clash is an error).

    Returns
    -------
    geoms : list of BlockGeometry ; materials : list of str ; names : list of list of str (one
    list per mesh) ; sites : (n_cells, 2) float64
    """
    from rockdem.geometry.blocks import BlockGeometry, block_geometry
    from rockdem.geometry.polygon import NO_JOINT

    geoms, mats, names, sites = [], [], [], []
    for m in meshes:
        where = f"[[mesh]] '{m.name}'"
        cm = mesh_region(
            m.region,
            m.cells,
            m.size,
            seed=m.seed,
            min_spacing=m.min_spacing,
            merge_fraction=m.merge_fraction,
            where=where,
        )
        mesh_names = []
        for k, ring in enumerate(cm.polygons, start=1):
            name = f"{m.name}{k}"
            if name in existing_names:
                raise SceneError(
                    f"generated cell name {name!r} clashes with another block; change the "
                    "[[mesh]] name",
                    where,
                )
            existing_names.add(name)
            tags = np.full(len(ring), NO_JOINT, np.int64)
            if _convex(ring):  # the usual cell: one convex piece, already clean
                geoms.append(BlockGeometry(name=name, outline=ring, pieces=[(ring, tags)]))
            else:
                geoms.append(block_geometry(name, ring, tags, f"{where} cell '{name}'"))
            mats.append(m.material)
            mesh_names.append(name)
        names.append(mesh_names)
        sites.append(cm.sites)
    return geoms, mats, names, (np.concatenate(sites) if sites else np.zeros((0, 2)))
