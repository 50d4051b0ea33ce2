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
the update will produce (exact rotation) and re-linearised there (:func:`exact_gap`). All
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
plastic path, damage …) is committed once per accepted step, in :func:`commit_contacts`, by
``update_traction`` on the real row with the converged gap and slip; an attempt that is cut
(Δt, penalty) never touches the history, so a cut rolls the law back by construction.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from rockdem.core.layout import (
    CF_FAILED,
    CF_STATE,
    CG_FX,
    CG_FY,
    CG_GAP,
    CG_LEN,
    CG_NX,
    CG_NY,
    CH_LAW,
    CH_SN,
    CH_SV,
    CH_TS,
    CH_US,
    CI_BLOCK_A,
    CI_BLOCK_B,
    CI_FEATURE,
    CI_JOINT,
    CI_KIND,
    CI_PAIR,
    CI_VERTEX,
    KIND_EDGE,
)
from rockdem.laws.coulomb import (
    COHESION_R,
    TAN_PHI_R,
)
from rockdem.laws.coulomb import LAW_ID as COULOMB_ID
from rockdem.laws.coulomb import strength as coulomb_strength
from rockdem.laws.dispatch import (
    dilation_opening,
    elastic_energy_density,
    tangent_stiffness,
    update_traction,
)
from rockdem.solvers.dda.blocks import (
    BS_UX,
    BS_UY,
    body_to_current,
    stretch_minus_identity,
    t_row,
)

# Iteration states.
OPEN = 0
LOCKED = 1
SLIDE_POS = 2
SLIDE_NEG = 3

# Column of the DDA shear spring's elastic displacement u_e in the shared history (m).
CH_UE = CH_LAW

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

# History columns after CH_UE (Coulomb contacts only: the columns from CH_LAW hold a joint
# law's own state on the other contacts): normal force of the last accepted step (N/m) and the
# last sliding direction (+1 / −1 along t).
CH_FN = CH_LAW + 1
CH_SGN = CH_LAW + 3
# Gap correction of the last accepted step (exact − linearised, m), the first guess of the next
# step's correction, for every contact: in the column DEM uses for its viscous contact stress
# (DDA has no such stress).
CH_CORR = CH_SV

# Per-contact integer columns (int64 array `cs`).
CS_UA, CS_UB, CS_CODE, CS_CODE1, CS_CODE2, CS_CODE0, CS_NCHG, CS_LAW = range(8)
N_CS = 8
#: Precision guard: a contact's penalty is lowered so that the penetration under the lighter
#: block's weight spans at least this many ulps of its gap's coordinates.
PRECISION_ULPS = 1e4
#: After this many state changes within one attempt a contact may only close or start sliding
#: (never open again or re-lock): the iteration cannot cycle for ever, whatever its length.
PIN_AFTER = 2


@njit(cache=True)
def _two_sum(a, b):
    """a + b and its exact rounding error (Knuth)."""
    s = a + b
    bb = s - a
    return s, (a - (s - bb)) + (b - bb)


@njit(cache=True)
def _rel(ca, cb, xb, xa, du):
    """(ca − cb) − xb + xa + du with compensated sums: the relative position of two contact
    points from their blocks' initial centroids ca, cb, their offsets xa, xb from the centroids
    and the difference du of the blocks' displacements, exact to a few ulps of the result."""
    s1, e1 = _two_sum(ca, -cb)
    s2, e2 = _two_sum(s1, -xb)
    s3, e3 = _two_sum(s2, xa)
    s4, e4 = _two_sum(s3, du)
    return s4 + (e1 + e2 + e3 + e4)


@njit(cache=True)
def contact_geometry(
    nc,
    cint,
    cgeo,
    chist,
    cflag,
    core_body,
    vertex_offsets,
    rounding,
    bs,
    pos0,
    uidx,
    size,
    young,
    mass,
    weight_scale,
    pfac,
    tol_scale,
    pen_ratio,
    first_step,
    cw,
    cs,
):
    """Gradients, tolerances and initial states of all contacts at the start of a step.

    Parameters
    ----------
    uidx : (nb,) int64
        Unknown index of each block (-1: fixed or driven).
    size : (nb,) float64
        Block size √area (m).
    young : (nb,) float64 ; pfac : float
        Young's modulus of each block (0 where none: rigid fixed blocks) and the penalty
        factor: the contact's penalty is pfac × the larger modulus of its two blocks.
    mass : (nb,) float64 ; weight_scale : float
        Block masses and |g| (0: no gravity, no precision guard).

    Returns the number of contacts whose penalty the precision guard lowered.
    tol_scale : float
        Open–close tolerance per unit block size (the contact's tolerance is tol_scale × the
        smaller block size, plus a round-off floor).
    pen_ratio : float
        Penetration limit per unit block size.
    first_step : bool
        Contacts touching (gap ≤ tol) at the first step start locked (born intact).
    """
    n_pieces = vertex_offsets.shape[0] - 1
    ga = np.empty(6)
    gb = np.empty(6)
    jac = np.empty(12)
    zero6 = np.zeros(6)
    capped = 0
    for c in range(nc):
        a = cint[c, CI_BLOCK_A]
        b = cint[c, CI_BLOCK_B]
        v = cint[c, CI_VERTEX]
        f = cint[c, CI_FEATURE]
        code = cint[c, CI_PAIR]
        lo = code // n_pieces
        hi = code - lo * n_pieces
        if vertex_offsets[lo] <= v < vertex_offsets[lo + 1]:
            pa = lo
            pb = hi
        else:
            pa = hi
            pb = lo
        ra = rounding[pa]
        rb = rounding[pb]
        # Relative geometry from the body-frame cores and the deformation gradients, the
        # centroid offset taken with a compensated difference: gaps keep their digits far
        # from the world origin and between blocks of very different sizes.
        xa_c, ya_c = body_to_current(bs, a, core_body[v, 0], core_body[v, 1])
        if cint[c, CI_KIND] == KIND_EDGE:
            b0 = vertex_offsets[pb]
            nbv = vertex_offsets[pb + 1] - b0
            f2 = b0 + (f - b0 + 1) % nbv
            xb, yb = body_to_current(bs, b, core_body[f, 0], core_body[f, 1])
            ex, ey = body_to_current(
                bs, b, core_body[f2, 0] - core_body[f, 0], core_body[f2, 1] - core_body[f, 1]
            )
            ln = math.sqrt(ex * ex + ey * ey)
            nx = ey / ln
            ny = -ex / ln
            # B's surface edge: the core edge offset by r_B (a material line of B), the offset
            # stretched with B (the surface of F (core ⊕ disc)); A's arc centre likewise sits
            # r_A from A's stretched surface (stretch_minus_identity: consistent with the
            # solve, which moves the surface points with the strain).
            xb += rb * nx
            yb += rb * ny
            if uidx[b] >= 0:
                ox, oy = stretch_minus_identity(bs, b, rb * nx, rb * ny)
                xb += ox
                yb += oy
            if uidx[a] >= 0:
                ox, oy = stretch_minus_identity(bs, a, ra * nx, ra * ny)
                xa_c -= ox
                ya_c -= oy
            cw[c, CW_XB] = xb
            cw[c, CW_YB] = yb
            cw[c, CW_XBS] = xb
            cw[c, CW_YBS] = yb
            cw[c, CW_EX] = ex
            cw[c, CW_EY] = ey
            cw[c, CW_RSUM] = ra
            cw[c, CW_KIND] = 0.0
            ux = _rel(pos0[a, 0], pos0[b, 0], xb, xa_c, bs[a, BS_UX] - bs[b, BS_UX])
            uy = _rel(pos0[a, 1], pos0[b, 1], yb, ya_c, bs[a, BS_UY] - bs[b, BS_UY])
            dist = (ux * ey - uy * ex) / ln + rb
        else:
            xb, yb = body_to_current(bs, b, core_body[f, 0], core_body[f, 1])
            for _ in range(2):
                # (second pass: the arc centres of the stretched surfaces, see corner–edge)
                ux = _rel(pos0[a, 0], pos0[b, 0], xb, xa_c, bs[a, BS_UX] - bs[b, BS_UX])
                uy = _rel(pos0[a, 1], pos0[b, 1], yb, ya_c, bs[a, BS_UY] - bs[b, BS_UY])
                dist = math.sqrt(ux * ux + uy * uy)
                if dist > 0.0:
                    nx = ux / dist
                    ny = uy / dist
                else:
                    nx = cgeo[c, CG_NX]
                    ny = cgeo[c, CG_NY]
                if _ == 1 or (uidx[a] < 0 and uidx[b] < 0):
                    break
                if uidx[b] >= 0:
                    ox, oy = stretch_minus_identity(bs, b, rb * nx, rb * ny)
                    xb += ox
                    yb += oy
                if uidx[a] >= 0:
                    ox, oy = stretch_minus_identity(bs, a, ra * nx, ra * ny)
                    xa_c -= ox
                    ya_c -= oy
            cw[c, CW_XB] = xb
            cw[c, CW_YB] = yb
            cw[c, CW_XBS] = xb + rb * nx
            cw[c, CW_YBS] = yb + rb * ny
            cw[c, CW_RSUM] = ra + rb
            cw[c, CW_KIND] = 1.0
        cw[c, CW_UX0] = ux
        cw[c, CW_UY0] = uy
        cw[c, CW_XA] = xa_c
        cw[c, CW_YA] = ya_c
        cw[c, CW_XAS] = xa_c - ra * nx
        cw[c, CW_YAS] = ya_c - ra * ny
        smin = min(size[a], size[b])
        big_b = abs(xb) + abs(yb) if uidx[b] >= 0 else 0.0
        cw[c, CW_RND] = 4e-16 * (abs(ux) + abs(uy) + abs(xa_c) + abs(ya_c) + big_b + smin)
        # Gradients at the start (the exact gap's, at D = 0: Shi's linearisation).
        exact_gap(c, cw, zero6, zero6, True, ga, gb, jac)
        for k in range(6):
            cw[c, CW_GA + k] = ga[k]
            cw[c, CW_GB + k] = gb[k]
            cw[c, CW_GA0 + k] = ga[k]
            cw[c, CW_GB0 + k] = gb[k]
        gap = dist - ra - rb
        cw[c, CW_GAP0] = gap
        # Shear: relative displacement along t of the two surface points in contact (B's is
        # the foot of A's arc centre on B's surface edge, or B's corner surface point).
        if cint[c, CI_KIND] == KIND_EDGE:
            w = (ux * ex + uy * ey) / (ln * ln)
            bpx = xb + w * ex
            bpy = yb + w * ey
        else:
            bpx = cw[c, CW_XBS]
            bpy = cw[c, CW_YBS]
        tx = -ny
        ty = nx
        t_row(xa_c - ra * nx, ya_c - ra * ny, tx, ty, ga)
        t_row(bpx, bpy, -tx, -ty, gb)
        for k in range(6):
            cw[c, CW_SA + k] = ga[k]
            cw[c, CW_SB + k] = gb[k]
        p_c = pfac * max(young[a], young[b])
        m = min(mass[a] if uidx[a] >= 0 else math.inf, mass[b] if uidx[b] >= 0 else math.inf)
        if weight_scale > 0.0:
            # Precision guard: the penetration under the lighter block's weight must span many
            # ulps of the gap, or the contact force is round-off (a 1 mm block 500 m from its
            # neighbour's reference point would see its weight resolved to ~50 %).
            mag = abs(ux) + abs(uy) + abs(xa_c) + abs(ya_c) + abs(xb) + abs(yb) + smin
            cap = m * weight_scale / (PRECISION_ULPS * 2.2e-16 * mag)
            if cap < p_c:
                p_c = cap
                capped += 1
        cw[c, CW_P] = p_c
        # Open–close band in force terms: OCI_FORCE_BAND × E × size, at most 1e-3 of the lighter
        # block's weight; as a gap it is band / p plus a round-off floor.
        band = tol_scale * pfac * max(young[a], young[b]) * smin
        if weight_scale > 0.0:
            band = min(band, 1e-3 * m * weight_scale)
        cw[c, CW_TOL] = band / p_c + 0.1 * cw[c, CW_RND]
        cw[c, CW_PLIM] = pen_ratio * smin
        cs[c, CS_UA] = uidx[a]
        cs[c, CS_UB] = uidx[b]
        st = cflag[c, CF_STATE]
        if st == 0:
            tol = cw[c, CW_TOL]
            closed = gap < -tol or (first_step and gap <= tol)
            cs[c, CS_CODE0] = LOCKED if closed else OPEN
        elif st == 1:
            cs[c, CS_CODE0] = LOCKED
        else:
            cs[c, CS_CODE0] = SLIDE_POS if chist[c, CH_SGN] >= 0.0 else SLIDE_NEG
    return capped


@njit(cache=True)
def _law_trial(law, prm, chist, cflag, c, gap, ds, dt, length, th, tf):
    """The law's response of contact ``c`` to the gap ``gap`` (m) and this step's slip ``ds``
    (m), evaluated on a scratch copy (``th`` (1, N_CHIST), ``tf`` (1, N_CFLAG)) of its history,
    which is left unchanged.

    Returns (σn, τ (Pa), law state (0 open, 1 stick, 2 slip), kn_t, ks_t (Pa/m) at the trial).
    """
    for k in range(chist.shape[1]):
        th[0, k] = chist[c, k]
    tf[0, 0] = cflag[c, 0]
    tf[0, 1] = cflag[c, 1]
    update_traction(law, prm, th, tf, 0, -gap, ds, dt, length)
    kn_t, ks_t, _lim = tangent_stiffness(law, prm, th, tf, 0, -gap)
    return th[0, CH_SN], th[0, CH_TS], tf[0, 0], kn_t, ks_t


@njit(cache=True)
def _law_springs(c, cw, prm, length, gap, ds, sn, ts, state, kn_t, ks_t):
    """Linearise the law of contact ``c`` at the trial (gap, ds) → (σn, τ, state) for the next
    assembly (see the module docstring); returns its iteration code."""
    fn = sn * length
    fs = ts * length
    kn = kn_t * length
    if not kn > 0.0:
        # A law whose tangent vanishes at σn = 0 (continuously yielding with en > 0): secant
        # through the trial, else its largest stiffness (column 0, the Δt bound's).
        kn = fn / -gap if (fn > 0.0 and gap < 0.0) else prm[0] * length
    cw[c, CW_KN] = kn
    cw[c, CW_NF0] = fn + kn * gap
    if state == 1:
        ks = max(ks_t, 0.0) * length
        cw[c, CW_KS] = ks
        cw[c, CW_FS0] = fs - ks * ds
        return LOCKED
    cw[c, CW_KS] = 0.0
    cw[c, CW_FS0] = fs
    if state == 0:
        return OPEN
    return SLIDE_POS if ts >= 0.0 else SLIDE_NEG


@njit(cache=True)
def contact_attempt(
    nc, cw, cs, dknown, cint, cgeo, chist, cflag, joint_law, joint_params, dt, corr_scale
):
    """Known-displacement terms and initial iteration states for one attempt of a step.

    The gap correction starts from the contact's last one × ``corr_scale`` ((Δt / Δt_prev)²:
    it comes from the rotation's second-order term). A joint-law contact (any law but Coulomb)
    starts from its law's response to the known displacements (``dt`` (s) the attempt's step);
    one that touched at the start stays closed for the first solve even if the law has no
    force there yet (its tangent spring keeps the blocks from falling through).
    """
    th = np.empty((1, chist.shape[1]))
    tf = np.empty((1, cflag.shape[1]), np.int8)
    for c in range(nc):
        for k in range(6):
            cw[c, CW_GA + k] = cw[c, CW_GA0 + k]
            cw[c, CW_GB + k] = cw[c, CW_GB0 + k]
        gk = 0.0
        sk = 0.0
        if cs[c, CS_UA] < 0:
            a = cint[c, CI_BLOCK_A]
            for k in range(6):
                gk += cw[c, CW_GA + k] * dknown[a, k]
                sk += cw[c, CW_SA + k] * dknown[a, k]
        if cs[c, CS_UB] < 0:
            b = cint[c, CI_BLOCK_B]
            for k in range(6):
                gk += cw[c, CW_GB + k] * dknown[b, k]
                sk += cw[c, CW_SB + k] * dknown[b, k]
        cw[c, CW_GAPK] = gk
        cw[c, CW_SK] = sk
        cw[c, CW_FN] = cw[c, CW_P] * max(-cw[c, CW_GAP0], 0.0)
        cw[c, CW_FF] = 0.0
        cw[c, CW_CORR] = chist[c, CH_CORR] * corr_scale
        code = cs[c, CS_CODE0]
        j = cint[c, CI_JOINT]
        is_law = j >= 0 and joint_law[j] != COULOMB_ID
        cs[c, CS_LAW] = 1 if is_law else 0
        cw[c, CW_GOPEN] = 0.0
        cw[c, CW_DS] = sk
        if is_law:
            law = joint_law[j]
            prm = joint_params[j]
            length = cgeo[c, CG_LEN]
            gap = cw[c, CW_GAP0] + gk + cw[c, CW_CORR]
            cw[c, CW_GOPEN] = dilation_opening(law, chist, c)
            sn, ts, st, kn_t, ks_t = _law_trial(
                law, prm, chist, cflag, c, gap, sk, dt, length, th, tf
            )
            touching = code != OPEN
            code = _law_springs(c, cw, prm, length, gap, sk, sn, ts, st, kn_t, ks_t)
            if code == OPEN and touching:
                code = LOCKED
                cw[c, CW_KS] = ks_t * length
                cw[c, CW_FS0] = ts * length - cw[c, CW_KS] * sk
        cs[c, CS_CODE] = code
        cs[c, CS_CODE1] = -1
        cs[c, CS_CODE2] = -2
        cs[c, CS_NCHG] = 0


@njit(cache=True, inline="always")
def _add_side(kd, rhs, u, cw, c, col_g, col_s, f0, penalty, k_shear, ue, locked, f_sl):
    """One block's diagonal 6 × 6 term and right-hand side of penalty contact ``c``.

    ``col_g`` / ``col_s``: the first ``cw`` column of the block's normal (g) and shear (s) gap
    gradients (CW_GA/CW_SA for block a, CW_GB/CW_SB for b). Normal spring p g gᵀ with force
    f0 = p g0; locked: shear spring k_s s sᵀ with elastic displacement ``ue``; sliding: the
    friction force ``f_sl`` along s instead of the shear spring.
    """
    for i in range(6):
        gi = cw[c, col_g + i]
        si = cw[c, col_s + i]
        rhs[u, i] -= f0 * gi
        if locked:
            rhs[u, i] -= k_shear * ue * si
            for j in range(6):
                kd[u, 6 * i + j] += (
                    penalty * gi * cw[c, col_g + j] + k_shear * si * cw[c, col_s + j]
                )
        else:
            rhs[u, i] -= f_sl * si
            for j in range(6):
                kd[u, 6 * i + j] += penalty * gi * cw[c, col_g + j]


@njit(cache=True)
def assemble_contacts(nc, cw, cs, cint, cgeo, chist, joint_params, shear_ratio, kd, rhs, kx, xact):
    """Add every closed contact's springs and every sliding contact's friction force.

    ``kd`` (nu, 36) and ``rhs`` (nu, 6) must hold the block terms on entry; ``kx`` (nc, 36)
    receives the A–B coupling block of each contact between two unknown blocks (row A, column
    B) and ``xact`` (nc,) flags whether it is non-zero.
    """
    for c in range(nc):
        code = cs[c, CS_CODE]
        xact[c] = 0
        if code == OPEN:
            continue
        ua = cs[c, CS_UA]
        ub = cs[c, CS_UB]
        g0 = cw[c, CW_GAP0] + cw[c, CW_GAPK] + cw[c, CW_CORR]
        locked = code == LOCKED
        f_sl = 0.0
        if cs[c, CS_LAW] != 0:
            # The joint law linearised at the last iterate (normal tangent and force
            # intercept; shear tangent while sticking, the law's shear force while slipping).
            penalty = cw[c, CW_KN]
            f0 = penalty * g0 - cw[c, CW_NF0]  # = −F_n at the unknowns' zero
            k_shear = cw[c, CW_KS]
            ue = 0.0
            if locked:
                fs0 = cw[c, CW_FS0] + k_shear * cw[c, CW_SK]  # F_s at the unknowns' zero
                if k_shear > 0.0:
                    ue = fs0 / k_shear
                else:  # a law at its bound has no shear tangent: its force is explicit
                    locked = False
                    f_sl = fs0
            else:
                # (a state frozen at sliding while the law sticks: its force at the last slip)
                f_sl = cw[c, CW_FS0] + k_shear * cw[c, CW_DS]
                k_shear = 0.0
                cw[c, CW_FF] = abs(f_sl)
        else:
            penalty = cw[c, CW_P]
            k_shear = shear_ratio * penalty
            f0 = penalty * g0
            ue = chist[c, CH_UE] + cw[c, CW_SK]
            if not locked:
                prm = joint_params[cint[c, CI_JOINT]]
                ff = max(cw[c, CW_FN], 0.0) * prm[TAN_PHI_R] + prm[COHESION_R] * cgeo[c, CG_LEN]
                cw[c, CW_FF] = ff
                f_sl = ff if code == SLIDE_POS else -ff
        if ua >= 0:
            _add_side(kd, rhs, ua, cw, c, CW_GA, CW_SA, f0, penalty, k_shear, ue, locked, f_sl)
        if ub >= 0:
            _add_side(kd, rhs, ub, cw, c, CW_GB, CW_SB, f0, penalty, k_shear, ue, locked, f_sl)
        if ua >= 0 and ub >= 0:
            xact[c] = 1
            for i in range(6):
                gi = cw[c, CW_GA + i]
                si = cw[c, CW_SA + i]
                for j in range(6):
                    val = penalty * gi * cw[c, CW_GB + j]
                    if locked:
                        val += k_shear * si * cw[c, CW_SB + j]
                    kx[c, 6 * i + j] = val


@njit(cache=True)
def _delta(d, xc, yc, xs, ys, exact):
    """Displacement over the step of a rounded contact point: d0 + (R(r0) − I) Xc + E Xs, with
    Xc its arc centre (a rounded corner's gap does not change when it turns about it) and Xs
    its surface point (the strain acts with the surface's lever arm); R − I → r0 J without the
    exact-rotation update. cos r0 − 1 is taken as −2 sin²(r0/2) (no cancellation)."""
    r0 = d[2]
    if exact:
        si = math.sin(r0)
        h = math.sin(0.5 * r0)
        cm = -2.0 * h * h
    else:
        si = r0
        cm = 0.0
    return (
        d[0] + cm * xc - si * yc + d[3] * xs + 0.5 * d[5] * ys,
        d[1] + si * xc + cm * yc + d[4] * ys + 0.5 * d[5] * xs,
    )


@njit(cache=True)
def _dpoint(d, xc, yc, xs, ys, exact, translate, out):
    """∂/∂D of :func:`_delta` (2 × 6, row-major into ``out`` (12,)); ``translate = False`` for
    a vector (no translation columns)."""
    for k in range(12):
        out[k] = 0.0
    if exact:
        co = math.cos(d[2])
        si = math.sin(d[2])
        out[2] = -si * xc - co * yc
        out[8] = co * xc - si * yc
    else:
        out[2] = -yc
        out[8] = xc
    if translate:
        out[0] = 1.0
        out[7] = 1.0
    out[3] = xs
    out[5] = 0.5 * ys
    out[10] = ys
    out[11] = 0.5 * xs


@njit(cache=True)
def exact_gap(c, cw, da, db, exact, ga, gb, jac):
    """Gap of contact c (m) after the blocks move by their step increments as the update will
    move them, and its gradients ``ga``, ``gb`` (6,) with respect to D_A, D_B there.

    The relative vector u = A's arc centre − B's reference point is its start value plus the
    two points' displacements (:func:`_delta`), so no world coordinate enters. Corner–edge:
    distance of A's arc centre from B's surface edge line (the edge vector moved with B, its
    length re-measured) − r_A; corner–corner: |u| − r_A − r_B. ``jac`` (12,) is work space. At
    D = 0 the gradients are Shi's linearisation with the strain columns at the surfaces.
    """
    dax, day = _delta(da, cw[c, CW_XA], cw[c, CW_YA], cw[c, CW_XAS], cw[c, CW_YAS], exact)
    dbx, dby = _delta(db, cw[c, CW_XB], cw[c, CW_YB], cw[c, CW_XBS], cw[c, CW_YBS], exact)
    ux = cw[c, CW_UX0] + dax - dbx
    uy = cw[c, CW_UY0] + day - dby
    if cw[c, CW_KIND] != 0.0:
        dist = math.sqrt(ux * ux + uy * uy)
        nx = ux / dist
        ny = uy / dist
        _dpoint(da, cw[c, CW_XA], cw[c, CW_YA], cw[c, CW_XAS], cw[c, CW_YAS], exact, True, jac)
        for k in range(6):
            ga[k] = nx * jac[k] + ny * jac[6 + k]
        _dpoint(db, cw[c, CW_XB], cw[c, CW_YB], cw[c, CW_XBS], cw[c, CW_YBS], exact, True, jac)
        for k in range(6):
            gb[k] = -(nx * jac[k] + ny * jac[6 + k])
        return dist - cw[c, CW_RSUM]
    e0x = cw[c, CW_EX]
    e0y = cw[c, CW_EY]
    dex, dey = _delta(db, e0x, e0y, e0x, e0y, exact)
    ex = e0x + dex - db[0]
    ey = e0y + dey - db[1]
    ln = math.sqrt(ex * ex + ey * ey)
    delta = ux * ey - uy * ex
    # ∂dist/∂u = n; ∂dist/∂e = (−uy, ux)/l − Δ e / l³.
    nx = ey / ln
    ny = -ex / ln
    gex = -uy / ln - delta * ex / ln**3
    gey = ux / ln - delta * ey / ln**3
    _dpoint(da, cw[c, CW_XA], cw[c, CW_YA], cw[c, CW_XAS], cw[c, CW_YAS], exact, True, jac)
    for k in range(6):
        ga[k] = nx * jac[k] + ny * jac[6 + k]
    _dpoint(db, cw[c, CW_XB], cw[c, CW_YB], cw[c, CW_XBS], cw[c, CW_YBS], exact, True, jac)
    for k in range(6):
        gb[k] = -(nx * jac[k] + ny * jac[6 + k])
    _dpoint(db, e0x, e0y, e0x, e0y, exact, False, jac)
    for k in range(6):
        gb[k] += gex * jac[k] + gey * jac[6 + k]
    return delta / ln - cw[c, CW_RSUM]


@njit(cache=True)
def evaluate_contacts(
    nc,
    cw,
    cs,
    cint,
    cgeo,
    chist,
    cflag,
    joint_params,
    joint_law,
    dt,
    shear_ratio,
    dsol,
    dknown,
    bs,
    exact,
    rev_tol,
):
    """Gaps and slips after a solve and the next iteration's states.

    The gap is also evaluated exactly for the positions the step's update will give (exact
    rotation included) and re-linearised there (Gauss–Newton on the spring energy ½ p gap²):
    the next assembly uses that gradient and constant, so the iteration converges to springs
    consistent with the moved geometry. States are decided on the gap the solve's springs saw,
    so a re-linearisation never flips a state by itself; the iteration goes on until the
    springs' model gap agrees with the moved geometry.

    A joint-law contact's next state is its law's state at the moved gap and the step's slip
    (``dt`` (s) the attempt's step, for the laws that use it), and its "change" is the largest
    difference between the forces the solve used and the law's forces there, relative to its
    normal force.

    Returns (number of state changes, largest relative change of a closed contact's spring
    force or a sliding contact's normal force since the previous iteration, number of the
    changes that open or close a contact, and the share of the friction work of this solve's
    sliding Coulomb contacts that is *created*: F_f |plastic slip| of the contacts whose plastic
    slip runs against their friction force by more than ``rev_tol`` × tol — pinned or not —
    over that plus the work the others dissipate (0: none; 1: friction only creates energy).
    """
    th = np.empty((1, chist.shape[1]))
    tf = np.empty((1, cflag.shape[1]), np.int8)
    changes = 0
    opened_closed = 0
    work_created = 0.0
    work_dissipated = 0.0
    fn_change = 0.0
    ga = np.empty(6)
    gb = np.empty(6)
    jac = np.empty(12)
    for c in range(nc):
        ua = cs[c, CS_UA]
        ub = cs[c, CS_UB]
        a = cint[c, CI_BLOCK_A]
        b = cint[c, CI_BLOCK_B]
        da = dsol[ua] if ua >= 0 else dknown[a]
        db = dsol[ub] if ub >= 0 else dknown[b]
        lin = cw[c, CW_GAP0] + cw[c, CW_GAPK]
        ds = cw[c, CW_SK]
        if ua >= 0:
            for k in range(6):
                lin += cw[c, CW_GA + k] * da[k]
                ds += cw[c, CW_SA + k] * da[k]
        if ub >= 0:
            for k in range(6):
                lin += cw[c, CW_GB + k] * db[k]
                ds += cw[c, CW_SB + k] * db[k]
        # States follow the gap the solve's springs saw (their linear model).
        gap = lin + cw[c, CW_CORR]
        exact_now = exact_gap(c, cw, da, db, exact, ga, gb, jac)
        # Re-linearise around this iterate (Gauss–Newton on ½ p gap²): the next solve's spring
        # is gap ≈ exact_now + g·(D − D_now) over the unknown sides.
        const = exact_now
        for k in range(6):
            if ua >= 0:
                const -= ga[k] * da[k]
                cw[c, CW_GA + k] = ga[k]
            if ub >= 0:
                const -= gb[k] * db[k]
                cw[c, CW_GB + k] = gb[k]
        cw[c, CW_CORR] = const - cw[c, CW_GAP0] - cw[c, CW_GAPK]
        cw[c, CW_GAP1] = exact_now
        ds_assembled = cw[c, CW_DS]  # the slip a law contact's frozen sliding force was taken at
        cw[c, CW_DS] = ds
        # Differences below the gap's round-off are noise, not a change of the model.
        rnd = cw[c, CW_RND]
        model_err = max(abs(exact_now - gap) - rnd, 0.0)
        if cint[c, CI_JOINT] < 0:
            cs[c, CS_CODE2] = cs[c, CS_CODE1]
            cs[c, CS_CODE1] = cs[c, CS_CODE]
            if gap < -cw[c, CW_TOL]:
                cs[c, CS_CODE] = LOCKED  # reported as "no law" by the caller
            continue
        code = cs[c, CS_CODE]
        if cs[c, CS_LAW] != 0:
            j = cint[c, CI_JOINT]
            length = cgeo[c, CG_LEN]
            # Forces of the solve just made (the law linearised at the previous iterate).
            if code == OPEN:
                fnu = 0.0
                fsu = 0.0
            else:
                fnu = cw[c, CW_NF0] - cw[c, CW_KN] * gap
                fsu = cw[c, CW_FS0] + cw[c, CW_KS] * (ds if code == LOCKED else ds_assembled)
            cw[c, CW_FNU] = fnu
            cw[c, CW_FSU] = fsu
            cw[c, CW_DGU] = lin - cw[c, CW_GAP0] - cw[c, CW_GAPK]
            sn, ts, st, kn_t, ks_t = _law_trial(
                joint_law[j], joint_params[j], chist, cflag, c, exact_now, ds, dt, length, th, tf
            )
            new = _law_springs(
                c, cw, joint_params[j], length, exact_now, ds, sn, ts, st, kn_t, ks_t
            )
            if new == code and code != OPEN:
                band = max(abs(sn * length), cw[c, CW_P] * cw[c, CW_TOL])
                dfn = max(abs(sn * length - fnu) - cw[c, CW_KN] * rnd, 0.0)
                rel = max(dfn, abs(ts * length - fsu)) / band
                if rel > fn_change:
                    fn_change = rel
            cw[c, CW_FN] = sn * length
        else:
            prm = joint_params[cint[c, CI_JOINT]]
            length = cgeo[c, CG_LEN]
            penalty = cw[c, CW_P]
            k_shear = shear_ratio * penalty
            tan_phi, coh, ten = coulomb_strength(prm, cflag[c, CF_FAILED])
            fn = -penalty * gap
            tol = cw[c, CW_TOL]
            new = code
            if code == OPEN:
                if gap < -tol:
                    fs = k_shear * ds
                    if abs(fs) <= fn * tan_phi + coh * length:
                        new = LOCKED
                    else:
                        new = SLIDE_POS if fs > 0.0 else SLIDE_NEG
            elif gap > tol + ten * length / penalty:
                new = OPEN
            elif code == LOCKED:
                fs = k_shear * (chist[c, CH_UE] + ds)
                if abs(fs) > max(fn, 0.0) * tan_phi + coh * length:
                    new = SLIDE_POS if fs > 0.0 else SLIDE_NEG
            else:
                # Plastic slip: the step's slip minus the change of the spring's elastic
                # displacement (held at the friction force while sliding).
                # A friction force inside the force band (no normal force, no cohesion) acts the
                # same whichever way the contact slides: the state stands.
                sgn = 1.0 if code == SLIDE_POS else -1.0
                plastic = ds - (sgn * cw[c, CW_FF] / k_shear - chist[c, CH_UE])
                if sgn * plastic > 0.0:
                    work_dissipated += cw[c, CW_FF] * sgn * plastic
                if sgn * plastic < -tol and cw[c, CW_FF] > penalty * tol:
                    new = LOCKED
                    if sgn * plastic < -rev_tol * tol:
                        # Its friction force pushes the slip instead of resisting it: accepting
                        # this solve would create energy F_f |slip| (issue 22); counted even
                        # when the contact is pinned below (the caller weighs it against the
                        # friction work of the other sliding contacts).
                        work_created -= cw[c, CW_FF] * sgn * plastic
            if new == code and code != OPEN:
                band = max(abs(fn), penalty * tol)
                rel = penalty * model_err / band
                if code != LOCKED:
                    rel = max(rel, max(abs(fn - cw[c, CW_FN]) - penalty * rnd, 0.0) / band)
                if rel > fn_change:
                    fn_change = rel
            # A contact that closes now was solved without its spring: p × its penetration is an
            # elastic trial, not a force, so its first friction force is zero (the next solve
            # gives the spring force; the iteration goes on until the friction has settled).
            cw[c, CW_FN] = 0.0 if code == OPEN else fn
        cs[c, CS_CODE2] = cs[c, CS_CODE1]
        cs[c, CS_CODE1] = code
        if new != code and cs[c, CS_NCHG] >= PIN_AFTER:
            # Pinned: only the conservative moves (close, start sliding) are still allowed.
            if new == OPEN or (new == LOCKED and code != OPEN):
                new = code
            elif code != OPEN and new != OPEN and code != LOCKED:
                new = code  # sliding keeps its direction once pinned
        if new != code:
            changes += 1
            cs[c, CS_NCHG] += 1
            if (new == OPEN) != (code == OPEN):
                opened_closed += 1
        cs[c, CS_CODE] = new
    created = 0.0
    if work_created > 0.0:
        created = work_created / (work_created + work_dissipated)
    return changes, fn_change, opened_closed, created


@njit(cache=True)
def marginal_changes(nc, cw, cs):
    """True when every contact that wants another state than the one just solved with is at
    the boundary: |gap| ≤ 10 tol (open ↔ closed) or |slip| ≤ 10 tol (locked ↔ sliding)."""
    for c in range(nc):
        used = cs[c, CS_CODE1]
        new = cs[c, CS_CODE]
        if used == new:
            continue
        lim = 10.0 * cw[c, CW_TOL]
        if used == OPEN or new == OPEN:
            if abs(cw[c, CW_GAP1] - cw[c, CW_GOPEN]) > lim:
                return False
        elif abs(cw[c, CW_DS]) > lim:
            return False
    return True


@njit(cache=True)
def two_cycle(nc, cs):
    """True when the states just computed repeat those of two iterations ago (and changed)."""
    any_change = False
    for c in range(nc):
        if cs[c, CS_CODE] != cs[c, CS_CODE2]:
            return False
        if cs[c, CS_CODE] != cs[c, CS_CODE1]:
            any_change = True
    return any_change


@njit(cache=True)
def resolve_two_cycle(nc, cs):
    """Break a 2-cycle: a contact flipping between open and closed is taken closed, one
    flipping between locked and sliding is taken sliding (the state of the two that respects
    the no-penetration and Coulomb limits). Returns the number of contacts resolved."""
    n = 0
    for c in range(nc):
        a = cs[c, CS_CODE]
        b = cs[c, CS_CODE1]
        if a == b:
            continue
        n += 1
        if a == OPEN:
            cs[c, CS_CODE] = b
        elif b == OPEN:
            cs[c, CS_CODE] = a
        elif a == LOCKED:
            cs[c, CS_CODE] = b
    return n


@njit(cache=True)
def max_penetration_ratio(nc, cw, cs):
    """Largest (−gap) / penetration limit over closed contacts, and that contact (joint-law
    contacts excluded: their overlap is the joint's own closure, not a penalty's error)."""
    worst = 0.0
    who = -1
    for c in range(nc):
        if cs[c, CS_CODE] == OPEN or cs[c, CS_LAW] != 0:
            continue
        r = -cw[c, CW_GAP1] / cw[c, CW_PLIM]
        if r > worst:
            worst = r
            who = c
    return worst, who


@njit(cache=True)
def commit_contacts(
    nc, cw, cs, cint, cgeo, chist, cflag, size, shear_ratio, joint_law, joint_params, dt, out
):
    """Write the accepted step's states into the contact history and the contact forces.

    Energy terms of the step (J per m), from the identity ΔKE = Dᵀ F(end of step) of the
    β = ½, γ = 1 scheme, per contact with stored energy E = ½ p gap² (closed) + ½ k_s u_e²:

    * a closed normal spring contributes algorithmic dissipation ½ p gap1² − p gap1 gap0 + E0_n
      (= ½ p (Δgap)² when it was already closed) and boundary work −F_n Δgap_known;
    * a locked shear spring: ½ k_s ds² and boundary work F_s ds_known;
    * a sliding contact: friction dissipation f ds − ΔE_s, boundary work f ds_known;
    * a contact that opens releases its stored energy (booked as friction dissipation, as the
      DEM Coulomb law does);
    * a joint-law contact commits its law (``update_traction`` on its history row with the
      converged gap and slip ds over ``dt`` (s): once per accepted step): stored energy
      L × ``elastic_energy_density``, friction dissipation L × the law's dissipation, boundary
      work of the solve's forces on the known displacements, and as algorithmic dissipation
      the rest of the work of the solve's forces F_n, F_s over the step,
      −F_n Δgap + F_s ds − ΔE − L d (½ kn Δgap² + ½ ks ds² for linear springs, as above).

    ``out`` receives (stored spring energy at the end, friction dissipation, algorithmic
    dissipation, boundary work, Σ |contact force|, closed contacts, largest overlap / block
    size, largest overlap / contact length).
    """
    spring = 0.0
    friction = 0.0
    algo = 0.0
    boundary = 0.0
    fsum = 0.0
    nclosed = 0
    ovl_size = 0.0
    ovl_len = 0.0
    for c in range(nc):
        code = cs[c, CS_CODE]
        g0 = cw[c, CW_GAP0]
        gk = cw[c, CW_GAPK]
        sk = cw[c, CW_SK]
        gap1 = cw[c, CW_GAP1]
        ds = cw[c, CW_DS]
        length = cgeo[c, CG_LEN]
        if cs[c, CS_LAW] != 0:
            j = cint[c, CI_JOINT]
            law = joint_law[j]
            prm = joint_params[j]
            e0 = length * elastic_energy_density(law, prm, chist[c, CH_SN], chist[c, CH_TS])
            d = length * update_traction(law, prm, chist, cflag, c, -gap1, ds, dt, length)
            sn = chist[c, CH_SN]
            ts = chist[c, CH_TS]
            e1 = length * elastic_energy_density(law, prm, sn, ts)
            fnu = cw[c, CW_FNU]
            fsu = cw[c, CW_FSU]
            if code == OPEN:
                fnu = 0.0
                fsu = 0.0
            w_known = -fnu * gk + fsu * sk
            w_unknown = -fnu * cw[c, CW_DGU] + fsu * (ds - sk)
            friction += d
            algo += w_known + w_unknown - (e1 - e0) - d
            boundary += w_known
            spring += e1
            fn = sn * length
            fs = ts * length
            if cflag[c, CF_STATE] != 0:
                nclosed += 1
                fsum += math.sqrt(fn * fn + fs * fs)
            if gap1 < 0.0 and cflag[c, CF_STATE] != 0:
                # The overlap indicators of the accuracy ledger cover law contacts too (a soft
                # joint may interpenetrate far more than a penalty contact).
                a = cint[c, CI_BLOCK_A]
                b = cint[c, CI_BLOCK_B]
                r = -gap1 / min(size[a], size[b])
                if r > ovl_size:
                    ovl_size = r
                r = -gap1 / length
                if r > ovl_len:
                    ovl_len = r
            chist[c, CH_CORR] = cw[c, CW_CORR]
            nx = cgeo[c, CG_NX]
            ny = cgeo[c, CG_NY]
            cgeo[c, CG_FX] = fn * nx + fs * ny
            cgeo[c, CG_FY] = fn * ny - fs * nx
            cgeo[c, CG_GAP] = gap1
            continue
        penalty = cw[c, CW_P]
        k_shear = shear_ratio * penalty
        ue0 = chist[c, CH_UE]
        closed0 = cflag[c, CF_STATE] != 0
        e0_n = 0.5 * chist[c, CH_FN] ** 2 / penalty if closed0 else 0.0
        e0_s = 0.5 * k_shear * ue0 * ue0
        if code == OPEN:
            fn = 0.0
            fs = 0.0
            ue = 0.0
            friction += e0_n + e0_s
            if cs[c, CS_CODE0] != OPEN or cflag[c, CF_STATE] != 0:
                cflag[c, CF_FAILED] = 1
            cflag[c, CF_STATE] = 0
        else:
            fn = -penalty * gap1
            if closed0:
                # The scheme's own dissipation; a mismatch between the stored energy and the
                # spring re-measured on the new geometry stays in the ledger's residual.
                algo += 0.5 * penalty * (gap1 - g0) ** 2
            else:
                algo += 0.5 * penalty * gap1 * gap1 - penalty * gap1 * g0
            boundary -= fn * gk
            if code == LOCKED:
                ue = ue0 + ds
                fs = k_shear * ue
                algo += 0.5 * k_shear * ds * ds
                cflag[c, CF_STATE] = 1
            else:
                ff = cw[c, CW_FF]
                fs = ff if code == SLIDE_POS else -ff
                chist[c, CH_SGN] = 1.0 if code == SLIDE_POS else -1.0
                ue = fs / k_shear
                friction += fs * ds - (0.5 * k_shear * ue * ue - e0_s)
                cflag[c, CF_STATE] = 2
                cflag[c, CF_FAILED] = 1
            boundary += fs * sk
            spring += 0.5 * penalty * gap1 * gap1 + 0.5 * k_shear * ue * ue
            nclosed += 1
            fsum += math.sqrt(fn * fn + fs * fs)
            if gap1 < 0.0:
                a = cint[c, CI_BLOCK_A]
                b = cint[c, CI_BLOCK_B]
                r = -gap1 / min(size[a], size[b])
                if r > ovl_size:
                    ovl_size = r
                r = -gap1 / length
                if r > ovl_len:
                    ovl_len = r
        chist[c, CH_SN] = fn / length
        chist[c, CH_TS] = fs / length
        chist[c, CH_US] += ds
        chist[c, CH_UE] = ue
        chist[c, CH_FN] = fn
        chist[c, CH_CORR] = cw[c, CW_CORR]
        nx = cgeo[c, CG_NX]
        ny = cgeo[c, CG_NY]
        cgeo[c, CG_FX] = fn * nx + fs * ny
        cgeo[c, CG_FY] = fn * ny - fs * nx
        cgeo[c, CG_GAP] = gap1
    out[0] = spring
    out[1] = friction
    out[2] = algo
    out[3] = boundary
    out[4] = fsum
    out[5] = nclosed
    out[6] = ovl_size
    out[7] = ovl_len


@njit(cache=True)
def rescale_penalty(nc, cw, cs, cflag, chist, ratio, shear_ratio):
    """Raise every contact's penalty by ``ratio``; return the energy this puts into the springs
    (J per m). Gaps are geometric and stay; each elastic shear displacement is divided by
    ``ratio`` so that the shear forces do not jump, and the open–close tolerance (a force
    band) shrinks by ``ratio``. Joint-law contacts keep their law's stiffness (only their
    tolerance, a force band over the penalty, follows)."""
    work = 0.0
    for c in range(nc):
        p_old = cw[c, CW_P]
        p_new = p_old * ratio
        if cs[c, CS_LAW] != 0:
            cw[c, CW_P] = p_new
            cw[c, CW_TOL] = (cw[c, CW_TOL] - 0.1 * cw[c, CW_RND]) / ratio + 0.1 * cw[c, CW_RND]
            continue
        if cflag[c, CF_STATE] != 0:
            fn = chist[c, CH_FN]
            work += 0.5 * fn * fn * (p_new - p_old) / (p_old * p_old)
            chist[c, CH_FN] = fn * ratio
        ue = chist[c, CH_UE]
        ue_new = ue / ratio
        work += 0.5 * shear_ratio * (p_new * ue_new * ue_new - p_old * ue * ue)
        chist[c, CH_UE] = ue_new
        cw[c, CW_P] = p_new
        cw[c, CW_TOL] = (cw[c, CW_TOL] - 0.1 * cw[c, CW_RND]) / ratio + 0.1 * cw[c, CW_RND]
    return work
