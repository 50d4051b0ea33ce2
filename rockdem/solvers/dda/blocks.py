"""DDA block kernels: the six unknowns of a block, its submatrices and its update.

Unknowns of block i over one step (Shi 1988), increments about the current centroid (x0, y0):

    D = (u0, v0, r0, εx, εy, γxy),   T(x, y) = [[1, 0, −Y, X, 0, Y/2],
                                                 [0, 1,  X, 0, Y, X/2]],  X = x − x0, Y = y − y0

so a material point moves by T D. Each submatrix is the Hessian / gradient of one energy term:

* elastic strain: K[εε] += S·E_mat (plane stress or plane strain, ``elastic_moduli``);
* accumulated stress: F[ε] −= S·(σx, σy, τxy);
* body force (gravity): F[u0, v0] += m g;
* inertia, constant acceleration over the step: K += 2M/Δt², F += 2M v0/Δt with v0 = k01 × the
  carried velocity; afterwards v1 = 2D/Δt − v0 (Newmark β = ½, γ = 1);
* fixed point (penalty p_f at a material point whose target is x*): K += p_f TᵀT,
  F += p_f Tᵀ(x* − x);
* point load f at a material point: F += Tᵀ f.

Geometry of a deformable block is kept as an affine map of its body frame: x = c + F·X_body
(F the 2 × 2 deformation gradient, identity at t = 0). Constant-strain DDA blocks stay affine
images of their reference shape, so vertices, area S = det F · S0 and second moments
∫XXᵀ dA = det F · F J0 Fᵀ are exact and never re-integrated. The mass m = ρ S0 is conserved (the
density follows the area).

Exact-rotation post-correction (Ke 1996; MacLaughlin 1997): the step is solved with the linear
rotation column of T, but the block is moved with F ← (R(r0) + E) F, E = [[εx, γ/2], [γ/2, εy]],
and its stress, accumulated strain and strain rate are rotated, σ ← R σ Rᵀ + E_mat ε. With the
correction off (Shi's original update) F ← (I + G) F with G the displacement gradient, which grows
a spinning block's area by (1 + r0²) per step.

Block stresses are tension-positive (continuum convention), unlike joint normal stresses.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# Block state columns (float64 array `bs`, one row per block).
BS_X, BS_Y, BS_TH = 0, 1, 2
BS_F11, BS_F12, BS_F21, BS_F22 = 3, 4, 5, 6
BS_V = 7  # 6 velocity components u̇0, v̇0, ṙ0, ε̇x, ε̇y, γ̇xy (7 .. 12)
BS_SXX, BS_SYY, BS_SXY = 13, 14, 15
BS_EXX, BS_EYY, BS_GXY = 16, 17, 18
# Centroid displacement from the initial centroid, kept apart from the position: contact
# geometry is taken from it and the initial centroids, so that a block far from the world
# origin keeps the digits of its small motions (x = x0 + u rounds at ulp(x), u at ulp(u)).
BS_UX, BS_UY = 19, 20
N_BS = 21

# Block constants (float64 array `bc`).
(
    BC_MASS,
    BC_AREA0,
    BC_JXX0,
    BC_JYY0,
    BC_JXY0,
    BC_RADIUS,
    BC_SIZE,
    BC_D11,
    BC_D12,
    BC_D33,
    BC_ULIM,
) = range(11)
N_BC = 11


def elastic_moduli(young: float, poisson: float, plane: str) -> tuple[float, float, float]:
    """(D11, D12, D33) of E_mat = [[D11, D12, 0], [D12, D11, 0], [0, 0, D33]] (Pa).

    plane stress: E/(1−ν²) [[1, ν, 0], [ν, 1, 0], [0, 0, (1−ν)/2]];
    plane strain: E/((1+ν)(1−2ν)) [[1−ν, ν, 0], [ν, 1−ν, 0], [0, 0, (1−2ν)/2]].
    D33 = G = E/(2(1+ν)) in both (γ is the engineering shear strain).
    """
    e, nu = float(young), float(poisson)
    if plane == "stress":
        f = e / (1.0 - nu * nu)
        return f, f * nu, 0.5 * f * (1.0 - nu)
    f = e / ((1.0 + nu) * (1.0 - 2.0 * nu))
    return f * (1.0 - nu), f * nu, 0.5 * f * (1.0 - 2.0 * nu)


def second_moments(vertices: np.ndarray, offsets: np.ndarray, piece_offsets: np.ndarray):
    """Body-frame second moments (∫X², ∫Y², ∫XY) of each block (m⁴ per m), shape (n_blocks, 3).

    ``vertices`` are the pieces' body-frame vertices (relative to the block centroid), CCW.
    """
    nb = len(piece_offsets) - 1
    out = np.zeros((nb, 3))
    for b in range(nb):
        for p in range(piece_offsets[b], piece_offsets[b + 1]):
            v = vertices[offsets[p] : offsets[p + 1]]
            x, y = v[:, 0], v[:, 1]
            x1, y1 = np.roll(x, -1), np.roll(y, -1)
            cr = x * y1 - x1 * y
            out[b, 0] += np.sum(cr * (x * x + x * x1 + x1 * x1)) / 12.0
            out[b, 1] += np.sum(cr * (y * y + y * y1 + y1 * y1)) / 12.0
            out[b, 2] += np.sum(cr * (x * y1 + 2.0 * x * y + 2.0 * x1 * y1 + x1 * y)) / 24.0
    return out


@njit(cache=True)
def current_moments(bs, bc, b):
    """Current area S and second moments (Sxx, Syy, Sxy) about the centroid of block b."""
    f11 = bs[b, BS_F11]
    f12 = bs[b, BS_F12]
    f21 = bs[b, BS_F21]
    f22 = bs[b, BS_F22]
    det = f11 * f22 - f12 * f21
    jxx = bc[b, BC_JXX0]
    jyy = bc[b, BC_JYY0]
    jxy = bc[b, BC_JXY0]
    # F J0 Fᵀ
    a11 = f11 * jxx + f12 * jxy
    a12 = f11 * jxy + f12 * jyy
    a21 = f21 * jxx + f22 * jxy
    a22 = f21 * jxy + f22 * jyy
    sxx = det * (a11 * f11 + a12 * f12)
    syy = det * (a21 * f21 + a22 * f22)
    sxy = det * (a11 * f21 + a12 * f22)
    return det * bc[b, BC_AREA0], sxx, syy, sxy


@njit(cache=True)
def mass_matrix(m, s, sxx, syy, sxy, out):
    """M = ρ ∫TᵀT dA (6 × 6, row-major into ``out`` (36,)), ρ = m / S, about the centroid."""
    rho = m / s
    for k in range(36):
        out[k] = 0.0
    out[0] = m
    out[7] = m
    out[14] = rho * (sxx + syy)
    out[15] = out[20] = -rho * sxy
    out[16] = out[26] = rho * sxy
    out[17] = out[32] = 0.5 * rho * (sxx - syy)
    out[21] = rho * sxx
    out[23] = out[33] = 0.5 * rho * sxy
    out[28] = rho * syy
    out[29] = out[34] = 0.5 * rho * sxy
    out[35] = 0.25 * rho * (sxx + syy)


@njit(cache=True)
def t_row(X, Y, dx, dy, out):
    """``out`` (6,) = (dx, dy) · T(X, Y): the generalised force of a unit force (dx, dy) at the
    point (X, Y) from the centroid, or the gradient of (dx, dy)·(T D) with respect to D."""
    out[0] = dx
    out[1] = dy
    out[2] = -Y * dx + X * dy
    out[3] = X * dx
    out[4] = Y * dy
    out[5] = 0.5 * (Y * dx + X * dy)


@njit(cache=True)
def point_displacement(d, X, Y):
    """(u, v) = T(X, Y) d for a 6-vector d (linear rotation)."""
    u = d[0] - Y * d[2] + X * d[3] + 0.5 * Y * d[5]
    v = d[1] + X * d[2] + Y * d[4] + 0.5 * X * d[5]
    return u, v


@njit(cache=True)
def world_vertices_affine(bs, piece_block, vertex_offsets, body, world):
    """x = c + F X_body for every vertex (cores or outlines), F and c from ``bs``."""
    for p in range(piece_block.shape[0]):
        b = piece_block[p]
        cx = bs[b, BS_X]
        cy = bs[b, BS_Y]
        f11 = bs[b, BS_F11]
        f12 = bs[b, BS_F12]
        f21 = bs[b, BS_F21]
        f22 = bs[b, BS_F22]
        for k in range(vertex_offsets[p], vertex_offsets[p + 1]):
            world[k, 0] = cx + f11 * body[k, 0] + f12 * body[k, 1]
            world[k, 1] = cy + f21 * body[k, 0] + f22 * body[k, 1]


@njit(cache=True)
def body_to_current(bs, b, x0, y0):
    """Current offset from the centroid of the material point at body-frame (x0, y0)."""
    return (
        bs[b, BS_F11] * x0 + bs[b, BS_F12] * y0,
        bs[b, BS_F21] * x0 + bs[b, BS_F22] * y0,
    )


@njit(cache=True)
def stretch_minus_identity(bs, b, wx, wy):
    """(V − I) w for block b, V the left stretch of its deformation gradient F = V R.

    The rounded surface of a deformable block is the affine image F (core ⊕ disc): the surface
    point r n beside a core corner (body frame Rᵀ n) is at F X_core + V r n, i.e. the rounding
    offset is stretched by V. A step's solve moves that surface point with the strain (the
    strain acts at the surface, dda/contact_gaps.py), so the next step must measure the gap
    from the stretched offset too, or every step starts with a spurious penetration change
    (V − I) r n — ε r, which times a 50 E penalty is of the order of the contact force itself
    for a slender block (issue 22). 2D polar decomposition: R = R(atan2(F21 − F12, F11 + F22)).
    """
    f11 = bs[b, BS_F11]
    f12 = bs[b, BS_F12]
    f21 = bs[b, BS_F21]
    f22 = bs[b, BS_F22]
    th = math.atan2(f21 - f12, f11 + f22)
    c = math.cos(th)
    s = math.sin(th)
    # V = F Rᵀ (symmetric for this θ)
    v11 = f11 * c - f12 * s - 1.0
    v12 = f11 * s + f12 * c
    v22 = f21 * s + f22 * c - 1.0
    return v11 * wx + v12 * wy, v12 * wx + v22 * wy


@njit(cache=True)
def max_displacement_ratio(bs, bc, ublk, dsol):
    """Largest vertex displacement of the step over each block's limit (max over blocks).

    The displacement of any point within the block's radius R is bounded by
    |(u0, v0)| + (|r0| + |εx| + |εy| + |γ|) R; the limit is ``bc[:, BC_ULIM]`` = g2 × R.
    Returns (ratio, block).
    """
    worst = 0.0
    who = -1
    for u in range(ublk.shape[0]):
        b = ublk[u]
        d = dsol[u]
        r = (
            bc[b, BC_RADIUS]
            * math.sqrt(
                bs[b, BS_F11] ** 2 + bs[b, BS_F12] ** 2 + bs[b, BS_F21] ** 2 + bs[b, BS_F22] ** 2
            )
            / math.sqrt(2.0)
        )
        disp = (
            math.sqrt(d[0] * d[0] + d[1] * d[1])
            + (abs(d[2]) + abs(d[3]) + abs(d[4]) + abs(d[5])) * r
        )
        ratio = disp / bc[b, BC_ULIM]
        if ratio > worst:
            worst = ratio
            who = b
    return worst, who


@njit(cache=True)
def _rotate_sym(xx, yy, xy, c, s):
    """R [[xx, xy], [xy, yy]] Rᵀ for R = [[c, −s], [s, c]]."""
    cc = c * c
    ss = s * s
    cs = c * s
    return (
        cc * xx - 2.0 * cs * xy + ss * yy,
        ss * xx + 2.0 * cs * xy + cc * yy,
        cs * (xx - yy) + (cc - ss) * xy,
    )


@njit(cache=True)
def update_blocks(bs, bc, ublk, dsol, dt, k01, exact, mw, out):
    """Accept a step: velocities, centroid, rotation, deformation gradient, stress, strain.

    ``out`` receives (kinetic energy after the step, kinetic energy removed by k01 < 1, strain
    energy after the step, algorithmic dissipation ½ S εᵀE_mat ε of the step, largest
    translational inertia force |m Δv| / Δt), J per m and N per m, with the mass matrices of the
    step's start configuration.
    """
    kinetic = 0.0
    removed = 0.0
    strain = 0.0
    algo = 0.0
    unbal = 0.0
    vnew = np.empty(6)
    for u in range(ublk.shape[0]):
        b = ublk[u]
        d = dsol[u]
        ke_old = 0.0
        ke_new = 0.0
        for i in range(6):
            vnew[i] = 2.0 * d[i] / dt - k01 * bs[b, BS_V + i]
        for i in range(6):
            for j in range(6):
                ke_old += 0.5 * mw[u, 6 * i + j] * bs[b, BS_V + i] * bs[b, BS_V + j]
                ke_new += 0.5 * mw[u, 6 * i + j] * vnew[i] * vnew[j]
        removed += (1.0 - k01 * k01) * ke_old
        kinetic += ke_new
        m = bc[b, BC_MASS]
        fx = m * (vnew[0] - k01 * bs[b, BS_V]) / dt
        fy = m * (vnew[1] - k01 * bs[b, BS_V + 1]) / dt
        f = math.sqrt(fx * fx + fy * fy)
        if f > unbal:
            unbal = f
        r0 = d[2]
        ex = d[3]
        ey = d[4]
        g = d[5]
        d11 = bc[b, BC_D11]
        d12 = bc[b, BC_D12]
        d33 = bc[b, BC_D33]
        s0, _, _, _ = current_moments(bs, bc, b)
        algo += 0.5 * s0 * (d11 * (ex * ex + ey * ey) + 2.0 * d12 * ex * ey + d33 * g * g)
        if exact:
            c = math.cos(r0)
            s = math.sin(r0)
            a11 = c + ex
            a12 = -s + 0.5 * g
            a21 = s + 0.5 * g
            a22 = c + ey
        else:
            c = 1.0
            s = 0.0
            a11 = 1.0 + ex
            a12 = -r0 + 0.5 * g
            a21 = r0 + 0.5 * g
            a22 = 1.0 + ey
        f11 = bs[b, BS_F11]
        f12 = bs[b, BS_F12]
        f21 = bs[b, BS_F21]
        f22 = bs[b, BS_F22]
        bs[b, BS_F11] = a11 * f11 + a12 * f21
        bs[b, BS_F12] = a11 * f12 + a12 * f22
        bs[b, BS_F21] = a21 * f11 + a22 * f21
        bs[b, BS_F22] = a21 * f12 + a22 * f22
        bs[b, BS_X] += d[0]
        bs[b, BS_Y] += d[1]
        bs[b, BS_UX] += d[0]
        bs[b, BS_UY] += d[1]
        bs[b, BS_TH] += r0
        sxx = bs[b, BS_SXX]
        syy = bs[b, BS_SYY]
        sxy = bs[b, BS_SXY]
        exx = bs[b, BS_EXX]
        eyy = bs[b, BS_EYY]
        gxy = bs[b, BS_GXY]
        vex = vnew[3]
        vey = vnew[4]
        vg = vnew[5]
        if exact:
            sxx, syy, sxy = _rotate_sym(sxx, syy, sxy, c, s)
            exx, eyy, hxy = _rotate_sym(exx, eyy, 0.5 * gxy, c, s)
            gxy = 2.0 * hxy
            vex, vey, hv = _rotate_sym(vex, vey, 0.5 * vg, c, s)
            vg = 2.0 * hv
        bs[b, BS_SXX] = sxx + d11 * ex + d12 * ey
        bs[b, BS_SYY] = syy + d12 * ex + d11 * ey
        bs[b, BS_SXY] = sxy + d33 * g
        bs[b, BS_EXX] = exx + ex
        bs[b, BS_EYY] = eyy + ey
        bs[b, BS_GXY] = gxy + g
        for i in range(3):
            bs[b, BS_V + i] = vnew[i]
        bs[b, BS_V + 3] = vex
        bs[b, BS_V + 4] = vey
        bs[b, BS_V + 5] = vg
        strain += strain_energy(bs, bc, b)
    out[0] = kinetic
    out[1] = removed
    out[2] = strain
    out[3] = algo
    out[4] = unbal


@njit(cache=True)
def strain_energy(bs, bc, b):
    """½ S σ : E_mat⁻¹ : σ of block b (J per m)."""
    s, _, _, _ = current_moments(bs, bc, b)
    d11 = bc[b, BC_D11]
    d12 = bc[b, BC_D12]
    det = d11 * d11 - d12 * d12
    sx = bs[b, BS_SXX]
    sy = bs[b, BS_SYY]
    ex = (d11 * sx - d12 * sy) / det
    ey = (d11 * sy - d12 * sx) / det
    return 0.5 * s * (sx * ex + sy * ey + bs[b, BS_SXY] ** 2 / bc[b, BC_D33])


# ------------------------------------------------------------------ prescribed motions
def motion_positions(kind: np.ndarray, offsets: np.ndarray, tab: np.ndarray, cum: np.ndarray):
    """Antiderivative X of each motion's velocity at its row times, X = 0 at its first row.

    Velocity tables are piecewise linear, acceleration tables give piecewise-quadratic
    velocities (``cum`` = velocity at each row); both are integrated exactly.
    """
    x = np.zeros((len(tab), 2))
    for k in range(len(kind)):
        s0, s1 = offsets[k], offsets[k + 1]
        for r in range(s0, s1 - 1):
            span = tab[r + 1, 0] - tab[r, 0]
            if kind[k] == 1:
                x[r + 1] = x[r] + 0.5 * (tab[r, 1:] + tab[r + 1, 1:]) * span
            else:
                x[r + 1] = (
                    x[r]
                    + cum[r] * span
                    + 0.5 * tab[r, 1:] * span**2
                    + (tab[r + 1, 1:] - tab[r, 1:]) * span**2 / 6.0
                )
    return x


@njit(cache=True)
def motion_state(kind, tab, cum, xrow, s0, s1, t):
    """(X, Y, vx, vy) of a prescribed motion at time t: the antiderivative of the velocity
    (anchored at the first row, see :func:`motion_positions`) and the velocity.

    Same interpolation as the DEM solver: before the first row the first row holds (velocity,
    or acceleration from t = 0); after the last row the velocity holds.
    """
    t0 = tab[s0, 0]
    if kind == 1:
        if t <= t0:
            return tab[s0, 1] * (t - t0), tab[s0, 2] * (t - t0), tab[s0, 1], tab[s0, 2]
        for k in range(s0, s1 - 1):
            if t <= tab[k + 1, 0]:
                h = t - tab[k, 0]
                span = tab[k + 1, 0] - tab[k, 0]
                ax = (tab[k + 1, 1] - tab[k, 1]) / span
                ay = (tab[k + 1, 2] - tab[k, 2]) / span
                return (
                    xrow[k, 0] + tab[k, 1] * h + 0.5 * ax * h * h,
                    xrow[k, 1] + tab[k, 2] * h + 0.5 * ay * h * h,
                    tab[k, 1] + ax * h,
                    tab[k, 2] + ay * h,
                )
        h = t - tab[s1 - 1, 0]
        return (
            xrow[s1 - 1, 0] + tab[s1 - 1, 1] * h,
            xrow[s1 - 1, 1] + tab[s1 - 1, 2] * h,
            tab[s1 - 1, 1],
            tab[s1 - 1, 2],
        )
    if t <= t0:
        h = t - t0
        return (
            cum[s0, 0] * h + 0.5 * tab[s0, 1] * h * h,
            cum[s0, 1] * h + 0.5 * tab[s0, 2] * h * h,
            cum[s0, 0] + tab[s0, 1] * h,
            cum[s0, 1] + tab[s0, 2] * h,
        )
    for k in range(s0, s1 - 1):
        if t <= tab[k + 1, 0]:
            h = t - tab[k, 0]
            span = tab[k + 1, 0] - tab[k, 0]
            jx = (tab[k + 1, 1] - tab[k, 1]) / span
            jy = (tab[k + 1, 2] - tab[k, 2]) / span
            return (
                xrow[k, 0] + cum[k, 0] * h + 0.5 * tab[k, 1] * h * h + jx * h**3 / 6.0,
                xrow[k, 1] + cum[k, 1] * h + 0.5 * tab[k, 2] * h * h + jy * h**3 / 6.0,
                cum[k, 0] + tab[k, 1] * h + 0.5 * jx * h * h,
                cum[k, 1] + tab[k, 2] * h + 0.5 * jy * h * h,
            )
    h = t - tab[s1 - 1, 0]
    return (
        xrow[s1 - 1, 0] + cum[s1 - 1, 0] * h,
        xrow[s1 - 1, 1] + cum[s1 - 1, 1] * h,
        cum[s1 - 1, 0],
        cum[s1 - 1, 1],
    )


@njit(cache=True)
def driven_increments(drv_block, drv_kind, drv_off, drv_tab, drv_cum, drv_x, t, dt, dknown):
    """Known displacement over [t, t + dt] of each driven block into ``dknown`` (nb, 6); rows
    of other blocks are left as they are (zero)."""
    for k in range(drv_block.shape[0]):
        b = drv_block[k]
        x0, y0, _, _ = motion_state(
            drv_kind[k], drv_tab, drv_cum, drv_x, drv_off[k], drv_off[k + 1], t
        )
        x1, y1, _, _ = motion_state(
            drv_kind[k], drv_tab, drv_cum, drv_x, drv_off[k], drv_off[k + 1], t + dt
        )
        dknown[b, 0] = x1 - x0
        dknown[b, 1] = y1 - y0


@njit(cache=True)
def move_driven(drv_block, drv_kind, drv_off, drv_tab, drv_cum, drv_x, t1, dknown, bs):
    """Accept the step for driven blocks: translate by ``dknown``, velocity at t1."""
    for k in range(drv_block.shape[0]):
        b = drv_block[k]
        _, _, vx, vy = motion_state(
            drv_kind[k], drv_tab, drv_cum, drv_x, drv_off[k], drv_off[k + 1], t1
        )
        bs[b, BS_X] += dknown[b, 0]
        bs[b, BS_Y] += dknown[b, 1]
        bs[b, BS_UX] += dknown[b, 0]
        bs[b, BS_UY] += dknown[b, 1]
        bs[b, BS_V] = vx
        bs[b, BS_V + 1] = vy
