"""Block update of the explicit DEM step: central differences, driven blocks, the rebuild test.

    v(t + Δt/2) = v(t − Δt/2) + (F + F_d) / m · Δt̄ ,  x(t + Δt) = x(t) + v(t + Δt/2) Δt

with Δt̄ = (Δt_prev + Δt)/2 (equal to Δt except at the one shortened final step) and the local
damping F_d = −α |F| sign(v) per DOF. Driven blocks take v(t + Δt/2) from their motion table;
fixed blocks never move. The kinetic ½ m v(t−½)·v(t+½), potential, damping and boundary-work
terms of the energy ledger (J/m) are evaluated here, at time t.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from rockdem.core.codes import FIXED, FREE
from rockdem.solvers.dem.state import (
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
    C_HAS_GRAVITY,
    S_DT,
    S_DT_PREV,
    S_TIME,
)


@njit(cache=True)
def world_vertices(pos, piece_block, vertex_offsets, body, world):
    """Rigid transform of body-frame vertices: x = c + R(θ) x_body.

    pos : (n_blocks, 3) [x, y, θ]; body, world : (n_vertices, 2).
    """
    for p in range(piece_block.shape[0]):
        b = piece_block[p]
        c = math.cos(pos[b, 2])
        s = math.sin(pos[b, 2])
        for k in range(vertex_offsets[p], vertex_offsets[p + 1]):
            world[k, 0] = pos[b, 0] + c * body[k, 0] - s * body[k, 1]
            world[k, 1] = pos[b, 1] + s * body[k, 0] + c * body[k, 1]


@njit(cache=True)
def motion_velocity(kind, tab, cum, s0, s1, t):
    """Prescribed velocity (vx, vy) at time t from rows tab[s0:s1] = [t, ax|vx, ay|vy].

    Acceleration tables (kind 0) are integrated exactly (piecewise-linear acceleration);
    ``cum[k]`` is the velocity at row k's time. Velocity tables (kind 1) are interpolated.
    Before the first row the first value holds; after the last, acceleration is zero.
    """
    if kind == 1:
        if t <= tab[s0, 0]:
            return tab[s0, 1], tab[s0, 2]
        for k in range(s0, s1 - 1):
            if t <= tab[k + 1, 0]:
                w = (t - tab[k, 0]) / (tab[k + 1, 0] - tab[k, 0])
                return (
                    tab[k, 1] + w * (tab[k + 1, 1] - tab[k, 1]),
                    tab[k, 2] + w * (tab[k + 1, 2] - tab[k, 2]),
                )
        return tab[s1 - 1, 1], tab[s1 - 1, 2]
    if t <= tab[s0, 0]:
        # cum[s0] is the velocity at the first row's time; integrate back with a0.
        dt0 = t - tab[s0, 0]
        return cum[s0, 0] + tab[s0, 1] * dt0, cum[s0, 1] + tab[s0, 2] * dt0
    for k in range(s0, s1 - 1):
        if t <= tab[k + 1, 0]:
            h = t - tab[k, 0]
            span = tab[k + 1, 0] - tab[k, 0]
            vx = cum[k, 0] + tab[k, 1] * h + 0.5 * (tab[k + 1, 1] - tab[k, 1]) / span * h * h
            vy = cum[k, 1] + tab[k, 2] * h + 0.5 * (tab[k + 1, 2] - tab[k, 2]) / span * h * h
            return vx, vy
    return cum[s1 - 1, 0], cum[s1 - 1, 1]


@njit(cache=True)
def integrate(state, blocks, cfg, motion):
    """Central-difference update of all blocks; energy ledger at time t.

    Parameters
    ----------
    state : tuple
        :func:`~rockdem.solvers.dem.state.pack_state`: x(t), v(t − Δt/2) and ``frc`` (the
        step's forces, without gravity) in; x(t + Δt), v(t + Δt/2), ``vmid`` and the ledger
        terms of ``acc`` out. Time t, Δt and Δt_prev (s) are read from ``sim``.
    blocks : tuple
        :func:`~rockdem.solvers.dem.state.pack_blocks` (masses, inverse masses, kinds).
    cfg : (N_CFG,) settings
        Gravity (m/s²) and the local damping factor α.
    motion : tuple
        :func:`~rockdem.solvers.dem.state.pack_motion` (driven blocks).

    Returns -1, or the index of a block whose force or velocity is not finite.
    """
    sim, _isim, acc, pos, vel, vmid, frc, _ref, pos0, _world, _chat = state
    mass3, inv_m, kind = blocks[0], blocks[1], blocks[2]
    drv_block, drv_kind, drv_off, drv_tab, drv_cum = motion
    time = sim[S_TIME]
    dt = sim[S_DT]
    dt_prev = sim[S_DT_PREV]
    dt_bar = 0.5 * (dt + dt_prev)
    alpha = cfg[C_DAMPING]
    has_g = cfg[C_HAS_GRAVITY] != 0.0
    gx = cfg[C_GX]
    gy = cfg[C_GY]
    kinetic = 0.0
    potential = 0.0
    damping = 0.0
    max_unbal = 0.0
    for b in range(pos.shape[0]):
        if kind[b] != FREE:
            continue
        fx = frc[b, 0]
        fy = frc[b, 1]
        if has_g:
            fx += mass3[b, 0] * gx
            fy += mass3[b, 0] * gy
            potential -= mass3[b, 0] * (
                gx * (pos[b, 0] - pos0[b, 0]) + gy * (pos[b, 1] - pos0[b, 1])
            )
        m = frc[b, 2]
        u = math.sqrt(fx * fx + fy * fy)
        if not (u < 1e300 and abs(m) < 1e300):
            return b
        if u > max_unbal:
            max_unbal = u
        for d in range(3):
            f = fx if d == 0 else (fy if d == 1 else m)
            v = vel[b, d]
            fd = 0.0
            if alpha > 0.0 and v != 0.0:
                fd = -alpha * abs(f) if v > 0.0 else alpha * abs(f)
            v_new = v + (f + fd) * inv_m[b, d] * dt_bar
            v_bar = 0.5 * (v + v_new)
            damping -= fd * v_bar * dt_bar
            kinetic += 0.5 * mass3[b, d] * v * v_new
            vel[b, d] = v_new
            vmid[b, d] = v_bar
            pos[b, d] += v_new * dt
    boundary = 0.0
    for k in range(drv_block.shape[0]):
        b = drv_block[k]
        vx, vy = motion_velocity(
            drv_kind[k], drv_tab, drv_cum, drv_off[k], drv_off[k + 1], time + 0.5 * dt
        )
        bx = 0.5 * (vel[b, 0] + vx)
        by = 0.5 * (vel[b, 1] + vy)
        # Work done by the driven block on the rest: minus the contact force on it times its
        # velocity.
        boundary -= (frc[b, 0] * bx + frc[b, 1] * by) * dt_bar
        vmid[b, 0] = bx
        vmid[b, 1] = by
        vel[b, 0] = vx
        vel[b, 1] = vy
        pos[b, 0] += vx * dt
        pos[b, 1] += vy * dt
    acc[A_KINETIC] = kinetic
    acc[A_POTENTIAL] = potential
    acc[A_DAMPING] += damping
    acc[A_BOUNDARY] += boundary
    acc[A_MAX_UNBAL] = max_unbal
    acc[A_RATIO] = max_unbal / acc[A_MEAN_FORCE] if acc[A_MEAN_FORCE] > 0.0 else np.inf
    return -1


@njit(cache=True)
def needs_rebuild(pos, ref_pos, radius, kind, half_margin):
    """True when a block moved more than half the margin since the last pair rebuild."""
    for b in range(pos.shape[0]):
        if kind[b] == FIXED:
            continue
        dx = pos[b, 0] - ref_pos[b, 0]
        dy = pos[b, 1] - ref_pos[b, 1]
        if math.sqrt(dx * dx + dy * dy) + abs(pos[b, 2] - ref_pos[b, 2]) * radius[b] > half_margin:
            return True
    return False
