"""DDA contact kernels: linearised gaps, penalty springs, friction and open–close states.

Contacts come from the shared detection (:func:`rockdem.contact.narrowphase2d.detect_contacts_2d`
on the current core vertices, UDEC corner rounding kept as in DEM) and keep their history by the
shared persistent key (:func:`rockdem.contact.history.carry_history`). For each contact, A owns
the corner P1 (a core vertex), B the contacted feature:

* corner–edge, edge P2→P3 of B's core (Shi's determinant, on the rounded surfaces): gap =
  distance of A's arc centre P1 from B's surface edge (the core edge offset by r_B) − r_A;
* corner–corner (the rounded corners' arc centres P1, Q): gap = |P1 − Q| − r_A − r_B — the
  rounding gives every contact a unique normal, so no reference edge has to be chosen.

An arc centre moves with its block's rotation (a rounded corner turning about it keeps its gap)
and with the strain of the surface point next to it, so a strain acts with the contact's true
lever arm (with the core points the stress of a block in a column is short by 2 d / h). At the
step start this is Shi's linearisation; after each solve the gap is re-evaluated on the geometry
the update will produce (exact rotation) and re-linearised there (``contact_gaps.exact_gap``). All
geometry is relative (body-frame cores, centroid displacements, compensated sums).

gap ≈ gap0 + gA·D_A + gB·D_B; the shear displacement of the step at the contact points on the two
rounded surfaces is ds = sA·D_A + sB·D_B along t = (−n_y, n_x). Known displacements of driven
blocks enter as constants. Springs (per contact, N/m per m thickness):

* normal (closed contacts): energy ½ p gap²  → K += p g gᵀ, F −= p gap0 g;
* shear (locked): energy ½ k_s (u_e + ds)², u_e the elastic shear displacement carried from the
  previous step, k_s = shear_ratio × p;
* friction (sliding): a force F_f = F_n tan φ_r + c_r L against the slip direction, F_n from the
  previous iteration (explicit within the step, so K stays symmetric).

States: OPEN, LOCKED, SLIDE_POS / SLIDE_NEG (sliding with A moving along +t / −t relative to B).
Transitions after each solve (tolerance tol per contact):

* open → closed when gap < −tol; then locked if |k_s ds| ≤ F_n tan φ + c L, else sliding;
* closed → open when gap > tol + T L / p (tension while bonded);
* locked → sliding when |k_s (u_e + ds)| > max(F_n, 0) tan φ + c L;
* sliding → locked when the plastic slip reverses (ds minus the change of the elastic shear
  displacement, which is held at F_f / k_s while sliding, against the assumed direction by more
  than tol: a contact at the friction limit with zero slip stays sliding, and one whose stored
  shear force exceeds a dropping limit yields instead of flip-flopping).

A contact that has changed state PIN_AFTER times within one attempt is pinned: from then on it
may only close or start sliding, so the states cannot cycle (2-cycles are also detected and
broken at once).

Peak values (φ, c, T) apply while the contact is intact; after it has slid or opened it is
"failed" (residual φ_r, c_r, T_r), the same semantics as the DEM Coulomb law. Sliding always uses
the residual envelope (sliding is a failure).

Other joint laws (Barton–Bandis, continuously yielding, bilinear Coulomb: every law whose
``JointLaw`` provides "tangent" and does not refuse DDA) replace the penalty springs by the
joint's own stiffness, per unit contact length L as in DEM. After each solve the law is
evaluated on a scratch copy of the contact's history — :func:`rockdem.laws.dispatch.update_traction`
with the moved gap and the step's slip ds — which gives σn*, τ* and the law's state (open,
stick, slip) of that iterate, and :func:`~rockdem.laws.dispatch.tangent_stiffness` its tangents.
The next assembly linearises the law there (Newton on the contact forces, so the system stays
symmetric):

* normal (closed): F_n ≈ L σn* − L kn_t (gap − gap*);
* shear, stick: F_s ≈ L τ* + L ks_t (ds − ds*);
* shear, slip: the law's F_s = L τ* (its shear limit at that iterate, hardening or softening
  with the slip) as an explicit force, like Coulomb friction.

The iteration stops when no contact changes state and the forces of the solve agree with the
law's at the moved geometry (``FN_TOLERANCE``). The law's history (shear stress, dilation,
plastic path, damage …) is committed once per accepted step, in
``contact_commit.commit_contacts``, by ``update_traction`` on the real row with the converged gap
and slip; an attempt that is cut (Δt, penalty) never touches the history, so a cut rolls the law
back by construction.

This module holds the contact work layout of DDA (states, ``cw`` and ``cs`` columns, the history
columns DDA gives its own meaning). The kernels live by job: :mod:`.contact_gaps` (geometry,
gaps and their gradients), :mod:`.contact_states` (attempt set-up, assembly of the springs,
the open–close evaluation) and :mod:`.contact_commit` (history and energy of an accepted step,
penalty raise).
"""

from __future__ import annotations

from rockdem.core.layout import (  # noqa: F401  (re-exported: C.CH_DDA_UE, ...)
    CH_DDA_CORR,
    CH_DDA_FN,
    CH_DDA_SGN,
    CH_DDA_UE,
)

# Iteration states.
OPEN = 0
LOCKED = 1
SLIDE_POS = 2
SLIDE_NEG = 3


# Per-contact work columns (float64 array `cw`).
CW_GA = 0  # 6: ∂gap/∂D_A
CW_GB = 6  # 6: ∂gap/∂D_B
CW_SA = 12  # 6: ∂ds/∂D_A
CW_SB = 18  # 6: ∂ds/∂D_B
CW_GAP0 = 24  # gap at the step start (m)
CW_GAPK = 25  # gap change from known (driven) displacements (m)
CW_SK = 26  # shear displacement from known displacements (m)
CW_FN = 27  # normal force used by friction this iteration (N/m)
CW_GAP1 = 28  # gap after the solve (m)
CW_DS = 29  # shear displacement of the step after the solve (m)
CW_TOL = 30  # open–close tolerance (m)
CW_PLIM = 31  # penetration limit (m)
CW_FF = 32  # friction force magnitude used this iteration (N/m)
# Contact points relative to their block's centroid at the step start (m), computed from the
# body-frame cores (F·X), never from world coordinates: A's arc centre and surface point; B's
# reference point twice (corner–edge: its surface edge start) or its arc centre and surface
# point (corner–corner).
CW_XA, CW_YA, CW_XAS, CW_YAS = 33, 34, 35, 36
CW_XB, CW_YB, CW_XBS, CW_YBS = 37, 38, 39, 40
CW_RSUM = 41  # gap = distance − RSUM: r_A + r_B (corner–corner), r_A (corner–edge)
CW_KIND = 42  # 0 corner–edge, 1 corner–corner
CW_CORR = 43  # gap model constant − (gap0 + known part) at the last iterate (m)
CW_GA0 = 44  # 6: ∂gap/∂D_A at the step start
CW_GB0 = 50  # 6: ∂gap/∂D_B at the step start
CW_P = 56  # penalty of this contact, factor × the larger Young's modulus of its blocks (N/m)
CW_RND = 57  # round-off of its gap (m)
CW_EX, CW_EY = 58, 59  # B's edge vector (corner–edge)
CW_UX0, CW_UY0 = 60, 61  # A's arc centre − B's reference point at the step start (m)
# Joint-law contacts (CS_LAW): the linearised law of the next assembly and what the last solve
# used (forces N/m, stiffnesses N/m per m).
CW_KN = 62  # normal tangent L kn_t
CW_NF0 = 63  # normal force intercept: F_n(gap) = NF0 − KN gap
CW_KS = 64  # shear tangent L ks_t while sticking (0: slip)
CW_FS0 = 65  # shear force intercept: F_s(ds) = FS0 + KS ds (stick) or FS0 (slip)
CW_FNU = 66  # normal force of the last solve's springs at its solution
CW_FSU = 67  # shear force of the last solve
CW_DGU = 68  # gap change from the unknown blocks in the last solve (m)
CW_GOPEN = 69  # gap at which the contact opens (0, or the law's dilation u_dil) (m)
N_CW = 70

# History columns with a DDA meaning (rockdem.core.layout, re-exported here): CH_DDA_UE,
# CH_DDA_FN, CH_DDA_SGN (Coulomb contacts only: from CH_LAW on, a joint-law contact holds its
# law's own state) and CH_DDA_CORR (every contact, in the column DEM uses for its viscous stress).

# Per-contact integer columns (int64 array `cs`).
CS_UA, CS_UB, CS_CODE, CS_CODE1, CS_CODE2, CS_CODE0, CS_NCHG, CS_LAW = range(8)
N_CS = 8
#: Precision guard: a contact's penalty is lowered so that the penetration under the lighter
#: block's weight spans at least this many ulps of its gap's coordinates.
PRECISION_ULPS = 1e4
#: After this many state changes within one attempt a contact may only close or start sliding
#: (never open again or re-lock): the iteration cannot cycle for ever, whatever its length.
PIN_AFTER = 2
