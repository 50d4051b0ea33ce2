"""RBSM: scene tables, bond table, static solver (V7 rows in quick form), breaking, extremes,
the explicit bond kernel and its DEM-hook helpers."""

from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path

import numpy as np
import pytest

import rockdem
from rockdem.core.errors import SceneError
from rockdem.interactions.bonds import kawai_moduli
from rockdem.model.model import build_model
from rockdem.scene import Bond, Load, Mesh
from rockdem.solvers.rbsm import kernels as RK
from rockdem.solvers.rbsm.driver import COLLAPSE, RbsmSolver
from rockdem.solvers.rbsm.path import failure_index, first_crossing

VALIDATION_DIR = Path(__file__).resolve().parents[3] / "validation"
sys.path.insert(0, str(VALIDATION_DIR))

import rbsm_common as C  # noqa: E402


def _load(name):
    spec = importlib.util.spec_from_file_location(name, VALIDATION_DIR / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod


elastic = _load("rbsm_elasticity")


def _run(scene, t=1.0):
    model = build_model(scene)
    s = RbsmSolver(model)
    status = s.advance(t)
    return model, s, status


# ----------------------------------------------------------------------------- stiffness
def test_kawai_moduli_and_poisson_limits():
    en, es = kawai_moduli(1e9, 0.25, "stress")
    assert en == pytest.approx(1e9 / (1 - 0.0625)) and es == pytest.approx(1e9 / 1.25)
    en, es = kawai_moduli(1e9, 0.25, "strain")
    assert en == pytest.approx(1e9 * 0.75 / (1.25 * 0.5)) and es == pytest.approx(0.8e9)
    for nu in (0.5, 0.6):
        with pytest.raises(SceneError, match=r"plane strain.*ν ≥ 0.5.*incompressible"):
            kawai_moduli(1e9, nu, "strain")
    assert kawai_moduli(1e9, 0.5, "stress")[0] == pytest.approx(1e9 / 0.75)
    with pytest.raises(SceneError, match="ν > −1"):
        kawai_moduli(1e9, -1.0, "stress")


def test_poisson_half_in_plane_strain_is_refused_by_the_scene():
    with pytest.raises(SceneError, match="poisson"):
        rockdem.Material(name="clay", density=2000.0, young=1e8, poisson=0.5)
    # A bond re-checks the plane-strain limit of the materials it joins, by name.
    from rockdem.scene.scene import _validate_rbsm_tables

    scene = C.uniaxial_scene("quad", 0.5, nu=0.0, plane="strain")
    scene.materials[0].poisson = 0.5  # bypassing Material's own check
    with pytest.raises(SceneError, match=r"\[\[bond\]\] 'rock'.*plane-strain springs need ν < 0.5"):
        _validate_rbsm_tables(scene, {m.name for m in scene.materials})


def test_bond_table_series_springs_and_rigid_material():
    model = build_model(C.uniaxial_scene("quad", 0.5, E=2e9, nu=0.0))
    t = model.bonds
    rock = t.law == 0
    # Cells of 0.5 m: h = 0.5 m, kn = ks = E / h (ν = 0); rigid platens: only the cell half.
    assert np.allclose(t.h[rock], 0.25)
    assert np.allclose(t.kn[rock], 2e9 / 0.5) and np.allclose(t.ks[rock], 2e9 / 0.5)
    assert np.allclose(t.kn[~rock], 2e9 / 0.25)
    assert t.n_points == 2 * t.n_bonds
    w = t.pt_w.reshape(-1, 2).sum(axis=1)
    assert np.allclose(w, t.length)


# ----------------------------------------------------------------------------- V7 quick
@pytest.mark.parametrize("cells", ["quad", "voronoi"])
def test_uniaxial_recovers_young_modulus(cells):
    e, nu, _n, _w = elastic.uniaxial(cells, 0.0)
    assert e == pytest.approx(1e9, rel=0.02)
    assert abs(nu) < 1e-6


def test_voronoi_poisson_effect_follows_the_network_theory():
    e, nu, _n, _w = elastic.uniaxial("voronoi", 0.2)
    e_exp, nu_exp = C.network_moduli(1e9, 0.2)
    assert e == pytest.approx(e_exp, rel=0.02)
    assert nu == pytest.approx(nu_exp, abs=0.01)
    assert nu < 0.2 / 3  # the honest limit: far below the input 0.2


def test_cantilever_within_one_percent_of_timoshenko_at_eight_cells():
    ref = C.timoshenko_tip(1e3, 10.0, 1.0, 1e9, 0.0)
    d4, _, _ = elastic.cantilever(4)
    d8, _, _ = elastic.cantilever(8)
    assert d8 == pytest.approx(ref, rel=0.01)
    assert abs(d8 - ref) < abs(d4 - ref)


def test_bar_p_wave_phase_error():
    """Standalone bond kernel: −1.62 % at 10 cells per wavelength (chain dispersion −1.64 %)."""
    cph, c, _ = elastic.bar_wave(courant=0.1)
    kh = 2 * math.pi / 10
    assert cph / c - 1 == pytest.approx(math.sin(kh / 2) / (kh / 2) - 1, abs=0.003)


def test_bar_p_wave_through_the_dem_solver():
    """Dynamic RBSM (method = "dem", bonds in the explicit step): the same phase error, and the
    energy ledger balances to ~1e-8 over three periods."""
    cph, c, _, residual = elastic.bar_wave_dem(courant=0.1, residual=True)
    kh = 2 * math.pi / 10
    assert cph / c - 1 == pytest.approx(math.sin(kh / 2) / (kh / 2) - 1, abs=0.003)
    assert abs(cph / c - 1 - (-0.0162)) < 0.0005
    assert residual < 1e-7


# ----------------------------------------------------------------------------- breaking
def _bar_tension(ft, n=4, coh=math.inf):
    """A 1 × n column pulled apart by its top platen (uniform tension)."""
    scene = C.uniaxial_scene("quad", 1.0, W=1.0, H=float(n), nu=0.0, d=-1e-3)
    scene.bonds[0] = Bond(
        name="rock", between=["rock", "rock"], plane="stress", tensile_strength=ft, cohesion=coh
    )
    scene.solver = rockdem.Solver(method="rbsm", duration=1.0)
    return scene


def test_tension_failure_at_the_right_load():
    # E = 1e9, n = 4 cells of 1 m: σ = E u / H; ft = 1e5 Pa is reached at u = 4e-4 m (t = 0.4).
    model = build_model(_bar_tension(1e5))
    s = RbsmSolver(model)
    platen = model.blocks.index("platen")
    assert s.advance(0.3) == 0 and not s.events
    assert s.reactions()[platen, 1] == pytest.approx(0.75e5, rel=1e-9)
    assert s.advance(1.0) == 0
    first = s.events[0]
    assert first["mode"] == "tension"
    assert first["time"] == pytest.approx(0.4, rel=1e-9)
    # The two points of the face (equal stress) break together and the column is cut: the
    # platen carries nothing more; each part stays held by its platen.
    assert len(s.events) == 2 and s.events[1]["bond"] == first["bond"]
    assert abs(s.reactions()[platen, 1]) < 1e-7 * 1e5  # open springs keep 1e-9 of kn
    assert s.ledger()["bonds_broken"] == 1 and (s.bond_states() == 2).sum() == 1


def test_a_detached_block_is_a_collapse():
    # Hang a cell from its bond: breaking it leaves the cell under gravity with nothing holding it.
    scene = C.uniaxial_scene("quad", 1.0, W=1.0, H=1.0, nu=0.0, d=0.0)
    scene.blocks = scene.blocks[1:]  # only the top platen (driven, not moving)
    scene.bonds[1] = Bond(name="platens", between=["rock", "steel"], plane="stress",
                          tensile_strength=1e3)  # fmt: skip
    scene.loads = [Load(force=[[0.0, 0.0, 0.0], [1.0, 0.0, -2e3]], blocks=["cell1"])]
    model = build_model(scene)
    s = RbsmSolver(model)
    assert s.advance(1.0) == COLLAPSE
    assert s.events[0]["time"] == pytest.approx(0.5, rel=1e-6)
    assert "cannot carry the load" in s.failure_message(COLLAPSE)


def test_shear_break_gives_residual_friction():
    # A square on a fixed base pressed down, then pushed sideways by a driven block on its side.
    E = 1e9
    scene = rockdem.Scene(
        materials=C.materials(E, 0.0),
        blocks=[
            rockdem.Block(
                name="base",
                material="steel",
                fixed=True,
                vertices=[[-1, -1], [2, -1], [2, 0], [-1, 0]],
            ),  # fmt: skip
            rockdem.Block(
                name="pusher",
                material="steel",
                vertices=[[-1, 0.2], [0, 0.2], [0, 0.8], [-1, 0.8]],
                motion=rockdem.Motion(velocity=[[0.0, 2e-4, 0.0]]),
            ),  # fmt: skip
        ],
        meshes=[
            Mesh(material="rock", region=[[0, 0], [1, 0], [1, 1], [0, 1]], cells="quad", size=1.0)
        ],  # fmt: skip
        bonds=[
            Bond(
                name="base",
                between=["rock", "steel"],
                plane="stress",
                tensile_strength=1e9,
                cohesion=1e4,
                friction=30.0,
                residual_friction=20.0,
            ),  # fmt: skip
        ],
        loads=[Load(force=[[0.0, 0.0, -1e5]], blocks=["cell1"])],
        solver=rockdem.Solver(method="rbsm", duration=1.0, dt=0.05),
        output=C.quiet_output(),
    )
    model, s, status = _run(scene)
    assert status == 0
    assert s.events and {e["mode"] for e in s.events} <= {"shear", "tension"}
    # The base face carries the vertical load with residual friction: τ / σn = tan 20°.
    base = model.bonds.law[model.bonds.pt_bond] == 0
    on_base = base & (np.abs(model.bonds.pt_xy[:, 1]) < 1e-9)
    sn, ts = s.sn[on_base], s.ts[on_base]
    assert np.all(s.pstate[on_base] == RK.SLIP)
    assert abs(ts.sum()) / sn.sum() == pytest.approx(math.tan(math.radians(20.0)), rel=1e-6)
    assert s.ledger()["bonds_broken"] >= 1


def test_failure_index_and_first_crossing():
    ft, c, tp = np.array([1.0]), np.array([2.0]), np.array([0.5])
    assert failure_index(np.array([-1.0]), np.array([0.0]), ft, c, tp)[0] == pytest.approx(1.0)
    assert failure_index(np.array([1.0]), np.array([2.5]), ft, c, tp)[0] == pytest.approx(1.0)
    eta = first_crossing(np.array([0.0]), np.array([0.0]), np.array([-4.0]), np.array([0.0]),
                         ft, c, tp)  # fmt: skip
    assert eta[0] == pytest.approx(0.25)
    eta = first_crossing(np.zeros(1), np.zeros(1), np.zeros(1), np.array([-8.0]), ft, c, tp)
    assert eta[0] == pytest.approx(0.25)
    inf = np.array([np.inf])
    eta = first_crossing(np.zeros(1), np.zeros(1), np.array([-9.0]), np.array([9.0]), inf, inf, tp)
    assert np.isinf(eta[0])


def test_brazilian_disc_splits_through_the_centre():
    br = _load("rbsm_brazilian")
    r = br.brazilian(14)
    assert r["status"] == 0
    assert r["first_mode"] == "tension" and abs(r["first_x"]) < 0.1
    assert r["crack_spans"]
    assert 0.6 < r["ratio"] < 1.2


# ----------------------------------------------------------------------------- extremes
def test_sliver_cells_do_not_change_the_stiffness():
    # A column with one sliver row of height 1e-6 m (kept: merge_fraction = 0).
    H, W, E = 2.0, 1.0, 1e9
    region = [[0, 0], [W, 0], [W, H], [0, H]]
    scene = C.uniaxial_scene("quad", 0.5, W=W, H=H, E=E)
    meshes = [
        Mesh(name="lo", material="rock", region=[[0, 0], [W, 0], [W, 1.0], [0, 1.0]],
             cells="quad", size=0.5, merge_fraction=0.0),
        Mesh(name="sl", material="rock", region=[[0, 1.0], [W, 1.0], [W, 1.0 + 1e-6],
             [0, 1.0 + 1e-6]], cells="quad", size=0.5, merge_fraction=0.0),
        Mesh(name="hi", material="rock", region=[[0, 1.0 + 1e-6], [W, 1.0 + 1e-6], [W, H],
             [0, H]], cells="quad", size=0.5, merge_fraction=0.0),
    ]  # fmt: skip
    scene.meshes = meshes
    assert region  # the same outer outline as the plain specimen
    model, s, status = _run(scene)
    assert status == 0
    sigma = -s.reactions()[model.blocks.index("platen"), 1] / W
    # Springs in series: E_apparent = σ H / u with the sliver adding ~1e-6 of compliance.
    assert sigma * H / 1e-4 == pytest.approx(E, rel=1e-4)
    areas = model.blocks.area
    assert areas.min() < 1e-6


def test_stiffness_contrast_1e6_between_materials():
    # Two layers in series: E1 = 1e10, E2 = 1e4 Pa (contrast 1e6), 1 m each, plane stress ν = 0.
    E1, E2, W = 1e10, 1e4, 1.0
    scene = C.uniaxial_scene("quad", 0.25, W=W, H=2.0, E=E1, d=1e-6)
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
        Bond(name="soft-steel", between=["soft", "steel"], plane="stress"),
    ]
    model, s, status = _run(scene)
    assert status == 0
    sigma = -s.reactions()[model.blocks.index("platen"), 1] / W
    expected = 1e-6 / (1.0 / E1 + 1.0 / E2)
    assert sigma == pytest.approx(expected, rel=1e-6)
    # Equilibrium of every free block to round-off despite the contrast.
    S = np.zeros_like(s.u)
    p = s.p
    RK.spring_forces(p["a"], p["b"], p["ra"], p["rb"], p["normal"], p["w"], s.sn, s.ts, S)
    free = model.blocks.kind == 0
    assert np.max(np.abs(S[free, :2])) < 1e-7 * abs(sigma) * W


# ----------------------------------------------------------------------------- scene input
def test_scene_file_with_mesh_bond_and_load(tmp_path):
    text = """
[scene]
name = "toml rbsm"
[[material]]
name = "rock"
density = 2500.0
young = 1e9
poisson = 0.0
[[material]]
name = "steel"
density = 7800.0
[[block]]
name = "clamp"
material = "steel"
vertices = [[-1.0, -0.5], [0.0, -0.5], [0.0, 1.5], [-1.0, 1.5]]
fixed = true
[[mesh]]
name = "c"
material = "rock"
region = [[0.0, 0.0], [4.0, 0.0], [4.0, 1.0], [0.0, 1.0]]
cells = "quad"
size = 0.25
[[bond]]
name = "rock"
between = ["rock", "rock"]
law = "kawai"
plane = "stress"
tensile_strength = inf
[[bond]]
name = "clamp"
between = ["rock", "steel"]
plane = "stress"
[[load]]
name = "tip"
force = [[0.0, 0.0, 0.0], [1.0, 0.0, -1000.0]]
on = "edges"
region = [[3.99, -0.1], [4.1, -0.1], [4.1, 1.1], [3.99, 1.1]]
[solver]
method = "rbsm"
duration = 1.0
[output]
interval = 0.5
"""
    path = tmp_path / "cantilever.toml"
    path.write_text(text)
    scene = rockdem.load_scene(path)
    assert scene.meshes[0].cells == "quad" and scene.bonds[0].tensile_strength == math.inf
    result = rockdem.run(scene, out=tmp_path / "out")
    assert result.status == "completed"
    assert result.summary["solver"] == "rbsm"
    assert result.summary["n_bonds"] > 0 and result.summary["broken_points"] == 0
    tip = result.history["c16"]
    assert tip["y"][-1] < tip["y"][0]
    assert tip["y"][1] - tip["y"][0] == pytest.approx(0.5 * (tip["y"][-1] - tip["y"][0]))
    assert (tmp_path / "out" / "frames" / "contacts_0000.vtu").exists()
    # Bond outputs: the table (one row per bond, all intact) and the VTK bond lines.
    rows = (tmp_path / "out" / "bonds.csv").read_text().splitlines()
    assert (
        rows[0].startswith("bond,block_a,block_b,") and len(rows) == 1 + result.summary["n_bonds"]
    )
    assert all(",intact," in r for r in rows[1:])
    assert np.all(result.history["c16"]["bonds_broken"] == 0)
    assert (tmp_path / "out" / "frames" / "bonds_0000.vtu").exists()


@pytest.mark.parametrize(
    ("table", "change", "message"),
    [
        ("mesh", {"cells": "hex"}, "expected one of voronoi, quad, triangle"),
        ("mesh", {"size": -1.0}, "key 'size'"),
        ("mesh", {"seed": 1.5}, "key 'seed'"),
        ("mesh", {"min_spacing": 0.9}, "min_spacing"),
        ("mesh", {"material": "nope"}, "not a defined material"),
        ("mesh", {"sizee": 1.0}, "did you mean 'size'"),
        ("bond", {"law": "glue"}, "expected one of kawai"),
        ("bond", {"plane": "both"}, "expected one of strain, stress"),
        ("bond", {"tensile_strength": -1.0}, "expected >= 0"),
        ("bond", {"friction": 95.0}, "0 <= angle < 90"),
        ("bond", {"between": ["rock", "air"]}, "unknown material 'air'"),
        ("load", {"region": None}, "exactly one of 'region'"),
        ("load", {"on": "faces"}, "expected 'area' or 'edges'"),
    ],
)
def test_scene_tables_are_strict(table, change, message):
    data = {
        "material": [
            {"name": "rock", "density": 2500.0, "young": 1e9, "poisson": 0.1},
            {"name": "steel", "density": 7800.0},
        ],
        "mesh": [
            {
                "material": "rock",
                "region": [[0, 0], [1, 0], [1, 1], [0, 1]],
                "cells": "quad",
                "size": 0.5,
            }
        ],  # fmt: skip
        "bond": [{"name": "b", "between": ["rock", "rock"]}],
        "load": [{"force": [[0.0, 0.0, -1.0]], "region": [[0, 0], [1, 0], [1, 1]]}],
        "solver": {"method": "rbsm", "duration": 1.0},
    }
    row = data[table][0]
    for k, v in change.items():
        if v is None:
            row.pop(k)
        else:
            row[k] = v
    with pytest.raises(SceneError, match=message):
        rockdem.scene_from_dict(data, source="x.toml")


def test_bonds_are_accepted_by_every_solver_and_need_an_elastic_material():
    scene = C.uniaxial_scene("quad", 0.5)
    scene.solver = rockdem.Solver(method="dem", duration=1.0)
    scene.validate()  # dynamic RBSM
    scene.solver = rockdem.Solver(method="dda", duration=1.0)
    scene.validate()  # bonded pairs in DDA (tests/solvers/dda/test_dda_bonds.py)
    scene = C.uniaxial_scene("quad", 0.5)
    scene.bonds.append(Bond(name="steel", between=["steel", "steel"]))
    with pytest.raises(SceneError, match="both lack 'young'"):
        scene.validate()


def test_unheld_block_is_refused():
    scene = C.uniaxial_scene("quad", 0.5)
    scene.blocks = scene.blocks[:1]
    scene.blocks.append(
        rockdem.Block(name="loose", material="rock", vertices=[[5, 5], [6, 5], [6, 6], [5, 6]])
    )
    with pytest.raises(SceneError, match="'loose'.*not connected through bonds"):
        RbsmSolver(build_model(scene))


# ----------------------------------------------------------------------------- explicit kernel
def _two_cells():
    scene = C.bar_scene(2)
    model = build_model(scene)
    return model, model.bonds.point_arrays(model.blocks.centroid)


def test_bond_kernel_matches_the_static_stiffness_and_is_objective():
    model, p = _two_cells()
    npt = model.bonds.n_points
    pos = np.zeros((model.blocks.n_blocks, 3))
    pos[:, :2] = model.blocks.centroid
    u = np.zeros_like(pos)
    u[2] = [1e-7, -2e-7, 3e-7]  # first cell (after the two fixed blocks)
    pstate = np.zeros(npt, np.int8)
    phist = np.zeros((npt, RK.N_PHIST))
    frc = np.zeros_like(pos)
    retire = np.array([np.inf, np.inf])
    RK.bond_forces(npt, pos + u, p["a"], p["b"], p["ra"], p["rb"], p["normal"], p["w"], p["kn"],
                   p["ks"], p["strength"], pstate, phist, retire, frc)  # fmt: skip
    dn, ds, sn, ts = (np.zeros(npt) for _ in range(4))
    RK.point_deformation(u, p["a"], p["b"], p["ra"], p["rb"], p["normal"], dn, ds)
    z = np.zeros(npt)
    RK.point_stress(dn, ds, pstate, z, z, p["kn"], p["ks"], z, z, sn, ts)
    S = np.zeros_like(u)
    RK.spring_forces(p["a"], p["b"], p["ra"], p["rb"], p["normal"], p["w"], sn, ts, S)
    assert np.allclose(frc, S, rtol=1e-5, atol=1e-9 * np.abs(S).max())
    # A rigid rotation of the whole assembly gives no force (total formulation, objective).
    th = 0.3
    rot = np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]])
    pos2 = pos.copy()
    pos2[:, :2] = model.blocks.centroid @ rot.T
    pos2[:, 2] = th
    frc[:] = 0.0
    e, d, nb = RK.bond_forces(npt, pos2, p["a"], p["b"], p["ra"], p["rb"], p["normal"], p["w"],
                              p["kn"], p["ks"], p["strength"], pstate, phist,
                              np.array([np.inf, np.inf]), frc)  # fmt: skip
    scale = float(np.max(p["kn"] * p["w"])) * 3.0  # force of a 1 m relative displacement
    assert np.abs(frc).max() < 1e-14 * scale and abs(e) < 1e-20 * scale and nb == 0


def test_bond_kernel_breaks_in_tension_then_retires():
    model, p = _two_cells()
    npt = model.bonds.n_points
    strength = p["strength"].copy()
    strength[:, 0] = 1e3  # ft
    pos = np.zeros((model.blocks.n_blocks, 3))
    pos[:, :2] = model.blocks.centroid
    pstate = np.zeros(npt, np.int8)
    phist = np.zeros((npt, RK.N_PHIST))
    frc = np.zeros_like(pos)
    retire = np.array([1e-3, 1e-3])
    args = (p["a"], p["b"], p["ra"], p["rb"], p["normal"], p["w"], p["kn"], p["ks"], strength)
    pos[2, 0] -= 1e-7  # the first cell moves left: −100 Pa between the cells, intact
    e, d, nb = RK.bond_forces(npt, pos, *args, pstate, phist, retire, frc)
    assert nb == 0 and e > 0
    pos[2, 0] -= 1e-5  # −1e4 Pa < −ft: the face between the cells breaks and opens
    e2, d2, nb2 = RK.bond_forces(npt, pos, *args, pstate, phist, retire, frc)
    assert nb2 == 2 and d2 > 0
    mid = (p["a"] == 2) & (p["b"] == 3)  # the face between the two cells is in tension
    assert np.all(pstate[mid] == RK.OPEN) and np.all(pstate[~mid] == RK.INTACT)
    pos[2, 0] -= 2e-3
    RK.bond_forces(npt, pos, *args, pstate, phist, retire, frc)
    assert np.all(pstate[mid] == RK.RETIRED)
    n = model.blocks.n_blocks
    codes, pt_pair, active = RK.pair_tables(p["a"], p["b"], n)
    RK.update_pair_active(pt_pair, pstate, active)
    assert not RK.bonded_pair_active(codes, active, 2 * n + 3)
    assert RK.bonded_pair_active(codes, active, 0 * n + 2)  # 'left' and the first cell
    assert not RK.bonded_pair_active(codes, active, 0 * n + 1)  # never bonded
