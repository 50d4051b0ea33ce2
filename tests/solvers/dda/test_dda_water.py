"""Water pressure in DDA (rockdem.solvers.dda.interactions): loads, equilibrium, motion, ledger.

Checks: the generalised water load of a block equals the exact resultant and moment of
rockdem.interactions.water and, in its strain columns, a fine quadrature of ∫ t X dl; Hoek & Bray's
wet V2 block held by cohesion presses on the plane with N' = W cosψ − U − V sinψ; with c = 0,
φ = 20° it slides at the limit-equilibrium acceleration; a submerged light block rises at the
Archimedes acceleration; the ledger closes with the water work; strength reduction by DDA gives
Hoek & Bray's 0.794; checkpoint/restore is bit-identical with water.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[3] / "validation"))

import slope_stability as S  # noqa: E402

import rockdem  # noqa: E402
from rockdem.analysis.planar import water_forces  # noqa: E402
from rockdem.fos import factor_of_safety  # noqa: E402
from rockdem.interactions.water import polygon_water  # noqa: E402
from rockdem.model.model import build_model  # noqa: E402
from rockdem.solvers.dda import interactions as W  # noqa: E402
from rockdem.solvers.dda.driver import DdaSolver  # noqa: E402

GW = 9810.0
G = 9.81
PSI = math.radians(30.0)
CRACK_DEPTH = 30.0 - 15.196152422706632  # the crack full: zw = its depth, 14.8038 m
PLANE_LENGTH = math.hypot(26.320508075688775, 15.196152422706632)


def wet_v2(friction=30.0, cohesion=48e3, duration=0.5, **solver):
    """cases/v2_planar_slide.toml, crack full of water, by DDA with the given plane strength."""
    sc = S.v2_scene("water")
    plane = next(j for j in sc.joints if j.name == "plane")
    plane.params["friction"] = friction
    plane.params["cohesion"] = cohesion
    plane.params["residual_cohesion"] = cohesion
    sc.solver = rockdem.Solver(method="dda", duration=duration, **solver)
    sc.output = rockdem.Output(
        interval=duration / 10, figure=False, contacts=False, checkpoint="none"
    )
    return sc


def test_generalised_load_is_exact_in_force_moment_and_strain_columns():
    """Rigid part = the exact resultant/moment; strain part = ∫ (−p n)·(X, Y) quadrature."""
    verts = np.array([[0.0, 0.0], [2.0, -0.3], [2.6, 1.4], [0.4, 1.9]])
    surf = np.array([[-1.0, 1.0], [1.1, 1.6], [3.0, 0.7]])  # kinked, crossing the block
    centre = np.array([1.2, 0.7])
    ref = polygon_water(verts, surf, GW, centre=centre)
    out = np.zeros(6)
    row = np.zeros(6)
    xs, zs = np.ascontiguousarray(surf[:, 0]), np.ascontiguousarray(surf[:, 1])
    for k in range(4):
        p, q = verts[k], verts[(k + 1) % 4]
        W.edge_terms(GW, xs, zs, p[0], p[1], q[0], q[1], centre[0], centre[1], row, out)
    assert np.allclose(out[:2], ref["force"], rtol=1e-12)
    assert math.isclose(out[2], ref["moment"], rel_tol=1e-12)
    # Strain columns by a midpoint rule of 2e5 points per edge (error ~ 1e-10 relative).
    strain = np.zeros(3)
    n_q = 200_000
    s = (np.arange(n_q) + 0.5) / n_q
    for k in range(4):
        p, q = verts[k], verts[(k + 1) % 4]
        pts = p + s[:, None] * (q - p)
        h = np.maximum(0.0, np.interp(pts[:, 0], surf[:, 0], surf[:, 1]) - pts[:, 1])
        d = q - p
        n = np.array([d[1], -d[0]]) / np.hypot(*d)
        df = -GW * h[:, None] * n[None, :] * (np.hypot(*d) / n_q)
        X, Y = pts[:, 0] - centre[0], pts[:, 1] - centre[1]
        strain += [
            np.sum(df[:, 0] * X),
            np.sum(df[:, 1] * Y),
            0.5 * np.sum(df[:, 0] * Y + df[:, 1] * X),
        ]
    assert np.allclose(out[3:], strain, rtol=1e-6, atol=1e-9 * np.abs(strain).max())


def _plane_normal_force(solver):
    """|Σ contact force · plane normal| over the contacts of wedge and base (N/m)."""
    b = solver.model.blocks
    c = solver.contacts()
    iw, ib = b.index("wedge"), b.index("base")
    on = ((c["block_a"] == iw) & (c["block_b"] == ib)) | (
        (c["block_a"] == ib) & (c["block_b"] == iw)
    )
    n = np.array([-math.sin(PSI), math.cos(PSI)])
    return abs(float(np.sum(c["force"][on] @ n)))


def test_wet_v2_block_held_by_cohesion_presses_with_the_effective_normal_force():
    """Hoek & Bray: N' = W cosψ − U − V sinψ (crack full, φ = 60°, c = 0: it holds), static
    DDA (k01 = 0); the crack, pushed open by V, carries nothing."""
    sc = wet_v2(friction=60.0, cohesion=0.0, duration=0.3, k01=0.0)
    solver = DdaSolver(build_model(sc))
    assert solver.advance(0.3) == 0
    U, V = water_forces(CRACK_DEPTH, PLANE_LENGTH, GW)
    weight = float(solver.model.blocks.mass[solver.model.blocks.index("wedge")]) * G
    expected = weight * math.cos(PSI) - U - V * math.sin(PSI)
    got = _plane_normal_force(solver)
    assert math.isclose(got, expected, rel_tol=1e-3), (got, expected)
    c = solver.contacts()
    back = solver.model.blocks.index("back")
    crack = (c["block_a"] == back) | (c["block_b"] == back)
    assert np.all(c["force"][crack] == 0.0)


def test_wet_v2_block_slides_at_the_limit_equilibrium_acceleration():
    """c = 0, φ = 20°, crack full: a = [W sinψ + V cosψ − (W cosψ − U − V sinψ) tanφ] / m."""
    sc = wet_v2(friction=20.0, cohesion=0.0, duration=0.3, k01=1.0)
    r = rockdem.run(sc, progress=False)
    U, V = water_forces(CRACK_DEPTH, PLANE_LENGTH, GW)
    h = r.history["wedge"]
    model = build_model(sc)
    weight = float(model.blocks.mass[model.blocks.index("wedge")]) * G
    phi = math.radians(20.0)
    n_eff = weight * math.cos(PSI) - U - V * math.sin(PSI)
    drive = weight * math.sin(PSI) + V * math.cos(PSI)
    a = (drive - n_eff * math.tan(phi)) / (weight / G)
    d = np.hypot(h["x"] - h["x"][0], h["y"] - h["y"][0])
    expected = 0.5 * a * h["time"][-1] ** 2
    assert math.isclose(d[-1], expected, rel_tol=0.01), (d[-1], expected)
    e = r.summary["energy"]
    assert e["water_work"] > 0.0  # the water pushed the block down the plane
    assert abs(e["relative_residual"]) < 1e-3, e


def floating_scene(density, level, duration=0.5, omega=0.0, young=5e9):
    sc = rockdem.Scene(
        scene=rockdem.SceneInfo(name="float", gravity=(0.0, -G)),
        materials=[rockdem.Material(name="rock", density=density, young=young, poisson=0.25)],
        joints=[
            rockdem.Joint(name="j", law="coulomb", params=dict(kn=1e10, ks=1e10, friction=30.0))
        ],
        blocks=[
            rockdem.Block(
                name="b",
                material="rock",
                vertices=[[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]],
                omega=omega,
            )
        ],
        solver=rockdem.Solver(method="dda", duration=duration, k01=1.0, dt=1e-3),
        output=rockdem.Output(
            interval=duration / 10, figure=False, contacts=False, checkpoint="none"
        ),
        water=rockdem.Water(surface=[[-5.0, level], [5.0, level]]),
    )
    return sc


def test_submerged_light_block_rises_at_archimedes_acceleration():
    """ρ = 800 kg/m³ under 5 m of water: a = (ρw/ρ − 1) g; DDA's constant-acceleration step
    is exact for a constant load, so x = ½ a t². The strain columns get the hydrostatic
    compression, which shrinks the area and the buoyancy: ~1.3e-5 of the area at E = 5 GPa
    under 55 kPa, ×5 in the net acceleration; E = 5e12 Pa makes that 7e-8."""
    r = rockdem.run(floating_scene(800.0, level=6.0, young=5e12), progress=False)
    h = r.history["b"]
    a = (GW / 800.0 - G) * 1.0
    rise = h["y"] - h["y"][0]
    assert np.allclose(rise, 0.5 * a * h["time"] ** 2, rtol=1e-6, atol=1e-12)
    assert abs(r.summary["energy"]["relative_residual"]) < 1e-9, r.summary["energy"]


@pytest.mark.parametrize("omega", [0.0, 1.0])
def test_bobbing_block_keeps_the_ledger_closed(omega):
    """A block heaving through the surface (and spinning): the booked water work closes the
    ledger; it matches −ΔΦ = −Δ∫p dA of the final position to the one-step lag."""
    r = rockdem.run(floating_scene(600.0, level=0.8, duration=0.6, omega=omega), progress=False)
    e = r.summary["energy"]
    assert abs(e["relative_residual"]) < 1e-6, e
    h = r.history["b"]
    verts0 = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]])
    c0 = verts0.mean(0)
    ang = h["rotation"][-1]
    rot = np.array([[math.cos(ang), -math.sin(ang)], [math.sin(ang), math.cos(ang)]])
    verts1 = (verts0 - c0) @ rot.T + [h["x"][-1], h["y"][-1]]
    surf = [[-5.0, 0.8], [5.0, 0.8]]
    d_phi = polygon_water(verts1, surf)["potential"] - polygon_water(verts0, surf)["potential"]
    assert math.isclose(e["water_work"], -d_phi, rel_tol=0.02, abs_tol=1e-3 * abs(d_phi))


def run_and_restore(sc, t_mid, t_end):
    """(a, b): a DDA run of ``sc`` to ``t_end`` checkpointed at ``t_mid``, and a fresh solver
    restored from that checkpoint and run to ``t_end`` (also used by test_dda_bolts)."""
    a = DdaSolver(build_model(sc))
    a.advance(t_mid)
    state = a.checkpoint_state()
    a.advance(t_end)
    b = DdaSolver(build_model(sc))
    b.restore_state(state)
    b.advance(t_end)
    return a, b


def test_checkpoint_restore_is_bit_identical_with_water():
    sc = wet_v2(friction=20.0, cohesion=0.0, duration=0.1, k01=1.0)
    a, b = run_and_restore(sc, 0.04, 0.1)
    assert np.array_equal(a.bs, b.bs) and np.array_equal(a.acc, b.acc)


def test_v2_water_row_by_dda_strength_reduction():
    """Hoek & Bray's crack full of water: FS = 0.794 (± 2 %), by DDA (static)."""
    r = factor_of_safety(S.v2_scene("water"), joints=["plane"], solver="dda")
    assert r.factor == pytest.approx(S.V2_PUBLISHED["water"], rel=0.02)
