"""DDA block terms of one step: the blocks' part of the system and of the step's work.

Each term is the Hessian / gradient of one energy (see :mod:`rockdem.solvers.dda.blocks`):
elastic strain, accumulated stress, body force, inertia (Newmark β = ½, γ = 1), fixed points
(a penalty spring to a target point) and point loads.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from rockdem.solvers.dda.blocks import (
    BC_D11,
    BC_D12,
    BC_D33,
    BC_MASS,
    BS_SXX,
    BS_SXY,
    BS_SYY,
    BS_V,
    BS_X,
    BS_Y,
    body_to_current,
    current_moments,
    mass_matrix,
    point_displacement,
    t_row,
)


@njit(cache=True)
def block_terms(bs, bc, ublk, uidx, dt, k01, gx, gy, pts, fp_factor, young, kb, fb, mw):
    """Per-step block part of the system: elastic + inertia (+ fixed points, point loads).

    Parameters
    ----------
    ublk : (nu,) int64 ; uidx : (nb,) int64
        Block of each unknown, unknown of each block (-1 for fixed and driven blocks).
    dt, k01 : float
        Step (s) and velocity carry-over.
    gx, gy : float
        Gravity (m/s²).
    pts : tuple
        Fixed points and point loads (see :func:`rockdem.solvers.dda.step.pack_boundary`):
        fp_block (nf,) owning block, fp_body (nf, 2) body-frame point (m), fp_target (nf, 2)
        target world point (m); pl_block (nl,), pl_body (nl, 2) m, pl_force (nl, 2) world force
        (N per m thickness).
    fp_factor : float ; young : (nb,) float64
        The fixed points' penalty is fp_factor × the block's Young's modulus (Pa): N/m per m.
    kb : (nu, 36) out
        Block submatrix (row-major 6 × 6) of each unknown.
    fb : (nu, 6) out
        Block right-hand side.
    mw : (nu, 36) out
        Mass matrix of each unknown (for the velocity update and the ledger).
    """
    fp_block, fp_body, fp_target, pl_block, pl_body, pl_force = pts
    c_in = 2.0 / (dt * dt)
    c_v = 2.0 / dt
    for u in range(ublk.shape[0]):
        b = ublk[u]
        s, sxx, syy, sxy = current_moments(bs, bc, b)
        m = bc[b, BC_MASS]
        mass_matrix(m, s, sxx, syy, sxy, mw[u])
        for k in range(36):
            kb[u, k] = c_in * mw[u, k]
        kb[u, 21] += s * bc[b, BC_D11]
        kb[u, 22] += s * bc[b, BC_D12]
        kb[u, 27] += s * bc[b, BC_D12]
        kb[u, 28] += s * bc[b, BC_D11]
        kb[u, 35] += s * bc[b, BC_D33]
        for i in range(6):
            acc = 0.0
            for j in range(6):
                acc += mw[u, 6 * i + j] * bs[b, BS_V + j]
            fb[u, i] = c_v * k01 * acc
        fb[u, 0] += m * gx
        fb[u, 1] += m * gy
        fb[u, 3] -= s * bs[b, BS_SXX]
        fb[u, 4] -= s * bs[b, BS_SYY]
        fb[u, 5] -= s * bs[b, BS_SXY]
    row = np.empty(6)
    row2 = np.empty(6)
    for k in range(fp_block.shape[0]):
        b = fp_block[k]
        u = uidx[b]
        if u < 0:
            continue
        fp_penalty = fp_factor * young[b]
        X, Y = body_to_current(bs, b, fp_body[k, 0], fp_body[k, 1])
        ex = fp_target[k, 0] - (bs[b, BS_X] + X)
        ey = fp_target[k, 1] - (bs[b, BS_Y] + Y)
        t_row(X, Y, 1.0, 0.0, row)
        t_row(X, Y, 0.0, 1.0, row2)
        for i in range(6):
            for j in range(6):
                kb[u, 6 * i + j] += fp_penalty * (row[i] * row[j] + row2[i] * row2[j])
            fb[u, i] += fp_penalty * (row[i] * ex + row2[i] * ey)
    for k in range(pl_block.shape[0]):
        b = pl_block[k]
        u = uidx[b]
        if u < 0:
            continue
        X, Y = body_to_current(bs, b, pl_body[k, 0], pl_body[k, 1])
        t_row(X, Y, pl_force[k, 0], pl_force[k, 1], row)
        for i in range(6):
            fb[u, i] += row[i]


@njit(cache=True)
def point_terms_work(bs, uidx, dsol, pts, fp_factor, young):
    """(algorithmic dissipation of the fixed-point springs ½ p_f |T D|², work of the point
    loads f · T D) of a step (J per m), in the step's start configuration (call before the
    update); ``pts`` as in :func:`block_terms`."""
    fp_block, fp_body, fp_target, pl_block, pl_body, pl_force = pts
    algo = 0.0
    work = 0.0
    for k in range(fp_block.shape[0]):
        b = fp_block[k]
        u = uidx[b]
        if u < 0:
            continue
        X, Y = body_to_current(bs, b, fp_body[k, 0], fp_body[k, 1])
        du, dv = point_displacement(dsol[u], X, Y)
        algo += 0.5 * fp_factor * young[b] * (du * du + dv * dv)
    for k in range(pl_block.shape[0]):
        b = pl_block[k]
        u = uidx[b]
        if u < 0:
            continue
        X, Y = body_to_current(bs, b, pl_body[k, 0], pl_body[k, 1])
        du, dv = point_displacement(dsol[u], X, Y)
        work += pl_force[k, 0] * du + pl_force[k, 1] * dv
    return algo, work


@njit(cache=True)
def fixed_point_energy(bs, fp_block, fp_body, fp_target, fp_factor, young):
    """Energy stored in the fixed-point springs, ½ p_f Σ |x* − x|² (J per m), p_f =
    fp_factor × the block's Young's modulus."""
    e = 0.0
    for k in range(fp_block.shape[0]):
        b = fp_block[k]
        X, Y = body_to_current(bs, b, fp_body[k, 0], fp_body[k, 1])
        ex = fp_target[k, 0] - (bs[b, BS_X] + X)
        ey = fp_target[k, 1] - (bs[b, BS_Y] + Y)
        e += 0.5 * fp_factor * young[b] * (ex * ex + ey * ey)
    return e
