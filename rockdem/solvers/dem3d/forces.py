"""Sub-contact forces of the 3D explicit step (3DEC's sub-contacts, :mod:`rockdem.core.layout3d`).

Per sub-contact c between blocks A and B (point p, unit normal n from B to A, gap, area share
A_c, all world):

1. Transport the contact basis (3DEC): t₁ ← t₁ − (t₁·n) n, renormalised (a new contact, or one
   whose t₁ became parallel to n, starts from ``contact.patch3d.initial_tangent``); t₂ = n × t₁.
   The stored shear components are kept, so the shear vector turns with the plane and keeps
   its magnitude. (A spin of the pair about n does not turn the basis.)
2. Relative velocity of A's material point against B's at p, v_r = (v_A + ω_A × r_A) −
   (v_B + ω_B × r_B) (r = p − centroid; velocities at t − Δt/2, as 2D), and the shear increment
   Δus = (v_r·t₁, v_r·t₂) Δt.
3. The law (:func:`rockdem.solvers.dem3d.traction.traction3`, every shared law with
   ``dus = (du1, du2)``): σn from kn·(−gap), τ = (τ₁, τ₂).
4. Force on A: F = A_c (σn n − τ₁ t₁ − τ₂ t₂) (the 2D sign: τ is the spring stress of the
   displacement of A relative to B, the force on A resists it); B gets −F; moments r × F about
   each centroid. Normal contact damping (fraction β of critical, ``cfg[C_NORMAL_DAMPING]``)
   adds σ_v = −c_n v_n / A_c, c_n = 2 β √(m_eff kn A_c), never making σn tensile.

Ledger sums: friction dissipation Σ A_c d (d: the law's J/m²), contact damping work
(trapezoid), the closed count, mean contact force, the largest overlap / block size.
"""

from __future__ import annotations

import math

from numba import njit

from rockdem.contact.patch3d import initial_tangent
from rockdem.core.codes import FREE
from rockdem.core.layout import CF_STATE, CH_SN, CH_SV, CH_TS, CI_BLOCK_A, CI_BLOCK_B, CI_JOINT
from rockdem.core.layout3d import (
    CG3_AREA,
    CG3_FX,
    CG3_FY,
    CG3_FZ,
    CG3_GAP,
    CG3_NX,
    CG3_NY,
    CG3_NZ,
    CG3_PX,
    CG3_PY,
    CG3_PZ,
    CH3_T1,
    CH3_TS2,
)
from rockdem.laws.dispatch import elastic_energy_density
from rockdem.solvers.dem3d.state import (
    A_FRICTION,
    A_MAX_OVL_SIZE,
    A_MEAN_FORCE,
    A_NCLOSED,
    A_OVL_SIZE_NOW,
    A_VISCOUS,
    C_LOCK,
    C_NORMAL_DAMPING,
    S_DT,
)
from rockdem.solvers.dem3d.traction import traction3


@njit(cache=True, inline="always")
def transport_basis(chist, c, nx, ny, nz):
    """t₁ of row ``c`` projected on the plane of normal n and renormalised, stored back; a
    zero t₁ (new contact) or one within 1e-6 of n starts from
    :func:`rockdem.contact.patch3d.initial_tangent`."""
    tx = chist[c, CH3_T1]
    ty = chist[c, CH3_T1 + 1]
    tz = chist[c, CH3_T1 + 2]
    d = tx * nx + ty * ny + tz * nz
    tx -= d * nx
    ty -= d * ny
    tz -= d * nz
    s = math.sqrt(tx * tx + ty * ty + tz * tz)
    if s > 1e-6:
        tx, ty, tz = tx / s, ty / s, tz / s
    else:
        tx, ty, tz = initial_tangent(nx, ny, nz)
    chist[c, CH3_T1] = tx
    chist[c, CH3_T1 + 1] = ty
    chist[c, CH3_T1 + 2] = tz
    return tx, ty, tz


@njit(cache=True, inline="always")
def _point_velocity(vel, b, rx, ry, rz):
    """v + ω × r of block b at offset r from its centroid."""
    wx, wy, wz = vel[b, 3], vel[b, 4], vel[b, 5]
    return (
        vel[b, 0] + wy * rz - wz * ry,
        vel[b, 1] + wz * rx - wx * rz,
        vel[b, 2] + wx * ry - wy * rx,
    )


@njit(cache=True, inline="always")
def _add_wrench(frc, b, sign, rx, ry, rz, fx, fy, fz):
    """frc[b] += sign · (F, r × F)."""
    frc[b, 0] += sign * fx
    frc[b, 1] += sign * fy
    frc[b, 2] += sign * fz
    frc[b, 3] += sign * (ry * fz - rz * fy)
    frc[b, 4] += sign * (rz * fx - rx * fz)
    frc[b, 5] += sign * (rx * fy - ry * fx)


@njit(cache=True, inline="always")
def _viscous_stress(mass_a, mass_b, kind_a, kind_b, beta, kn, area, sn, vn):
    """Viscous normal stress σ_v = −c_n v_n / A (Pa), c_n = 2 β √(m_eff kn A), of a compressed
    contact (0 when open), never making σn tensile (as 2D, area for length)."""
    if sn <= 0.0:
        return 0.0
    if kind_b != FREE:
        m_eff = mass_a
    elif kind_a != FREE:
        m_eff = mass_b
    else:
        m_eff = mass_a * mass_b / (mass_a + mass_b)
    sv = -2.0 * beta * math.sqrt(m_eff * kn * area) * vn / area
    return -sn if sn + sv < 0.0 else sv


@njit(cache=True)
def contact_forces3(n, contacts, state, blocks, laws, cfg):
    """Tractions of the first ``n`` sub-contacts and their resultants on the blocks.

    Parameters
    ----------
    n : int
    contacts : tuple
        (cint, cgeo, chist, cflag) in the 3D layout (:mod:`rockdem.core.layout3d`); the
        history is updated (basis transported, tractions), the force on A (N) written.
    state : tuple
        :func:`~rockdem.solvers.dem3d.state.pack_state`: x(t), v(t − Δt/2), Δt read; ``frc``
        (nb, 6) zeroed and written ([F, M] world, N and N·m), ``acc`` sums booked.
    blocks, laws : tuple
        :func:`~rockdem.solvers.dem3d.state.pack_blocks`, ``pack_laws``.
    cfg : (N_CFG,) float64
        ``C_NORMAL_DAMPING`` β (0: none); ``C_LOCK`` ≠ 0: friction locked (the settle).

    Returns
    -------
    int
        -1 when fine; the row index of a contact without a joint (NO_LAW); ``-2 - index`` when
        the law returned NaN.
    """
    cint, cgeo, chist, cflag = contacts
    sim, _isim, acc, pos, vel, _mom, _vmid, frc, _ref, _pos0 = state
    mass, _inertia, _inv_m, kind, _radius, size, _material = blocks
    _pair_joint, joint_law, params = laws
    dt = sim[S_DT]
    beta = cfg[C_NORMAL_DAMPING]
    locked = cfg[C_LOCK] != 0.0
    frc[:, :] = 0.0
    friction = 0.0
    viscous = 0.0
    max_ovl = 0.0
    sum_force = 0.0
    n_active = 0
    n_closed = 0
    for c in range(n):
        j = cint[c, CI_JOINT]
        if j < 0:
            return c
        a = cint[c, CI_BLOCK_A]
        b = cint[c, CI_BLOCK_B]
        px, py, pz = cgeo[c, CG3_PX], cgeo[c, CG3_PY], cgeo[c, CG3_PZ]
        nx, ny, nz = cgeo[c, CG3_NX], cgeo[c, CG3_NY], cgeo[c, CG3_NZ]
        area = cgeo[c, CG3_AREA]
        t1x, t1y, t1z = transport_basis(chist, c, nx, ny, nz)
        t2x, t2y, t2z = ny * t1z - nz * t1y, nz * t1x - nx * t1z, nx * t1y - ny * t1x
        rax, ray, raz = px - pos[a, 0], py - pos[a, 1], pz - pos[a, 2]
        rbx, rby, rbz = px - pos[b, 0], py - pos[b, 1], pz - pos[b, 2]
        vax, vay, vaz = _point_velocity(vel, a, rax, ray, raz)
        vbx, vby, vbz = _point_velocity(vel, b, rbx, rby, rbz)
        vrx, vry, vrz = vax - vbx, vay - vby, vaz - vbz
        du1 = (vrx * t1x + vry * t1y + vrz * t1z) * dt
        du2 = (vrx * t2x + vry * t2y + vrz * t2z) * dt
        overlap = -cgeo[c, CG3_GAP]
        d = traction3(joint_law[j], params[j], chist, cflag, c, overlap, du1, du2, dt, area, locked)
        if d != d:
            return -2 - c
        friction += d * area
        sn = chist[c, CH_SN]
        ts1 = chist[c, CH_TS]
        ts2 = chist[c, CH3_TS2]
        if cflag[c, CF_STATE] > 0:
            n_closed += 1
        if beta > 0.0:
            vn = vrx * nx + vry * ny + vrz * nz
            sv = _viscous_stress(
                mass[a], mass[b], kind[a], kind[b], beta, params[j, 0], area, sn, vn
            )
            viscous -= 0.5 * (chist[c, CH_SV] + sv) * area * vn * dt
            chist[c, CH_SV] = sv
            sn += sv
        fx = area * (sn * nx - ts1 * t1x - ts2 * t2x)
        fy = area * (sn * ny - ts1 * t1y - ts2 * t2y)
        fz = area * (sn * nz - ts1 * t1z - ts2 * t2z)
        cgeo[c, CG3_FX] = fx
        cgeo[c, CG3_FY] = fy
        cgeo[c, CG3_FZ] = fz
        _add_wrench(frc, a, 1.0, rax, ray, raz, fx, fy, fz)
        _add_wrench(frc, b, -1.0, rbx, rby, rbz, fx, fy, fz)
        if cflag[c, CF_STATE] != 0:
            sum_force += math.sqrt(fx * fx + fy * fy + fz * fz)
            n_active += 1
        if overlap > 0.0:
            r = overlap / min(size[a], size[b])
            if r > max_ovl:
                max_ovl = r
    acc[A_FRICTION] += friction
    acc[A_VISCOUS] += viscous
    acc[A_OVL_SIZE_NOW] = max_ovl
    if max_ovl > acc[A_MAX_OVL_SIZE]:
        acc[A_MAX_OVL_SIZE] = max_ovl
    acc[A_MEAN_FORCE] = sum_force / n_active if n_active > 0 else 0.0
    acc[A_NCLOSED] = n_closed
    return -1


@njit(cache=True)
def contact_elastic_energy3(n, cint, cgeo, chist, cflag, joint_law, params):
    """Energy (J) stored in the sub-contact springs: Σ over closed rows of
    A_c · ``elastic_energy_density(law, σn, |τ|)`` (:mod:`rockdem.laws.dispatch`)."""
    elastic = 0.0
    for c in range(n):
        j = cint[c, CI_JOINT]
        if cflag[c, CF_STATE] > 0 and j >= 0:
            ts = math.sqrt(chist[c, CH_TS] ** 2 + chist[c, CH3_TS2] ** 2)
            elastic += cgeo[c, CG3_AREA] * elastic_energy_density(
                joint_law[j], params[j], chist[c, CH_SN], ts
            )
    return elastic
