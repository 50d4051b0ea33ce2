"""Rigid-body rotation kernels: unit quaternions and the symplectic free-rotor drift.

Conventions (SPEC_3D): q = (w, x, y, z), unit, rotates the block's *principal* (body) frame to
the world: x_world = c + R(q) x_body. Angular momentum L and angular velocity ω are world
vectors unless named ``*_body``; the principal moments I = (I1, I2, I3) are diagonal in the
body frame, so Euler's equations I ω̇_body = M_body − ω_body × (I ω_body) hold there.

The rotation is advanced by the splitting of Dullweber, Leimkuhler & McLachlan (1997, J. Chem.
Phys. 107, 5840), the rotation part of NO_SQUISH (Miller et al. 2002): the free-rotor
Hamiltonian T = Σ π_k² / (2 I_k) of the body angular momentum π = Rᵀ L is split into three
exactly solvable rotations about the body axes, composed symmetrically

    Φ_h = R₁(h/2) R₂(h/2) R₃(h) R₂(h/2) R₁(h/2),   R_k(τ): φ = τ π_k / I_k,
          body turned by φ about axis k (q ← q ⊗ (cos φ/2, sin φ/2 e_k)),
          π turned by −φ about axis k (the world-fixed L seen from the turned body).

Each sub-step is an exact rotation, so |π| and the world angular momentum R(q) π are kept to
round-off, the map is symplectic and time-reversible (second order), and the energy error is
bounded (no drift), O((ω h)²). Torques enter as kicks of L between drifts (:mod:`.integrate`).
"""

from __future__ import annotations

import math

from numba import njit


@njit(cache=True, inline="always")
def rotate(qw, qx, qy, qz, vx, vy, vz):
    """R(q) v: a body vector to the world (q unit)."""
    # t = 2 q_v × v ; v' = v + w t + q_v × t
    tx = 2.0 * (qy * vz - qz * vy)
    ty = 2.0 * (qz * vx - qx * vz)
    tz = 2.0 * (qx * vy - qy * vx)
    return (
        vx + qw * tx + qy * tz - qz * ty,
        vy + qw * ty + qz * tx - qx * tz,
        vz + qw * tz + qx * ty - qy * tx,
    )


@njit(cache=True, inline="always")
def rotate_inv(qw, qx, qy, qz, vx, vy, vz):
    """R(q)ᵀ v: a world vector to the body frame."""
    return rotate(qw, -qx, -qy, -qz, vx, vy, vz)


@njit(cache=True, inline="always")
def world_inverse_inertia(qw, qx, qy, qz, i1, i2, i3, lx, ly, lz):
    """I_w⁻¹ L = R I⁻¹ Rᵀ L (rad/s): the angular velocity of world momentum L at orientation q,
    principal moments (i1, i2, i3) kg·m²."""
    bx, by, bz = rotate_inv(qw, qx, qy, qz, lx, ly, lz)
    return rotate(qw, qx, qy, qz, bx / i1, by / i2, bz / i3)


@njit(cache=True, inline="always")
def _axis_turn(q, pi, k, phi):
    """Sub-step R_k: body turned by ``phi`` (rad) about body axis k; q and π (4,), (3,) tuples."""
    c = math.cos(phi)
    s = math.sin(phi)
    ch = math.cos(0.5 * phi)
    sh = math.sin(0.5 * phi)
    qw, qx, qy, qz = q
    px, py, pz = pi
    if k == 0:
        # q ⊗ (ch, sh, 0, 0); π ← R_x(φ)ᵀ π
        q = (qw * ch - qx * sh, qx * ch + qw * sh, qy * ch + qz * sh, qz * ch - qy * sh)
        pi = (px, c * py + s * pz, -s * py + c * pz)
    elif k == 1:
        q = (qw * ch - qy * sh, qx * ch - qz * sh, qy * ch + qw * sh, qz * ch + qx * sh)
        pi = (c * px - s * pz, py, s * px + c * pz)
    else:
        q = (qw * ch - qz * sh, qx * ch + qy * sh, qy * ch - qx * sh, qz * ch + qw * sh)
        pi = (c * px + s * py, -s * px + c * py, pz)
    return q, pi


@njit(cache=True, inline="always")
def free_rotor_drift(qw, qx, qy, qz, lx, ly, lz, i1, i2, i3, h):
    """Free rotation over ``h`` (s) with world angular momentum L (kept): Φ_h of the module
    docstring.

    Returns
    -------
    q : 4-tuple
        The new unit orientation (renormalised).
    w_mid : 3-tuple
        World angular velocity (rad/s) at the middle of the symmetric splitting, R(q_½) π_½ / I:
        the mean angular velocity of the step to second order (the contact kinematics'
        rotation rate over the step).
    """
    q = (qw, qx, qy, qz)
    pi = rotate_inv(qw, qx, qy, qz, lx, ly, lz)
    half = 0.5 * h
    q, pi = _axis_turn(q, pi, 0, half * pi[0] / i1)
    q, pi = _axis_turn(q, pi, 1, half * pi[1] / i2)
    q, pi = _axis_turn(q, pi, 2, half * pi[2] / i3)
    w_mid = rotate(q[0], q[1], q[2], q[3], pi[0] / i1, pi[1] / i2, pi[2] / i3)
    q, pi = _axis_turn(q, pi, 2, half * pi[2] / i3)
    q, pi = _axis_turn(q, pi, 1, half * pi[1] / i2)
    q, pi = _axis_turn(q, pi, 0, half * pi[0] / i1)
    norm = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    return (q[0] / norm, q[1] / norm, q[2] / norm, q[3] / norm), w_mid
