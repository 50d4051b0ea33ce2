"""Rigid-body kernels of the 3D DEM: the free asymmetric top, the intermediate-axis flip,
free fall, a constant torque, and invariance under a rotation of the whole configuration."""

import math

import numpy as np
import pytest
from numba import njit

from rockdem.core.codes import FREE
from rockdem.solvers.dem3d import state as S
from rockdem.solvers.dem3d.integrate import integrate3
from rockdem.solvers.dem3d.rigid import rotate, rotate_inv


def _quat_mul(a, b):
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array(
        [
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        ]
    )


def _matrix(q):
    """R(q) (3, 3) by rotating the unit vectors with the kernel's helper."""
    return np.column_stack([rotate(*q, *e) for e in np.eye(3)])


class OneBody:
    """One free block stepped by integrate3 alone (no contacts): forces are set by hand."""

    def __init__(self, inertia, q0, w_body0, v0=(0.0, 0.0, 0.0), x0=(0.0, 0.0, 0.0), g=None):
        self.inertia = np.array([inertia], float)
        self.mass = np.array([2.0])
        self.pos = np.zeros((1, 7))
        self.pos[0, :3] = x0
        self.pos[0, 3:] = q0
        w_world = np.array(rotate(*q0, *w_body0))
        self.vel = np.zeros((1, 6))
        self.vel[0, :3] = v0
        self.vel[0, 3:] = w_world
        self.mom = np.array([rotate(*q0, *(self.inertia[0] * np.asarray(w_body0)))])
        self.vmid = self.vel.copy()
        self.frc = np.zeros((1, 6))
        self.sim = np.zeros(S.N_SIM)
        self.acc = np.zeros(S.N_ACC)
        self.cfg = np.zeros(S.N_CFG)
        if g is not None:
            self.cfg[S.C_GX : S.C_GZ + 1] = g
            self.cfg[S.C_HAS_GRAVITY] = 1.0
        z1 = np.zeros(1)
        self.state = S.pack_state(
            self.sim, np.zeros(S.N_ISIM, np.int64), self.acc, self.pos, self.vel, self.mom,
            self.vmid, self.frc, self.pos.copy(), self.pos[:, :3].copy(),
        )  # fmt: skip
        self.blocks = S.pack_blocks(
            self.mass, self.inertia, 1.0 / self.mass, np.array([FREE], np.int64), z1 + 1.0,
            z1 + 1.0, np.zeros(1, np.int64),
        )  # fmt: skip
        self.motion = S.pack_motion(
            np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(1, np.int64),
            np.zeros((1, 4)), np.zeros((1, 3)),
        )  # fmt: skip

    def run(self, n, dt):
        _run(n, dt, self.state, self.blocks, self.cfg, self.motion)

    def body_momentum(self):
        return np.array(rotate_inv(*self.pos[0, 3:], *self.mom[0]))

    def energy(self):
        pi = self.body_momentum()
        return 0.5 * float(np.sum(pi * pi / self.inertia[0]))

    def w_body(self):
        return self.body_momentum() / self.inertia[0]


@njit
def _run(n, dt, state, blocks, cfg, motion):
    sim = state[0]
    for _ in range(n):
        sim[S.S_DT] = dt
        integrate3(state, blocks, cfg, motion)
        sim[S.S_TIME] += dt
        sim[S.S_DT_PREV] = dt


Q0 = np.array([0.9, 0.2, -0.3, 0.25]) / np.linalg.norm([0.9, 0.2, -0.3, 0.25])


@pytest.mark.parametrize("dt", [1e-3, 2e-3])
def test_free_asymmetric_top_conserves_energy_and_momentum(dt):
    """Principal moments 1:2:3, generic spin, 1e4 steps: kinetic energy and world angular
    momentum (from the state, L = R(q) π) within 1e-6 relative; the body |π| to round-off."""
    body = OneBody((1.0, 2.0, 3.0), Q0, (0.6, 0.8, -0.5))
    e0 = body.energy()
    l0 = body.mom[0].copy()
    pi0 = np.linalg.norm(body.body_momentum())
    energies = []
    for _ in range(100):
        body.run(100, dt)
        energies.append(body.energy())
        np.testing.assert_allclose(body.mom[0], l0, rtol=0, atol=1e-14)
        assert abs(np.linalg.norm(body.body_momentum()) - pi0) < 1e-13 * pi0
    drift = max(abs(e - e0) for e in energies) / e0
    assert drift < 1e-6, drift
    # The body really tumbles (a test of a body that does not turn would pass trivially).
    assert body.sim[S.S_TIME] * np.linalg.norm(body.w_body()) > 5.0
    assert abs(np.linalg.norm(body.pos[0, 3:]) - 1.0) < 1e-14


def test_intermediate_axis_flips_and_extreme_axes_stay():
    """Spin about the intermediate axis (I2) with a 1e-3 perturbation flips ω2's sign within
    30 s (linear growth rate ω √((I2 − I1)(I3 − I2)/(I1 I3)) = 0.577/s); spin about the axes of
    the smallest and the largest moment stays within 1e-2 of its start."""
    inertia = (1.0, 2.0, 3.0)
    dt = 5e-3
    flip = OneBody(inertia, Q0, (1e-3, 1.0, 1e-3))
    w2 = []
    for _ in range(120):
        flip.run(50, dt)
        w2.append(flip.w_body()[1])
    assert min(w2) < -0.9 and w2[0] > 0.99
    for axis in (0, 2):
        w0 = np.full(3, 1e-3)
        w0[axis] = 1.0
        stay = OneBody(inertia, Q0, tuple(w0))
        for _ in range(120):
            stay.run(50, dt)
            assert abs(stay.w_body()[axis] - 1.0) < 1e-2


def test_free_fall_matches_parabola_to_round_off():
    """x(t) = x0 + v0 t + ½ g t² at every sampled step (the half-kick start of velocity
    Verlet makes the leapfrog exact for a constant force), while the block tumbles."""
    g = np.array([0.3, -0.2, -9.81])
    x0 = np.array([1.0, 2.0, 3.0])
    v0 = np.array([0.5, -1.0, 4.0])
    body = OneBody((1.0, 2.0, 3.0), Q0, (0.6, 0.8, -0.5), v0=v0, x0=x0, g=g)
    dt = 1e-3
    for k in range(1, 11):
        body.run(100, dt)
        t = k * 100 * dt
        exact = x0 + v0 * t + 0.5 * g * t * t
        np.testing.assert_allclose(body.pos[0, :3], exact, rtol=0, atol=1e-12)


def test_constant_torque_spins_up_a_spherical_body_exactly():
    """I1 = I2 = I3 = I, constant world torque M from rest: L(t) = M t, the rotation angle
    ½ |M|/I t² about M's axis, to round-off (kick–drift leapfrog with a half-kick start)."""
    body = OneBody((2.0, 2.0, 2.0), Q0, (0.0, 0.0, 0.0))
    torque = np.array([0.3, -0.4, 1.2])
    body.frc[0, 3:] = torque
    dt = 1e-3
    n = 1000
    body.run(n, dt)
    t = n * dt
    # The state holds L(t − Δt/2).
    np.testing.assert_allclose(body.mom[0], torque * (t - 0.5 * dt), rtol=1e-12)
    angle = 0.5 * np.linalg.norm(torque) / 2.0 * t * t
    axis = torque / np.linalg.norm(torque)
    turn = np.concatenate([[math.cos(angle / 2)], math.sin(angle / 2) * axis])
    expected = _quat_mul(turn, Q0)
    np.testing.assert_allclose(_matrix(body.pos[0, 3:]), _matrix(expected), atol=1e-12)


def test_rotation_invariance():
    """The configuration turned by a rotation Q (orientation Q ⊗ q0, momentum Q L0) evolves as
    the turned original: R(q') = Q R(q) and L' = Q L after 2000 steps, to 1e-12."""
    rng = np.random.default_rng(7)
    qr = rng.normal(size=4)
    qr /= np.linalg.norm(qr)
    a = OneBody((1.0, 2.0, 3.0), Q0, (0.6, 0.8, -0.5))
    b = OneBody((1.0, 2.0, 3.0), _quat_mul(qr, Q0), (0.6, 0.8, -0.5))
    torque = np.array([0.1, 0.05, -0.2])
    a.frc[0, 3:] = torque
    b.frc[0, 3:] = rotate(*qr, *torque)
    a.run(2000, 2e-3)
    b.run(2000, 2e-3)
    rq = _matrix(qr)
    np.testing.assert_allclose(_matrix(b.pos[0, 3:]), rq @ _matrix(a.pos[0, 3:]), atol=1e-12)
    np.testing.assert_allclose(b.mom[0], rq @ a.mom[0], atol=1e-12)
    np.testing.assert_allclose(b.vel[0, 3:], rq @ a.vel[0, 3:], atol=1e-12)
