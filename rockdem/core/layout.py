"""Column layout of the fixed-capacity contact arrays shared by every solver.

Contacts are stored as four 2D arrays with one row per contact (capacity rows allocated, the
first ``n_contacts`` valid). Rows are sorted by (pair code, vertex), which makes the history
transfer between steps a linear merge and the contact order deterministic.

``cint`` (C, N_CINT) int64
    PAIR: code lo_piece * n_pieces + hi_piece; VERTEX: global index of the contacting corner
    (owned by piece/block A); FEATURE: global vertex index of the first vertex of the contacted
    edge of piece B (EDGE kind) or of the contacted corner of B (CORNER kind); KIND; BLOCK_A,
    BLOCK_B: block indices (A owns the corner); JOINT: index of the governing joint (-1: none).
``cgeo`` (C, N_CGEO) float64
    contact point (m), unit normal from B to A, gap (m, negative = overlap), contact length (m),
    force on A (N per m thickness).
``chist`` (C, N_CHIST) float64
    history: normal stress σn (Pa, compression +), shear stress τ (Pa), accumulated shear
    displacement us (m), viscous normal stress of contact damping σ_v (Pa, last step), then
    STATE_WIDTH law-specific variables starting at CH_LAW.
``cflag`` (C, N_CFLAG) int8
    contact state (open / stick / slip) and the "failed" flag (peak strength passed).
"""

from __future__ import annotations

#: Number of float64 per-contact state variables available to a law (beyond the common
#: normal stress, shear stress, shear displacement, state and failed flag).
STATE_WIDTH = 4

CI_PAIR, CI_VERTEX, CI_FEATURE, CI_KIND, CI_BLOCK_A, CI_BLOCK_B, CI_JOINT = range(7)
N_CINT = 7
CG_PX, CG_PY, CG_NX, CG_NY, CG_GAP, CG_LEN, CG_FX, CG_FY = range(8)
N_CGEO = 8
CH_SN, CH_TS, CH_US, CH_SV = range(4)
CH_LAW = 4
N_CHIST = 4 + STATE_WIDTH
CF_STATE, CF_FAILED = range(2)
N_CFLAG = 2

KIND_EDGE = 0
KIND_CORNER = 1

#: Spatial dimension of the geometry and block-state arrays, defined here once: vertices and
#: centroids are (n, DIM), a block's DOF row is [translation (DIM), rotation (N_ROT)]. Two
#: dimensions are DIM = 2 of this layout, not a separate one (3D, DIM = 3, is not built).
DIM = 2
#: Rotational degrees of freedom per block: 1 in 2D (θ about the out-of-plane axis), 3 in 3D.
N_ROT = DIM * (DIM - 1) // 2
