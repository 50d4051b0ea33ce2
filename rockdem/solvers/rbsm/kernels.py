"""Compiled kernels of the rigid-body–spring model (RBSM): static assembly and the explicit
bond-force kernel that the DEM step can call.

Every kernel works on the bond *Gauss points* (two per bond, see
:mod:`rockdem.interactions.bonds`), given as flat arrays:

    a, b (np,) int64          the two blocks (force convention: the normal points from a to b)
    ra, rb (np, 2)            the point relative to the initial centroids of a and b (m)
    normal (np, 2)            unit face normal from a to b in the initial configuration
    w (np,)                   length share of the point (m): half the face length
    kn, ks (np,)              spring stiffness per unit length (Pa/m)
    strength (np, 5)          ft, c, tan φ, tan φ_r, c_r (interactions.bonds.ST_*)

Relative displacement δ = u_b(x) − u_a(x) at the point, δn = δ·n (opening positive),
δs = δ·t with t = (−n_y, n_x) (the layout of rockdem.contact: tangent = normal turned +90°).
Stresses, compression positive: σn = −kn δn, τ = ks (δs − δp) (δp: plastic slip of a broken
point); force on b = w (σn n − τ t), on a the opposite.

Point states (``pstate`` int8): INTACT; broken points are OPEN, STICK or SLIP (a frictional
contact, compression only, |τ| ≤ c_r + σn tan φ_r); RETIRED (explicit solver: the point carries
nothing, the ordinary contacts of its block pair carry the face — see :func:`bond_step`; the
standalone :func:`bond_forces` retires a broken point after an opening or slip threshold).

Kernels never raise and never allocate in a step.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

INTACT = 0
OPEN = 1
STICK = 2
SLIP = 3
RETIRED = 4

# Columns of the per-point history of the explicit kernel (phist, (np, N_PHIST) float64).
PH_DP, PH_DS, PH_TAU, PH_SN = range(4)
N_PHIST = 4

# Strength columns (same as interactions.bonds.ST_*).
_FT, _C, _TAN, _TAN_R, _C_R = range(5)


@njit(cache=True, inline="always")
def _point_kinematics(pos, ia, ib, ra, rb, normal):
    """Arms, current normal and relative displacement of one bond point.

    The point sits at body-frame offsets ``ra`` (cell ia) and ``rb`` (cell ib) from the cells'
    centroids, both (2,) m; its normal ``normal`` (2,) is the face's reference normal turned by
    the cells' mean rotation. Returns (rax, ray, rbx, rby, nx, ny, dn, ds): the world arms (m),
    the normal, and the normal and shear relative displacement (m) of b's material point from
    a's, dn = (x_b − x_a)·n, ds = (x_b − x_a)·t with t = (−n_y, n_x).
    """
    ca = math.cos(pos[ia, 2])
    sa = math.sin(pos[ia, 2])
    cb = math.cos(pos[ib, 2])
    sb = math.sin(pos[ib, 2])
    rax = ca * ra[0] - sa * ra[1]
    ray = sa * ra[0] + ca * ra[1]
    rbx = cb * rb[0] - sb * rb[1]
    rby = sb * rb[0] + cb * rb[1]
    dx = (pos[ib, 0] + rbx) - (pos[ia, 0] + rax)
    dy = (pos[ib, 1] + rby) - (pos[ia, 1] + ray)
    tm = 0.5 * (pos[ia, 2] + pos[ib, 2])
    cm = math.cos(tm)
    sm = math.sin(tm)
    nx = cm * normal[0] - sm * normal[1]
    ny = sm * normal[0] + cm * normal[1]
    return rax, ray, rbx, rby, nx, ny, dx * nx + dy * ny, -dx * ny + dy * nx


def spring_points(p: dict) -> tuple:
    """The point arrays of :func:`assemble_coo` as one tuple, built once per model from
    ``BondTable.point_arrays``: (a, b, ra, rb, normal, w, kn, ks) (module docstring)."""
    return (p["a"], p["b"], p["ra"], p["rb"], p["normal"], p["w"], p["kn"], p["ks"])


@njit(cache=True)
def assemble_coo(pts, state, sdir, tan_r, eps, rows, cols, vals):
    """Stiffness of every Gauss point in COO form (36 entries per point, 3 DOF per block).

    Local stiffness C (force on b = −w C δ + const) by state: INTACT and STICK
    kn n nᵀ + ks t tᵀ; SLIP kn (n − s tan φ_r t) nᵀ (s = ``sdir``: the shear stress follows the
    normal stress on the residual envelope, a non-symmetric tangent); OPEN ``eps`` × the intact
    C (keeps a detached block's matrix regular; its huge displacement is then reported).
    K_point = w Lᵀ C L with δ = L [u_a, u_b], u = [ux, uy, θ] (small rotations).

    pts : tuple (a, b, ra, rb, normal, w, kn, ks) — see :func:`spring_points`
    state : (np,) int8 ; sdir : (np,) float64 (±1) ; tan_r : (np,) float64 ; eps : float
    rows, cols : (36 np,) int64 out ; vals : (36 np,) float64 out
    """
    a, b, ra, rb, normal, w, kn, ks = pts
    for k in range(a.shape[0]):
        nx = normal[k, 0]
        ny = normal[k, 1]
        tx = -ny
        ty = nx
        st = state[k]
        if st == SLIP:
            mu = sdir[k] * tan_r[k]
            vx = nx - mu * tx
            vy = ny - mu * ty
            c00 = kn[k] * vx * nx
            c01 = kn[k] * vx * ny
            c10 = kn[k] * vy * nx
            c11 = kn[k] * vy * ny
        else:
            c00 = kn[k] * nx * nx + ks[k] * tx * tx
            c01 = kn[k] * nx * ny + ks[k] * tx * ty
            c10 = c01
            c11 = kn[k] * ny * ny + ks[k] * ty * ty
            if st == OPEN or st == RETIRED:
                c00 *= eps
                c01 *= eps
                c10 *= eps
                c11 *= eps
        ww = w[k]
        # L: row 0 (δx) and row 1 (δy) over [ua_x, ua_y, θa, ub_x, ub_y, θb].
        l0 = (-1.0, 0.0, ra[k, 1], 1.0, 0.0, -rb[k, 1])
        l1 = (0.0, -1.0, -ra[k, 0], 0.0, 1.0, rb[k, 0])
        ia = 3 * a[k]
        ib = 3 * b[k]
        base = 36 * k
        for i in range(6):
            di = ia + i if i < 3 else ib + i - 3
            # (C L)[:, j] then Lᵀ (C L)
            for j in range(6):
                dj = ia + j if j < 3 else ib + j - 3
                cl0 = c00 * l0[j] + c01 * l1[j]
                cl1 = c10 * l0[j] + c11 * l1[j]
                rows[base + 6 * i + j] = di
                cols[base + 6 * i + j] = dj
                vals[base + 6 * i + j] = ww * (l0[i] * cl0 + l1[i] * cl1)


@njit(cache=True, inline="always")
def _residual_clamp(ts, sn, c_r, tan_r):
    """Trial shear stress ``ts`` returned to the residual envelope |τ| ≤ τ_lim of a broken
    point, τ_lim = max(c_r + σn tan φ_r, 0) (Pa); returns (τ, τ_lim)."""
    tl = c_r + sn * tan_r
    if tl < 0.0:
        tl = 0.0
    if ts > tl:
        ts = tl
    elif ts < -tl:
        ts = -tl
    return ts, tl


@njit(cache=True)
def point_deformation(u, a, b, ra, rb, normal, dn, ds):
    """Opening δn and slip δs of every point for block displacements u (n_blocks, 3)."""
    for k in range(a.shape[0]):
        ia = a[k]
        ib = b[k]
        dx = (u[ib, 0] - u[ib, 2] * rb[k, 1]) - (u[ia, 0] - u[ia, 2] * ra[k, 1])
        dy = (u[ib, 1] + u[ib, 2] * rb[k, 0]) - (u[ia, 1] + u[ia, 2] * ra[k, 0])
        nx = normal[k, 0]
        ny = normal[k, 1]
        dn[k] = dx * nx + dy * ny
        ds[k] = -dx * ny + dy * nx


@njit(cache=True)
def point_stress(dn, ds, state, sdir, dp, kn, ks, tan_r, c_r, sn, ts):
    """Stresses (compression positive) of every point from its deformation and state."""
    for k in range(dn.shape[0]):
        st = state[k]
        if st == OPEN or st == RETIRED:
            sn[k] = 0.0
            ts[k] = 0.0
        elif st == SLIP:
            sn[k] = -kn[k] * dn[k]
            ts[k] = sdir[k] * (c_r[k] + tan_r[k] * sn[k])
        else:
            sn[k] = -kn[k] * dn[k]
            ts[k] = ks[k] * (ds[k] - dp[k])


@njit(cache=True)
def spring_forces(a, b, ra, rb, normal, w, sn, ts, out):
    """Generalised forces [Fx, Fy, M] of the bond springs on the blocks (small rotations, about
    the initial centroids); ``out`` (n_blocks, 3) is zeroed first."""
    out[:, :] = 0.0
    for k in range(a.shape[0]):
        nx = normal[k, 0]
        ny = normal[k, 1]
        fx = w[k] * (sn[k] * nx + ts[k] * ny)
        fy = w[k] * (sn[k] * ny - ts[k] * nx)
        ia = a[k]
        ib = b[k]
        out[ib, 0] += fx
        out[ib, 1] += fy
        out[ib, 2] += rb[k, 0] * fy - rb[k, 1] * fx
        out[ia, 0] -= fx
        out[ia, 1] -= fy
        out[ia, 2] -= ra[k, 0] * fy - ra[k, 1] * fx


@njit(cache=True)
def gerschgorin_rows(rows, cols, vals, inv_sqrt_m, out):
    """Σ_j |K_ij| / √(m_i m_j) per DOF i (COO input, duplicates allowed); ``out`` zeroed."""
    out[:] = 0.0
    for k in range(rows.shape[0]):
        i = rows[k]
        j = cols[k]
        out[i] += abs(vals[k]) * inv_sqrt_m[i] * inv_sqrt_m[j]


# ----------------------------------------------------------------------------- explicit
@njit(cache=True)
def bond_forces(
    n_points, pos, a, b, ra, rb, normal, w, kn, ks, strength, pstate, phist, retire, frc
):
    """Forces of the bonds on the blocks for one explicit step; adds into ``frc``.

    Large rotations, total formulation: the two material points that coincided at t = 0,
    x_a = c_a + R(θ_a) ra and x_b = c_b + R(θ_b) rb, give δ = x_b − x_a, resolved on the normal
    turned by the mean rotation (θ_a + θ_b)/2. The force acts at (x_a + x_b)/2; moments are
    taken about the current centroids.

    * INTACT: σn = −kn δn, τ = ks δs; the point breaks when σn < −ft (tension cut-off) or
      |τ| > c + σn tan φ (Mohr–Coulomb) and becomes a frictional contact in the same step.
    * broken: open (δn > 0: no stress, δp follows δs) or closed with σn = −kn δn and
      τ = ks (δs − δp) returned to |τ| ≤ c_r + σn tan φ_r (δp updated while slipping).
    * a broken point whose opening exceeds ``retire[0]`` (m) or whose slip since breaking
      exceeds ``retire[1]`` (m) is RETIRED: it carries nothing and the DEM contact detection
      takes over that face (see docs/rbsm.md, "DEM hook").

    Parameters
    ----------
    n_points : int
    pos : (n_blocks, 3) [x, y, θ] at time t (θ from the initial orientation)
    a, b, ra, rb, normal, w, kn, ks, strength : point arrays (module docstring)
    pstate : (np,) int8, in/out ; phist : (np, N_PHIST) float64, in/out
        δp, last δs, last τ, last σn.
    retire : (2,) float64 — opening and slip beyond which a broken point retires (m)
    frc : (n_blocks, 3) — forces and moments are *added* (the caller zeroes it once per step)

    Returns
    -------
    elastic : float
        Energy in the bond springs at time t (J/m).
    dissipated : float
        Energy dissipated in this step by breaking (the drop of the point's spring energy) and
        by friction on broken points (trapezoid work minus spring energy change, like the
        Coulomb law) (J/m).
    broken : int
        Points that broke in this step (-1 - k if the stress of point k is not finite).
    """
    elastic = 0.0
    dissipated = 0.0
    broken = 0
    for k in range(n_points):
        st = pstate[k]
        if st == RETIRED:
            continue
        ia = a[k]
        ib = b[k]
        rax, ray, rbx, rby, nx, ny, dn, ds = _point_kinematics(pos, ia, ib, ra[k], rb[k], normal[k])
        knk = kn[k]
        ksk = ks[k]
        ww = w[k]
        if st == INTACT:
            sn = -knk * dn
            ts = ksk * ds
            ft = strength[k, _FT]
            lim = strength[k, _C] + sn * strength[k, _TAN]
            if sn < -ft or abs(ts) > lim:
                e_before = 0.5 * (sn * sn / knk + ts * ts / ksk)
                broken += 1
                phist[k, PH_DP] = ds
                phist[k, PH_DS] = ds
                phist[k, PH_TAU] = 0.0
                st = OPEN
                sn = 0.0
                ts = 0.0
                if dn <= 0.0:
                    sn = -knk * dn
                    ts, tl = _residual_clamp(ksk * ds, sn, strength[k, _C_R], strength[k, _TAN_R])
                    phist[k, PH_DP] = ds - ts / ksk
                    st = SLIP if abs(ts) >= tl else STICK
                e_after = 0.5 * (sn * sn / knk + ts * ts / ksk)
                dissipated += ww * (e_before - e_after)
                phist[k, PH_TAU] = ts
        else:
            tau_old = phist[k, PH_TAU]
            dus = ds - phist[k, PH_DS]
            if dn > 0.0:
                sn = 0.0
                ts = 0.0
                phist[k, PH_DP] = ds
                st = OPEN
                dissipated += ww * (0.5 * tau_old * dus + 0.5 * tau_old * tau_old / ksk)
            else:
                sn = -knk * dn
                tl = strength[k, _C_R] + sn * strength[k, _TAN_R]
                if tl < 0.0:
                    tl = 0.0
                ts = ksk * (ds - phist[k, PH_DP])
                st = STICK
                if ts > tl or ts < -tl:
                    ts = tl if ts > 0.0 else -tl
                    phist[k, PH_DP] = ds - ts / ksk
                    st = SLIP
                dissipated += ww * (
                    0.5 * (tau_old + ts) * dus - (ts * ts - tau_old * tau_old) / (2.0 * ksk)
                )
            if dn > retire[0] or abs(ds) > retire[1]:
                st = RETIRED
                dissipated += ww * 0.5 * (sn * sn / knk + ts * ts / ksk)
                sn = 0.0
                ts = 0.0
        if not (abs(sn) < 1e300 and abs(ts) < 1e300):
            return elastic, dissipated, -1 - k
        phist[k, PH_DS] = ds
        phist[k, PH_TAU] = ts
        phist[k, PH_SN] = sn
        pstate[k] = st
        if sn == 0.0 and ts == 0.0:
            continue
        elastic += ww * 0.5 * (sn * sn / knk + ts * ts / ksk)
        fx = ww * (sn * nx + ts * ny)
        fy = ww * (sn * ny - ts * nx)
        px = 0.5 * ((pos[ia, 0] + rax) + (pos[ib, 0] + rbx))
        py = 0.5 * ((pos[ia, 1] + ray) + (pos[ib, 1] + rby))
        frc[ib, 0] += fx
        frc[ib, 1] += fy
        frc[ib, 2] += (px - pos[ib, 0]) * fy - (py - pos[ib, 1]) * fx
        frc[ia, 0] -= fx
        frc[ia, 1] -= fy
        frc[ia, 2] -= (px - pos[ia, 0]) * fy - (py - pos[ia, 1]) * fx
    return elastic, dissipated, broken


@njit(cache=True)
def bonded_pair_active(pair_codes, pair_active, code):
    """Whether the block pair ``code`` (= lo * n_blocks + hi) still has a bond that is not fully
    retired: binary search in the sorted ``pair_codes`` (n_pairs,) with ``pair_active``
    (n_pairs,) int8. The DEM contact loop skips contacts of such pairs (the bond carries them)."""
    lo = 0
    hi = pair_codes.shape[0] - 1
    while lo <= hi:
        mid = (lo + hi) >> 1
        c = pair_codes[mid]
        if c == code:
            return pair_active[mid] != 0
        if c < code:
            lo = mid + 1
        else:
            hi = mid - 1
    return False


@njit(cache=True)
def update_pair_active(pt_pair, pstate, pair_active):
    """pair_active[p] = 1 while some point of block pair p is not RETIRED (pt_pair: (np,) index
    of each point's pair in the sorted pair list)."""
    pair_active[:] = 0
    for k in range(pt_pair.shape[0]):
        if pstate[k] != RETIRED:
            pair_active[pt_pair[k]] = 1


def pair_tables(a: np.ndarray, b: np.ndarray, n_blocks: int):
    """Sorted block-pair codes of the points and each point's pair index (for the DEM hook)."""
    lo = np.minimum(a, b)
    hi = np.maximum(a, b)
    codes = lo * n_blocks + hi
    uniq, inv = np.unique(codes, return_inverse=True)
    return uniq.astype(np.int64), inv.astype(np.int64), np.ones(len(uniq), np.int8)


# ----------------------------------------------------------------------------- DEM hook
# The DEM step carries the bonds as one tuple ``bonds`` (built by rbsm.cells.DemBonds); the
# explicit solver never looks inside it. Its state parts are double-buffered: buffer
# ``bint[BI_CUR]`` holds the committed state; a step reads it and writes the other buffer, which
# becomes committed when the step succeeds (the step counter has moved on when the next step
# starts). A failed step therefore leaves the committed bond state untouched, like the contact
# arrays, and the solver keeps the last good state.
(
    B_A,
    B_B,
    B_RA,
    B_RB,
    B_NORMAL,
    B_W,
    B_KN,
    B_KS,
    B_STRENGTH,
    B_PSTATE,
    B_PHIST,
    B_ACC,
    B_INT,
    B_PAIRS,
    B_ACTIVE,
    B_PT_PAIR,
    B_HANDOVER,
) = range(17)
# bint (int64): committed buffer, step whose result is in the other buffer (-1: none).
BI_CUR, BI_WRITTEN = range(2)
N_BINT = 2
# Columns of the double-buffered explicit point history phist (2, np, N_DEM_PHIST): last δn,
# last δs (m), last σn, last τ (Pa), time of breaking (s, NaN while intact), mode (0 intact,
# 1 tension, 2 shear).
PD_DN, PD_DS, PD_SN, PD_TAU, PD_TBREAK, PD_MODE = range(6)
N_DEM_PHIST = 6
# Bond accumulators bacc (2, N_BACC), J/m: elastic energy in the bond springs now, energy
# dissipated by breaking (cumulative), points broken in tension, in shear (cumulative counts),
# hand-over energy (cumulative: the spring energy the contacts of a block pair start with when
# they take the face over — a model switch at a possibly compressed face, a source of the
# ledger). ``bonds[B_HANDOVER]`` (3,) is the step's scratch: [0] this step's hand-over energy
# (contact loop), [1] Σ |force| and [2] the count of the contacts and bond points carrying force
# (contact loop, then bond_step): the mean force of the unbalanced-force ratio.
BA_ELASTIC, BA_FRACTURE, BA_N_TENSION, BA_N_SHEAR, BA_HANDOVER = range(5)
N_BACC = 5


@njit(cache=True)
def committed_buffer(bint, step):
    """Index of the buffer that holds the committed bond state before step ``step``."""
    cur = bint[BI_CUR]
    if bint[BI_WRITTEN] >= 0 and bint[BI_WRITTEN] < step:
        cur = 1 - cur
    return cur


@njit(cache=True)
def bonded_contact(bonds, a, b, n_blocks):
    """True while every bond point between blocks a and b is intact: the DEM contact loop then
    leaves their contacts to the bond (no double counting of a bonded face). Binary search of
    the pair code min(a, b) n_blocks + max(a, b) in the sorted pair list."""
    return bonded_pair_active(bonds[B_PAIRS], bonds[B_ACTIVE], min(a, b) * n_blocks + max(a, b))


@njit(cache=True)
def bond_step(bonds, pos, frc, time, step):
    """Bond forces of one explicit step at positions x(t); adds into ``frc`` (n_blocks, 3).

    Same spring law and large-rotation kinematics as :func:`bond_forces` (total formulation:
    δ = x_b − x_a of the two material points that coincided at t = 0, resolved on the normal
    turned by the mean rotation): σn = −kn δn, τ = ks δs, per Gauss point; a point breaks when
    σn < −ft (tension) or |τ| > c + σn tan φ (shear). Hand-over to the contacts:

    * while every point of a block pair is intact, the pair's ordinary contacts carry nothing
      (``pair_active`` = 1, see :func:`bonded_contact`);
    * in the step a point breaks it still carries the residual-strength stress (open: none;
      closed: compression kn δn and |τ| ≤ c_r + σn tan φ_r); it is RETIRED at the end of the
      step and its pair's contacts — the joint law, born failed (residual strength) — carry the
      face from the next step on, next to the pair's points that are still intact (they keep
      their springs and strength: a partly broken face is a contact plus the remaining
      springs). In that next step the retired point's force drops to zero.

    Energy: the spring energy U = w (σn²/kn + τ²/ks)/2 of the points that carry a stress goes
    to ``bacc[BA_ELASTIC]``. A breaking or retiring point dissipates D = W − ΔU, with
    W = w [−(σn,old + σn)/2 (δn − δn,old) + (τ_old + τ)/2 (δs − δs,old)] the trapezoid work done
    on it — the pairing of forces and displacements of the leapfrog's kinetic-energy identity,
    so the ledger balances (for an intact point W = ΔU exactly and nothing is computed);
    D goes to ``BA_FRACTURE``.

    Parameters
    ----------
    bonds : tuple
        The bond tuple (B_* layout; rbsm.cells.DemBonds).
    pos : (n_blocks, 3) float64
        [x, y, θ] at time t (m, rad).
    frc : (n_blocks, 3) float64, in/out
        Forces (N/m) and moments (N·m/m) added.
    time : float
        t (s), recorded as the breaking time.
    step : int
        Index of the step (for the buffer commit rule).

    Returns
    -------
    int
        -1, or the index of a point whose stress is not finite (the step must be undone).
    """
    a = bonds[B_A]
    n_points = a.shape[0]
    if n_points == 0:
        return -1
    b = bonds[B_B]
    ra = bonds[B_RA]
    rb = bonds[B_RB]
    normal = bonds[B_NORMAL]
    w = bonds[B_W]
    kn = bonds[B_KN]
    ks = bonds[B_KS]
    strength = bonds[B_STRENGTH]
    pstate2 = bonds[B_PSTATE]
    phist2 = bonds[B_PHIST]
    bacc2 = bonds[B_ACC]
    bint = bonds[B_INT]
    active = bonds[B_ACTIVE]
    pt_pair = bonds[B_PT_PAIR]
    cur = committed_buffer(bint, step)
    nxt = 1 - cur
    bint[BI_CUR] = cur
    bint[BI_WRITTEN] = step
    ps0 = pstate2[cur]
    ph0 = phist2[cur]
    ps1 = pstate2[nxt]
    ph1 = phist2[nxt]
    elastic = 0.0
    fracture = 0.0
    n_tension = 0.0
    n_shear = 0.0
    for k in range(n_points):
        st = ps0[k]
        for c in range(N_DEM_PHIST):
            ph1[k, c] = ph0[k, c]
        ps1[k] = st
        if st == RETIRED and ph0[k, PD_SN] == 0.0 and ph0[k, PD_TAU] == 0.0:
            continue
        ia = a[k]
        ib = b[k]
        rax, ray, rbx, rby, nx, ny, dn, ds = _point_kinematics(pos, ia, ib, ra[k], rb[k], normal[k])
        knk = kn[k]
        ksk = ks[k]
        ww = w[k]
        sn_old = ph0[k, PD_SN]
        ts_old = ph0[k, PD_TAU]
        if st == RETIRED:
            # The step after breaking: the force drops to zero; the work done on the point over
            # the step and its stored energy are dissipated.
            sn = 0.0
            ts = 0.0
            work = -0.5 * sn_old * (dn - ph0[k, PD_DN]) + 0.5 * ts_old * (ds - ph0[k, PD_DS])
            fracture += ww * (work + 0.5 * (sn_old * sn_old / knk + ts_old * ts_old / ksk))
        else:
            sn = -knk * dn
            ts = ksk * ds
            ft = strength[k, _FT]
            lim = strength[k, _C] + sn * strength[k, _TAN]
            if sn < -ft or abs(ts) > lim:
                if sn < -ft:
                    ph1[k, PD_MODE] = 1.0
                    n_tension += 1.0
                else:
                    ph1[k, PD_MODE] = 2.0
                    n_shear += 1.0
                ph1[k, PD_TBREAK] = time
                ps1[k] = RETIRED
                if dn > 0.0:
                    sn = 0.0
                    ts = 0.0
                else:
                    ts, _tl = _residual_clamp(ts, sn, strength[k, _C_R], strength[k, _TAN_R])
                u_old = 0.5 * (sn_old * sn_old / knk + ts_old * ts_old / ksk)
                u_new = 0.5 * (sn * sn / knk + ts * ts / ksk)
                work = -0.5 * (sn_old + sn) * (dn - ph0[k, PD_DN]) + 0.5 * (ts_old + ts) * (
                    ds - ph0[k, PD_DS]
                )
                fracture += ww * (work - (u_new - u_old))
        if not (abs(sn) < 1e300 and abs(ts) < 1e300 and abs(dn) < 1e300 and abs(ds) < 1e300):
            return k
        ph1[k, PD_DN] = dn
        ph1[k, PD_DS] = ds
        ph1[k, PD_SN] = sn
        ph1[k, PD_TAU] = ts
        if sn == 0.0 and ts == 0.0:
            continue
        elastic += ww * 0.5 * (sn * sn / knk + ts * ts / ksk)
        fx = ww * (sn * nx + ts * ny)
        fy = ww * (sn * ny - ts * nx)
        px = 0.5 * ((pos[ia, 0] + rax) + (pos[ib, 0] + rbx))
        py = 0.5 * ((pos[ia, 1] + ray) + (pos[ib, 1] + rby))
        if fx != 0.0 or fy != 0.0:
            bonds[B_HANDOVER][1] += math.sqrt(fx * fx + fy * fy)
            bonds[B_HANDOVER][2] += 1.0
        frc[ib, 0] += fx
        frc[ib, 1] += fy
        frc[ib, 2] += (px - pos[ib, 0]) * fy - (py - pos[ib, 1]) * fx
        frc[ia, 0] -= fx
        frc[ia, 1] -= fy
        frc[ia, 2] -= (px - pos[ia, 0]) * fy - (py - pos[ia, 1]) * fx
    # A pair is held by its bond (its contacts skipped) while all its points are intact.
    pair_intact(pt_pair, ps1, active)
    acc0 = bacc2[cur]
    acc1 = bacc2[nxt]
    acc1[BA_ELASTIC] = elastic
    acc1[BA_FRACTURE] = acc0[BA_FRACTURE] + fracture
    acc1[BA_N_TENSION] = acc0[BA_N_TENSION] + n_tension
    acc1[BA_N_SHEAR] = acc0[BA_N_SHEAR] + n_shear
    acc1[BA_HANDOVER] = acc0[BA_HANDOVER] + bonds[B_HANDOVER][0]
    return -1


@njit(cache=True)
def pair_intact(pt_pair, pstate, pair_active):
    """pair_active[p] = 1 while every point of block pair p is INTACT (explicit hand-over)."""
    pair_active[:] = 1
    for k in range(pt_pair.shape[0]):
        if pstate[k] != INTACT:
            pair_active[pt_pair[k]] = 0
