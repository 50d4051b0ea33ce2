"""What every joint law shares: registry names, scene selection, the solvers' capability check,
the Δt columns, the DDA-facing tangent function, and the energy ledger inside the DEM."""

from __future__ import annotations

import math
import tomllib

import numpy as np
import pytest

import rockdem
import rockdem.lab as lab
from rockdem.core.errors import SceneError
from rockdem.core.layout import N_CFLAG, N_CHIST
from rockdem.laws import LAWS, JointLaw, Param, get_law
from rockdem.laws.dispatch import elastic_energy_density, tangent_stiffness, update_traction
from rockdem.model.model import build_model

#: One parameter set per law (SI), all with kn, ks of order 1e10 Pa/m.
PARAMS = {
    "coulomb": dict(kn=1e10, ks=1e10, friction=30.0, dilation=5.0),
    "bilinear-coulomb": dict(
        kn=1e10, ks=1e10, friction=40.0, friction_high=28.0, transition_stress=2e6, dilation=8.0
    ),
    "barton-bandis": dict(
        jrc=10.0, jcs=100e6, residual_friction=28.0, block_length=1.0, kni=1e10, vm=3e-4, ks=1e10
    ),
    "continuously-yielding": dict(
        kn=1e10, ks=1e10, friction=30.0, initial_friction=40.0, roughness=1e-3
    ),
    "rate-state": dict(kn=1e10, ks=1e10, mu0=0.6, a=0.01, b=0.005, dc=1e-5),
}


def test_registry_names_and_aliases():
    assert set(LAWS) == set(PARAMS)
    assert get_law("barton-cundall") is get_law("barton-bandis")
    for name in ("continuously-yielding", "rate-state", "bilinear-coulomb"):
        assert get_law(name).name == name
    assert len({law.law_id for law in LAWS.values()}) == len(LAWS)
    for law in LAWS.values():
        assert {"traction", "tangent"} <= law.provides, law.name
        assert law.reference
    with pytest.raises(SceneError, match="known laws"):
        get_law("barton")


@pytest.mark.parametrize("name", sorted(PARAMS))
def test_each_law_is_selectable_in_a_scene_file_and_runs_in_dem(name):
    """``law = "<name>"`` in a [[joint]] table: a block settles on a fixed base, the run ends
    normally and the energy ledger closes."""
    law_line = "barton-cundall" if name == "barton-bandis" else name
    keys = "\n".join(f"{k} = {v!r}" for k, v in PARAMS[name].items())
    text = f"""
[scene]
name = "t"
gravity = [0.0, -9.81]
[[material]]
name = "rock"
density = 2500.0
[[joint]]
name = "j"
law = "{law_line}"
{keys}
[[block]]
name = "base"
material = "rock"
fixed = true
vertices = [[0.0, -1.0], [4.0, -1.0], [4.0, 0.0], [0.0, 0.0]]
[[block]]
name = "b"
material = "rock"
vertices = [[1.0, 0.0], [2.0, 0.0], [2.0, 1.0], [1.0, 1.0]]
velocity = [0.05, 0.0]
[solver]
method = "dem"
duration = 0.05
damping = {{ kind = "local", factor = 0.2 }}
[output]
interval = 0.05
figure = false
contacts = false
"""
    scene = rockdem.scene_from_dict(tomllib.loads(text), "t.toml")
    assert scene.joints[0].law == name
    from rockdem.solvers.dem.driver import DemSolver

    solver = DemSolver(build_model(scene))
    assert solver.advance(0.05) == 0
    e = solver.energy()
    # Dilation's work against σn is booked with the σn of its step (the Coulomb law's rule):
    # a first-order-in-Δt residual in this dynamic run (1.5e-3 for 10° of dilation at the
    # default step, halving with Δt); the quasi-static shear box below closes to < 1e-3.
    assert abs(e["relative_residual"]) < 3e-3, e
    c = solver.contacts()
    assert len(c["normal_stress"]) >= 2 and np.all(np.isfinite(c["shear_stress"]))


def test_solver_refuses_a_law_it_cannot_use(monkeypatch):
    """The DEM needs a law's "traction" update; a law that provides only "tangent" is refused
    at build time with a message naming the law, the solver and the joint."""
    import rockdem.laws as laws

    coulomb = get_law("coulomb")
    fake = JointLaw(
        name="tangent-only",
        law_id=99,
        params=(Param("kn", "Pa/m", "normal stiffness", None, 0.0, exclusive_minimum=True),),
        provides=frozenset({"tangent"}),
        pack_fn=lambda v: coulomb.pack(
            {**coulomb.validate(dict(kn=v["kn"], ks=1.0, friction=1.0), "x")}
        ),
    )
    monkeypatch.setitem(laws._ALIASES, "tangent-only", fake)
    scene = rockdem.Scene(
        scene=rockdem.SceneInfo(name="t"),
        materials=[rockdem.Material(name="rock", density=2500.0)],
        joints=[rockdem.Joint(name="soft", law="tangent-only", params=dict(kn=1e9))],
        blocks=[rockdem.Block(name="b", material="rock", vertices=[[0, 0], [1, 0], [1, 1]])],
        solver=rockdem.Solver(method="dem", duration=0.1),
        output=rockdem.Output(interval=0.1, figure=False, contacts=False),
    )
    with pytest.raises(SceneError, match="'tangent-only' cannot be used by the 'dem' solver") as e:
        build_model(scene)
    assert "[[joint]] 'soft'" in str(e.value) and "'traction'" in str(e.value)
    with pytest.raises(SceneError, match="no traction update"):
        lab.direct_shear(fake, 1e6, 1e-3, kn=1e9)


@pytest.mark.parametrize("name", sorted(PARAMS))
def test_time_step_columns_bound_every_tangent_the_law_produces(name):
    """Columns 0 and 1 (used by the Δt bound) are ≥ every normal and shear tangent met along a
    closure to high stress and a cyclic shear."""
    prm = lab.law_row(name, **PARAMS[name])
    c = lab.normal_closure(name, np.linspace(0.0, 200e6, 2001)[1:], **PARAMS[name])
    kn_num = np.diff(c.normal_stress) / np.diff(c.closure)
    assert np.max(kn_num) <= prm[0] * (1 + 1e-6)
    # shear tangent ∂τ_new/∂Δus of one update, at states along a cyclic shear (a finite
    # difference of the update itself: the rate-state law also relaxes in time at Δus = 0, which
    # is not a stiffness)
    law = get_law(name)
    path = np.concatenate([np.linspace(0, 4e-3, 2001)[1:], np.linspace(4e-3, -4e-3, 4001)[1:]])
    r = lab.direct_shear(name, 1e6, path, velocity=1e-3, **PARAMS[name])
    worst = 0.0
    for k in range(0, len(path), 50):
        chist = np.zeros((1, N_CHIST))
        cflag = np.zeros((1, N_CFLAG), np.int8)
        chist[0, :3] = r.normal_stress[k], r.shear_stress[k], r.shear_displacement[k]
        chist[0, 4:] = r.state[k]
        cflag[0] = r.flags[k]
        du = np.diff(np.concatenate([[0.0], path]))[min(k, len(path) - 1)]
        tau = []
        for d in (du - 1e-9, du + 1e-9):
            ch, cf = chist.copy(), cflag.copy()
            update_traction(law.law_id, prm, ch, cf, 0, r.overlap[k], d, abs(du) / 1e-3, 1.0)
            tau.append(ch[0, 1])
        worst = max(worst, (tau[1] - tau[0]) / 2e-9)
    assert 0.0 < worst <= prm[1] * (1 + 1e-6)


@pytest.mark.parametrize("name", sorted(PARAMS))
def test_tangent_stiffness_matches_the_update(name):
    """The DDA-facing ``tangent_stiffness`` at a sheared state: kn_t is the derivative of the
    updated normal stress with respect to the overlap, it changes no state, and τ_limit is the
    stress a slipping contact carries (a slip step ends at τ_limit of the state it started
    from, to the step's own change of state)."""
    law = get_law(name)
    prm = lab.law_row(name, **PARAMS[name])
    chist = np.zeros((1, N_CHIST))
    cflag = np.zeros((1, N_CFLAG), np.int8)
    ov = None
    r = lab.direct_shear(name, 1e6, 2e-3, steps=400, **PARAMS[name])
    ov = r.overlap[-1]
    # rebuild the final state through the same updates
    chist[0, 0], chist[0, 1], chist[0, 2] = r.normal_stress[-1], r.shear_stress[-1], 2e-3
    chist[0, 4:] = r.state[-1]
    cflag[0] = r.flags[-1]
    before = chist.copy()
    kn_t, ks_t, tau_lim = tangent_stiffness(law.law_id, prm, chist, cflag, 0, ov)
    np.testing.assert_array_equal(chist, before)
    h = 1e-9 * ov
    sig = []
    for o in (ov - h, ov + h):
        ch, cf = chist.copy(), cflag.copy()
        update_traction(law.law_id, prm, ch, cf, 0, o, 0.0, 1.0, 1.0)
        sig.append(ch[0, 0])
    assert kn_t == pytest.approx((sig[1] - sig[0]) / (2 * h), rel=1e-5)
    assert 0.0 < ks_t <= prm[1]
    assert tau_lim == pytest.approx(abs(r.shear_stress[-1]), rel=0.02)
    unknown = tangent_stiffness(77, prm, chist, cflag, 0, ov)
    assert all(math.isnan(x) for x in unknown)
    assert math.isnan(update_traction(77, prm, chist, cflag, 0, ov, 0.0, 1.0, 1.0))


@pytest.mark.parametrize("name", sorted(PARAMS))
def test_laboratory_energy_balance(name):
    """work of the tractions = Δ stored + dissipated along a cyclic shear at constant normal
    load: the law's dissipation is consistent with what its springs store (up to the one-step
    lag of dilation's normal work, second order)."""
    path = np.concatenate([np.linspace(0, 3e-3, 1501)[1:], np.linspace(3e-3, -3e-3, 3001)[1:]])
    r = lab.direct_shear(name, 1e6, path, **PARAMS[name])
    assert np.max(np.abs(r.energy_residual)) <= 1e-4 * r.work[-1]
    assert r.dissipated[-1] > 0.0
    e = [
        elastic_energy_density(get_law(name).law_id, lab.law_row(name, **PARAMS[name]), s, t)
        for s, t in zip(r.normal_stress[-3:], r.shear_stress[-3:], strict=True)
    ]
    np.testing.assert_allclose(e, r.elastic[-3:], rtol=1e-12)


@pytest.mark.parametrize("name", sorted(PARAMS))
def test_dem_shear_box_energy_ledger_and_lab_agreement(name):
    """Each law in the DEM shear box (slab pushed across a base under its weight): the ledger
    closes, and the joint's τ(us) follows the laboratory driver's within 2 % of its peak."""
    p = PARAMS[name]
    if name == "bilinear-coulomb":  # no brittle drop (a dynamic event in the DEM, a jump in τ(u))
        p = {**p, "residual_friction": 40.0, "residual_friction_high": 28.0}
    dem = lab.dem_direct_shear(
        name, p, normal_stress=1e6, shear_displacement=2e-3, velocity=4e-3, settle=0.1, ramp=0.1
    )
    assert abs(dem.energy["relative_residual"]) < 1e-3, dem.energy
    ref = lab.direct_shear(name, 1e6, 3e-3, steps=3000, velocity=4e-3, **p)
    u = dem.shear_displacement
    live = dem.pushing & (u > 1e-5)
    tau_lab = np.interp(u[live], ref.shear_displacement, ref.shear_stress)
    err = np.max(np.abs(dem.shear_stress[live] - tau_lab)) / np.max(np.abs(ref.shear_stress))
    assert err <= 0.02, (name, err)
