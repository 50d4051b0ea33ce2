"""Dynamic RBSM: bonds in the explicit DEM solver (method = "dem" with [[mesh]] and [[bond]]).

Breaking against the analytic load, no double counting of bonded faces, the energy ledger,
bit-identical restart, the rock-bridge case (cracks and slides / holds), bond outputs, and the
extremes (sliver cells, stiffness contrast 1e6, ν ≥ 0.5 in plane strain, DDA refusing bonds).
"""

from __future__ import annotations

import csv
import math
import sys
from pathlib import Path

import numpy as np
import pytest

import rockdem
from rockdem.core.codes import EQUILIBRIUM
from rockdem.core.errors import SceneError
from rockdem.model.model import build_model
from rockdem.scene import Bond, Mesh
from rockdem.solvers.accuracy import assess
from rockdem.solvers.dem.driver import DemSolver
from rockdem.solvers.rbsm import kernels as RK
from rockdem.solvers.rbsm.cells import DemBonds
from rockdem.solvers.rbsm.driver import RbsmSolver

ROOT = Path(__file__).resolve().parents[3]
sys.path.insert(0, str(ROOT / "validation"))

import rbsm_common as C  # noqa: E402

CASE = ROOT / "cases" / "rock_bridge_slope.toml"
JOINT = rockdem.Joint(name="j", law="coulomb", params={"kn": 1e9, "ks": 1e9, "friction": 30.0})


def _dem(scene, duration, **kw):
    scene.joints = [JOINT]
    scene.solver = rockdem.Solver(method="dem", duration=duration, **kw)
    scene.validate()
    return scene


def _exact_dt(model) -> float:
    """2/√λ_max of M^(-1/2) K M^(-1/2) over the free DOF (dense eigenvalues, small models)."""
    b = model.blocks
    p = model.bonds.point_arrays(b.centroid)
    n = model.bonds.n_points
    rows, cols, vals = np.zeros(36 * n, np.int64), np.zeros(36 * n, np.int64), np.zeros(36 * n)
    z = np.zeros(n)
    RK.assemble_coo(RK.spring_points(p), np.zeros(n, np.int8), z, z, 1.0, rows, cols, vals)
    nd = 3 * b.n_blocks
    K = np.zeros((nd, nd))
    np.add.at(K, (rows, cols), vals)
    free = np.repeat(b.kind == 0, 3)
    m = np.column_stack([b.mass, b.mass, b.inertia]).ravel()[free]
    s = 1.0 / np.sqrt(m)
    lam = np.linalg.eigvalsh(K[np.ix_(free, free)] * s[:, None] * s[None, :]).max()
    return 2.0 / math.sqrt(lam)


# ----------------------------------------------------------------------------- breaking
def test_tension_break_at_the_analytic_time_and_ledger_balances():
    """A 1 × 4 column (E = 1e9 Pa, cells 1 m) pulled by its platen at v = 1e-4 m/s: the uniform
    stress E v t / H reaches ft = 1e5 Pa at t = ft H / (E v) = 4 s (the stress wave of the start
    adds ρ c v = 158 Pa, 0.16 %). Both points of one face break in tension in the same step;
    the energy ledger (boundary work, bond springs, fracture) balances through the break."""
    scene = C.uniaxial_scene("quad", 1.0, W=1.0, H=4.0, nu=0.0, d=-1e-4)
    scene.bonds[0] = Bond(name="rock", between=["rock", "rock"], plane="stress",
                          tensile_strength=1e5)  # fmt: skip
    model = build_model(_dem(scene, 5.0))
    s = DemSolver(model)
    assert s.advance(3.9) == 0
    assert s.bonds.ledger(s.steps)["broken_points"] == 0
    assert s.advance(5.0) == 0
    ps, ph, _ = s.bonds.state(s.steps)
    broken = np.flatnonzero(ps != RK.INTACT)
    t_break = ph[broken, RK.PD_TBREAK]
    first = broken[t_break == t_break.min()]
    assert len(first) == 2 and first[0] // 2 == first[1] // 2  # one face, both points at once
    assert t_break.min() == pytest.approx(4.0, rel=0.005)
    assert np.all(ph[broken, RK.PD_MODE] == 1)  # tension
    # After the cut each part rings at ±ft about zero stress; the part pulled by the platen
    # also carries the platen's wave (ρ c v above that), so a second face may crack later.
    assert s.energy()["bond_fracture_dissipated"] > 0.0


def test_breaking_keeps_the_energy_ledger_exact():
    """A free 1 × 4 column whose halves move apart at ±0.1 m/s: the impulsive stress ρ c v =
    158 kPa exceeds ft = 1e5 Pa, the middle face (at least) cracks and the parts fly apart.
    Kinetic + bond spring energy + fracture dissipation stay equal to the initial kinetic
    energy to round-off (trapezoid work of the breaking points, no hand-over energy: the
    faces open)."""
    scene = C.uniaxial_scene("quad", 1.0, W=1.0, H=4.0, nu=0.0, d=0.0)
    scene.blocks = []
    scene.bonds = [Bond(name="rock", between=["rock", "rock"], plane="stress",
                        tensile_strength=1e5)]  # fmt: skip
    model = build_model(_dem(scene, 0.05))
    y = model.blocks.centroid[:, 1]
    model.velocity0[:, 1] = np.where(y > 2.0, 0.1, -0.1)
    s = DemSolver(model)
    assert s.advance(0.05) == 0
    e = s.energy()
    assert s.bonds.ledger(s.steps)["broken_points"] >= 2
    assert e["bond_fracture_dissipated"] > 1e-3 * e["initial_kinetic"]
    assert e["bond_handover_energy"] == 0.0
    assert abs(e["relative_residual"]) < 1e-9


def test_bonded_faces_are_not_counted_twice():
    """Contacts of intact bonded pairs carry nothing: a 1 × 4 column settling under gravity
    (damped to rest) matches the static RBSM solution. With the contacts counted as well
    (joint kn = bond kn here) it would settle about half as much."""
    scene = C.uniaxial_scene("quad", 1.0, W=1.0, H=4.0, nu=0.0, d=0.0)
    scene.blocks = scene.blocks[:1]  # the fixed base only
    scene.scene = rockdem.SceneInfo(name="column", gravity=[0.0, -9.81])
    static = RbsmSolver(build_model(scene))
    assert static.advance(1.0) == 0
    u_static = static.u[:, 1]
    scene = _dem(scene, 3.0, damping={"kind": "local", "factor": 0.8})
    model = build_model(scene)
    s = DemSolver(model)
    assert s.advance(3.0) == 0
    u_dem = s.pos[:, 1] - s.pos0[:, 1]
    top = int(np.argmax(model.blocks.centroid[:, 1]))
    assert u_static[top] < 0.0
    assert u_dem[top] == pytest.approx(u_static[top], rel=1e-3)
    assert s.bonds.ledger(s.steps)["broken_points"] == 0


def test_quasi_static_bonded_column_stops_at_equilibrium():
    """The unbalanced-force ratio of a bonded model counts the bond forces in its mean force
    (a fully bonded column has no active contact): quasi-static mode stops with status
    equilibrium, well before the duration, at the static RBSM settlement (within 1e-3)."""
    scene = C.uniaxial_scene("quad", 1.0, W=1.0, H=4.0, nu=0.0, d=0.0)
    scene.blocks = scene.blocks[:1]
    scene.scene = rockdem.SceneInfo(name="column", gravity=[0.0, -9.81])
    static = RbsmSolver(build_model(scene))
    assert static.advance(1.0) == 0
    scene = _dem(
        scene, 10.0, damping={"kind": "local", "factor": 0.8}, mode="quasi-static",
        unbalanced_ratio=1e-5,
    )  # fmt: skip
    model = build_model(scene)
    s = DemSolver(model)
    assert s.advance(10.0) == EQUILIBRIUM
    assert s.time < 5.0
    top = int(np.argmax(model.blocks.centroid[:, 1]))
    u_dem = s.pos[top, 1] - s.pos0[top, 1]
    assert u_dem == pytest.approx(static.u[top, 1], rel=1e-3)
    assert s.ledger()["unbalanced_ratio"] < 1e-5


def test_restart_from_a_checkpoint_is_bit_identical_with_bonds():
    """Checkpoint after the bridge started breaking, restore into a fresh solver: the continued
    run equals the uninterrupted one bit for bit (positions, bond states, ledger)."""
    scene = rockdem.load_scene(CASE)
    a = DemSolver(build_model(scene))
    assert a.advance(0.0015) == 0
    state = a.checkpoint_state()
    assert state["bond_pstate"].shape == (a.bonds.n_points,)
    b = DemSolver(build_model(scene))
    b.restore_state(state)
    assert a.advance(0.03) == 0 and b.advance(0.03) == 0
    assert np.array_equal(a.pos, b.pos) and np.array_equal(a.vel, b.vel)
    for x, y in zip(a.bonds.state(a.steps), b.bonds.state(b.steps), strict=True):
        assert np.array_equal(x, y, equal_nan=True)
    assert a.energy() == b.energy()
    assert a.bonds.ledger(a.steps)["broken_points"] > 0


# ----------------------------------------------------------------------------- the case
def _bridge_run(tensile, cohesion, duration=1.0):
    scene = rockdem.load_scene(CASE)
    for bond in scene.bonds:
        if bond.name == "bridge-rock":
            bond.tensile_strength = tensile
            bond.cohesion = cohesion
    scene.solver.duration = duration
    model = build_model(scene)
    s = DemSolver(model)
    assert s.advance(duration) == 0
    k = model.blocks.index("block")
    return s, s.pos[k, :2] - s.pos0[k]


def test_rock_bridge_cracks_in_tension_and_the_block_slides():
    """Case values: the bridge's tensile capacity ft × 0.4 m = 8 kN/m is below the horizontal
    pull of the out-of-balance weight, 14.8 kN/m (see the case file): the bridge cracks, first
    in tension, and the block then slides down the 35° joint like the free block,
    d = a t²/2 with a = g (sin 35° − cos 35° tan 30°) = 0.987 m/s² (1 %; measured +0.4 %)."""
    s, d = _bridge_run(2e4, 1e5)
    led = s.bonds.ledger(s.steps)
    ps, ph, _ = s.bonds.state(s.steps)
    first = np.nanargmin(ph[:, RK.PD_TBREAK])
    assert ph[first, RK.PD_MODE] == 1  # the first crack is a tension crack
    assert ph[first, RK.PD_TBREAK] < 0.01
    assert led["broken_points_tension"] > led["broken_points_shear"]
    # every bridge-rock face on one side is cracked: the block is free to move
    dist = math.hypot(*d)
    a = 9.81 * (
        math.sin(math.radians(35)) - math.cos(math.radians(35)) * math.tan(math.radians(30))
    )
    assert dist == pytest.approx(0.5 * a * 1.0**2, rel=0.01)
    assert math.degrees(math.atan2(d[1], d[0])) == pytest.approx(-35.0, abs=0.5)
    assert abs(s.energy()["relative_residual"]) < 1e-3


@pytest.mark.xfail(
    strict=True,
    reason="issue 12's chatter rule grades the cracked bridge 'check': contacts open 6.28e-4 "
    "times per contact per step (good <= 1e-4) as the block slides over the cell corners",
)
def test_rock_bridge_case_is_a_good_run():
    """A shipped case is an example of a good run (issue 19.8: with an open crack foot the
    bridge fell onto one cell corner, overlap 0.117 of the cell, 3.9 of its contact length)."""
    s, d = _bridge_run(2e4, 1e5)
    summary = {"status": "completed", "solver": "dem", "mode": "dynamic"}
    summary.update(s.ledger(), energy=s.energy())
    assert summary["max_overlap_to_size"] < 1e-3 and summary["max_overlap_to_length"] < 1e-2
    assert assess(summary)["verdict"] == "good", assess(summary)


def test_rock_bridge_holds_when_strong():
    """ft = 2 MPa, c = 10 MPa: capacity 800 kN/m, 3.9 × the most the bridge can be asked to
    carry (all of the down-slope weight W sin 35° = 103 kN/m, doubled by the sudden loading):
    no bond breaks and the block only moves elastically (< 0.1 mm)."""
    s, d = _bridge_run(2e6, 1e7, duration=0.3)
    assert s.bonds.ledger(s.steps)["broken_points"] == 0
    assert math.hypot(*d) < 1e-4
    assert abs(s.energy()["relative_residual"]) < 1e-6


def test_bond_outputs(tmp_path):
    """bonds.csv (one row per bond), VTK bond lines with state and forces, the history column
    bonds_broken and the summary counts."""
    import meshio

    scene = rockdem.load_scene(CASE)
    scene.solver.duration = 0.02
    scene.output.interval = 0.01
    scene.output.figure = False
    result = rockdem.run(scene, out=tmp_path)
    s = result.summary
    assert s["n_bonds"] == 38 and s["n_bond_points"] == 76
    assert s["broken_points"] == s["broken_points_tension"] + s["broken_points_shear"] > 0
    assert "bond_elastic" in s["energy"] and "bond_handover_energy" in s["energy"]
    with open(tmp_path / "bonds.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 38
    assert {r["state"] for r in rows} <= {"intact", "partly_broken", "broken"}
    broken = [r for r in rows if r["state"] == "broken"]
    assert broken and all(float(r["break_time_1"]) <= 0.02 for r in broken)
    assert sum((r["mode_1"] != "") + (r["mode_2"] != "") for r in rows) == s["broken_points"]
    frame = meshio.read(tmp_path / "frames" / "bonds_0002.vtu")
    assert frame.cells[0].type == "line" and len(frame.cells[0].data) == 38
    state = frame.cell_data["state"][0]
    assert (state == 2).sum() == len(broken)
    assert "normal_force" in frame.cell_data and "shear_force" in frame.cell_data
    assert (tmp_path / "frames" / "bonds.pvd").exists()
    h = result.history
    counts = np.array([h[n]["bonds_broken"] for n in h.names])  # (blocks, times)
    assert counts[:, 0].sum() == 0 and counts[:, -1].sum() == 2 * s["broken_points"]


# ----------------------------------------------------------------------------- extremes
def test_sliver_cells_in_the_explicit_solver():
    """A column with a sliver row 1e-6 m high (kept): Δt falls with the sliver's mass (the bound
    stays below the exact 2/√λ_max) and the run is stable with a balanced ledger."""
    W, H = 1.0, 2.0
    scene = C.uniaxial_scene("quad", 0.5, W=W, H=H, nu=0.0, d=0.0)
    scene.blocks = scene.blocks[:1]
    scene.scene = rockdem.SceneInfo(name="sliver", gravity=[0.0, -9.81])
    scene.meshes = [
        Mesh(name="lo", material="rock", region=[[0, 0], [W, 0], [W, 1.0], [0, 1.0]],
             cells="quad", size=0.5, merge_fraction=0.0),
        Mesh(name="sl", material="rock", region=[[0, 1.0], [W, 1.0], [W, 1.0 + 1e-6],
             [0, 1.0 + 1e-6]], cells="quad", size=0.5, merge_fraction=0.0),
        Mesh(name="hi", material="rock", region=[[0, 1.0 + 1e-6], [W, 1.0 + 1e-6], [W, H],
             [0, H]], cells="quad", size=0.5, merge_fraction=0.0),
    ]  # fmt: skip
    model = build_model(_dem(scene, 1.0))
    assert model.blocks.area.min() < 1e-6
    dt_bonds = DemBonds(model).critical_time_step()
    exact = _exact_dt(model)
    assert dt_bonds <= exact and dt_bonds > 0.05 * exact
    s = DemSolver(model)
    assert s.advance(2000 * s.dt) == 0
    assert abs(s.energy()["relative_residual"]) < 1e-6
    assert np.all(np.isfinite(s.pos))


def test_stiffness_contrast_1e6_in_the_explicit_solver():
    """Two bonded layers, E = 1e10 and 1e4 Pa: the step follows the stiff layer (bound below
    the exact one), the free vibration stays stable and the ledger balances."""
    E1, E2, W = 1e10, 1e4, 1.0
    scene = C.uniaxial_scene("quad", 0.25, W=W, H=2.0, E=E1, d=0.0)
    scene.blocks = scene.blocks[:1]
    scene.materials.append(rockdem.Material(name="soft", density=2000.0, young=E2, poisson=0.0))
    scene.meshes = [
        Mesh(name="hard", material="rock", region=[[0, 0], [W, 0], [W, 1], [0, 1]], cells="quad",
             size=0.25),
        Mesh(name="soft", material="soft", region=[[0, 1], [W, 1], [W, 2], [0, 2]], cells="quad",
             size=0.25),
    ]  # fmt: skip
    scene.bonds += [
        Bond(name="soft", between=["soft", "soft"], plane="stress"),
        Bond(name="soft-rock", between=["soft", "rock"], plane="stress"),
    ]
    model = build_model(_dem(scene, 1.0))
    dt_bonds = DemBonds(model).critical_time_step()
    exact = _exact_dt(model)
    assert dt_bonds <= exact and dt_bonds > 0.05 * exact
    free = model.blocks.kind == 0
    model.velocity0[free, 1] = 1e-3 * np.sin(np.pi * model.blocks.centroid[free, 1] / 2.0)
    s = DemSolver(model)
    assert s.advance(3000 * s.dt) == 0
    assert abs(s.energy()["relative_residual"]) < 1e-8
    soft = np.array([n.startswith("soft") for n in model.blocks.names])
    assert np.max(np.abs(s.pos[soft, 1] - s.pos0[soft, 1])) > 0.0


@pytest.mark.parametrize("method", ["rbsm", "dem"])
def test_poisson_half_in_plane_strain_is_refused_for_every_bonded_solver(method):
    from rockdem.scene.scene import _validate_rbsm_tables

    scene = C.uniaxial_scene("quad", 0.5, nu=0.0, plane="strain")
    scene.solver = rockdem.Solver(method=method, duration=1.0)
    scene.materials[0].poisson = 0.5  # bypassing Material's own check
    with pytest.raises(SceneError, match=r"\[\[bond\]\] 'rock'.*plane-strain springs need ν < 0.5"):
        _validate_rbsm_tables(scene, {m.name for m in scene.materials})


def test_resume_of_a_bonded_run_gives_the_same_files(tmp_path, monkeypatch):
    """The rock-bridge case cut at its 3rd mid-run checkpoint (bonds breaking meanwhile) and
    resumed: history, bonds.csv, frames (blocks and bond lines) and summary equal the
    uninterrupted run's byte for byte."""
    import json

    import rockdem.io.checkpoint as ck
    from rockdem.runner import runner
    from rockdem.runner.runner import EXECUTION_FIELDS

    scene = rockdem.load_scene(CASE)
    scene.solver.duration = 0.02
    scene.output.interval = 0.005
    scene.output.figure = False
    runner.run(scene, out=tmp_path / "ref")
    scene.output.checkpoint = rockdem.scene.scene.Checkpoints(every_steps=200)
    original = ck.write_checkpoint
    count = {"n": 0}

    def write_then_stop(*args, **kw):
        original(*args, **kw)
        count["n"] += 1
        if count["n"] == 3:
            raise KeyboardInterrupt

    monkeypatch.setattr(ck, "write_checkpoint", write_then_stop)
    with pytest.raises(KeyboardInterrupt):
        runner.run(scene, out=tmp_path / "cut")
    monkeypatch.setattr(ck, "write_checkpoint", original)
    result = runner.run(scene, out=tmp_path / "cut", resume=True)
    assert result.summary["resumed_from_step"] == 600
    assert result.summary["broken_points"] > 0
    for name in ("history.csv", "bonds.csv"):
        assert (tmp_path / "ref" / name).read_bytes() == (tmp_path / "cut" / name).read_bytes()
    frames = sorted(p.name for p in (tmp_path / "ref" / "frames").iterdir())
    assert "bonds_0004.vtu" in frames
    assert frames == sorted(p.name for p in (tmp_path / "cut" / "frames").iterdir())
    for name in frames:
        a = (tmp_path / "ref" / "frames" / name).read_bytes()
        assert a == (tmp_path / "cut" / "frames" / name).read_bytes(), name

    def summary(folder):
        data = json.loads((folder / "summary.json").read_text())
        return {k: v for k, v in data.items() if k not in EXECUTION_FIELDS}

    assert summary(tmp_path / "ref") == summary(tmp_path / "cut")


def test_a_non_finite_bond_stress_is_named():
    """A non-finite bond stress stops the step (UNSTABLE_NAN) and the message names the bond's
    two blocks, not a joint law."""
    from rockdem.core import codes

    model = build_model(rockdem.load_scene(CASE))
    s = DemSolver(model)
    assert s.advance(10 * s.dt) == codes.OK
    s.bonds.arrays[RK.B_KN][0] = np.nan  # a corrupted stiffness: σn is NaN
    assert s.advance(12 * s.dt) == codes.UNSTABLE_NAN
    msg = s.failure_message(codes.UNSTABLE_NAN)
    a, b = (model.blocks.names[i] for i in model.bonds.block[0])
    assert f"the stress of the bond between blocks '{a}' and '{b}' is not finite" in msg
    assert s.steps == 10  # the failing step was undone
