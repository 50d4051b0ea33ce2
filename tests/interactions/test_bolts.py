"""Rock bolts (rockdem.interactions.bolts): hand solutions, yield, energy, scene input.

The bolted block: a 2 m × 1 m block on a flat fixed base with gravity rotated by θ = 30°
(VALIDATION.md V1's "equivalent" form), φ = 20°, and a bolt from the block's centroid 20 m into
the base at θT = 36° from the plane's normal, pointing up-slope (Hoek & Bray's convention:
it adds T cos θT to the normal force and T sin θT to the resistance). Pretensioned to its yield
force, the bolt holds the constant force T while the block slides away from its anchor, so

    a = [W sin θ − T sin θT − (W cos θ + T cos θT) tan φ] / m,   FS = (W cosθ + T cosθT) tanφ
                                                                      / (W sinθ − T sinθT).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import block, coulomb

import rockdem
from rockdem.core.errors import SceneError

G = 9.81
THETA = math.radians(30.0)
PHI = 20.0
RHO = 2500.0
MASS = RHO * 2.0
W = MASS * G
THETA_T = math.radians(36.0)
A_POINT = (1.0, 0.5)
BOLT_DIR = (-math.sin(THETA_T), -math.cos(THETA_T))  # into the base, up-slope (+x is down-slope)
BOLT_LENGTH = 20.0
B_POINT = (A_POINT[0] + BOLT_LENGTH * BOLT_DIR[0], A_POINT[1] + BOLT_LENGTH * BOLT_DIR[1])


def incline_scene(bolts, duration=0.3, gravity=None, velocity=None, friction=PHI):
    g = gravity if gravity is not None else (G * math.sin(THETA), -G * math.cos(THETA))
    return rockdem.Scene(
        scene=rockdem.SceneInfo(name="bolted", gravity=g),
        materials=[rockdem.Material(name="rock", density=RHO)],
        joints=[coulomb(kn=1e10, ks=1e10, friction=friction)],
        blocks=[
            block("slab", [[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]], velocity=velocity),
            block("base", [[-40.0, -30.0], [40.0, -30.0], [40.0, 0.0], [-40.0, 0.0]], fixed=True),
        ],
        solver=rockdem.Solver(method="dem", duration=duration),
        output=rockdem.Output(
            interval=duration / 6, figure=False, contacts=False, checkpoint="none"
        ),
        bolts=bolts,
    )


def bolt(tension, **kw):
    kw.setdefault("stiffness", 1e8)
    return rockdem.Bolt(
        name="B1",
        a=A_POINT,
        b=B_POINT,
        blocks=("slab", "base"),
        yield_force=tension,
        pretension=tension,
        **kw,
    )


def hand_acceleration(T):
    n = W * math.cos(THETA) + T * math.cos(THETA_T)
    drive = W * math.sin(THETA) - T * math.sin(THETA_T)
    return (drive - n * math.tan(math.radians(PHI))) / MASS


def slab_displacement(r):
    h = r.history["slab"]
    return h["x"] - h["x"][0]


def test_pretensioned_bolt_at_yield_is_the_constant_limit_equilibrium_force():
    T = 5000.0
    r = rockdem.run(incline_scene([bolt(T)]))
    d = slab_displacement(r)
    t = r.history.time
    a = hand_acceleration(T)
    assert a > 0.5  # slides
    assert math.isclose(d[-1], 0.5 * a * t[-1] ** 2, rel_tol=0.01), (d[-1], 0.5 * a * t[-1] ** 2)
    force = r.history["slab"]["bolt_force:B1"]
    assert np.allclose(force[1:], T, rtol=1e-12)  # at yield all along
    assert r.summary["bolts"]["B1"]["plastic_elongation"] > 0.0
    e = r.summary["energy"]
    assert e["bolt_plastic_dissipated"] > 0.0
    # Plastic work of a constant force T over the stretch: T × Δℓ (per metre, spacing 1 m).
    stretch = r.summary["bolts"]["B1"]["plastic_elongation"]
    assert math.isclose(e["bolt_plastic_dissipated"], T * stretch, rel_tol=1e-9)


def test_bolt_holds_a_block_that_slides_without_it():
    T = 20000.0
    n = W * math.cos(THETA) + T * math.cos(THETA_T)
    fs = n * math.tan(math.radians(PHI)) / (W * math.sin(THETA) - T * math.sin(THETA_T))
    assert fs > 1.5
    held = rockdem.run(incline_scene([bolt(T)], duration=0.3))
    free = rockdem.run(incline_scene([], duration=0.3))
    # VALIDATION.md V1's stick criterion: creep below 1 mm (the block settles onto the base
    # from zero overlap and bounces without damping, which lets it slip a little at first).
    assert np.max(np.abs(slab_displacement(held))) < 1e-3
    assert slab_displacement(free)[-1] > 0.05
    # The block settles into the base by the normal spring's compression n / (kn × 2 m) (×2 for
    # the dynamic overshoot): the bolt shortens by at most that and loses k_a times it.
    force = held.history["slab"]["bolt_force:B1"]
    loss = 1e8 * 2.0 * n / (1e10 * 2.0)
    assert np.all(force <= T * (1 + 1e-12)) and np.all(force >= T - loss), (force, T - loss)


def test_elastic_bolt_oscillation_period_and_energy_ledger():
    """No gravity, no contact: a block pulled back by one elastic axial bolt from a fixed
    anchor oscillates along the bolt with ω² = k / m; energy balances."""
    k = 2e6
    s = rockdem.Scene(
        scene=rockdem.SceneInfo(name="spring"),
        materials=[rockdem.Material(name="rock", density=RHO)],
        joints=[coulomb()],
        blocks=[
            block("slab", [[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]], velocity=(0.1, 0.0)),
            block("anchor", [[-6.0, 0.0], [-5.0, 0.0], [-5.0, 1.0], [-6.0, 1.0]], fixed=True),
        ],
        solver=rockdem.Solver(method="dem", duration=1.0),
        output=rockdem.Output(interval=0.005, figure=False, contacts=False, checkpoint="none"),
        bolts=[
            rockdem.Bolt(name="B1", a=(1.0, 0.5), b=(-5.5, 0.5), stiffness=k, shear_stiffness=k)
        ],
    )
    r = rockdem.run(s)
    x = slab_displacement(r)
    omega = math.sqrt(k / MASS)
    t = r.history.time
    assert np.allclose(x, 0.1 / omega * np.sin(omega * t), atol=2e-3 * 0.1 / omega)
    e = r.summary["energy"]
    assert abs(e["relative_residual"]) < 1e-9, e
    assert e["bolt_plastic_dissipated"] == 0.0


def test_yielding_bolt_saturates_and_books_its_plastic_work():
    """An unpretensioned bolt pulled by a sliding block: N = k δ up to the yield force, then
    constant; the ledger stays closed with the plastic work."""
    y = 3000.0
    s = incline_scene(
        [
            rockdem.Bolt(
                name="B1", a=A_POINT, b=B_POINT, stiffness=2e5, yield_force=y, shear_stiffness=1e4
            )
        ],
        duration=0.6,
        friction=0.0,
    )
    r = rockdem.run(s)
    force = r.history["slab"]["bolt_force:B1"]
    assert force.max() == pytest.approx(y, rel=1e-12)
    assert np.all(force <= y * (1 + 1e-12))
    e = r.summary["energy"]
    assert e["bolt_plastic_dissipated"] > 0.0
    # Frictionless, so the ledger holds only the bolt, gravity and the normal springs; the
    # yield onsets within a step leave O(k Δx²) each (measured 2.8e-9).
    assert abs(e["relative_residual"]) < 1e-8, e


def test_bolt_found_by_point_and_scene_errors(tmp_path):
    s = incline_scene([rockdem.Bolt(name="B1", a=A_POINT, b=B_POINT, stiffness=1e8)])
    from rockdem.model.model import build_model

    m = build_model(s)
    assert m.bolts.blocks.tolist() == [[0, 1]]
    with pytest.raises(SceneError, match="no block contains it"):
        build_model(incline_scene([rockdem.Bolt(name="B1", a=(1.0, 5.0), b=B_POINT, stiffness=1)]))
    with pytest.raises(SceneError, match="lies outside block 'slab'"):
        build_model(
            incline_scene(
                [
                    rockdem.Bolt(
                        name="B", a=(5.0, 0.5), b=B_POINT, blocks=("slab", "base"), stiffness=1
                    )
                ]
            )
        )
    with pytest.raises(SceneError, match="above 'yield_force'"):
        rockdem.Bolt(name="B", a=(0, 0), b=(1, 1), stiffness=1.0, yield_force=1.0, pretension=2.0)
    from rockdem.scene.toml import load_scene

    f = tmp_path / "s.toml"
    f.write_text(
        """
[scene]
gravity = [0.0, -9.81]
[[material]]
name = "rock"
density = 2500.0
[[joint]]
name = "j"
law = "coulomb"
kn = 1e9
ks = 1e9
friction = 30.0
[[block]]
name = "b"
material = "rock"
vertices = [[0, 0], [1, 0], [1, 1]]
[solver]
method = "dem"
duration = 0.1
[[bolt]]
name = "B1"
a = [0.5, 0.2]
b = [0.5, -1.0]
stifness = 1e8
"""
    )
    with pytest.raises(SceneError, match=r"s.toml: \[\[bolt\]\] 'B1': unknown key 'stifness'"):
        load_scene(f)


def test_checkpoint_restore_continues_bit_for_bit_with_bolts_and_water():
    from rockdem.model.model import build_model
    from rockdem.solvers.dem.driver import DemSolver

    s = incline_scene(
        [rockdem.Bolt(name="B1", a=A_POINT, b=B_POINT, stiffness=2e5, yield_force=3000.0)],
        duration=0.2,
        friction=5.0,
        gravity=(0.0, -G),
    )
    s.scene = rockdem.SceneInfo(name="w", gravity=(0.0, -G))
    s.water = rockdem.Water(surface=[[-50.0, 0.6], [50.0, 0.7]])
    s.blocks[0] = block(
        "slab", [[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]], velocity=(1.0, 0.0)
    )
    a = DemSolver(build_model(s))
    a.advance(0.1)
    state = a.checkpoint_state()
    b = DemSolver(build_model(s))
    b.restore_state(state)
    a.advance(0.2)
    b.advance(0.2)
    assert np.array_equal(a.pos, b.pos)
    assert np.array_equal(a.bolt_state, b.bolt_state)
    assert np.array_equal(a.lacc, b.lacc)
    assert a.bolt_forces()["B1"]["plastic_elongation"] > 0.0
