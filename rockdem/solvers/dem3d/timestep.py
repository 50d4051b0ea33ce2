"""Critical time step of the 3D explicit DEM: Gerschgorin's bound on the 6-DOF blocks.

A sub-contact at r (from the centroid) with unit normal n and area share A is a normal spring
kn A along n and a shear spring ks A in the plane; the contact point of the block moves by
u = B q with q = [Δx, Δθ] and B = [I₃, −[r]×], so the block's stiffness is

    K = Σ Bᵀ D B,   D = A (kn n nᵀ + ks (I₃ − n nᵀ))    (6 × 6, translation–rotation coupling
                                                          in the off-diagonal blocks −D [r]×)

in the principal frame, where the mass matrix is diag(m, m, m, I₁, I₂, I₃). The largest
eigenvalue of M^(-1/2) K M^(-1/2) is at most its largest absolute row sum (Gerschgorin); the
coupling to the neighbour on the other side of each contact is counted by a factor 2, as the 2D
bound (:func:`rockdem.model.model.critical_time_step`) does, and Δt_crit = 2/√λ. The bound of
the run puts every face of every free block in contact at the largest joint stiffnesses, with
each face's area shared equally among its vertices (corners are the farthest points of a face:
the largest lever arms).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from rockdem.core.codes import FREE

#: Coupling to the neighbours across the contacts (as 2D).
NEIGHBOUR_FACTOR = 2.0


@njit(cache=True)
def block_stiffness(points, normals, areas, block, kn, ks, out):
    """Add K = Σ Bᵀ D B of every contact point into ``out[block[k]]``.

    points, normals : (n, 3) float64 — r from the block's centroid (m), unit normal, in the
    block's principal frame; areas : (n,) m²; block : (n,) int64; kn, ks : Pa/m;
    out : (nb, 6, 6) float64, accumulated.
    """
    bmat = np.zeros((3, 6))
    dmat = np.zeros((3, 3))
    for k in range(points.shape[0]):
        rx, ry, rz = points[k, 0], points[k, 1], points[k, 2]
        for i in range(3):
            for j in range(3):
                nn = normals[k, i] * normals[k, j]
                dmat[i, j] = areas[k] * ((kn - ks) * nn + (ks if i == j else 0.0))
        bmat[:, :] = 0.0
        for i in range(3):
            bmat[i, i] = 1.0
        # −[r]× : u = Δx + Δθ × r = Δx − r × Δθ
        bmat[0, 4] = rz
        bmat[0, 5] = -ry
        bmat[1, 3] = -rz
        bmat[1, 5] = rx
        bmat[2, 3] = ry
        bmat[2, 4] = -rx
        b = block[k]
        for i in range(6):
            for j in range(6):
                s = 0.0
                for p in range(3):
                    for q in range(3):
                        s += bmat[p, i] * dmat[p, q] * bmat[q, j]
                out[b, i, j] += s


def gerschgorin_eigen_bound(stiffness: np.ndarray, mass: np.ndarray, inertia: np.ndarray):
    """Largest absolute row sum of M^(-1/2) K M^(-1/2) per block (1/s²), an upper bound on its
    eigenvalues (without the neighbour factor).

    stiffness : (nb, 6, 6) N/m, N, N·m ; mass : (nb,) kg ; inertia : (nb, 3) kg·m².
    """
    scale = 1.0 / np.sqrt(np.column_stack([mass, mass, mass, inertia]))
    scaled = np.abs(stiffness) * scale[:, :, None] * scale[:, None, :]
    return scaled.sum(axis=2).max(axis=1)


def face_corner_points(blocks):
    """Every face's vertices as contact points: (points (n, 3) body frame m, normals (n, 3),
    area shares (n,) m² — the face's area over its vertex count, block (n,) int64)."""
    fvo = blocks.face_vertex_offsets
    counts = np.diff(fvo)
    face = np.repeat(np.arange(len(counts)), counts)
    piece_of_face = np.repeat(np.arange(blocks.n_pieces), np.diff(blocks.face_offsets))
    points = blocks.vertices[blocks.face_vertices]
    normals = blocks.face_normal[face]
    areas = (blocks.face_area / counts)[face]
    block = blocks.piece_block[piece_of_face][face].astype(np.int64)
    return points, normals, areas, block


def critical_time_step3(blocks, kn: float, ks: float) -> float:
    """Δt_crit (s) of the run: 2/√λ, λ = NEIGHBOUR_FACTOR × the largest Gerschgorin bound over
    the free blocks with every face in contact at stiffnesses kn, ks (Pa/m); inf when nothing
    can vibrate (no free block, or zero stiffness)."""
    free = blocks.kind == FREE
    if not np.any(free) or max(kn, ks) <= 0.0:
        return math.inf
    points, normals, areas, block = face_corner_points(blocks)
    stiffness = np.zeros((blocks.n_blocks, 6, 6))
    block_stiffness(points, normals, areas, block, float(kn), float(ks), stiffness)
    lam = NEIGHBOUR_FACTOR * gerschgorin_eigen_bound(
        stiffness[free], blocks.mass[free], blocks.inertia[free]
    )
    top = float(np.max(lam))
    return 2.0 / math.sqrt(top) if top > 0.0 else math.inf
