"""Blocks: the reference configuration of every block, as struct-of-arrays in CSR layout.

Layout (2D; 3D adds a face level inside each piece with the same CSR idea):

    block b   -> pieces   piece_offsets[b] : piece_offsets[b + 1]
    piece p   -> vertices vertex_offsets[p] : vertex_offsets[p + 1]   (convex, CCW, body frame)

A block is one rigid (or, in DDA, simply deformable) body; it is made of one or more *convex
pieces* so that a concave input is represented exactly (3DEC's "joined" blocks) while contact
detection only ever sees convex polygons. Pieces of one block never contact each other.

Body-frame coordinates are relative to the block's centroid in its initial orientation, so the
rigid kinematics are x_world = c + R(θ) x_body with θ = 0 at t = 0. ``core_vertices`` are the
pieces eroded by their corner-rounding radius: the rounded block is ``core ⊕ disc(rounding)``
(UDEC corner rounding), which gives a unique, continuous contact normal everywhere.

Everything here is built once, in Python, before a run; the arrays are immutable afterwards.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from rockdem.core.codes import DRIVEN, FIXED, FREE  # noqa: E402, F401  (block kinds)
from rockdem.core.errors import SceneError
from rockdem.core.layout import DIM, N_ROT
from rockdem.geometry.convex import convex_pieces
from rockdem.geometry.polygon import INTERNAL_EDGE
from rockdem.geometry.properties import (
    erode_convex_polygon,
    min_edge_length,
    perimeter_moments,
    polygon_mass_properties,
)


@dataclass(frozen=True)
class BlockGeometry:
    """One block before assembly: name, outline (world, m) and its convex pieces with tags."""

    name: str
    outline: np.ndarray  # (n, dim) CCW world coordinates
    pieces: list  # list of (vertices (m, dim) world, tags (m,) int64)


@dataclass
class Blocks:
    """Reference geometry and mass properties of all blocks (per unit thickness in 2D).

    The spatial dimension ``dim`` comes from :data:`rockdem.core.layout.DIM` (2); a block has
    ``n_dof = dim + n_rot`` degrees of freedom, [translation (dim), rotation (n_rot)] (n_rot = 1
    in 2D). ``inertia`` stays one moment per block, (n_blocks,): the moment about the
    out-of-plane axis, which is all of the inertia tensor in 2D. 3D plan: a (n_blocks, n_rot,
    n_rot) principal-frame tensor next to it (its consumers — the critical step in model, the
    DEM mass rows, the bolt effective mass — index it per block today, so changing its shape
    here would change their arithmetic; they move with the 3D solver).

    Attributes
    ----------
    names : list of str, (n_blocks,)
    piece_offsets : (n_blocks + 1,) int64
    piece_block : (n_pieces,) int64
        Owning block of each piece.
    vertex_offsets : (n_pieces + 1,) int64
    vertices : (n_vertices, dim) float64
        Piece vertices in the body frame (m).
    core_vertices : (n_vertices, dim) float64
        Pieces eroded by their rounding radius, body frame (m).
    edge_joint : (n_vertices,) int64
        Joint index of edge k (vertex k to the next of its piece); -1 none, -2 internal edge.
    rounding : (n_pieces,) float64
        Corner-rounding radius of each piece (m).
    outline_offsets : (n_blocks + 1,) int64, outline_vertices : (n_outline, dim) float64
        Whole-block outlines in the body frame, for output.
    centroid : (n_blocks, dim) float64
        Initial centroid (m).
    area : (n_blocks,) m², mass : (n_blocks,) kg/m, inertia : (n_blocks,) kg·m²/m
    material : (n_blocks,) int64
        Index into the scene's materials.
    kind : (n_blocks,) int8
        FREE, FIXED or DRIVEN.
    radius : (n_blocks,) m
        Largest distance of a vertex from the centroid.
    perimeter : (n_blocks,) m, perimeter_moment : (n_blocks,) m³, perimeter_radius : (n_blocks,) m²
        ∮ dl, ∮ |r − c|² dl and ∮ |r − c| dl over the outline (bounds for the critical step).
    """

    names: list
    piece_offsets: np.ndarray
    piece_block: np.ndarray
    vertex_offsets: np.ndarray
    vertices: np.ndarray
    core_vertices: np.ndarray
    edge_joint: np.ndarray
    rounding: np.ndarray
    outline_offsets: np.ndarray
    outline_vertices: np.ndarray
    centroid: np.ndarray
    area: np.ndarray
    mass: np.ndarray
    inertia: np.ndarray
    material: np.ndarray
    kind: np.ndarray
    radius: np.ndarray
    perimeter: np.ndarray
    perimeter_moment: np.ndarray
    perimeter_radius: np.ndarray

    @property
    def n_blocks(self) -> int:
        return len(self.names)

    @property
    def dim(self) -> int:
        """Spatial dimension of the vertex and centroid arrays (:data:`core.layout.DIM`)."""
        return DIM

    @property
    def n_rot(self) -> int:
        """Rotational degrees of freedom per block (1 in 2D)."""
        return N_ROT

    @property
    def n_dof(self) -> int:
        """Degrees of freedom per block: dim translations then n_rot rotations (3 in 2D)."""
        return DIM + N_ROT

    @property
    def n_pieces(self) -> int:
        return len(self.piece_block)

    def index(self, name: str) -> int:
        """Index of the block called ``name``."""
        return self.names.index(name)


_GAUSS16 = (
    0.5 * (np.polynomial.legendre.leggauss(16)[0] + 1.0),
    np.polynomial.legendre.leggauss(16)[1],
)


def _perimeter_radius(outline: np.ndarray) -> float:
    """∮ |r| dl over a closed polygon (m²), r from the origin; 16-point Gauss per edge (|r| is
    smooth along an edge that does not pass through the origin, which holds for an outline
    around its own centroid)."""
    t, w = _GAUSS16
    a = outline
    b = np.roll(outline, -1, axis=0)
    pts = a[:, None, :] + t[None, :, None] * (b - a)[:, None, :]
    r = np.hypot(pts[..., 0], pts[..., 1])
    lengths = np.hypot(*(b - a).T)
    return float(np.sum(0.5 * lengths * (r @ w)))


def default_rounding(geoms: list[BlockGeometry]) -> float:
    """1 % of the median length of the external edges of all pieces (m)."""
    lengths = []
    for g in geoms:
        for verts, tags in g.pieces:
            edges = np.roll(verts, -1, axis=0) - verts
            ext = tags != INTERNAL_EDGE
            lengths.append(np.hypot(edges[ext, 0], edges[ext, 1]))
    return 0.01 * float(np.median(np.concatenate(lengths)))


def assemble_blocks(
    geoms: list[BlockGeometry],
    densities: np.ndarray,
    material: np.ndarray,
    kind: np.ndarray,
    rounding: float,
) -> Blocks:
    """Build :class:`Blocks` from validated block geometries.

    Parameters
    ----------
    geoms : list of BlockGeometry, (n_blocks,)
    densities : (n_blocks,) float64
        Density of each block's material (kg/m³).
    material : (n_blocks,) int64
    kind : (n_blocks,) int8
    rounding : float
        Corner-rounding radius d (m). Each piece uses min(d, ¼ of its shortest edge); blocks
        whose radius had to be reduced are reported in one warning (never silently).
    """
    n = len(geoms)
    piece_offsets = np.zeros(n + 1, np.int64)
    vertex_offsets = [0]
    piece_block, verts_all, core_all, tags_all, round_all = [], [], [], [], []
    outline_offsets = np.zeros(n + 1, np.int64)
    outline_all = []
    centroid = np.zeros((n, DIM))
    area = np.zeros(n)
    polar = np.zeros(n)
    radius = np.zeros(n)
    perimeter = np.zeros(n)
    pmoment = np.zeros(n)
    pradius = np.zeros(n)
    reduced = []
    for b, g in enumerate(geoms):
        props = [polygon_mass_properties(verts) for verts, _tags in g.pieces]
        a_sum = sum(a for a, _, _ in props)
        c_b = sum(a * c for a, c, _ in props) / a_sum
        centroid[b] = c_b
        area[b] = a_sum
        # Polar moment about the block centroid, each piece's parallel-axis term taken with its
        # offset from that centroid — never about the world origin, where subtracting
        # A |c|² (|c|² ~ 1e13 m² at UTM coordinates) would swamp a small block's moment.
        polar[b] = sum(j + a * float((c - c_b) @ (c - c_b)) for a, c, j in props)
        p_len, p_mom_origin = perimeter_moments(g.outline)
        # perimeter_moments is about the outline's centroid, which is the block centroid.
        perimeter[b] = p_len
        pmoment[b] = p_mom_origin
        pradius[b] = _perimeter_radius(g.outline - c_b)
        outline_all.append(g.outline - c_b)
        outline_offsets[b + 1] = outline_offsets[b] + len(g.outline)
        radius[b] = float(np.max(np.hypot(*(g.outline - c_b).T)))
        for verts, tags in g.pieces:
            d = min(rounding, 0.25 * min_edge_length(verts))
            if d < rounding * (1 - 1e-12):
                reduced.append(g.name)
            while True:
                try:
                    core = erode_convex_polygon(verts, d)
                    break
                except ValueError:
                    d *= 0.5
                    reduced.append(g.name)
            piece_block.append(b)
            verts_all.append(verts - c_b)
            core_all.append(core - c_b)
            tags_all.append(np.asarray(tags, np.int64))
            round_all.append(d)
            vertex_offsets.append(vertex_offsets[-1] + len(verts))
        piece_offsets[b + 1] = len(piece_block)
    if reduced:
        names = sorted(set(reduced))
        warnings.warn(
            f"corner rounding {rounding:.3g} m reduced on {len(names)} block(s) with edges "
            f"shorter than 4 x rounding: {', '.join(names[:5])}{' ...' if len(names) > 5 else ''}",
            stacklevel=2,
        )
    mass = densities * area
    return Blocks(
        names=[g.name for g in geoms],
        piece_offsets=piece_offsets,
        piece_block=np.asarray(piece_block, np.int64),
        vertex_offsets=np.asarray(vertex_offsets, np.int64),
        vertices=np.ascontiguousarray(np.concatenate(verts_all)),
        core_vertices=np.ascontiguousarray(np.concatenate(core_all)),
        edge_joint=np.concatenate(tags_all),
        rounding=np.asarray(round_all),
        outline_offsets=outline_offsets,
        outline_vertices=np.ascontiguousarray(np.concatenate(outline_all)),
        centroid=centroid,
        area=area,
        mass=mass,
        inertia=densities * polar,
        material=np.asarray(material, np.int64),
        kind=np.asarray(kind, np.int8),
        radius=radius,
        perimeter=perimeter,
        perimeter_moment=pmoment,
        perimeter_radius=pradius,
    )


def block_geometry(name: str, outline: np.ndarray, tags: np.ndarray, where: str) -> BlockGeometry:
    """Split a cleaned outline into convex pieces (see :func:`convex_pieces`)."""
    pieces = convex_pieces(outline, tags, where)
    if not pieces:
        raise SceneError("polygon could not be split into convex pieces", where)
    return BlockGeometry(name=name, outline=outline, pieces=pieces)
