"""Water pressure below a phreatic surface (rockdem.interactions.water): closed forms and ledger.

Checks: Hoek & Bray's planar block (VALIDATION.md V2) gets U = ½ γw zw A on the sliding plane
and V = ½ γw zw² in the crack, at their centres of pressure, from the compiled step kernel; a
fully submerged block gets γw × area upward (buoyancy) and rises at the Archimedes
acceleration; the V2 block with a full crack slides at the limit-equilibrium acceleration; the
water potential closes the energy ledger; bad input is one clear error.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import block, coulomb, scene

import rockdem
from rockdem.analysis.planar import plane_geometry, water_forces
from rockdem.interactions import loads as L
from rockdem.interactions.water import polygon_water
from rockdem.model.model import build_model
from rockdem.solvers.dem.driver import DemSolver

GW = 9810.0
GAMMA_ROCK = 25.5e3
G = 9.81
GEO = plane_geometry(30.0, 60.0, 30.0, crack_offset=9.0)
TOE, CRACK_BOTTOM, CRACK_TOP, CREST = GEO.vertices
ROCK = [
    [-10.0, 0.0],
    [0.0, 0.0],
    list(CRACK_BOTTOM),
    list(CRACK_TOP),
    [60.0, 30.0],
    [60.0, -10.0],
    [-10.0, -10.0],
]


def v2_scene(zw, friction=30.0, duration=0.2, water=True):
    """The V2 block on fixed rock; phreatic line from the crack water level to the toe."""
    xc, zb = CRACK_BOTTOM
    return rockdem.Scene(
        scene=rockdem.SceneInfo(name="v2", gravity=(0.0, -G)),
        materials=[rockdem.Material(name="rock", density=GAMMA_ROCK / G)],
        joints=[coulomb(kn=1e10, ks=1e10, friction=friction)],
        blocks=[
            block("slide", [list(p) for p in GEO.vertices]),
            block("rock", ROCK, fixed=True),
        ],
        solver=rockdem.Solver(method="dem", duration=duration),
        output=rockdem.Output(
            interval=duration / 4, figure=False, contacts=False, checkpoint="none"
        ),
        water=rockdem.Water(surface=[[0.0, 0.0], [xc, zb + zw]], unit_weight=GW) if water else None,
    )


def kernel_load(solver):
    """Force and moment the compiled step kernel applies at t = 0 (frc starts from zero)."""
    frc = np.zeros_like(solver.frc)
    lacc = np.zeros(L.N_LACC)
    la = solver.loads
    L.apply_loads(
        0, solver.pos, solver.model.blocks.kind, solver.model.blocks.radius, frc, la.lcfg,
        lacc, la.outline_offsets, la.outline_body, la.surface, la.bolt_blocks, la.bolt_par,
        la.bolt_state.copy(),
    )  # fmt: skip
    return frc, lacc


@pytest.mark.parametrize("zw", [GEO.crack_depth, 7.0, 2.5])
def test_hoek_bray_uplift_and_crack_force_from_the_step_kernel(zw):
    solver = DemSolver(build_model(v2_scene(zw)))
    frc, _ = kernel_load(solver)
    U, V = water_forces(zw, GEO.plane_length, GW)
    psi = math.radians(30.0)
    # Uplift normal to the plane (up and out of the slope), crack force toward −x.
    expected = np.array([-U * math.sin(psi) - V, U * math.cos(psi)])
    assert np.allclose(frc[0, :2], expected, rtol=1e-12, atol=1e-6 * U)
    # Moment about the centroid: U at A/3 from the crack bottom, V at zw/3 above it.
    c = solver.pos[0, :2]
    pu = np.array(CRACK_BOTTOM) + (np.array(TOE) - np.array(CRACK_BOTTOM)) / 3.0
    pv = np.array(CRACK_BOTTOM) + np.array([0.0, zw / 3.0])
    fu = np.array([-U * math.sin(psi), U * math.cos(psi)])
    fv = np.array([-V, 0.0])

    def cross(r, f):
        return r[0] * f[1] - r[1] * f[0]

    m = cross(pu - c, fu) + cross(pv - c, fv)
    assert math.isclose(frc[0, 2], m, rel_tol=1e-10, abs_tol=1e-9 * U * GEO.plane_length)
    # The fixed rock gets no water force.
    assert np.all(frc[1] == 0.0)
    # Hoek & Bray's own numbers for the full crack (zw = z = 14.8038 m, A = 30.3923 m).
    if zw == GEO.crack_depth:
        assert math.isclose(zw, 14.8038, abs_tol=5e-5)
        assert math.isclose(U, 0.5 * 9810 * 14.8038 * 30.3923, rel_tol=1e-5)


def test_polygon_water_buoyancy_and_potential():
    sq = [[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]]
    r = polygon_water(sq, [[-10.0, 5.0], [10.0, 5.0]], GW)
    assert np.allclose(r["force"], [0.0, GW * 2.0], rtol=1e-14, atol=1e-9)
    assert abs(r["moment"]) < 1e-9 * GW
    assert math.isclose(r["potential"], GW * 2.0 * (5.0 - 0.5), rel_tol=1e-14)
    # Clockwise input, tilted surface through a kink: same load as the CCW ring.
    tri = [[0.0, 0.0], [3.0, 0.5], [1.0, 2.0]]
    surf = [[-1.0, 1.0], [1.5, 2.5], [4.0, 0.2]]
    a = polygon_water(tri, surf, GW)
    b = polygon_water(tri[::-1], surf, GW)
    assert np.allclose(a["force"], b["force"], rtol=1e-13)
    assert math.isclose(a["moment"], b["moment"], rel_tol=1e-12)


def test_submerged_kinked_surface_matches_quadrature():
    """A polygon cut by a kinked surface: resultant equals −∮ p n dl by dense quadrature."""
    poly = np.array([[0.0, 0.0], [3.0, -0.5], [4.0, 1.5], [1.0, 2.5], [-0.5, 1.2]])
    surf = np.array([[-2.0, 0.5], [1.2, 2.2], [2.5, 1.0], [6.0, 1.8]])
    r = polygon_water(poly, surf, GW, centre=(1.0, 1.0))
    f = np.zeros(2)
    m = 0.0
    n_q = 20000
    s = (np.arange(n_q) + 0.5) / n_q
    for k in range(len(poly)):
        p, q = poly[k], poly[(k + 1) % len(poly)]
        pts = p + s[:, None] * (q - p)
        h = np.maximum(0.0, np.interp(pts[:, 0], surf[:, 0], surf[:, 1]) - pts[:, 1])
        d = q - p
        n = np.array([d[1], -d[0]]) / np.hypot(*d)
        dl = np.hypot(*d) / n_q
        df = -GW * h[:, None] * n[None, :] * dl
        f += df.sum(0)
        m += np.sum((pts[:, 0] - 1.0) * df[:, 1] - (pts[:, 1] - 1.0) * df[:, 0])
    assert np.allclose(r["force"], f, rtol=1e-6)
    assert math.isclose(r["moment"], m, rel_tol=1e-6)


def floating_scene(density, omega=0.0, duration=2.0, level=0.8):
    return rockdem.Scene(
        scene=rockdem.SceneInfo(name="float", gravity=(0.0, -G)),
        materials=[rockdem.Material(name="rock", density=density)],
        joints=[coulomb()],
        blocks=[block("b", [[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]], omega=omega)],
        solver=rockdem.Solver(method="dem", duration=duration, dt=1e-4),
        output=rockdem.Output(
            interval=duration / 20, figure=False, contacts=False, checkpoint="none"
        ),
        water=rockdem.Water(surface=[[-5.0, level], [5.0, level]]),
    )


def test_fully_submerged_light_block_rises_at_archimedes_acceleration():
    # ρ = 800 kg/m³ under 5 m of water: a = (ρw/ρ − 1) g while fully submerged.
    r = rockdem.run(floating_scene(800.0, duration=0.5, level=6.0))
    h = r.history["b"]
    a = (GW / 800.0 - G) * 1.0
    rise = h["y"] - h["y"][0]
    t = h["time"]
    # The leapfrog starts from v(−Δt/2) = 0, so under a constant force it gives exactly
    # x_n = ½ a t (t + Δt): the force is γw A − ρ g A to round-off.
    dt = r.summary["dt"]
    assert np.allclose(rise, 0.5 * a * t * (t + dt), rtol=1e-9, atol=1e-12)
    assert np.allclose(rise[1:], 0.5 * a * t[1:] ** 2, rtol=dt / t[1] + 1e-9)
    assert abs(r.summary["energy"]["relative_residual"]) < 1e-12


@pytest.mark.parametrize("omega", [0.0, 1.0])
def test_bobbing_block_closes_the_energy_ledger(omega):
    """A floating block oscillating through the surface (and spinning): the water's potential
    Φ(t) − Φ(0) closes the ledger, and the heave period is 2π √(ρ h / (ρw g))."""
    r = rockdem.run(floating_scene(600.0, omega=omega))
    e = r.summary["energy"]
    assert "water_potential" in e
    assert abs(e["relative_residual"]) < 1e-9, e
    if omega == 0.0:
        y = r.history["b"]["y"]
        # Equilibrium draft 0.6 m below a surface at 0.8 m: centroid at 0.7 m, released at 0.5.
        assert math.isclose(0.5 * (y.max() + y.min()), 0.7, abs_tol=2e-3)
        t_min = r.history.time[np.argmin(y[5:]) + 5]
        period = 2.0 * math.pi * math.sqrt(600.0 * 1.0 / GW)  # ρ h / (ρw g), ρw g = γw
        assert abs(t_min - period) <= 0.1 + 1e-9  # history sampled every 0.1 s


def test_v2_block_with_full_crack_slides_at_the_limit_equilibrium_acceleration():
    """c = 0, φ = 20°, crack full: a = [W sinψ + V cosψ − (W cosψ − U − V sinψ) tanφ] / m."""
    zw = GEO.crack_depth
    r = rockdem.run(v2_scene(zw, friction=20.0))
    U, V = water_forces(zw, GEO.plane_length, GW)
    W = GAMMA_ROCK * GEO.area
    psi, phi = math.radians(30.0), math.radians(20.0)
    n_eff = W * math.cos(psi) - U - V * math.sin(psi)
    drive = W * math.sin(psi) + V * math.cos(psi)
    a = (drive - n_eff * math.tan(phi)) / (W / G)
    h = r.history["slide"]
    d = np.hypot(h["x"] - h["x"][0], h["y"] - h["y"][0])
    expected = 0.5 * a * h["time"][-1] ** 2
    assert math.isclose(d[-1], expected, rel_tol=0.01), (d[-1], expected)
    assert r.summary["energy"]["water_potential"] < 0.0  # the water did work on the block


def test_water_scene_keys_are_strict_and_documented_errors():
    from rockdem.core.errors import SceneError
    from rockdem.scene.toml import scene_from_dict

    base = {
        "scene": {"gravity": [0.0, -9.81]},
        "material": [{"name": "rock", "density": 2500.0}],
        "joint": [{"name": "j", "law": "coulomb", "kn": 1e9, "ks": 1e9, "friction": 30.0}],
        "block": [{"name": "b", "material": "rock", "vertices": [[0, 0], [1, 0], [1, 1]]}],
        "solver": {"method": "dem", "duration": 0.1},
    }
    ok = scene_from_dict({**base, "water": {"surface": [[0.0, 1.0], [2.0, 1.5]]}}, "s.toml")
    assert ok.water.unit_weight == 9810.0
    with pytest.raises(SceneError, match=r"s.toml: \[water\]: unknown key 'unit_wieght'"):
        scene_from_dict(
            {**base, "water": {"surface": [[0, 1], [2, 1]], "unit_wieght": 1}}, "s.toml"
        )
    with pytest.raises(SceneError, match="strictly increasing"):
        scene_from_dict({**base, "water": {"surface": [[0, 1], [0, 2]]}}, "s.toml")
    with pytest.raises(SceneError, match=r"gravity = \[0.0, -g\]"):
        scene_from_dict(
            {**base, "scene": {"gravity": [1.0, -9.81]}, "water": {"surface": [[0, 1], [1, 1]]}}
        )
    with pytest.raises(SceneError, match="DEM and DDA solvers only"):
        scene_from_dict(
            {
                **base,
                "solver": {"method": "rbsm", "duration": 0.1},
                "water": {"surface": [[0, 1], [1, 1]]},
            }
        )


def test_no_water_means_no_water_terms():
    s = scene([block("b", [[0, 0], [1, 0], [1, 1], [0, 1]])], duration=0.01)
    r = rockdem.run(s)
    assert "water_potential" not in r.summary["energy"]
    assert DemSolver(build_model(s)).loads.lcfg[L.L_HAS_WATER] == 0.0


@pytest.mark.parametrize(
    ("name", "slide"), [("v2_wet_bolted.toml", "slide"), ("v2_domain_wet_bolted.toml", "block2")]
)
def test_v2_toml_example_applies_hoek_bray_u_v_and_t(name, slide):
    """tests/data/v2_*wet_bolted.toml (the examples given to the strength-reduction cases): at
    t = 0 the step kernel applies U, V and the bolt force T = 1000 kN/m at 36° from the plane's
    normal, i.e. the loads of Hoek & Bray's formula, exactly."""
    from pathlib import Path

    from rockdem.scene.toml import load_scene

    s = load_scene(Path(__file__).resolve().parents[1] / "data" / name)
    solver = DemSolver(build_model(s))
    k = solver.model.blocks.index(slide)
    frc, lacc = kernel_load(solver)
    frc[0] = frc[k]
    U, V = water_forces(GEO.crack_depth, GEO.plane_length, GW)
    T = 1.0e6
    psi, theta_t = math.radians(30.0), math.radians(36.0)
    normal = np.array([-math.sin(psi), math.cos(psi)])  # out of the plane, into the block
    up_dip = np.array([math.cos(psi), math.sin(psi)])
    bolt = T * (-math.cos(theta_t) * normal + math.sin(theta_t) * up_dip)
    expected = U * normal + np.array([-V, 0.0]) + bolt
    assert np.allclose(frc[0, :2], expected, rtol=1e-9, atol=1e-9 * U)
    # Initial bolt energy: T² / (2 k) per metre.
    # (ℓ(0) − ℓ0 is round-off: anchors are rebuilt from centroid + body offset.)
    assert math.isclose(lacc[L.P_BOLT_ELASTIC0], T**2 / (2 * 1e9), rel_tol=1e-10)


def test_contacts_carry_the_effective_normal_force_at_equilibrium():
    """V2 block, crack full, φ = 60° (it holds), at quasi-static equilibrium: the sliding-plane
    contacts carry N' = W cos ψ − U − V sin ψ (effective stress σ' = σ − p) and the crack,
    pushed open by V, carries nothing."""
    zw = GEO.crack_depth
    s = v2_scene(zw, friction=60.0, duration=5.0)
    s.solver = rockdem.Solver(
        method="dem",
        duration=5.0,
        damping={"kind": "local", "factor": 0.8},
        mode="quasi-static",
        unbalanced_ratio=1e-6,
    )
    solver = DemSolver(build_model(s))
    from rockdem.core import codes

    assert solver.advance(5.0) == codes.EQUILIBRIUM
    c = solver.contacts()
    psi = math.radians(30.0)
    n = np.array([-math.sin(psi), math.cos(psi)])
    on_plane = np.abs(c["normal"] @ n) > 0.999
    normal_force = float(np.sum(c["normal_stress"][on_plane] * c["length"][on_plane]))
    U, V = water_forces(zw, GEO.plane_length, GW)
    W = GAMMA_ROCK * GEO.area
    n_eff = W * math.cos(psi) - U - V * math.sin(psi)
    assert math.isclose(normal_force, n_eff, rel_tol=1e-4), (normal_force, n_eff)
    assert np.all(c["normal_stress"][~on_plane] == 0.0)
