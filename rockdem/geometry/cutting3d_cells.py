"""Fast cutting by three plane families at once: the cells of their slab indices.

Three families with independent normals n₁, n₂, n₃ divide space into parallelepiped cells, one
per triple of slab indices (i₁, i₂, i₃); slab i of family s lies between its planes i − 1 and
i (the outermost slabs are closed by "virtual" planes just outside the domain). A cell's corners
are x = N⁻¹ (t₁, t₂, t₃) (N: the normals as rows), computed for all cells at once. Against the
domain's face planes, a cell is

* empty — all its corners on or outside one domain plane: skipped;
* interior — all corners inside every domain plane and no virtual side: the block IS the
  parallelepiped (vertices and faces written directly, vectorised);
* on the boundary — the parallelepiped clipped by the domain planes that cross it.

So the cost is a few numpy operations per cell plus clipping for the O(N^(2/3)) boundary cells,
instead of N × (number of families) clips (block by block). Fewer than three families are
padded with virtual families without planes (normals completing a frame).
"""

from __future__ import annotations

import math

import numpy as np

from rockdem.geometry.cutting3d import _PROVISIONAL, _Family, clip_convex_polyhedron
from rockdem.geometry.polyhedron import BOX_FACES

_INDEPENDENT = 0.05  # |det(n₁, n₂, n₃)| below this: families too close to parallel for cells
_CHUNK = 100_000  # cells classified per numpy pass (memory ~ 8 × 3 × nf doubles per cell)
_VIRTUAL = _PROVISIONAL + 1  # tag of a virtual side of a boundary cell while it is clipped


def pick_cell_families(fams: list[_Family]) -> tuple[list[_Family], list[_Family]]:
    """Choose up to three families (in order) with independent normals for the cell cut, pad
    to three with virtual families without planes; the others are cut piece by piece.

    Returns ([] , fams) when there is no family at all."""
    if not fams:
        return [], []
    chosen, rest = [], []
    for fam in fams:
        trial = [f.normal for f in chosen] + [fam.normal]
        ok = len(chosen) < 3 and _independent(trial)
        (chosen if ok else rest).append(fam)
    while len(chosen) < 3:
        normals = [f.normal for f in chosen]
        n = np.cross(normals[0], normals[1]) if len(normals) == 2 else _perpendicular(normals[0])
        n /= np.linalg.norm(n)
        chosen.append(_Family(n, np.zeros(0), -1, math.inf, np.zeros(3), -1))
    return chosen, rest


def _perpendicular(n: np.ndarray) -> np.ndarray:
    axis = np.eye(3)[int(np.argmin(np.abs(n)))]
    return np.cross(n, axis)


def _independent(normals: list) -> bool:
    if len(normals) == 1:
        return True
    if len(normals) == 2:
        return float(np.linalg.norm(np.cross(normals[0], normals[1]))) > _INDEPENDENT
    return abs(float(np.linalg.det(np.array(normals)))) > _INDEPENDENT


def _domain_planes(dv: np.ndarray, faces: list) -> tuple[np.ndarray, np.ndarray]:
    """Outward unit normals (nf, 3) and offsets (nf,) of the domain's faces."""
    normals, ds = [], []
    for f in faces:
        p = dv[f]
        c = p.mean(axis=0)
        r = p - c
        n = np.cross(r, np.roll(r, -1, axis=0)).sum(axis=0)
        n /= np.linalg.norm(n)
        normals.append(n)
        ds.append(float(n @ c))
    return np.array(normals), np.array(ds)


def _extended_offsets(fams, dv, size):
    """Plane offsets of each family closed by virtual planes 1 % of the size outside the
    domain: the parallelepipeds then cover the domain's part of every cell."""
    out = []
    for fam in fams:
        p = dv @ fam.normal
        margin = 0.01 * size
        out.append(np.concatenate([[p.min() - margin], fam.offsets, [p.max() + margin]]))
    return out


def _cell_corners(ext, inv, i1, i2, i3):
    """Corners (C, 8, 3) of cells (i1, i2, i3); corner k has bits (k & 1, k>>1 & 1, k>>2 & 1)
    = low/high side along families 1, 2, 3."""
    bits = np.array([[k & 1, (k >> 1) & 1, (k >> 2) & 1] for k in range(8)])
    t = np.stack(
        [
            ext[0][i1[:, None] + bits[None, :, 0]],
            ext[1][i2[:, None] + bits[None, :, 1]],
            ext[2][i3[:, None] + bits[None, :, 2]],
        ],
        axis=2,
    )
    return t @ inv.T


def cut_by_cells(domain, fams: list[_Family], tol: float, size: float) -> list:
    """Cut a convex domain by three families (:func:`pick_cell_families`) at once.

    Parameters
    ----------
    domain : (vertices (m, 3), faces, tags (nf,) int64) — validated, convex
    fams : three families, normals independent
    tol : on-plane tolerance, m ; size : domain size, m

    Returns
    -------
    list of (vertices (k, 3), faces list[list[int]], tags (nf,) int64), cells in lexicographic
    (i₁, i₂, i₃) order; family faces carry the families' provisional tags
    (:func:`rockdem.geometry.cutting3d.resolve_tags` sets the final ones).
    """
    dv, dfaces, dtags = domain
    normals = np.array([f.normal for f in fams])
    inv = np.linalg.inv(normals)
    loops = BOX_FACES if np.linalg.det(inv) > 0.0 else BOX_FACES[:, ::-1]
    face_list = loops.tolist()
    provisional = np.repeat([f.provisional for f in fams], 2)  # faces -1, +1 of each family
    ext = _extended_offsets(fams, dv, size)
    a_dom, d_dom = _domain_planes(dv, dfaces)
    n_slabs = [len(e) - 1 for e in ext]
    grid = np.stack(np.meshgrid(*[np.arange(n) for n in n_slabs], indexing="ij"), -1).reshape(-1, 3)
    pieces = []
    for start in range(0, len(grid), _CHUNK):
        cell = grid[start : start + _CHUNK]
        corners = _cell_corners(ext, inv, *cell.T)
        s = corners @ a_dom.T - d_dom  # (C, 8, nfd): > 0 outside a domain plane
        empty = np.any(np.all(s >= -tol, axis=1), axis=1)
        # faces -1, +1 of families 1, 2, 3 on a virtual plane
        virtual = np.empty((len(cell), 6), bool)
        virtual[:, 0::2] = cell == 0
        virtual[:, 1::2] = cell == np.array(n_slabs) - 1
        interior = np.all(s <= tol, axis=(1, 2)) & ~np.any(virtual, axis=1)
        # virtual sides occur in boundary cells only, clipped away by the domain planes
        tags = np.where(virtual, _VIRTUAL, provisional[None, :])
        crossing = np.any(s > tol, axis=1) & np.any(s < -tol, axis=1)  # (C, nfd)
        n_cross = crossing.sum(axis=1)
        n_real = 6 - virtual.sum(axis=1)
        for c in np.flatnonzero(~empty).tolist():
            if interior[c]:
                pieces.append((corners[c], face_list, tags[c]))
                continue
            if n_cross[c] <= n_real[c]:  # fewer clips: the cell by the domain planes
                piece = _clip_to_domain(
                    (corners[c], face_list, tags[c]), a_dom, d_dom, dtags, crossing[c], tol
                )
            else:  # the domain by the cell's real planes
                piece = _clip_by_cell((dv, dfaces, dtags), fams, ext, cell[c], tol)
            if piece is not None:
                if np.any(piece[2] == _VIRTUAL):
                    raise RuntimeError("cut_by_cells: a virtual face survived the domain clip")
                pieces.append(piece)
    return pieces


def _clip_to_domain(piece, a_dom, d_dom, dtags, crossing, tol):
    for j in np.flatnonzero(crossing).tolist():
        piece, _ = clip_convex_polyhedron(*piece, a_dom[j], float(d_dom[j]), int(dtags[j]), tol)
        if piece is None:
            return None
    return piece


def _clip_by_cell(piece, fams, ext, cell, tol):
    """The domain clipped by the real planes of one cell: above its low plane and below its
    high plane in each family (virtual sides skipped); new faces get provisional tags."""
    for s, fam in enumerate(fams):
        i = int(cell[s])
        if i > 0:
            _, piece = clip_convex_polyhedron(*piece, fam.normal, ext[s][i], fam.provisional, tol)
        if piece is not None and i < len(ext[s]) - 2:
            piece, _ = clip_convex_polyhedron(
                *piece, fam.normal, ext[s][i + 1], fam.provisional, tol
            )
        if piece is None:
            return None
    return piece
