"""Dem3dSolver runs on small models: free fall onto a slab, a cube at rest (static overlap),
the energy ledger, bit-exact checkpoint/restore, refusals, registration."""

import math

import numpy as np
import pytest
from model3d import box, model3d, rotation

import rockdem
from rockdem.core import codes
from rockdem.core.errors import SceneError
from rockdem.solvers import solver_class
from rockdem.solvers.dem3d.driver import Dem3dSolver

G = 9.81


def _slab_and_cube(gap=0.0, **kw):
    return [
        box("slab", (-2, -2, -1), (2, 2, 0), fixed=True),
        box("cube", (-0.5, -0.5, gap), (0.5, 0.5, 1 + gap), **kw),
    ]


def test_registered_as_the_3d_dem():
    assert solver_class("dem", 3) is Dem3dSolver


def test_free_fall_then_impact_energy_ledger():
    """A cube 0.05 m above a slab, spinning about z: its centroid follows z0 − ½ g t² to
    round-off until the first contact; it bounces (no damping), its spinning corners slide
    (friction dissipation > 0), and the energy ledger closes over the impact: |residual| <
    1e-3 of the energy released by the fall, m g h (measured 4.2e-4, 2.8e-4 at Δt/2: the
    contact onset within a step)."""
    m = model3d(_slab_and_cube(0.05, omega=(0.0, 0.0, 0.4)), duration=0.3)
    s = Dem3dSolver(m)
    z0 = s.pos[1, 2]
    t_hit = math.sqrt(2 * 0.05 / G)
    t = 0.8 * t_hit
    assert s.advance(t) == codes.OK
    assert s.isim[1] == 0  # no contact yet
    assert abs(s.pos[1, 2] - (z0 - 0.5 * G * t * t)) < 1e-12
    assert s.advance(0.16) == codes.OK
    e = s.energy()
    assert s.pos[1, 2] > 0.53 and s.vmid[1, 2] > 0  # on its way up again
    assert e["friction_dissipated"] > 0
    assert abs(e["residual"]) < 1e-3 * 2500 * G * 0.05, e


def test_cube_at_rest_has_the_static_overlap():
    """A cube on a slab, locally damped to rest: the overlap of its base is ρ g V/(kn A) (the
    four corner sub-contacts share the 1 m² face), to 1e-3 relative; no rotation, no drift."""
    m = model3d(_slab_and_cube(), duration=0.5, damping={"factor": 0.8})
    s = Dem3dSolver(m)
    assert s.advance(0.5) == codes.OK
    overlap = 0.5 - s.pos[1, 2]  # centroid started at z = 0.5
    expected = 2500 * G * 1.0 / (1e9 * 1.0)
    assert abs(overlap - expected) < 1e-3 * expected
    c = s.contacts()
    assert len(c["area"]) == 4 and abs(c["area"].sum() - 1.0) < 1e-12
    np.testing.assert_allclose(s.pos[1, :2], 0.0, atol=1e-12)
    np.testing.assert_allclose(s.pos[1, 3:], [1, 0, 0, 0], atol=1e-12)
    assert abs(c["force"][:, 2].sum() - 2500 * G) < 1e-3 * 2500 * G


def test_checkpoint_restore_is_bit_exact():
    """A tumbling cube bouncing and sliding on a slab: checkpoint mid-run, restore into a fresh
    solver, continue (through Verlet pair rebuilds); every state array equals the uninterrupted
    run's bit for bit."""
    blocks = _slab_and_cube(0.02, omega=(0.7, -0.3, 0.5), velocity=(3.0, 1.0, 0.0))
    m = model3d(blocks, duration=0.2)
    a = Dem3dSolver(m)
    assert a.advance(0.1) == codes.OK
    ck = a.checkpoint_state()
    assert a.advance(0.2) == codes.OK
    b = Dem3dSolver(model3d(blocks, duration=0.2))
    b.restore_state(ck)
    assert b.advance(0.2) == codes.OK
    assert a.steps == b.steps and int(a.isim[5]) > 0  # it touched the slab
    assert int(a.isim[4]) > int(ck["isim"][4]) > 0  # pair rebuilds before and after the pause
    for name in ("pos", "vel", "mom", "vmid", "acc"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    nc = int(a.isim[1])
    assert np.array_equal(a.buf.chist[:nc], b.buf.chist[:nc])
    cols = a.state_columns()
    assert list(cols)[:7] == ["x", "y", "z", "qw", "qx", "qy", "qz"] and len(cols) == 13


def test_pause_does_not_change_the_result():
    blocks = _slab_and_cube(0.01, omega=(0.2, 0.1, 0.0))
    a = Dem3dSolver(model3d(blocks, duration=0.1))
    b = Dem3dSolver(model3d(blocks, duration=0.1))
    assert a.advance(0.1) == codes.OK
    assert b.advance(0.1, pause_step=37) == codes.PAUSED and b.steps == 37
    assert b.advance(0.1) == codes.OK
    assert np.array_equal(a.pos, b.pos)


def test_refusals():
    with pytest.raises(SceneError, match="dt"):
        Dem3dSolver(model3d(_slab_and_cube(0.1), dt=1.0))
    with pytest.raises(SceneError, match="overlap"):
        Dem3dSolver(model3d(_slab_and_cube(-0.01)))


def test_shared_laws_run_in_3d():
    """The shared laws take the 3D shear vector (laws/shear.py): a bilinear Coulomb joint with
    one line (no transition) is the Coulomb joint — a cube spinning and sliding on the slab
    follows the same path to 1e-12 m."""
    blocks = _slab_and_cube(0.0, omega=(0.0, 0.0, 2.0), velocity=(1.0, 0.5, 0.0))
    bl = rockdem.Joint(
        name="bl", law="bilinear-coulomb", params=dict(kn=1e9, ks=1e9, friction=30.0)
    )
    runs = []
    for joints in (None, [bl]):
        s = Dem3dSolver(model3d(blocks, joints=joints, duration=0.2))
        assert s.advance(0.2) == codes.OK
        runs.append(s)
    a, b = runs
    assert np.abs(a.pos - b.pos).max() < 1e-12
    assert np.linalg.norm(a.pos[1, :2]) > 0.05 and a.energy()["friction_dissipated"] > 0


def test_oblique_impact_conserves_momentum():
    """Two tumbling cubes collide off-centre without gravity (no damping, φ = 30°, sliding
    contacts): total linear momentum Σ m v and angular momentum about the origin
    Σ c × m v + L (the leapfrog's discrete invariant, c(t) with v, L at t − Δt/2) are kept to
    1e-12 of their scale through the impact."""
    turn = rotation((1.0, 2.0, 0.5), 35.0)
    blocks = [
        box("a", (-0.5, -0.5, -0.5), (0.5, 0.5, 0.5), velocity=(1.0, 0.1, 0.0),
            omega=(0.5, 1.0, -2.0)),
        box("b", (0.7, 0.1, -0.4), (1.7, 1.1, 0.6), rot=turn, about=(1.2, 0.6, 0.1),
            velocity=(-1.0, 0.0, 0.2), omega=(-1.0, 0.3, 0.8)),
    ]  # fmt: skip
    s = Dem3dSolver(model3d(blocks, gravity=None, duration=0.4))
    mass = s.model.blocks.mass

    def momenta():
        p = (mass[:, None] * s.vel[:, :3]).sum(0)
        j = (np.cross(s.pos[:, :3], mass[:, None] * s.vel[:, :3]) + s.mom).sum(0)
        return p, j

    p0, j0 = momenta()
    touched = 0
    for t in np.linspace(0.02, 0.4, 20):
        assert s.advance(t) == codes.OK
        touched += int(s.isim[1])
        p, j = momenta()
        scale = float(np.abs(mass[:, None] * s.vel[:, :3]).max())
        assert np.abs(p - p0).max() < 1e-12 * scale
        assert np.abs(j - j0).max() < 1e-12 * (scale * 2.0 + np.abs(s.mom).max())
    assert touched > 0  # they did collide
    v_rel = s.vel[0, :3] - s.vel[1, :3]
    assert v_rel[0] < 0  # and rebounded


def test_settle_holds_blocks_in_flight_and_releases():
    """Equilibrium start with a cube resting on the slab and another in the air: the resting
    one is settled (its base carries its weight, at rest), the flying one is held, and after the
    release the clock and the ledger start at zero and the flying cube falls from rest as
    z0 − ½ g t² to round-off."""
    blocks = _slab_and_cube() + [box("high", (1.0, 1.0, 2.0), (1.5, 1.5, 2.5))]
    s = Dem3dSolver(model3d(blocks, duration=0.2))
    z_high = s.pos[2, 2]
    info = s.prepare_start()
    assert info["start"] == "equilibrium" and info["converged"]
    assert info["settled_blocks"] == 1 and info["held_blocks"] == 1
    assert s.time == 0.0 and s.steps == 0 and s.pos[2, 2] == z_high
    c = s.contacts()
    assert abs(c["force"][:, 2].sum() - 2500 * G) < 1e-4 * 2500 * G
    assert s.advance(0.2) == codes.OK
    assert abs(s.pos[2, 2] - (z_high - 0.5 * G * 0.2**2)) < 1e-12
    assert np.linalg.norm(s.pos[1, :3] - s.pos0[1]) < 1e-8  # the settled cube stays
    assert abs(s.energy()["relative_residual"]) < 1e-6


def test_driven_plate_drags_a_cube():
    """A plate driven at 1 m/s along x under a flat block at rest (1 × 1 × 0.25 m, φ = 30°,
    equilibrium start): the block accelerates at g tan φ until it moves with the plate
    (t* = 0.1767 s); the plate's boundary work equals the block's kinetic energy plus the
    friction dissipated (ledger residual < 1e-3 of the work). (A 1 m cube would rock: the
    friction suddenly applied at its base tips it by twice the static eccentricity
    μ h/2 = 0.29 m, beyond its half-width, and its front edge lifts.)"""
    plate = box("plate", (-2, -2, -1), (2, 2, 0), fixed=False)
    plate["motion"] = (1, [[0.0, 1.0, 0.0, 0.0], [10.0, 1.0, 0.0, 0.0]])
    cube = box("cube", (-0.5, -0.5, 0), (0.5, 0.5, 0.25))
    s = Dem3dSolver(model3d([plate, cube], duration=0.3))
    assert s.prepare_start()["start"] == "equilibrium"
    a = G * math.tan(math.radians(30.0))
    assert s.advance(0.1) == codes.OK
    assert abs(s.vmid[1, 0] / (a * 0.1) - 1.0) < 0.01
    assert abs(s.vmid[1, 1]) < 1e-9 and abs(s.vmid[0, 0] - 1.0) < 1e-12
    assert s.advance(0.3) == codes.OK
    # Stuck on its shear springs, the block rings about the plate's velocity with the amplitude
    # g tan φ / √(ks A / m) = 4.5e-3 m/s.
    assert abs(s.vmid[1, 0] - 1.0) < 5e-3
    e = s.energy()
    assert abs(e["boundary_work"] - (e["kinetic"] + e["friction_dissipated"] + e["elastic"])) < (
        1e-3 * e["boundary_work"]
    )
    assert abs(e["kinetic"] - 0.5 * 625 * 1.0) < 0.01 * 312.5
