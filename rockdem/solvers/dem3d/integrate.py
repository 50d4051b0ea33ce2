"""Block update of the 3D explicit step: a kick–drift leapfrog for translation and rotation.

Translation (central differences, as 2D):

    v(t + Δt/2) = v(t − Δt/2) + (F + m g + F_d) / m · Δt̄ ,   x(t + Δt) = x(t) + v(t + Δt/2) Δt

Rotation (the Dullweber–Leimkuhler–McLachlan splitting, :mod:`.rigid`): a kick of the world
angular momentum, then the free-rotor drift, which solves Euler's equations in the principal
frame, I ω̇ = −ω × (I ω), by exact sub-rotations:

    L(t + Δt/2) = L(t − Δt/2) + (M + M_d) Δt̄ ,   q(t + Δt) = Φ_Δt(q(t), L(t + Δt/2))

Δt̄ = (Δt_prev + Δt)/2; Δt_prev = 0 at the start of a run, so the first kick is a half kick from
the velocities at t = 0 (velocity Verlet: a constant force then gives x(t) = x0 + v0 t + ½ a t²
exactly). Local damping per DOF, the 2D rule on all six DOF (world components):
F_d,i = −α |F_i| sign(v_i), M_d,i = −α |M_i| sign(ω_i) with v, ω at t − Δt/2.

Energy ledger terms at time t (J): kinetic ½ m v(t−½)·v(t+½) + ½ L(t−½)·I_w(t)⁻¹ L(t+½)
(I_w⁻¹ = R I⁻¹ Rᵀ at q(t): the leapfrog's bilinear kinetic energy), potential −m g·(x − x0),
damping work −F_d·v̄ Δt̄ − M_d·ω̄ Δt̄ (ω̄ = I_w(t)⁻¹ ½ (L(t−½) + L(t+½))), boundary work of the
driven blocks.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from rockdem.core.codes import FREE
from rockdem.solvers.dem3d.rigid import free_rotor_drift, world_inverse_inertia
from rockdem.solvers.dem3d.state import (
    A_BOUNDARY,
    A_DAMPING,
    A_KINETIC,
    A_MAX_UNBAL,
    A_MEAN_FORCE,
    A_POTENTIAL,
    A_RATIO,
    C_DAMPING,
    C_GX,
    C_GY,
    C_GZ,
    C_HAS_GRAVITY,
    S_DT,
    S_DT_PREV,
    S_TIME,
)


@njit(cache=True)
def motion_velocity3(kind, tab, cum, s0, s1, t):
    """Prescribed velocity (vx, vy, vz) (m/s) at time t from rows tab[s0:s1] = [t, a|v (3)].

    As 2D's ``motion_velocity``: acceleration tables (kind 0) integrated exactly (piecewise
    linear acceleration, ``cum[k]`` the velocity at row k), velocity tables (kind 1)
    interpolated; the first value holds before the first row, zero acceleration after the last.
    """
    if kind == 1:
        if t <= tab[s0, 0]:
            return tab[s0, 1], tab[s0, 2], tab[s0, 3]
        for k in range(s0, s1 - 1):
            if t <= tab[k + 1, 0]:
                w = (t - tab[k, 0]) / (tab[k + 1, 0] - tab[k, 0])
                return (
                    tab[k, 1] + w * (tab[k + 1, 1] - tab[k, 1]),
                    tab[k, 2] + w * (tab[k + 1, 2] - tab[k, 2]),
                    tab[k, 3] + w * (tab[k + 1, 3] - tab[k, 3]),
                )
        return tab[s1 - 1, 1], tab[s1 - 1, 2], tab[s1 - 1, 3]
    if t <= tab[s0, 0]:
        dt0 = t - tab[s0, 0]
        return (
            cum[s0, 0] + tab[s0, 1] * dt0,
            cum[s0, 1] + tab[s0, 2] * dt0,
            cum[s0, 2] + tab[s0, 3] * dt0,
        )
    for k in range(s0, s1 - 1):
        if t <= tab[k + 1, 0]:
            h = t - tab[k, 0]
            span = tab[k + 1, 0] - tab[k, 0]
            f = 0.5 * h * h / span
            return (
                cum[k, 0] + tab[k, 1] * h + (tab[k + 1, 1] - tab[k, 1]) * f,
                cum[k, 1] + tab[k, 2] * h + (tab[k + 1, 2] - tab[k, 2]) * f,
                cum[k, 2] + tab[k, 3] * h + (tab[k + 1, 3] - tab[k, 3]) * f,
            )
    return cum[s1 - 1, 0], cum[s1 - 1, 1], cum[s1 - 1, 2]


@njit(cache=True, inline="always")
def _damped(f, v, alpha):
    """Local damping force −α |f| sign(v) of one DOF (0 at v = 0)."""
    if alpha > 0.0 and v != 0.0:
        return -alpha * abs(f) if v > 0.0 else alpha * abs(f)
    return 0.0


@njit(cache=True)
def _rotate_block(b, pos, vel, mom, vmid, frc, inertia, alpha, dt, dt_bar):
    """Rotation of free block b: damped kick of L, free-rotor drift of q; returns the
    rotational kinetic energy at t and the damping work (J) of the step."""
    qw, qx, qy, qz = pos[b, 3], pos[b, 4], pos[b, 5], pos[b, 6]
    i1, i2, i3 = inertia[b, 0], inertia[b, 1], inertia[b, 2]
    l0 = (mom[b, 0], mom[b, 1], mom[b, 2])
    md = (
        _damped(frc[b, 3], vel[b, 3], alpha),
        _damped(frc[b, 4], vel[b, 4], alpha),
        _damped(frc[b, 5], vel[b, 5], alpha),
    )
    lx = l0[0] + (frc[b, 3] + md[0]) * dt_bar
    ly = l0[1] + (frc[b, 4] + md[1]) * dt_bar
    lz = l0[2] + (frc[b, 5] + md[2]) * dt_bar
    wx, wy, wz = world_inverse_inertia(qw, qx, qy, qz, i1, i2, i3, lx, ly, lz)
    kinetic = 0.5 * (l0[0] * wx + l0[1] * wy + l0[2] * wz)
    w0x, w0y, w0z = world_inverse_inertia(qw, qx, qy, qz, i1, i2, i3, l0[0], l0[1], l0[2])
    wbx = 0.5 * (wx + w0x)
    wby = 0.5 * (wy + w0y)
    wbz = 0.5 * (wz + w0z)
    damping = -(md[0] * wbx + md[1] * wby + md[2] * wbz) * dt_bar
    q, w_mid = free_rotor_drift(qw, qx, qy, qz, lx, ly, lz, i1, i2, i3, dt)
    mom[b, 0] = lx
    mom[b, 1] = ly
    mom[b, 2] = lz
    vmid[b, 3] = wbx
    vmid[b, 4] = wby
    vmid[b, 5] = wbz
    for d in range(3):
        vel[b, 3 + d] = w_mid[d]
    for d in range(4):
        pos[b, 3 + d] = q[d]
    return kinetic, damping


@njit(cache=True)
def integrate3(state, blocks, cfg, motion):
    """Leapfrog update of all blocks (module docstring); ledger terms at time t into ``acc``.

    Parameters
    ----------
    state : tuple
        :func:`~rockdem.solvers.dem3d.state.pack_state`: x(t), v(t − Δt/2), L(t − Δt/2) and the
        step's contact forces ``frc`` (N, N·m, without gravity) in; x(t + Δt), v(t + Δt/2),
        L(t + Δt/2), ``vmid`` and the ledger terms out.
    blocks : tuple
        :func:`~rockdem.solvers.dem3d.state.pack_blocks`.
    cfg : (N_CFG,) float64
        Gravity (m/s²), local damping α.
    motion : tuple
        :func:`~rockdem.solvers.dem3d.state.pack_motion`.

    Returns -1, or the index of a block whose force or velocity is not finite.
    """
    sim, _isim, acc, pos, vel, mom, vmid, frc, _ref, pos0 = state
    mass, inertia, inv_m, kind = blocks[0], blocks[1], blocks[2], blocks[3]
    drv_block, drv_kind, drv_off, drv_tab, drv_cum = motion
    dt = sim[S_DT]
    dt_bar = 0.5 * (dt + sim[S_DT_PREV])
    alpha = cfg[C_DAMPING]
    has_g = cfg[C_HAS_GRAVITY] != 0.0
    g = (cfg[C_GX], cfg[C_GY], cfg[C_GZ])
    kinetic = 0.0
    potential = 0.0
    damping = 0.0
    max_unbal = 0.0
    for b in range(pos.shape[0]):
        if kind[b] != FREE:
            continue
        fx, fy, fz = frc[b, 0], frc[b, 1], frc[b, 2]
        if has_g:
            fx += mass[b] * g[0]
            fy += mass[b] * g[1]
            fz += mass[b] * g[2]
            potential -= mass[b] * (
                g[0] * (pos[b, 0] - pos0[b, 0])
                + g[1] * (pos[b, 1] - pos0[b, 1])
                + g[2] * (pos[b, 2] - pos0[b, 2])
            )
        u = math.sqrt(fx * fx + fy * fy + fz * fz)
        m2 = frc[b, 3] ** 2 + frc[b, 4] ** 2 + frc[b, 5] ** 2
        if not (u < 1e300 and m2 < 1e300):
            return b
        if u > max_unbal:
            max_unbal = u
        for d in range(3):
            f = fx if d == 0 else (fy if d == 1 else fz)
            v = vel[b, d]
            fd = _damped(f, v, alpha)
            v_new = v + (f + fd) * inv_m[b] * dt_bar
            v_bar = 0.5 * (v + v_new)
            damping -= fd * v_bar * dt_bar
            kinetic += 0.5 * mass[b] * v * v_new
            vel[b, d] = v_new
            vmid[b, d] = v_bar
            pos[b, d] += v_new * dt
        k_rot, d_rot = _rotate_block(b, pos, vel, mom, vmid, frc, inertia, alpha, dt, dt_bar)
        kinetic += k_rot
        damping += d_rot
        if not (abs(vel[b, 3]) + abs(vel[b, 4]) + abs(vel[b, 5]) < 1e300):
            return b
    boundary = 0.0
    for k in range(drv_block.shape[0]):
        b = drv_block[k]
        vd = motion_velocity3(
            drv_kind[k], drv_tab, drv_cum, drv_off[k], drv_off[k + 1], sim[S_TIME] + 0.5 * dt
        )
        for d in range(3):
            v_bar = 0.5 * (vel[b, d] + vd[d])
            # Work done by the driven block on the rest: minus the contact force on it times
            # its velocity.
            boundary -= frc[b, d] * v_bar * dt_bar
            vmid[b, d] = v_bar
            vel[b, d] = vd[d]
            pos[b, d] += vd[d] * dt
    acc[A_KINETIC] = kinetic
    acc[A_POTENTIAL] = potential
    acc[A_DAMPING] += damping
    acc[A_BOUNDARY] += boundary
    acc[A_MAX_UNBAL] = max_unbal
    acc[A_RATIO] = max_unbal / acc[A_MEAN_FORCE] if acc[A_MEAN_FORCE] > 0.0 else np.inf
    return -1
