"""Rock bolts in DDA (rockdem.solvers.dda.interactions): hand solutions, yield, ledger, refusals.

The bolted incline of tests/interactions/test_bolts.py (2 m × 1 m block on a flat fixed base,
gravity rotated
by θ = 30°, φ = 20°, bolt from the block into the base at θT = 36° from the normal, up-slope),
by DDA: pretensioned to its yield force the bolt holds the constant force T while the block
slides away, a = [W sinθ − T sinθT − (W cosθ + T cosθT) tanφ] / m; an elastic bolt that holds
the block; a bolt between two moving blocks (off-diagonal coupling) at the two-mass frequency;
Hoek & Bray's V2 bolted rows by strength reduction (1.695, 1.000); checkpoint/restore.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[3] / "validation"))

import slope_stability as S  # noqa: E402
from test_bolts import (  # noqa: E402
    A_POINT,
    B_POINT,
    MASS,
    THETA,
    THETA_T,
    W,
    bolt,
    hand_acceleration,
    incline_scene,
    slab_displacement,
)
from test_dda_water import run_and_restore  # noqa: E402

import rockdem  # noqa: E402
from rockdem.fos import factor_of_safety  # noqa: E402
from rockdem.model.model import build_model  # noqa: E402
from rockdem.solvers.dda.driver import DdaSolver  # noqa: E402

PHI = math.radians(20.0)


def dda_incline(bolts, duration=0.3, k01=1.0, dt=None, **kw):
    sc = incline_scene(bolts, duration=duration, **kw)
    sc.materials = [rockdem.Material(name="rock", density=2500.0, young=5e9, poisson=0.25)]
    sc.solver = rockdem.Solver(method="dda", duration=duration, k01=k01, dt=dt)
    return sc


def test_pretensioned_bolt_at_yield_gives_the_limit_equilibrium_acceleration():
    T = 5000.0
    r = rockdem.run(dda_incline([bolt(T)]), progress=False)
    d = slab_displacement(r)
    t = r.history.time
    a = hand_acceleration(T)
    assert a > 0.5
    assert math.isclose(d[-1], 0.5 * a * t[-1] ** 2, rel_tol=0.01), (d[-1], 0.5 * a * t[-1] ** 2)
    b = r.summary["bolts"]["B1"]
    assert math.isclose(b["axial_force"], T, rel_tol=1e-12)  # at yield all along
    e = r.summary["energy"]
    # Plastic work of the constant force T over the plastic stretch.
    assert b["plastic_elongation"] > 0.0
    assert math.isclose(e["bolt_plastic_dissipated"], T * b["plastic_elongation"], rel_tol=1e-9)
    assert abs(e["relative_residual"]) < 1e-3, e


def test_elastic_bolt_holds_a_block_that_slides_without_it():
    """T = 20 kN/m at yield but a stiff elastic bolt: FS > 1.5, the block stays put (< 1 mm)."""
    T = 20000.0
    n = W * math.cos(THETA) + T * math.cos(THETA_T)
    fs = n * math.tan(PHI) / (W * math.sin(THETA) - T * math.sin(THETA_T))
    assert fs > 1.5
    held = rockdem.run(dda_incline([bolt(T)]), progress=False)
    free = rockdem.run(dda_incline([]), progress=False)
    assert np.max(np.abs(slab_displacement(held))) < 1e-3
    assert slab_displacement(free)[-1] > 0.05
    e = held.summary["energy"]
    assert e["initial_bolt_elastic"] == pytest.approx(0.5 * T * T / 1e8, rel=1e-12)
    # The bolt barely works here (its energy changes by ~5 mJ/m); the ledger's residual is the
    # ~0.05 J/m of the block settling onto the base, as without the bolt: not a bolt check.


def test_soft_elastic_bolt_static_equilibrium_force():
    """An elastic bolt without pretension (k = 1e5 N/m) on a frictionless flat base, gravity
    tilted: static DDA settles where the bolt's axial component balances the drive. With the
    bolt nearly unrotated, N ≈ W sinθ / sinθT (shear stiffness 0)."""
    sc = dda_incline(
        [rockdem.Bolt(name="B1", a=A_POINT, b=B_POINT, blocks=("slab", "base"), stiffness=1e5)],
        duration=100.0,
        dt=1.0,
        k01=0.0,
        friction=0.0,
    )
    solver = DdaSolver(build_model(sc))
    assert solver.advance(100.0) == 0
    n = solver.bolt_forces()["B1"]["axial_force"]
    # The block slid by u; the bolt axis turned by ~u cosθT / 20 m: first-order exact balance
    # along the base with the current axis.
    u = solver.pos[0, 0] - 1.0
    ax = np.array(A_POINT) + [u, 0.0] - np.array(B_POINT)
    e = ax / np.hypot(*ax)
    assert math.isclose(n * e[0], MASS * 9.81 * math.sin(THETA), rel_tol=1e-3), (n, u)


def test_checkpoint_restore_is_bit_identical_with_a_bolt():
    sc = dda_incline([bolt(5000.0)], duration=0.1)
    a, b = run_and_restore(sc, 0.04, 0.1)
    assert np.array_equal(a.bs, b.bs) and np.array_equal(a.bolt_state, b.bolt_state)


def test_bolt_between_two_moving_blocks_oscillates_at_the_two_mass_frequency():
    """Two free 1 m × 1 m blocks 2 m apart, no gravity, no contact, joined centroid to centroid
    by an elastic bolt (k = 1e6 N/m); block b starts at v0 = 0.1 m/s along the axis. Relative
    motion: ω = √(k/μ), μ = m/2, so at t = T/4 the bolt force is k v0/ω × exp(−ζ π/2) with the
    β = ½, γ = 1 scheme's damping ratio ζ = ωΔt/4 (7e-5 at Δt = 1e-5 s: a 1.1e-4 loss, which
    the test resolves); momentum is conserved and the ledger closes with the bolt's elastic and
    algorithmic terms."""
    k, v0, rho = 1e6, 0.1, 2500.0
    mu = rho * 1.0 / 2.0
    omega = math.sqrt(k / mu)
    t_end = 0.5 * math.pi / omega
    sc = rockdem.Scene(
        scene=rockdem.SceneInfo(name="pair", gravity=(0.0, 0.0)),
        materials=[rockdem.Material(name="rock", density=rho, young=5e9, poisson=0.25)],
        joints=[
            rockdem.Joint(name="j", law="coulomb", params=dict(kn=1e10, ks=1e10, friction=30.0))
        ],
        blocks=[
            rockdem.Block(name="a", material="rock", vertices=[[0, 0], [1, 0], [1, 1], [0, 1]]),
            rockdem.Block(
                name="b",
                material="rock",
                vertices=[[3, 0], [4, 0], [4, 1], [3, 1]],
                velocity=(v0, 0.0),
            ),
        ],
        solver=rockdem.Solver(method="dda", duration=t_end, k01=1.0, dt=1e-5),
        output=rockdem.Output(interval=t_end / 4, figure=False, contacts=False, checkpoint="none"),
        bolts=[rockdem.Bolt(name="B", a=(0.5, 0.5), b=(3.5, 0.5), blocks=("a", "b"), stiffness=k)],
    )
    solver = DdaSolver(build_model(sc))
    assert solver.n_coupled == 1
    assert solver.advance(t_end) == 0
    n = solver.bolt_forces()["B"]["axial_force"]
    expected = k * v0 / omega * math.exp(-0.25 * omega * 1e-5 * 0.5 * math.pi)
    assert math.isclose(n, expected, rel_tol=1e-5), (n, expected, k * v0 / omega)
    p = rho * (solver.vmid[0, 0] + solver.vmid[1, 0])
    assert math.isclose(p, rho * v0, rel_tol=1e-9)
    e = solver.energy()
    assert abs(e["relative_residual"]) < 1e-8, e
    assert e["bolt_algorithmic_dissipated"] > 0.0


def test_v2_bolt_row_by_dda_strength_reduction():
    """Hoek & Bray, dry with the 1000 kN/m bolt at 36°: FS = 1.695 (± 2 %), by DDA (static)."""
    r = factor_of_safety(S.v2_scene("bolt"), joints=["plane"], solver="dda")
    assert r.factor == pytest.approx(S.V2_PUBLISHED["bolt"], rel=0.02)


def test_v2_water_and_bolt_row_by_dda_strength_reduction():
    """Crack full of water and the bolt: FS = 1.000 (± 2 %), by DDA (static)."""
    r = factor_of_safety(S.v2_scene("water+bolt"), joints=["plane"], solver="dda")
    assert r.factor == pytest.approx(S.V2_PUBLISHED["water+bolt"], rel=0.02)
