"""DDA loads from the scene's water table and rock bolts (kernels; flag-gated, no allocation).

Both enter Shi's system of one step as block terms of the unknown blocks, evaluated on the
geometry at the *start* of the step (not per open–close iteration: the loads would then depend
on the trial solution, which makes the system unsymmetric and the iteration chase a moving
right-hand side; the start-of-step geometry is also what the contact gradients linearise about).
The lag is one step of motion, O(Δu) in the load.

Water (``[water]``, :mod:`rockdem.interactions.water`)
    Pressure p = γw max(0, z_w(x) − z) on every edge of a FREE block's deformed outline, split
    at the phreatic polyline's kinks and where the head changes sign, each part a trapezoidal
    load −p n of resultant R = γw l (h0 + h1)/2 at its centre of pressure P (fraction
    (h0 + 2 h1)/(3 (h0 + h1)) of the part). With X, Y linear along the part, ∫ t X dl = R n X(P)
    exactly, so the generalised load of the part is Tᵀ(P) f (f = −R n; ``blocks.t_row``):
    force, moment about the centroid (rotation column) and the work-conjugate loads of the
    constant strains, (∫ f_x X, ∫ f_y Y, ½ ∫ (f_x Y + f_y X)) — the whole load is exact on the
    step's start geometry, rigid part and strain part alike. Ledger: the work of the constant
    load over the step, Σ Fwᵀ D, is booked (``water_work``, an input like the point loads'
    boundary work). For a pressure field fixed in space it equals −ΔΦ, Φ = ∫_block p dA, up to
    the second-order change of the load over the step.

Bolts (``[[bolt]]``, :mod:`rockdem.interactions.bolts`)
    A bolt is a point-to-point spring between anchor A (material point of block a) and B (of
    block b): axial N = T0 + k_a (ℓ − ℓ0 − δp), |N| ≤ N_y, and shear S = −k_s s across the
    initial axis e0 (s = u − (u·e0) e0, u = (B − B0) − (A − A0)), as in the DEM. Linearised over
    the step about the start geometry (e the current axis, P = I − e0 e0ᵀ), the end that belongs
    to an unknown block gets K += Tᵀ (k_a e eᵀ + k_s P) T and F += Tᵀ f0 with f0 the bolt's force
    on that end at the start of the step. Elastic–perfectly plastic, decided per step: a bolt at
    yield at the start of the step (|N0| = N_y) has no axial stiffness in that step and carries
    ±N_y as a load; after the step the axial force is recomputed from the moved anchors with the
    DEM's return mapping (δp takes any excess over N_y, N_y |Δδp| is dissipated). So an elastic
    bolt that reaches yield within a step overshoots for that one step, and a yielded bolt that
    unloads does so one step late. Ledger: bolt elastic energy N²/(2 k_a) + ½ k_s |s|² from the
    moved anchors, plastic work, and the implicit scheme's ½ Δᵀ K Δ (algorithmic). A bolt
    between two unknown blocks also couples them: K_ab = −T_aᵀ K T_b is written as an extra
    element row after the contact rows (``coupling_rows``), which the linear solvers read like
    a contact's off-diagonal block. A driven end is refused by the setup (its motion's work
    through the bolt would not be booked).

Bonds (``[[mesh]]`` + ``[[bond]]``, :mod:`rockdem.interactions.bonds`)
    Every intact Gauss point is a spring row of the same kind after the bolts' rows:
    K = w (kn n nᵀ + ks t tᵀ) between the two cells' material points at the point (Kawai
    stiffness × the point's length share w, reference normal n), force from the relative
    displacement δ = x_b(P) − x_a(P) (zero for any common rigid motion). A driven end's known
    step displacement enters the other end's right-hand side and its work is boundary work.
    Contacts of pairs with an intact point are compacted out of the step's contact list
    (``drop_bonded_contacts``). Strength is checked after each accepted step (``bond_commit``);
    points past it break then, without redoing the step (one-step lag), and their spring
    energy is dissipated. The bonded cells are made near-rigid by the setup (dda/setup.py).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from rockdem.core.layout import CI_BLOCK_A, CI_BLOCK_B
from rockdem.interactions.bolts import (
    BP_AX,
    BP_AY,
    BP_BX,
    BP_BY,
    BP_E0X,
    BP_E0Y,
    BP_KA,
    BP_KS,
    BP_YIELD,
    bolt_kinematics,
    bolt_response,
)
from rockdem.interactions.water import edge_frame, next_kink, part_resultant, wet_span
from rockdem.solvers.dda import blocks as B

# Columns of the DDA bolt state ``bolt_state`` (n_bolts, N_BOLT).
BT_DP, BT_N, BT_S, BT_W = range(4)
N_BOLT = 4


# --------------------------------------------------------------------------- water
@njit(cache=True)
def _span(gamma, xs, zs, x0, y0, dx, dy, sa, sb, nx, ny, cx, cy, row, out):
    """Add Tᵀ(P) f of the wet part of the edge between parameters sa < sb (z_w linear there)
    to ``out`` (the part and its resultant f at P: rockdem.interactions.water)."""
    wet, ax, ay, bx, by, ha, hb = wet_span(xs, zs, x0, y0, dx, dy, sa, sb)
    if not wet:
        return
    loaded, _length, px, py, fx, fy = part_resultant(gamma, ax, ay, bx, by, ha, hb, nx, ny)
    if not loaded:
        return
    B.t_row(px - cx, py - cy, fx, fy, row)
    for i in range(6):
        out[i] += row[i]


@njit(cache=True)
def edge_terms(gamma, xs, zs, x0, y0, x1, y1, cx, cy, row, out):
    """Add the generalised water load (6,) of edge (x0, y0) → (x1, y1) of a counter-clockwise
    outline (block on the left; outward normal (dy, −dx)/l) about centroid (cx, cy) to ``out``.
    ``row`` (6,) is scratch."""
    dx, dy, length, nx, ny = edge_frame(x0, y0, x1, y1)
    if length == 0.0:
        return
    sa, i = 0.0, 0
    while sa < 1.0:
        i, sb = next_kink(xs, x0, dx, sa, i)
        _span(gamma, xs, zs, x0, y0, dx, dy, sa, sb, nx, ny, cx, cy, row, out)
        sa = sb


@njit(cache=True)
def water_terms(bs, ublk, w_on, outline_offsets, outline_body, xs, zs, gamma, wload):
    """Generalised water load of every unknown block on its current (deformed) outline.

    Parameters
    ----------
    bs : (n_blocks, N_BS) float64
        Block state (centroid, deformation gradient F; outline x = c + F X_body).
    ublk : (nu,) int64 ; w_on : (nu,) int8
        Block of each unknown; 1 where the block is FREE (water loads free blocks only).
    outline_offsets : (n_blocks + 1,) int64 ; outline_body : (n_outline, 2) float64
        Counter-clockwise outlines in the body frame (m).
    xs, zs : (n_points,) float64 ; gamma : float
        Phreatic polyline (m); γw (N/m³).
    wload : (nu, 6) float64, out
        Tᵀ f summed over the wet parts: (Fx, Fy, M, ∫fx X, ∫fy Y, ½∫(fx Y + fy X)) (N/m, N·m/m).
    """
    row = np.empty(6)
    for u in range(ublk.shape[0]):
        for i in range(6):
            wload[u, i] = 0.0
        if w_on[u] == 0:
            continue
        b = ublk[u]
        cx = bs[b, B.BS_X]
        cy = bs[b, B.BS_Y]
        f11 = bs[b, B.BS_F11]
        f12 = bs[b, B.BS_F12]
        f21 = bs[b, B.BS_F21]
        f22 = bs[b, B.BS_F22]
        k0 = outline_offsets[b]
        k1 = outline_offsets[b + 1]
        px = cx + f11 * outline_body[k1 - 1, 0] + f12 * outline_body[k1 - 1, 1]
        py = cy + f21 * outline_body[k1 - 1, 0] + f22 * outline_body[k1 - 1, 1]
        for k in range(k0, k1):
            qx = cx + f11 * outline_body[k, 0] + f12 * outline_body[k, 1]
            qy = cy + f21 * outline_body[k, 0] + f22 * outline_body[k, 1]
            edge_terms(gamma, xs, zs, px, py, qx, qy, cx, cy, row, wload[u])
            px = qx
            py = qy


# --------------------------------------------------------------------------- bolts
@njit(cache=True)
def _anchor(bs, b, bx, by):
    """Current offset (X, Y) from block b's centroid of its material point at body (bx, by)."""
    return (
        bs[b, B.BS_F11] * bx + bs[b, B.BS_F12] * by,
        bs[b, B.BS_F21] * bx + bs[b, B.BS_F22] * by,
    )


@njit(cache=True)
def _bolt_geometry(bs, bolt_blocks, par, i):
    """(XA, YA, XB, YB, ℓ, ex, ey, sx, sy) of bolt i in the current configuration: the anchor
    offsets from their centroids (moved with F) and rockdem.interactions.bolts's kinematics."""
    a = bolt_blocks[i, 0]
    b = bolt_blocks[i, 1]
    xa, ya = _anchor(bs, a, par[i, BP_AX], par[i, BP_AY])
    xb, yb = _anchor(bs, b, par[i, BP_BX], par[i, BP_BY])
    ell, ex, ey, sx, sy = bolt_kinematics(
        par, i, bs[a, B.BS_X] + xa, bs[a, B.BS_Y] + ya, bs[b, B.BS_X] + xb, bs[b, B.BS_Y] + yb
    )
    return xa, ya, xb, yb, ell, ex, ey, sx, sy


# Columns of the per-step bolt terms ``bg`` (n_bolts, N_BG): anchor offsets from their
# centroids, the spring's 2 × 2 stiffness (xx, xy, yy) and the start-of-step force on B.
G_XA, G_YA, G_XB, G_YB, G_KXX, G_KXY, G_KYY, G_FBX, G_FBY = range(9)
N_BG = 9


@njit(cache=True)
def bolt_terms(bs, uidx, bolt_blocks, par, bolt_state, bg, bu):
    """The bolts' linearised terms at the start of the step.

    Parameters
    ----------
    bolt_blocks : (n_bolts, 2) int64 ; par : (n_bolts, N_BP) float64
        Blocks a, b and parameters (rockdem.interactions.bolts, per metre of thickness).
    bolt_state : (n_bolts, N_BOLT) float64
        Committed plastic elongation δp (m), axial force N (N/m), shear force, plastic work.
    bg : (n_bolts, N_BG) out
        Anchor offsets (m), K = k_a e eᵀ + k_s (I − e0 e0ᵀ) (N/m per m; k_a = 0 at yield) and
        the force on B, f_B = −N0 e − k_s s0 (N/m); A gets −f_B.
    bu : (n_bolts, 2) int64 out
        Unknown index of ends a and b (−1: fixed).
    """
    for i in range(bolt_blocks.shape[0]):
        xa, ya, xb, yb, _ell, ex, ey, sx, sy = _bolt_geometry(bs, bolt_blocks, par, i)
        n0 = bolt_state[i, BT_N]
        ks = par[i, BP_KS]
        ka = par[i, BP_KA]
        if abs(n0) >= par[i, BP_YIELD] * (1.0 - 1e-12):
            ka = 0.0  # at yield: constant force ±N_y over this step
        e0x = par[i, BP_E0X]
        e0y = par[i, BP_E0Y]
        bg[i, G_XA] = xa
        bg[i, G_YA] = ya
        bg[i, G_XB] = xb
        bg[i, G_YB] = yb
        bg[i, G_KXX] = ka * ex * ex + ks * (1.0 - e0x * e0x)
        bg[i, G_KXY] = ka * ex * ey - ks * e0x * e0y
        bg[i, G_KYY] = ka * ey * ey + ks * (1.0 - e0y * e0y)
        bg[i, G_FBX] = -n0 * ex - ks * sx
        bg[i, G_FBY] = -n0 * ey - ks * sy
        bu[i, 0] = uidx[bolt_blocks[i, 0]]
        bu[i, 1] = uidx[bolt_blocks[i, 1]]


@njit(cache=True)
def _spring_block(bg, i, X1, Y1, X2, Y2, sign, t4, out):
    """out (36,) += sign × T(X1, Y1)ᵀ K T(X2, Y2) of bolt i's 2 × 2 stiffness K (t4 (4, 6)
    scratch)."""
    kxx = bg[i, G_KXX]
    kxy = bg[i, G_KXY]
    kyy = bg[i, G_KYY]
    row = t4[0]
    row2 = t4[1]
    cx = t4[2]
    cy = t4[3]
    B.t_row(X1, Y1, 1.0, 0.0, row)
    B.t_row(X1, Y1, 0.0, 1.0, row2)
    B.t_row(X2, Y2, 1.0, 0.0, cx)
    B.t_row(X2, Y2, 0.0, 1.0, cy)
    for p in range(6):
        for q in range(6):
            out[6 * p + q] += sign * (
                kxx * row[p] * cx[q]
                + kxy * (row[p] * cy[q] + row2[p] * cx[q])
                + kyy * row2[p] * cy[q]
            )


@njit(cache=True)
def add_terms(wload, has_water, bg, bu, t4, kb, fb):
    """kb += the springs' T_aᵀ K T_a, T_bᵀ K T_b; fb += water loads and the springs' Tᵀ f
    (``t4`` (4, 6) scratch)."""
    if has_water:
        for u in range(wload.shape[0]):
            for i in range(6):
                fb[u, i] += wload[u, i]
    row = t4[0]
    for i in range(bu.shape[0]):
        ua = bu[i, 0]
        ub = bu[i, 1]
        if ua >= 0:
            xa, ya = bg[i, G_XA], bg[i, G_YA]
            _spring_block(bg, i, xa, ya, xa, ya, 1.0, t4, kb[ua])
            B.t_row(xa, ya, -bg[i, G_FBX], -bg[i, G_FBY], row)
            for k in range(6):
                fb[ua, k] += row[k]
        if ub >= 0:
            xb, yb = bg[i, G_XB], bg[i, G_YB]
            _spring_block(bg, i, xb, yb, xb, yb, 1.0, t4, kb[ub])
            B.t_row(xb, yb, bg[i, G_FBX], bg[i, G_FBY], row)
            for k in range(6):
                fb[ub, k] += row[k]


@njit(cache=True)
def coupling_rows(nc, bg, bu, t4, cs, kx, xact, cs_ua, cs_ub):
    """Write the off-diagonal K_ab = −T_aᵀ K T_b of every bolt between two unknown blocks as
    element rows nc, nc + 1, … after the contacts (the linear solvers read rows < nc + n the
    same way as contact rows); return n. ``t4`` (4, 6) scratch."""
    n = 0
    for i in range(bu.shape[0]):
        ua = bu[i, 0]
        ub = bu[i, 1]
        if ua < 0 or ub < 0:
            continue
        r = nc + n
        cs[r, cs_ua] = ua
        cs[r, cs_ub] = ub
        for k in range(36):
            kx[r, k] = 0.0
        _spring_block(bg, i, bg[i, G_XA], bg[i, G_YA], bg[i, G_XB], bg[i, G_YB], -1.0, t4, kx[r])
        xact[r] = 1
        n += 1
    return n


@njit(cache=True)
def step_work(wload, has_water, dsol):
    """Water work Σ Fwᵀ D of the accepted step (J/m)."""
    work = 0.0
    if has_water:
        for u in range(wload.shape[0]):
            for i in range(6):
                work += wload[u, i] * dsol[u, i]
    return work


@njit(cache=True)
def bolt_commit(bs, bolt_blocks, par, bolt_state):
    """Axial force with the return mapping and shear force from the moved anchors (after the
    block update); return (elastic energy, total plastic work) (J/m)."""
    elastic = 0.0
    plastic = 0.0
    for i in range(bolt_blocks.shape[0]):
        _xa, _ya, _xb, _yb, ell, ex, ey, sx, sy = _bolt_geometry(bs, bolt_blocks, par, i)
        n, dp_new, dw, shear, e = bolt_response(par, i, ell, ex, ey, sx, sy, bolt_state[i, BT_DP])
        bolt_state[i, BT_W] += dw
        bolt_state[i, BT_DP] = dp_new
        bolt_state[i, BT_N] = n
        bolt_state[i, BT_S] = shear
        elastic += e
        plastic += bolt_state[i, BT_W]
    return elastic, plastic


# --------------------------------------------------------------------------- bonds
# Columns of the per-point bond state ``bond_state`` (n_points, N_BOND).
BD_STATE, BD_TBREAK = range(2)
N_BOND = 2
#: Point states: intact, broken in tension, broken in shear.
BOND_INTACT, BOND_TENSION, BOND_SHEAR = 0, 1, 2


@njit(cache=True)
def drop_bonded_contacts(nc, cint, cgeo, chist, cflag, pair_key, pt_pair, bond_state, nb, count):
    """Remove (compact away) the contacts of block pairs with an intact bond point; return the
    new count. ``pair_key`` (n_pairs,) sorted keys a·nb + b (a < b) of the bonded pairs,
    ``pt_pair`` (n_points,) each point's pair, ``count`` (n_pairs,) int64 scratch."""
    if pair_key.shape[0] == 0:
        return nc
    for k in range(count.shape[0]):
        count[k] = 0
    for p in range(pt_pair.shape[0]):
        if bond_state[p, BD_STATE] == BOND_INTACT:
            count[pt_pair[p]] += 1
    keep = 0
    for c in range(nc):
        a = cint[c, CI_BLOCK_A]
        b = cint[c, CI_BLOCK_B]
        if a > b:
            a, b = b, a
        key = a * nb + b
        j = np.searchsorted(pair_key, key)
        if j < pair_key.shape[0] and pair_key[j] == key and count[j] > 0:
            continue
        if keep != c:
            cint[keep, :] = cint[c, :]
            cgeo[keep, :] = cgeo[c, :]
            chist[keep, :] = chist[c, :]
            cflag[keep, :] = cflag[c, :]
        keep += 1
    return keep


@njit(cache=True)
def _bond_delta(bs, pa, pb, ra, rb, p):
    """(Xa, Ya, Xb, Yb, δx, δy): current anchor offsets and δ = x_b(P) − x_a(P) of point p."""
    a = pa[p]
    b = pb[p]
    xa = bs[a, B.BS_F11] * ra[p, 0] + bs[a, B.BS_F12] * ra[p, 1]
    ya = bs[a, B.BS_F21] * ra[p, 0] + bs[a, B.BS_F22] * ra[p, 1]
    xb = bs[b, B.BS_F11] * rb[p, 0] + bs[b, B.BS_F12] * rb[p, 1]
    yb = bs[b, B.BS_F21] * rb[p, 0] + bs[b, B.BS_F22] * rb[p, 1]
    # Centroid displacements (BS_UX, BS_UY) keep the digits of the small relative motion.
    dx = (bs[b, B.BS_UX] + xb - rb[p, 0]) - (bs[a, B.BS_UX] + xa - ra[p, 0])
    dy = (bs[b, B.BS_UY] + yb - rb[p, 1]) - (bs[a, B.BS_UY] + ya - ra[p, 1])
    return xa, ya, xb, yb, dx, dy


@njit(cache=True)
def bond_terms(bs, uidx, pa, pb, ra, rb, normal, w, kn, ks, bond_state, off, bg, bu):
    """Spring rows off, off + 1, … of ``bg``/``bu`` for the bond points (start of the step).

    Per intact point: K = w (kn n nᵀ + ks t tᵀ) (t = n turned +90°; N/m per m) and the force on
    cell b, f_B = −w (kn δn n + ks δs t), δ = x_b(P) − x_a(P) of the two cells' material points
    that were at the Gauss point P (δn = δ·n opening, δs = δ·t slip). A broken point gets no
    row (bu = −1, K = 0).
    """
    for p in range(pa.shape[0]):
        r = off + p
        if bond_state[p, BD_STATE] != BOND_INTACT:
            for k in range(N_BG):
                bg[r, k] = 0.0
            bu[r, 0] = -1
            bu[r, 1] = -1
            continue
        xa, ya, xb, yb, dx, dy = _bond_delta(bs, pa, pb, ra, rb, p)
        nx = normal[p, 0]
        ny = normal[p, 1]
        tx = -ny
        ty = nx
        dn = dx * nx + dy * ny
        dsl = dx * tx + dy * ty
        kw = w[p] * kn[p]
        sw = w[p] * ks[p]
        bg[r, G_XA] = xa
        bg[r, G_YA] = ya
        bg[r, G_XB] = xb
        bg[r, G_YB] = yb
        bg[r, G_KXX] = kw * nx * nx + sw * tx * tx
        bg[r, G_KXY] = kw * nx * ny + sw * tx * ty
        bg[r, G_KYY] = kw * ny * ny + sw * ty * ty
        bg[r, G_FBX] = -(kw * dn * nx + sw * dsl * tx)
        bg[r, G_FBY] = -(kw * dn * ny + sw * dsl * ty)
        bu[r, 0] = uidx[pa[p]]
        bu[r, 1] = uidx[pb[p]]


@njit(cache=True)
def driven_loads(bg, bu, sdrv, dknown, fb):
    """Spring rows with a driven end: its known step displacement Δ_d enters the other end's
    right-hand side, fb[u] += Tᵀ K (±T_d Δ_d) (``sdrv`` (n_rows, 2): driven block of each
    end, −1 if not driven)."""
    for i in range(bu.shape[0]):
        for end in range(2):
            d = sdrv[i, end]
            u = bu[i, 1 - end]
            if d < 0 or u < 0:
                continue
            xd = bg[i, G_XB] if end == 1 else bg[i, G_XA]
            yd = bg[i, G_YB] if end == 1 else bg[i, G_YA]
            xo = bg[i, G_XA] if end == 1 else bg[i, G_XB]
            yo = bg[i, G_YA] if end == 1 else bg[i, G_YB]
            ddx, ddy = B.point_displacement(dknown[d], xd, yd)
            # Force on the other end from the driven end's motion: K (Δ_d) toward it.
            fx = bg[i, G_KXX] * ddx + bg[i, G_KXY] * ddy
            fy = bg[i, G_KXY] * ddx + bg[i, G_KYY] * ddy
            fb[u, 0] += fx
            fb[u, 1] += fy
            fb[u, 2] += -yo * fx + xo * fy
            fb[u, 3] += xo * fx
            fb[u, 4] += yo * fy
            fb[u, 5] += 0.5 * (yo * fx + xo * fy)


@njit(cache=True)
def spring_step_work(bg, bu, sdrv, dsol, dknown):
    """(algorithmic ½ Δᵀ K Δ, work of the driven ends) of the spring rows over the accepted
    step; Δ = Δ_B − Δ_A the relative displacement of the two anchors (fixed ends: 0, driven
    ends: their known motion). The driven end d does work −f_d1 · Δ_d with f_d1 the spring's
    end-of-step force on it (f_B1 = f_B0 − K Δ, f_A1 = −f_B1)."""
    algo = 0.0
    work = 0.0
    for i in range(bu.shape[0]):
        dax = 0.0
        day = 0.0
        dbx = 0.0
        dby = 0.0
        if bu[i, 0] >= 0:
            dax, day = B.point_displacement(dsol[bu[i, 0]], bg[i, G_XA], bg[i, G_YA])
        elif sdrv[i, 0] >= 0:
            dax, day = B.point_displacement(dknown[sdrv[i, 0]], bg[i, G_XA], bg[i, G_YA])
        if bu[i, 1] >= 0:
            dbx, dby = B.point_displacement(dsol[bu[i, 1]], bg[i, G_XB], bg[i, G_YB])
        elif sdrv[i, 1] >= 0:
            dbx, dby = B.point_displacement(dknown[sdrv[i, 1]], bg[i, G_XB], bg[i, G_YB])
        dx = dbx - dax
        dy = dby - day
        kdx = bg[i, G_KXX] * dx + bg[i, G_KXY] * dy
        kdy = bg[i, G_KXY] * dx + bg[i, G_KYY] * dy
        algo += 0.5 * (dx * kdx + dy * kdy)
        fbx = bg[i, G_FBX] - kdx
        fby = bg[i, G_FBY] - kdy
        if sdrv[i, 1] >= 0:
            work -= fbx * dbx + fby * dby
        if sdrv[i, 0] >= 0:
            work += fbx * dax + fby * day
    return algo, work


@njit(cache=True)
def bond_commit(bs, pa, pb, ra, rb, normal, w, kn, ks, strength, bond_state, t1):
    """Stresses of the intact points from the moved cells, strength check, breaking.

    Stresses (Pa, compression positive, as rockdem.interactions.bonds): σn = −kn δn,
    τ = ks δs. A point breaks in tension when −σn > ft, else in shear when
    |τ| > c + σn tan φ (σn > 0 only); all points past their strength at the end of the step
    break together (no redo: a one-step lag), and their spring energy is dissipated.
    ``strength`` (n_points, 5): ft, c, tan φ, tan φ_r, c_r.

    Returns
    -------
    (elastic energy of the intact points, energy released by this step's breaks, new breaks)
    """
    elastic = 0.0
    released = 0.0
    n_new = 0
    for p in range(pa.shape[0]):
        if bond_state[p, BD_STATE] != BOND_INTACT:
            continue
        _xa, _ya, _xb, _yb, dx, dy = _bond_delta(bs, pa, pb, ra, rb, p)
        nx = normal[p, 0]
        ny = normal[p, 1]
        dn = dx * nx + dy * ny
        dsl = -dx * ny + dy * nx
        e = 0.5 * w[p] * (kn[p] * dn * dn + ks[p] * dsl * dsl)
        sn = -kn[p] * dn
        tau = ks[p] * dsl
        mode = BOND_INTACT
        if -sn > strength[p, 0]:
            mode = BOND_TENSION
        elif abs(tau) > strength[p, 1] + max(sn, 0.0) * strength[p, 2]:
            mode = BOND_SHEAR
        if mode != BOND_INTACT:
            bond_state[p, BD_STATE] = mode
            bond_state[p, BD_TBREAK] = t1
            released += e
            n_new += 1
        else:
            elastic += e
    return elastic, released, n_new


__all__ = [
    "BT_DP",
    "BT_N",
    "BT_S",
    "BT_W",
    "N_BOLT",
    "add_terms",
    "bond_commit",
    "bond_terms",
    "coupling_rows",
    "driven_loads",
    "drop_bonded_contacts",
    "spring_step_work",
    "bolt_commit",
    "bolt_terms",
    "step_work",
    "water_terms",
]
