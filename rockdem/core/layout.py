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
    history: normal stress σn (Pa, compression +), shear stress τ (Pa, N_SHEAR components from
    CH_TS), accumulated shear displacement us (m, N_SHEAR components from CH_US), viscous normal
    stress of contact damping σ_v (Pa, last step), then STATE_WIDTH law-specific variables
    starting at CH_LAW. The shear blocks are vectors in the contact plane, ``DIM - 1``
    components (one in 2D, where the columns are 0 σn, 1 τ, 2 us, 3 σ_v, 4… law state).
``cflag`` (C, N_CFLAG) int8
    contact state (open / stick / slip) and the "failed" flag (peak strength passed).
"""

from __future__ import annotations

#: Spatial dimension of the model; the shear traction and shear displacement of a contact are
#: vectors of N_SHEAR = DIM - 1 components in the contact plane.
DIM = 2
N_SHEAR = DIM - 1

#: Number of float64 per-contact state variables available to a law (beyond the common
#: normal stress, shear stress, shear displacement, state and failed flag).
STATE_WIDTH = 4

CI_PAIR, CI_VERTEX, CI_FEATURE, CI_KIND, CI_BLOCK_A, CI_BLOCK_B, CI_JOINT = range(7)
N_CINT = 7
CG_PX, CG_PY, CG_NX, CG_NY, CG_GAP, CG_LEN, CG_FX, CG_FY = range(8)
N_CGEO = 8
CH_SN = 0
CH_TS = 1  # first of N_SHEAR shear-stress components
CH_US = CH_TS + N_SHEAR  # first of N_SHEAR shear-displacement components
CH_SV = CH_US + N_SHEAR
CH_LAW = CH_SV + 1
N_CHIST = CH_LAW + STATE_WIDTH
CF_STATE, CF_FAILED = range(2)
N_CFLAG = 2

KIND_EDGE = 0
KIND_CORNER = 1

# DDA's own meanings of history columns. DDA has no viscous contact stress, so CH_SV holds its gap
# correction; a DDA Coulomb contact keeps its shear spring where a joint law keeps its own state
# (CH_LAW on): a contact has one law, so the two uses never meet on one row.
#: Gap correction of the last accepted step, exact − linearised (m): the next step's first guess.
CH_DDA_CORR = CH_SV
#: Coulomb contact: elastic shear displacement u_e of the shear spring (m).
CH_DDA_UE = CH_LAW
#: Coulomb contact: normal force of the last accepted step (N per m thickness).
CH_DDA_FN = CH_LAW + 1
#: Coulomb contact: last sliding direction (+1 / −1 along the tangent t).
CH_DDA_SGN = CH_LAW + 3
