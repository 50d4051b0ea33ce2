"""Invariants of the contact detection and the explicit DEM solver.

Each test states the physical law or symmetry it checks and the tolerance it allows.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import block, coulomb, rect, scene

import rockdem
from rockdem.core import codes
from rockdem.core.layout import CG_GAP, CG_LEN, CG_NX, CG_NY, CI_PAIR, CI_VERTEX
from rockdem.model.model import build_model
from rockdem.solvers.dem import state as S
from rockdem.solvers.dem.driver import DemSolver
from rockdem.solvers.dem.integrate import world_vertices


def _pile():
    """Four blocks touching one another at edges and corners, one of them tilted."""
    return [
        block("base", rect(-2.0, -1.0, 6.0, 1.0), fixed=True),
        block("a", rect(0.0, 0.0, 1.0, 1.0)),
        block("b", rect(1.0, 0.0, 1.0, 0.5)),
        block("c", rect(0.2, 1.0, 0.6, 0.6)),
        block("tilt", rect(2.5, 0.0, 0.8, 0.8, angle_deg=20.0, about=(2.5, 0.0))),
    ]


def _contacts(blocks, angle=0.0, shift=(0.0, 0.0)):
    sc = scene(blocks, contact=rockdem.Contact(tolerance=0.02))
    solver = DemSolver(build_model(sc))
    c, s = math.cos(angle), math.sin(angle)
    rot = np.array([[c, -s], [s, c]])
    solver.pos[:, :2] = solver.pos[:, :2] @ rot.T + np.asarray(shift)
    solver.pos[:, 2] += angle
    b = solver.model.blocks
    world_vertices(solver.pos, b.piece_block, b.vertex_offsets, b.core_vertices, solver.core_world)
    n = solver._detect_now()
    return solver.new.cint[:n].copy(), solver.new.cgeo[:n].copy(), rot


@pytest.mark.parametrize(
    "angle,shift", [(0.7, (3.0, -5.0)), (math.pi / 2, (0, 0)), (-2.3, (1e3, 2e3))]
)
def test_detection_is_invariant_under_rigid_motion(angle, shift):
    """Rotating and translating the whole assembly gives the same contacts (same keys, gaps,
    lengths) and normals rotated with it — to 1e-9 relative."""
    c0, g0, _ = _contacts(_pile())
    c1, g1, rot = _contacts(_pile(), angle, shift)
    assert len(c0) >= 8
    assert np.array_equal(c0[:, [CI_PAIR, CI_VERTEX]], c1[:, [CI_PAIR, CI_VERTEX]])
    scale = 1e-9 * (1 + max(abs(shift[0]), abs(shift[1])))
    np.testing.assert_allclose(g1[:, CG_GAP], g0[:, CG_GAP], atol=scale)
    np.testing.assert_allclose(g1[:, CG_LEN], g0[:, CG_LEN], rtol=1e-9, atol=scale)
    np.testing.assert_allclose(g1[:, [CG_NX, CG_NY]], g0[:, [CG_NX, CG_NY]] @ rot.T, atol=1e-9)


def test_face_contact_is_two_end_contacts_sharing_the_length():
    """A 1 m block resting on a long base: two contacts at its bottom corners whose lengths add
    up to the face length (plus the rounding band of the two side edges, 2 × ½ (r_a + r_b))."""
    sc = scene(
        [block("base", rect(-5, -1, 10, 1), fixed=True), block("a", rect(0, 0, 1, 0.5))],
        contact=rockdem.Contact(rounding=0.01),
    )
    solver = DemSolver(build_model(sc))
    n = solver._detect_now()
    g = solver.new.cgeo[:n]
    assert n == 2
    np.testing.assert_allclose(g[:, CG_NY], 1.0, atol=1e-12)
    np.testing.assert_allclose(g[:, CG_GAP], 0.0, atol=1e-12)
    np.testing.assert_allclose(g[:, CG_LEN].sum(), 1.0 - 2 * 0.01 + 2 * 0.5 * 0.02, rtol=1e-12)


def test_newton_third_law_and_momentum_in_a_collision():
    """Two free blocks colliding obliquely without gravity: the contact forces are equal and
    opposite at one point, so linear and angular momentum are conserved to round-off."""
    blocks = [
        block("a", rect(0.0, 0.0, 1.0, 1.0), velocity=[2.0, 0.3], omega=0.5),
        block(
            "b", rect(1.05, 0.3, 0.8, 1.2, angle_deg=-15.0, about=(1.05, 0.3)), velocity=[-1.0, 0.0]
        ),
    ]
    sc = scene(blocks, gravity=None, duration=0.06, joints=[coulomb(friction=20.0)])
    solver = DemSolver(build_model(sc))
    m = solver.mass3

    def momenta():
        p = np.sum(m[:, :2] * solver.vel[:, :2], axis=0)
        x = solver.pos[:, :2]
        v = solver.vel
        L = np.sum(m[:, 2] * v[:, 2] + m[:, 0] * (x[:, 0] * v[:, 1] - x[:, 1] * v[:, 0]))
        return p, L

    p0, L0 = momenta()
    assert solver.advance(0.06) == codes.OK
    assert solver.isim[S.I_MAXCONT] >= 1, "the blocks must have collided"
    p1, L1 = momenta()
    np.testing.assert_allclose(p1, p0, rtol=0, atol=1e-9 * np.abs(p0).max())
    # Angular momentum with half-step velocities and positions at integer steps agrees to
    # O(dt) drift of the leapfrog, far below the impulse exchanged (~|p| × 1 m).
    assert abs(L1 - L0) < 1e-6 * np.abs(p0).max()


@pytest.mark.parametrize("dt_safety,bound", [(0.5, 5e-3), (0.1, 2e-4)])
def test_undamped_elastic_bounce_conserves_energy(dt_safety, bound):
    """A block dropped 0.1 m on a frictionless fixed base, no damping, bounces for 1 s (three
    impacts). Kinetic + potential + elastic energy is conserved up to the leapfrog's error at
    the non-smooth onset of contact, which falls as Δt²: the ledger's residual stays below
    0.5 % of the potential drop at the default step (dt_safety 0.5) and below 0.02 % at
    dt_safety 0.1 (measured 0.24 % and 0.006 %). The block rises back to its release height
    within 1 % of the drop."""
    h0 = 0.1
    blocks = [block("base", rect(-2, -1, 4, 1), fixed=True), block("a", rect(-0.5, h0, 1.0, 0.5))]
    sc = scene(
        blocks,
        duration=1.0,
        interval=0.001,
        dt_safety=dt_safety,
        joints=[coulomb(friction=0.0, kn=1e8, ks=1e8)],
    )
    r = rockdem.run(sc)
    e = r.summary["energy"]
    drop = 2500 * 0.5 * 9.81 * h0
    assert r.status == "completed"
    assert abs(e["residual"]) < bound * drop, e
    y = r.history["a"]["y"]
    t = r.history.time
    t_fall = math.sqrt(2 * h0 / 9.81)
    window = (t > 1.5 * t_fall) & (t < 2.5 * t_fall)
    assert abs(y[window].max() - y[0]) < 0.01 * h0


def test_stack_comes_to_rest_under_local_damping():
    """Five blocks stacked on a fixed base under gravity with local damping 0.8 reach the
    equilibrium criterion (unbalanced-force ratio 1e-5); the bottom contact then carries the
    weight of the stack: overlap = W / (kn × width) within 2 %."""
    kn = 1e9
    blocks = [block("base", rect(-1, -1, 3, 1), fixed=True)]
    blocks += [block(f"b{k}", rect(0.0, 0.5 * k, 1.0, 0.5)) for k in range(5)]
    sc = scene(
        blocks,
        duration=5.0,
        damping={"kind": "local", "factor": 0.8},
        mode="quasi-static",
        joints=[coulomb(kn=kn, ks=kn)],
    )
    r = rockdem.run(sc)
    assert r.status == "equilibrium", r.summary["message"]
    assert r.summary["unbalanced_ratio"] < 1e-5
    v = np.hypot(r.history.columns["vx"][-1], r.history.columns["vy"][-1])
    assert v.max() < 1e-5
    weight = 5 * 2500 * 0.5 * 9.81
    # Bottom block centroid drop = overlap at the base (rigid blocks): W / (kn L), L ≈ 1 m
    # (face length, 2 × ½ rounding band added by the corner contacts).
    L = 1.0
    drop = 0.25 - r.history["b0"]["y"][-1]
    assert drop == pytest.approx(weight / (kn * L), rel=0.02)


def test_contact_history_survives_redetection():
    """A block launched along a frictional base slides d = v0² / (2 μ g) and stops. The pair
    list is rebuilt many times on the way (margin 5 mm), and each corner's accumulated shear
    displacement still equals the whole sliding distance (1 %), and the stopping distance
    matches the analytic one (1 %)."""
    v0, phi = 2.0, 30.0
    mu = math.tan(math.radians(phi))
    blocks = [
        block("base", rect(-1, -1, 10, 1), fixed=True),
        block("a", rect(0.0, 0.0, 1.0, 0.5), velocity=[v0, 0.0]),
    ]
    sc = scene(
        blocks,
        duration=0.8,
        contact=rockdem.Contact(margin=0.005),
        joints=[coulomb(friction=phi, kn=1e9, ks=1e9)],
    )
    solver = DemSolver(build_model(sc))
    assert solver.advance(0.8) == codes.OK
    d = solver.pos[1, 0] - solver.pos0[1, 0]
    assert d == pytest.approx(v0**2 / (2 * mu * 9.81), rel=0.01)
    assert solver.isim[S.I_NREBUILDS] > 20
    n = int(solver.isim[S.I_NCONT])
    assert n == 2
    # us is measured along the tangent t = (-ny, nx) = -x here: the block moved by +d.
    np.testing.assert_allclose(-solver.buf.chist[:n, 2], d, rtol=0.01)


def _column_solver(dt_factor):
    blocks = [block("base", rect(-1, -1, 3, 1), fixed=True)]
    blocks += [block(f"b{k}", rect(0.5 * (k % 2), 0.5 * (k // 2), 0.5, 0.5)) for k in range(6)]
    sc = scene(blocks, duration=1.0, dt_safety=1.0, joints=[coulomb(kn=1e9, ks=1e9)])
    solver = DemSolver(build_model(sc))
    solver.dt = dt_factor * solver.dt_crit
    status = solver.advance(5000 * solver.dt)
    # Above the bound the run is stopped by the runaway-kinetic-energy check (issue 7).
    assert status == (codes.OK if dt_factor <= 1.0 else codes.UNSTABLE_ENERGY)
    return solver


def test_critical_time_step_bound_is_stable():
    """Δt = Δt_crit (the Gerschgorin bound itself) on a 2 × 3 column of blocks touching on all
    sides, undamped, 5000 steps: the energy balance closes to 5 % (measured 2 %) and the kinetic
    energy stays below the gravitational energy released. At 3 × Δt_crit the same model blows
    up (kinetic energy > 10 × the energy released, energy balance off by more than half; the
    run stops as unstable at its last good state), so the bound is tight to a factor < 3
    (measured instability from about 2.5 ×)."""
    stable = _column_solver(1.0)
    e = stable.energy()
    assert abs(e["relative_residual"]) < 0.05
    assert e["kinetic"] < -e["potential"]
    unstable = _column_solver(3.0).energy()
    assert unstable["kinetic"] > 10 * abs(e["potential"])
    assert abs(unstable["relative_residual"]) > 0.5
