"""Sub-contact force kernel of the 3D DEM on hand-made contact rows: Newton's third law,
friction dissipation of a sliding contact, the transported shear basis, the friction sign."""

import math

import numpy as np
from helpers3d import FIXED, FREE, Bodies, Rows, coulomb_params

from rockdem.contact.patch3d import initial_tangent
from rockdem.core.layout import CF_STATE, CH_SN, CH_TS, CH_US
from rockdem.core.layout3d import CG3_FX, CG3_NX, CH3_T1, CH3_TS2, CH3_US2
from rockdem.laws.coulomb import STATE_SLIP, STATE_STICK
from rockdem.solvers.dem3d import state as S
from rockdem.solvers.dem3d.forces import contact_forces3


def _laws(params):
    return (np.zeros((1, 1), np.int64), np.zeros(len(params), np.int64), params)


def test_newton_third_law_force_and_moment():
    """Three free blocks, twelve random sub-contacts with random velocities: Σ F = 0 and
    Σ (c × F + M) = 0 about the origin, to 1e-12 of the largest force (moment) scale."""
    rng = np.random.default_rng(3)
    bodies = Bodies(rng.normal(size=(3, 3)) * 2.0)
    bodies.vel[:] = rng.normal(size=(3, 6)) * 0.03
    rows = Rows(12)
    for c in range(12):
        a, b = rng.choice(3, 2, replace=False)
        rows.set(c, a, b, rng.normal(size=3), rng.normal(size=3), -1e-4 * rng.random(), 0.3)
    params = coulomb_params(kn=1e9, ks=4e8, friction=25.0)
    for _ in range(3):  # some rows slide, some stick: both paths
        assert contact_forces3(12, rows.arrays(), bodies.state, bodies.blocks, _laws(params),
                               bodies.cfg) == -1  # fmt: skip
    f = bodies.frc
    total = f[:, :3].sum(0)
    moment = (np.cross(bodies.pos[:, :3], f[:, :3]) + f[:, 3:]).sum(0)
    scale = np.abs(f[:, :3]).max()
    assert np.abs(total).max() < 1e-12 * scale
    assert np.abs(moment).max() < 1e-12 * scale * np.abs(bodies.pos[:, :3]).max()
    states = set(rows.cflag[:, CF_STATE])
    assert STATE_SLIP in states and STATE_STICK in states


def _sliding_pair(v, area=0.5, overlap=1e-4, friction=30.0, normal=(0.0, 0.0, 1.0)):
    """Block 0 (free) on block 1 (fixed) with one sub-contact at the centroid of 0's base."""
    n = np.asarray(normal, float) / np.linalg.norm(normal)
    bodies = Bodies([n * 0.5, -n * 0.5], kinds=[FREE, FIXED])
    bodies.vel[0, :3] = v
    rows = Rows(1)
    rows.set(0, 0, 1, (0.0, 0.0, 0.0), n, -overlap, area)
    return bodies, rows, coulomb_params(kn=1e9, ks=1e8, friction=friction)


def test_sliding_contact_dissipates_mu_n_du():
    """Steady sliding at v (in the plane, oblique to both tangents): each step dissipates
    μ N |Δu| = tan φ · kn un A · |v| Δt (rel. 1e-12), and the friction force on the moving block
    points against v with magnitude μ N."""
    v = np.array([0.3, -0.4, 0.0])
    bodies, rows, params = _sliding_pair(v)
    dt = bodies.sim[S.S_DT]
    laws = _laws(params)
    n_force = 1e9 * 1e-4 * 0.5
    mu = math.tan(math.radians(30.0))
    for _ in range(20):  # ks Δu = 5e3 Pa per step: slip after a few steps
        contact_forces3(1, rows.arrays(), bodies.state, bodies.blocks, laws, bodies.cfg)
    assert rows.cflag[0, CF_STATE] == STATE_SLIP
    before = bodies.acc[S.A_FRICTION]
    steps = 10
    for _ in range(steps):
        contact_forces3(1, rows.arrays(), bodies.state, bodies.blocks, laws, bodies.cfg)
    dissipated = bodies.acc[S.A_FRICTION] - before
    expected = mu * n_force * np.linalg.norm(v) * dt * steps
    assert abs(dissipated - expected) < 1e-12 * expected
    force = rows.cgeo[0, CG3_FX : CG3_FX + 3]
    shear = force[:2]
    np.testing.assert_allclose(shear, -mu * n_force * v[:2] / np.linalg.norm(v), rtol=1e-12)
    assert abs(force[2] - n_force) < 1e-9 * n_force
    # The shear displacement accumulated is the sliding distance.
    us = math.hypot(rows.chist[0, CH_US], rows.chist[0, CH3_US2])
    assert abs(us - np.linalg.norm(v) * dt * 30) < 1e-12


def test_basis_transport_keeps_shear_magnitude():
    """A stuck contact with a shear traction τ; the normal turns by 20° about a random axis in
    the plane with no relative motion: |τ| is unchanged (1e-12), the new t₁ is a unit vector in
    the new plane, and the shear force stays in the plane (normal force = A σn)."""
    bodies, rows, params = _sliding_pair(np.zeros(3), friction=45.0)
    laws = _laws(params)
    rows.chist[0, CH3_T1 : CH3_T1 + 3] = initial_tangent(0.0, 0.0, 1.0)
    rows.chist[0, CH_TS] = 3e4
    rows.chist[0, CH3_TS2] = -2e4
    tau0 = math.hypot(3e4, -2e4)
    contact_forces3(1, rows.arrays(), bodies.state, bodies.blocks, laws, bodies.cfg)
    assert rows.cflag[0, CF_STATE] == STATE_STICK
    axis = np.array([0.6, 0.8, 0.0])
    ang = math.radians(20.0)
    n_new = np.array([0, 0, 1.0]) * math.cos(ang) + np.cross(axis, [0, 0, 1.0]) * math.sin(ang)
    rows.cgeo[0, CG3_NX : CG3_NX + 3] = n_new
    contact_forces3(1, rows.arrays(), bodies.state, bodies.blocks, laws, bodies.cfg)
    tau = math.hypot(rows.chist[0, CH_TS], rows.chist[0, CH3_TS2])
    assert abs(tau - tau0) < 1e-12 * tau0
    t1 = rows.chist[0, CH3_T1 : CH3_T1 + 3]
    assert abs(np.linalg.norm(t1) - 1.0) < 1e-14 and abs(t1 @ n_new) < 1e-14
    force = rows.cgeo[0, CG3_FX : CG3_FX + 3]
    sigma = rows.chist[0, CH_SN]
    assert abs(force @ n_new - 0.5 * sigma) < 1e-9 * 0.5 * sigma
    shear = force - (force @ n_new) * n_new
    assert abs(np.linalg.norm(shear) - 0.5 * tau0) < 1e-9 * tau0


def test_locked_friction_stays_elastic():
    """The settle's friction lock: a contact driven past its strength stays stick with
    τ = ks us (elastic), keeps its intact flag and dissipates nothing."""
    v = np.array([0.3, -0.4, 0.0])
    bodies, rows, params = _sliding_pair(v)
    bodies.cfg[S.C_LOCK] = 1.0
    laws = _laws(params)
    for _ in range(30):
        contact_forces3(1, rows.arrays(), bodies.state, bodies.blocks, laws, bodies.cfg)
    assert rows.cflag[0, CF_STATE] == STATE_STICK and rows.cflag[0, 1] == 0
    assert bodies.acc[S.A_FRICTION] == 0.0
    us = np.array([rows.chist[0, CH_US], rows.chist[0, CH3_US2]])
    tau = np.array([rows.chist[0, CH_TS], rows.chist[0, CH3_TS2]])
    np.testing.assert_allclose(tau, 1e8 * us, rtol=1e-12)
    assert np.linalg.norm(tau) > math.tan(math.radians(30.0)) * rows.chist[0, CH_SN]
