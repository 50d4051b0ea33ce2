"""Column layout of the 3D contact arrays: the 2D layout of :mod:`rockdem.core.layout` extended.

Why a sibling module and not ``DIM = 3`` in :mod:`rockdem.core.layout`: numba compiles against
module constants, and one process runs 2D and 3D scenes side by side (the tests, an ensemble).
So the dimension-dependent parts exist once per dimension, while everything a joint law reads
keeps the same column in both: the 3D history row is the 2D row (σn, τ₁, us₁, σ_v, law state)
followed by the second shear components and the contact's tangent basis. A law therefore
compiles once and runs in both dimensions; it learns the number of shear components from the
shear increment it is given (a float in 2D, a 2-tuple in 3D; :mod:`rockdem.laws.shear`).

Sub-contacts (3DEC) carry the forces in 3D: one common plane per piece pair, and on it a patch
represented by points, each with an area share and its own history row.

``cint`` (C, N_CINT) int64 — same columns as 2D
    PAIR: lo_piece * n_pieces + hi_piece; VERTEX: the sub-contact key (:func:`subcontact_key`),
    unique within the pair and stable while the same features touch, so
    :func:`rockdem.contact.history.carry_history` carries the history by (PAIR, VERTEX) as in 2D;
    FEATURE: second feature id (face of B for KIND3_VERTEX_FACE, edge of B for KIND3_EDGE_EDGE);
    KIND: one of the KIND3_* below; BLOCK_A, BLOCK_B; JOINT (−1: none).
``cgeo`` (C, N_CGEO3) float64
    contact point (m, world), unit normal from B to A, gap (m, negative = overlap), area share
    (m²), force on A (N, world).
``chist`` (C, N_CHIST3) float64
    columns 0 … N_CHIST − 1 exactly as in 2D (τ₁ at CH_TS, us₁ at CH_US), then τ₂ at CH3_TS2,
    us₂ at CH3_US2 and the first tangent t₁ of the contact basis at CH3_T1 (3 columns, world).
    The shear components are in the basis (t₁, t₂ = n × t₁). The basis is *transported* with the
    contact: each step t₁ is projected on the new plane and renormalised, the components are kept
    — the stored shear vector turns with the plane and keeps its magnitude (3DEC). A new contact
    starts from :func:`rockdem.contact.narrowphase3d.initial_tangent` of its normal.
``cflag`` (C, N_CFLAG) int8 — as 2D.
"""

from __future__ import annotations

from rockdem.core.layout import N_CFLAG, N_CHIST, N_CINT

#: Spatial dimension, rotational and total degrees of freedom of a 3D block.
DIM3 = 3
N_ROT3 = 3
N_DOF3 = DIM3 + N_ROT3
#: Shear components of a 3D contact (in its plane).
N_SHEAR3 = DIM3 - 1

CG3_PX, CG3_PY, CG3_PZ, CG3_NX, CG3_NY, CG3_NZ, CG3_GAP, CG3_AREA, CG3_FX, CG3_FY, CG3_FZ = range(
    11
)
N_CGEO3 = 11

#: Second shear-traction and shear-displacement components (the first are CH_TS and CH_US).
CH3_TS2 = N_CHIST
CH3_US2 = N_CHIST + 1
#: First tangent t₁ (3 columns) of the transported contact basis.
CH3_T1 = N_CHIST + 2
N_CHIST3 = N_CHIST + 5

#: Sub-contact kinds: a vertex of piece A against a face of piece B, or an edge of A crossing an
#: edge of B (the points of a face–face patch are of both kinds, see narrowphase3d).
KIND3_VERTEX_FACE = 0
KIND3_EDGE_EDGE = 1

#: Bits of a feature index in a sub-contact key (2**21 ≈ 2.1e6 vertices or edges per model).
KEY_FEATURE_BITS = 21


def subcontact_key(kind: int, feature_a: int, feature_b: int) -> int:
    """The history key of a sub-contact: kind, then the two feature ids, packed in one int64.

    Vertex–face: (vertex of A, 0) — the face of B is not part of the key, so a vertex sliding
    from one face of B onto the next keeps its history (as a 2D corner keeps it across the
    rounded corner of B). Edge–edge: (edge of A, edge of B). Compiled code packs the same bits.
    """
    return (kind << (2 * KEY_FEATURE_BITS)) | (feature_a << KEY_FEATURE_BITS) | feature_b


__all__ = [
    "CG3_AREA",
    "CG3_FX",
    "CG3_FY",
    "CG3_FZ",
    "CG3_GAP",
    "CG3_NX",
    "CG3_NY",
    "CG3_NZ",
    "CG3_PX",
    "CG3_PY",
    "CG3_PZ",
    "CH3_T1",
    "CH3_TS2",
    "CH3_US2",
    "DIM3",
    "KEY_FEATURE_BITS",
    "KIND3_EDGE_EDGE",
    "KIND3_VERTEX_FACE",
    "N_CFLAG",
    "N_CGEO3",
    "N_CHIST3",
    "N_CINT",
    "N_DOF3",
    "N_ROT3",
    "N_SHEAR3",
    "subcontact_key",
]
