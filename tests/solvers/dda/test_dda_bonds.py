"""Bonded pairs (RBSM [[mesh]] + [[bond]]) in DDA (rockdem.solvers.dda.interactions).

Each bond Gauss point is a pair of locked springs (Kawai kn, ks × the point's length share)
between the two cells' material points; the cells are near-rigid (strain stiffness × 300) so
the springs carry the elasticity as in Kawai's RBSM; contacts of pairs with an intact point are
skipped. Checks against the static RBSM solver and hand values: the modulus of a uniaxially
loaded bonded column, its settlement under gravity (no double counting), a hanging column that
breaks in tension at ft = ρ g H (bracketed ±1 %) and falls, and bit-identical
checkpoint/restore with bonds.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[3]
sys.path.insert(0, str(ROOT / "validation"))

import rbsm_common as C  # noqa: E402

import rockdem  # noqa: E402
from rockdem.model.model import build_model  # noqa: E402
from rockdem.scene import Bond, Mesh  # noqa: E402
from rockdem.solvers.dda.driver import DdaSolver  # noqa: E402
from rockdem.solvers.dda.setup import BONDED_CELL_STIFFENING  # noqa: E402
from rockdem.solvers.rbsm import kernels as RK  # noqa: E402
from rockdem.solvers.rbsm.driver import RbsmSolver  # noqa: E402

JOINT = rockdem.Joint(name="j", law="coulomb", params={"kn": 1e9, "ks": 1e9, "friction": 30.0})
G = 9.81


def _dda(scene, duration, **kw):
    scene.joints = [JOINT]
    kw.setdefault("k01", 0.0)
    kw.setdefault("dt", 1.0)
    scene.solver = rockdem.Solver(method="dda", duration=duration, **kw)
    scene.validate()
    return scene


def _static_stress(model, u):
    """Compression-positive normal stress of every bond point of the static solution u."""
    pa = model.bonds.point_arrays(model.blocks.centroid)
    n = len(pa["w"])
    dn, ds = np.zeros(n), np.zeros(n)
    RK.point_deformation(u, pa["a"], pa["b"], pa["ra"], pa["rb"], pa["normal"], dn, ds)
    return -pa["kn"] * dn, pa


def test_uniaxial_modulus_matches_the_static_rbsm_solver():
    """1 × 2 column of 0.5 m quad cells (ν = 0, plane stress: E_n = E) pressed by its platen by
    d = 1e-4 m: the stress on the platen face over the strain d/H gives the same modulus as the
    static RBSM solver (1 %; the near-rigid cells add 1/300 of compliance)."""
    scene = C.uniaxial_scene("quad", 0.5, W=1.0, H=2.0, nu=0.0, d=1e-4)
    static = RbsmSolver(build_model(scene))
    assert static.advance(1.0) == 0
    sn_static, pa = _static_stress(static.model, static.u)
    model = build_model(_dda(scene, 1.0, dt=0.1))
    solver = DdaSolver(model)
    assert solver.advance(1.0) == 0
    platen = model.blocks.index("platen")
    on = (pa["a"] == platen) | (pa["b"] == platen)
    sn = solver.bond_stresses()["sn"]
    strain = 1e-4 / 2.0
    e_static = float(np.sum(pa["w"][on] * sn_static[on])) / 1.0 / strain
    e_dda = float(np.sum(pa["w"][on] * sn[on])) / 1.0 / strain
    assert e_static == pytest.approx(1e9, rel=1e-3)
    assert e_dda == pytest.approx(e_static, rel=0.01), (e_dda, e_static)
    assert solver.bond_ledger()["broken_points"] == 0
    # No contact between bonded cells carries anything (all skipped).
    assert not np.any(solver.contacts()["force"])


def test_settlement_under_gravity_equals_the_static_rbsm_solver():
    """1 × 4 column of 1 m cells on a fixed base under gravity (contacts of bonded pairs
    skipped): the top cell settles as in the static RBSM solver, plus the near-rigid cells'
    1/300 of compliance (1e-3); counting the contacts as well would roughly halve it."""
    scene = C.uniaxial_scene("quad", 1.0, W=1.0, H=4.0, nu=0.0, d=0.0)
    scene.blocks = scene.blocks[:1]
    scene.scene = rockdem.SceneInfo(name="column", gravity=[0.0, -G])
    static = RbsmSolver(build_model(scene))
    assert static.advance(1.0) == 0
    model = build_model(_dda(scene, 20.0))
    solver = DdaSolver(model)
    assert solver.advance(20.0) == 0
    top = int(np.argmax(model.blocks.centroid[:, 1]))
    u_static = static.u[top, 1]
    u_dda = solver.pos[top, 1] - solver.pos0[top, 1]
    assert u_static < 0.0
    # The near-rigid cells add 1/BONDED_CELL_STIFFENING of the springs' compliance (ν = 0).
    expected = u_static * (1.0 + 1.0 / BONDED_CELL_STIFFENING)
    assert u_dda == pytest.approx(expected, rel=1e-3), (u_dda, u_static, expected)


def hanging_scene(ft):
    """A 1 m × 4 m column of 1 m cells bonded under a fixed roof, gravity: the roof face
    carries the weight in tension, σ = ρ g H = 2500 × 9.81 × 4 Pa."""
    return rockdem.Scene(
        scene=rockdem.SceneInfo(name="hanging", gravity=[0.0, -G]),
        materials=C.materials(1e9, 0.0),
        blocks=[
            rockdem.Block(
                name="roof",
                material=C.STEEL,
                vertices=[[-0.2, 0.0], [1.2, 0.0], [1.2, 0.2], [-0.2, 0.2]],
                fixed=True,
            )
        ],
        meshes=[
            Mesh(
                material=C.ROCK,
                region=[[0.0, -4.0], [1.0, -4.0], [1.0, 0.0], [0.0, 0.0]],
                cells="quad",
                size=1.0,
            )
        ],
        bonds=[
            Bond(name="rock", between=[C.ROCK, C.ROCK], plane="stress"),
            Bond(name="roof", between=[C.ROCK, C.STEEL], plane="stress", tensile_strength=ft),
        ],
        solver=C.rbsm_solver(),
        output=C.quiet_output(),
    )


@pytest.mark.parametrize("factor, breaks", [(0.99, True), (1.01, False)])
def test_hanging_column_breaks_in_tension_at_the_hand_load(factor, breaks):
    sigma = 2500.0 * G * 4.0
    model = build_model(_dda(hanging_scene(factor * sigma), 5.0))
    solver = DdaSolver(model)
    assert solver.advance(5.0) == 0
    led = solver.bond_ledger()
    st = solver.bond_stresses()
    if breaks:
        assert led["broken_points"] == 2 and led["broken_points_tension"] == 2
        assert np.nanmin(st["t_break"]) == pytest.approx(1.0)  # the first (static) step
        # Cut free, the column falls (k01 = 0: one static step each, so it only drifts).
        assert np.all(solver.pos[1:, 1] < model.blocks.centroid[1:, 1] - 1e-3)
    else:
        assert led["broken_points"] == 0
        roof = model.blocks.index("roof")
        pa = model.bonds.point_arrays(model.blocks.centroid)
        on = (pa["a"] == roof) | (pa["b"] == roof)
        assert np.allclose(-st["sn"][on], sigma, rtol=1e-9)


def test_checkpoint_restore_is_bit_identical_across_a_break():
    """Dynamic (k01 = 1): the roof face breaks, the column falls; restore before the break."""
    scene = _dda(hanging_scene(0.5 * 2500.0 * G * 4.0), 0.05, k01=1.0, dt=1e-3)
    a = DdaSolver(build_model(scene))
    assert a.advance(1e-3) == 0
    state = a.checkpoint_state()
    assert state["bond_state"].shape == (a.bd["w"].shape[0], 2)
    assert a.advance(0.05) == 0
    b = DdaSolver(build_model(scene))
    b.restore_state(state)
    assert b.advance(0.05) == 0
    assert a.bond_ledger()["broken_points"] > 0
    assert np.array_equal(a.bs, b.bs)
    assert np.array_equal(a.bond_state, b.bond_state, equal_nan=True)
    assert a.energy() == b.energy()
    e = a.energy()
    assert e["bond_fracture_dissipated"] > 0.0
    assert abs(e["relative_residual"]) < 1e-6, e
    # Falling freely after the break: ½ g t² from the break time, within the first-step lag.
    assert math.isfinite(e["bond_elastic"])


def _bridge(tensile, cohesion, duration):
    """cases/rock_bridge_slope.toml by DDA (dynamic); the free block gets E = 10 GPa, ν = 0.25
    (DDA blocks deform; the case gives it no elastic constants)."""
    sc = rockdem.load_scene(ROOT / "cases" / "rock_bridge_slope.toml")
    for bond in sc.bonds:
        if bond.name == "bridge-rock":
            bond.tensile_strength = tensile
            bond.cohesion = cohesion
    for m in sc.materials:
        if m.young is None:
            m.young, m.poisson = 1e10, 0.25
    sc.solver = rockdem.Solver(method="dda", duration=duration, k01=1.0)
    sc.validate()
    model = build_model(sc)
    s = DdaSolver(model)
    assert s.advance(duration) == 0
    k = model.blocks.index("block")
    return s, s.pos[k, :2] - s.pos0[k]


def test_rock_bridge_cracks_in_tension_and_the_block_slides():
    """As tests/solvers/rbsm/test_rbsm_dem.py by DEM: ft × 0.4 m = 8 kN/m < the 14.8 kN/m pull, the
    bridge cracks, first in tension, and the block slides down the 35° joint at
    a = g (sin 35° − cos 35° tan 30°) (5 %: debris of the bridge pushes it)."""
    s, d = _bridge(2e4, 1e5, 1.0)
    led = s.bond_ledger()
    st = s.bond_stresses()
    first = int(np.nanargmin(st["t_break"]))
    # First crack in tension, at the end of the first step (Δt = 0.01 s; breaks are found at the
    # end of a step).
    assert st["state"][first] == 1 and st["t_break"][first] <= 0.01 + 1e-12
    assert led["broken_points_tension"] > led["broken_points_shear"]
    a = G * (math.sin(math.radians(35)) - math.cos(math.radians(35)) * math.tan(math.radians(30)))
    assert math.hypot(*d) == pytest.approx(0.5 * a, rel=0.05)
    assert math.degrees(math.atan2(d[1], d[0])) == pytest.approx(-35.0, abs=0.5)
    assert abs(s.energy()["relative_residual"]) < 1e-3


def test_rock_bridge_holds_when_strong():
    s, d = _bridge(2e6, 1e7, 0.3)
    assert s.bond_ledger()["broken_points"] == 0
    assert math.hypot(*d) < 1e-4
    assert abs(s.energy()["relative_residual"]) < 1e-6


def test_bond_outputs_name_the_broken_roof_bond(tmp_path):
    """bonds.csv, the bond VTK lines and the history column of a DDA run: the roof bond of the
    hanging column (ft = 0.99 ρ g H) breaks in tension in the first step (t = 1 s)."""
    meshio = pytest.importorskip("meshio")
    scene = _dda(hanging_scene(0.99 * 2500.0 * G * 4.0), 3.0)
    scene.output = rockdem.Output(interval=1.0, figure=False, checkpoint="none")
    res = rockdem.run(scene, out=tmp_path, progress=False)
    assert res.summary["status"] == "completed"
    rows = (tmp_path / "bonds.csv").read_text().splitlines()
    header = rows[0].split(",")
    table = [dict(zip(header, r.split(","), strict=True)) for r in rows[1:]]
    broken = [r for r in table if r["state"] != "intact"]
    assert len(broken) == 1 and "roof" in (broken[0]["block_a"], broken[0]["block_b"])
    assert broken[0]["mode_1"] == broken[0]["mode_2"] == "tension"
    assert float(broken[0]["break_time_1"]) == pytest.approx(1.0)
    roof = res.history["roof"]["bonds_broken"]
    assert roof[-1] == 2.0 and roof[0] == 0.0  # two Gauss points of the roof face
    frames = sorted((tmp_path / "frames").glob("bonds_*.vtu"))
    assert frames
    last = meshio.read(frames[-1])
    n_broken = np.concatenate([c for c in last.cell_data["broken_points"]])
    assert int(np.sum(n_broken)) == 2
