"""Barton–Bandis joint law: PHYSICS.md §5 worked example, closure, reversal, aperture, extremes,
and a DEM shear box against the laboratory driver."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import block, rect

import rockdem
import rockdem.lab as lab
from rockdem.core.errors import SceneError
from rockdem.core.layout import CH_LAW, N_CFLAG, N_CHIST
from rockdem.laws import get_law
from rockdem.laws.barton_bandis import (
    DELTA_P,
    JCSN,
    JRCN,
    KN_MAX,
    KS,
    SIG_STAR,
    barton_bandis_update,
    peak_displacement,
    peak_strength,
    scale_corrected,
)
from rockdem.model.model import build_model, critical_time_step

#: PHYSICS.md §5: JRC0 = 10, JCS0 = 100 MPa, φr = 28°, L0 = 0.1 m, Ln = 1 m.
WORKED = dict(jrc=10.0, jcs=100e6, residual_friction=28.0, sample_length=0.1, block_length=1.0)
#: Closure and stiffness: Kni = 10 MPa/mm, Vm = 0.3 mm, ks = 100 MPa/mm.
STIFF = dict(kni=1e10, vm=3e-4, ks=1e11)
BB = {**WORKED, **STIFF}


def _row(**kw):
    law = get_law("barton-bandis")
    return law.pack(law.validate({**BB, **kw}, "[[joint]] 'bb'"))


# --------------------------------------------------------------------------- worked example
def test_scale_correction_and_peak_displacement_of_physics_md():
    jrcn, jcsn = scale_corrected(10.0, 100e6, 0.1, 1.0)
    assert jrcn == pytest.approx(6.31, abs=0.005)
    assert jcsn == pytest.approx(50.1e6, abs=0.05e6)
    assert peak_displacement(jrcn, 1.0) == pytest.approx(3.7e-3, abs=0.05e-3)
    prm = _row()
    assert prm[JRCN] == pytest.approx(jrcn, rel=1e-14) and prm[JCSN] == pytest.approx(jcsn)
    assert prm[DELTA_P] == pytest.approx(3.673e-3, abs=1e-6)


@pytest.mark.parametrize("sigma_n,tau_p", [(1e6, 0.80e6), (5e6, 3.41e6)])
def test_worked_example_peak_strength_from_the_laboratory_curve(sigma_n, tau_p):
    """The peak of the direct-shear curve is Barton's τp (PHYSICS.md: 0.80 and 3.41 MPa, ±0.5 %)
    and lies at δp ≈ 3.7 mm; the closed-form τp agrees to round-off."""
    dp = _row()[DELTA_P]
    path = np.union1d(np.linspace(0.0, 0.02, 4001)[1:], [dp])  # the path passes through δp
    r = lab.direct_shear("barton-bandis", normal_stress=sigma_n, shear_displacement=path, **BB)
    u_peak, t_peak = r.peak()
    assert t_peak == pytest.approx(tau_p, rel=0.005)
    exact = float(peak_strength(sigma_n, 10 * 10**-0.2, 100e6 * 10**-0.3, 28.0))
    assert t_peak == pytest.approx(exact, rel=1e-9)
    assert u_peak == pytest.approx(dp, rel=1e-12)
    assert u_peak == pytest.approx(3.7e-3, abs=0.05e-3)
    assert np.all(np.abs(r.normal_stress - sigma_n) <= 1e-9 * sigma_n)  # constant normal load
    assert np.all(r.iterations > 0)


def test_pre_peak_hardening_and_post_peak_softening_follow_barton_table():
    """Monotonic loading reproduces Barton's mobilised-JRC curve exactly (ks above its slope):
    φ_mob = φr at 0.3 δp, φr + 0.75 i at 0.6 δp, φr + i at δp, φr + 0.85 i at 2 δp, ... and
    the dilation starts once JRC_mob > 0 (δ > 0.3 δp)."""
    s = 1e6
    prm = _row()
    dp = prm[DELTA_P]
    i = math.radians(prm[JRCN] * math.log10(prm[JCSN] / s))
    phi_r = math.radians(28.0)
    r = lab.direct_shear(
        "barton-bandis", normal_stress=s, shear_displacement=12 * dp, steps=12000, **BB
    )
    for x, ratio in [(0.3, 0.0), (0.6, 0.75), (1.0, 1.0), (2.0, 0.85), (4.0, 0.70), (10.0, 0.5)]:
        tau = np.interp(x * dp, r.shear_displacement, r.shear_stress)
        assert tau == pytest.approx(s * math.tan(phi_r + ratio * i), rel=2e-3), x
    u = r.shear_displacement
    assert np.all(r.normal_displacement[u < 0.29 * dp] < 1e-12)
    assert r.normal_displacement[-1] > 0.2e-3
    # ΔV: σn stays at the target while the joint dilates, so the overlap falls by the dilation.
    assert r.overlap[0] - r.overlap[-1] == pytest.approx(r.normal_displacement[-1], rel=1e-12)


def test_dilation_rate_is_the_mobilised_dilation_angle():
    """Δv/Δu = tan(d_mob), d_mob = (JRC_mob/JRCn) i / M, at the peak and after (M = 2, 1)."""
    s = 1e6
    for m in (2.0, 1.0):
        prm = _row(damage=m)
        dp = prm[DELTA_P]
        i = math.radians(prm[JRCN] * math.log10(prm[JCSN] / s))
        r = lab.direct_shear(
            "barton-bandis", normal_stress=s, shear_displacement=3 * dp, steps=6000, damage=m, **BB
        )
        u, v = r.shear_displacement, r.normal_displacement
        for x, ratio in [(1.0, 1.0), (2.0, 0.85)]:
            k = int(np.searchsorted(u, x * dp))
            rate = (v[k + 5] - v[k - 5]) / (u[k + 5] - u[k - 5])
            assert rate == pytest.approx(math.tan(ratio * i / m), rel=0.02), (m, x)


def test_normal_closure_is_the_bandis_hyperbola_tending_to_vm():
    """σn = Kni ΔV/(1 − ΔV/Vm): closure → Vm as σn grows (to 0.99 Vm at 99 Kni Vm with a cap
    high enough); with the default cap kn_max = 100 Kni the hyperbola holds up to 0.9 Vm and
    the joint continues linearly at kn_max (the stiffness of the Δt bound)."""
    kni, vm = STIFF["kni"], STIFF["vm"]
    s = kni * vm * np.array([0.01, 0.1, 1.0, 9.0, 49.0, 99.0])
    c = lab.normal_closure("barton-bandis", s, **{**BB, "kn_max": 1e4 * kni})
    np.testing.assert_allclose(c.closure, s * vm / (kni * vm + s), rtol=1e-10)
    assert c.closure[-1] / vm == pytest.approx(0.99, rel=1e-9)
    assert np.all(np.diff(c.closure) > 0) and np.all(c.closure < vm)
    prm = _row()
    assert prm[KN_MAX] == 100 * kni
    assert prm[SIG_STAR] == pytest.approx(9 * kni * vm, rel=1e-12)
    d = lab.normal_closure("barton-bandis", [prm[SIG_STAR], prm[SIG_STAR] + 1e6], **BB)
    assert d.closure[0] == pytest.approx(0.9 * vm, rel=1e-12)
    assert d.closure[1] - d.closure[0] == pytest.approx(1e6 / (100 * kni), rel=1e-9)


def test_time_step_columns_are_the_largest_stiffnesses():
    """Columns 0 and 1 are kn_max and ks: no closure reaches a larger tangent (checked against
    a numerical derivative of the law's normal stress) and the model's Δt bound uses them."""
    prm = _row(kn_max=5e11)
    assert prm[0] == 5e11 and prm[1] == prm[KS] == 1e11
    chist = np.zeros((1, N_CHIST))
    cflag = np.zeros((1, N_CFLAG), np.int8)
    ovl = np.linspace(0.0, 2 * STIFF["vm"], 2001)
    sig = []
    for o in ovl:
        barton_bandis_update(prm, chist, cflag, 0, o, 0.0)
        sig.append(chist[0, 0])
    assert np.max(np.diff(sig) / np.diff(ovl)) <= 5e11 * (1 + 1e-9)
    j = rockdem.Joint(name="j", law="barton-bandis", params={**BB, "kn_max": 5e11})
    sc = rockdem.Scene(
        scene=rockdem.SceneInfo(name="t", gravity=(0.0, -9.81)),
        materials=[rockdem.Material(name="rock", density=2500.0)],
        joints=[j],
        blocks=[block("a", rect(0, 0, 1, 1), fixed=True), block("b", rect(0, 1, 1, 1))],
        solver=rockdem.Solver(method="dem", duration=0.01),
        output=rockdem.Output(interval=0.01, figure=False, contacts=False),
    )
    m = build_model(sc)
    assert m.max_stiffness == 5e11
    assert critical_time_step(m) > 0


# --------------------------------------------------------------------------- reversal, aperture
def _cyclic(amplitude, cycles, n=2000, **kw):
    pts = [0.0]
    for _ in range(cycles):
        pts += [amplitude, -amplitude]
    pts.append(0.0)
    path = np.concatenate(
        [np.linspace(a, b, n + 1)[1:] for a, b in zip(pts[:-1], pts[1:], strict=True)]
    )
    return lab.direct_shear(
        "barton-bandis", normal_stress=1e6, shear_displacement=path, **{**BB, **kw}
    ), n


def test_shear_reversal_unloads_elastically_and_damage_is_cumulative():
    """On reversal the joint unloads with ks; moving back to the mated position it rides down
    the asperities (strength below σn tan φr, closing), past it up the other side (opening);
    every later stroke is weaker than the first peak (roughness damage carries over)."""
    r, n = _cyclic(0.01, 2)
    tau, u, v = r.shear_stress, r.shear_displacement, r.normal_displacement
    ks = STIFF["ks"]
    k = n  # the first reversal point
    assert (tau[k + 1] - tau[k]) / (u[k + 1] - u[k]) == pytest.approx(ks, rel=1e-9)
    base = 1e6 * math.tan(math.radians(28.0))
    back = slice(n + n // 4, n + n // 2 - 10)  # first return stroke, us > 0, moving to 0
    assert np.all(np.abs(tau[back]) < base)
    assert np.all(np.diff(v[back]) < 0.0)  # closing
    beyond = slice(n + n // 2 + 100, 2 * n)  # us < 0, moving away
    assert np.all(np.abs(tau[beyond]) > base)
    assert np.all(np.diff(v[beyond]) > 0.0)  # opening again
    first_peak = np.max(np.abs(tau[: n + 1]))
    for s in range(1, 4):
        assert np.max(np.abs(tau[s * n + 1 : (s + 1) * n + 1])) < first_peak
    assert np.all(v >= -1e-15)
    # The damage (κ) only grows.
    assert np.all(np.diff(r.state[:, 1]) >= 0.0)


def test_hydraulic_aperture_is_barton_e_from_mechanical_aperture():
    """E = E0 − un and e = min(E, E²/JRC0^2.5) (µm): closure lowers it, dilation raises it."""
    e0 = 500e-6
    r = lab.direct_shear(
        "barton-bandis", normal_stress=1e6, shear_displacement=0.01, steps=2000, aperture=e0, **BB
    )
    big_e = e0 - r.overlap
    np.testing.assert_allclose(r.mechanical_aperture, big_e, rtol=1e-12)
    e_um = np.minimum(big_e * 1e6, (big_e * 1e6) ** 2 / 10.0**2.5)
    np.testing.assert_allclose(r.hydraulic_aperture, e_um * 1e-6, rtol=1e-12)
    assert r.hydraulic_aperture[-1] > r.hydraulic_aperture[0]
    c = lab.normal_closure("barton-bandis", [1e5, 1e6, 1e7], aperture=e0, **BB)
    assert np.all(np.diff(c.hydraulic_aperture) < 0.0)
    # Coulomb has no aperture.
    r2 = lab.direct_shear("coulomb", 1e6, 1e-3, kn=1e10, ks=1e10, friction=30.0, steps=10)
    assert r2.hydraulic_aperture is None


# --------------------------------------------------------------------------- extremes
@pytest.mark.parametrize("sigma_n", [1e-6, 1e-3, 1.0])
def test_vanishing_normal_stress_caps_the_log_term(sigma_n):
    """σn → 0: log10(JCS/σn) → ∞, the bracket is capped at max_friction (70°): τp/σn = tan 70°
    and the dilation angle at (70° − φr)/M, finite."""
    path = np.union1d(np.linspace(0.0, 0.01, 2001)[1:], [_row()[DELTA_P]])
    r = lab.direct_shear("barton-bandis", normal_stress=sigma_n, shear_displacement=path, **BB)
    k = int(np.argmax(r.shear_stress))
    assert r.shear_stress[k] / r.normal_stress[k] == pytest.approx(
        math.tan(math.radians(70.0)), rel=1e-9
    )
    # σn is held to what one ulp of the overlap resolves (un ≈ −u_dil ≫ the closure here)
    assert r.normal_stress[k] == pytest.approx(sigma_n, rel=1e-3)
    assert np.all(r.iterations > 0)
    assert np.all(np.isfinite(r.shear_stress)) and np.all(np.isfinite(r.normal_displacement))
    k = int(np.searchsorted(r.shear_displacement, 3.673e-3))
    rate = (r.normal_displacement[k + 5] - r.normal_displacement[k - 5]) / (
        r.shear_displacement[k + 5] - r.shear_displacement[k - 5]
    )
    assert rate == pytest.approx(math.tan(math.radians((70.0 - 28.0) / 2.0)), rel=0.02)


def test_zero_normal_stress_gives_no_strength_and_no_nan():
    r = lab.direct_shear("barton-bandis", 0.0, 0.005, steps=100, **BB)
    assert np.all(r.shear_stress == 0.0) and np.all(np.isfinite(r.overlap))


def test_normal_stress_above_jcs_gives_residual_friction():
    """σn ≥ JCSn: the log term is clamped at 0 — τ = σn tan φr beyond the toe, no dilation."""
    s = 2 * 100e6 * 10**-0.3
    r = lab.direct_shear(
        "barton-bandis",
        normal_stress=s,
        shear_displacement=0.02,
        steps=2000,
        **{**BB, "kn_max": 1e14},
    )
    assert r.peak()[1] == pytest.approx(s * math.tan(math.radians(28.0)), rel=1e-9)
    assert np.max(np.abs(r.normal_displacement)) < 1e-15


@pytest.mark.parametrize("jrc", [0.0, 20.0])
def test_roughness_extremes(jrc):
    """JRC 0: no scale effect, δp = 0 (no toe), τ = σn tan φr once elastic, no dilation, e = E.
    JRC 20: the scale correction and the capped bracket stay finite; peak = Barton's formula."""
    s = 1e6
    r = lab.direct_shear(
        "barton-bandis", normal_stress=s, shear_displacement=0.02, steps=4000, **{**BB, "jrc": jrc}
    )
    jrcn, jcsn = scale_corrected(jrc, 100e6, 0.1, 1.0)
    expected = float(peak_strength(s, jrcn, jcsn, 28.0))
    assert r.peak()[1] == pytest.approx(expected, rel=2e-3)
    assert np.all(np.isfinite(r.shear_stress)) and np.all(np.isfinite(r.normal_displacement))
    if jrc == 0.0:
        assert jrcn == 0.0 and jcsn == 100e6 and peak_displacement(jrcn, 1.0) == 0.0
        assert np.max(r.normal_displacement) < 1e-15
        np.testing.assert_allclose(r.hydraulic_aperture, r.mechanical_aperture)
        assert r.shear_stress[-1] == pytest.approx(s * math.tan(math.radians(28.0)), rel=1e-12)
    else:
        assert jrcn == pytest.approx(20 * 10**-0.4) and jcsn == pytest.approx(100e6 * 10**-0.6)
        assert r.normal_displacement[-1] > 0.0


@pytest.mark.parametrize(
    "key,value",
    [
        ("jrc", -1.0),
        ("jrc", 21.0),
        ("jcs", -5e6),
        ("jcs", 0.0),
        ("residual_friction", -3.0),
        ("kni", -1.0),
        ("vm", 0.0),
        ("ks", -1e9),
        ("sample_length", -0.1),
        ("block_length", 0.0),
        ("kn_max", 1e9),  # below kni
        ("damage", 0.0),
        ("max_friction", 20.0),  # below φr
        ("aperture", 1e-4),  # below vm
    ],
)
def test_bad_parameters_are_refused_naming_the_key(key, value):
    with pytest.raises(SceneError, match=key):
        get_law("barton-bandis").validate({**BB, key: value}, "[[joint]] 'bb'")
    with pytest.raises(SceneError, match=key):
        lab.direct_shear("barton-bandis", 1e6, 1e-3, **{**BB, key: value})


@pytest.mark.parametrize("key", ["jrc", "jcs", "residual_friction", "kni", "vm", "ks"])
def test_missing_parameters_are_refused_naming_the_key(key):
    params = {k: v for k, v in BB.items() if k != key}
    with pytest.raises(SceneError, match=f"missing key '{key}'"):
        get_law("barton-cundall").validate(params, "[[joint]] 'bb'")


def test_unmated_contact_has_residual_friction_and_no_dilation():
    """A contact born after the start (failed flag) is unmated: φr at once, no dilation."""
    r = lab.direct_shear("barton-bandis", 1e6, 0.01, steps=1000, failed=True, **BB)
    assert r.peak()[1] == pytest.approx(1e6 * math.tan(math.radians(28.0)), rel=1e-12)
    assert np.max(r.normal_displacement) < 1e-15
    assert r.state[-1, 1] > 99 * 3.67e-3  # κ set to 100 δp


def test_opening_releases_the_shear_spring():
    prm = _row()
    chist = np.zeros((1, N_CHIST))
    cflag = np.zeros((1, N_CFLAG), np.int8)
    barton_bandis_update(prm, chist, cflag, 0, 7e-5, 0.0)
    barton_bandis_update(prm, chist, cflag, 0, 7e-5, 1e-6)
    tau = chist[0, 1]
    assert tau > 0
    d = barton_bandis_update(prm, chist, cflag, 0, -chist[0, CH_LAW] - 1e-9, 0.0)
    assert chist[0, 0] == 0.0 and chist[0, 1] == 0.0 and cflag[0, 0] == 0
    assert d == pytest.approx(0.5 * tau * tau / prm[KS], rel=1e-12)


# --------------------------------------------------------------------------- DEM vs laboratory
def test_dem_block_sliding_under_constant_normal_load_follows_the_lab_curve():
    """A slab pushed across a base on a Barton–Bandis joint under its weight (σn = 1 MPa), run
    with the DEM solver, follows the laboratory driver's τ(us) within 2 % of the peak at every
    sample and the peak within 2 %; its rise follows the lab's dilation."""
    dem = lab.dem_direct_shear(
        "barton-bandis",
        BB,
        normal_stress=1e6,
        shear_displacement=8e-3,
        velocity=4e-3,
        interval=0.01,
    )
    ref = lab.direct_shear("barton-bandis", 1e6, 0.012, steps=6000, **BB)
    u = dem.shear_displacement
    live = dem.pushing & (u > 1e-5)
    tau_lab = np.interp(u[live], ref.shear_displacement, ref.shear_stress)
    peak = ref.peak()[1]
    err = np.max(np.abs(dem.shear_stress[live] - tau_lab)) / peak
    assert err <= 0.02, err
    assert np.max(dem.shear_stress) == pytest.approx(peak, rel=0.02)
    assert u[live][np.argmax(dem.shear_stress[live])] == pytest.approx(3.7e-3, abs=0.1e-3)
    dil_lab = np.interp(u[-1], ref.shear_displacement, ref.normal_displacement)
    assert dem.normal_displacement[-1] == pytest.approx(dil_lab, rel=0.02)
    assert abs(dem.energy["relative_residual"]) < 1e-3


def test_dilating_contacts_keep_their_history_at_the_default_tolerance():
    """The shear box at the default ``[contact] tolerance`` (= rounding, 0.1 mm) dilates by
    ~0.55 mm: the narrow phase keeps the joint's contacts (gap < tolerance + dilation), so
    they carry their shear displacement (= the slab's) and stay compressed at σn to the end."""
    scene = lab.dem_scene("barton-bandis", BB, shear_displacement=8e-3, velocity=4e-3)
    assert scene.contact.tolerance is None  # the scene default
    dem = lab.dem_direct_shear(
        "barton-bandis", BB, normal_stress=1e6, shear_displacement=8e-3, velocity=4e-3
    )
    assert dem.normal_displacement[-1] > 5 * 1e-4  # five times the tolerance
    live = dem.pushing & (dem.shear_displacement > 1e-4)
    slip = dem.slab_displacement[live] - dem.slab_displacement[live][0]
    us = dem.shear_displacement[live] - dem.shear_displacement[live][0]
    assert np.max(np.abs(us - slip)) < 1e-3 * us[-1]
    assert dem.normal_stress[-1] == pytest.approx(1e6, rel=0.01)


def test_dda_block_sliding_follows_the_lab_curve():
    """The same shear box with ``[solver] method = "dda"`` (the joint's own stiffness in the
    springs, the law committed once per accepted step): within 2 % of the laboratory curve,
    peak at δp, the lab's dilation. ``g2`` is lowered so that some steps are cut and redone:
    the law's history must roll back with them, so the contacts' accumulated shear
    displacement equals the slab's displacement (it would count every open–close iteration
    and every cut attempt otherwise)."""
    dda = lab.dem_direct_shear(
        "barton-bandis",
        BB,
        normal_stress=1e6,
        shear_displacement=8e-3,
        velocity=4e-3,
        interval=0.01,
        method="dda",
        solver_options=dict(g2=6e-5),
    )
    ref = lab.direct_shear("barton-bandis", 1e6, 0.012, steps=6000, **BB)
    u = dda.shear_displacement
    live = dda.pushing & (u > 1e-5)
    tau_lab = np.interp(u[live], ref.shear_displacement, ref.shear_stress)
    peak = ref.peak()[1]
    err = np.max(np.abs(dda.shear_stress[live] - tau_lab)) / peak
    assert err <= 0.02, err  # measured 0.52 %
    assert np.max(dda.shear_stress) == pytest.approx(peak, rel=0.02)
    assert u[live][np.argmax(dda.shear_stress[live])] == pytest.approx(3.7e-3, abs=0.1e-3)
    dil_lab = np.interp(u[-1], ref.shear_displacement, ref.normal_displacement)
    assert dda.normal_displacement[-1] == pytest.approx(dil_lab, rel=0.02)
    assert dda.ledger["dt_cuts"] > 0  # the rollback was exercised
    # the slab (centroid) and the joint move together up to the slab's elastic strain
    assert np.max(np.abs(u - dda.slab_displacement)) < 1e-3 * u[-1]
    assert abs(dda.energy["relative_residual"]) < 1e-6


def test_dda_overlap_indicators_include_joint_law_contacts():
    """The accuracy ledger's largest overlap covers contacts of a law other than Coulomb: after
    the shear box settles under σn = 1 MPa (no shear yet), the ledger's max overlap / block size
    (a maximum over the run) is at least the current deepest closure of the slab's contacts over
    the smaller block's size, and at most twice it (a load applied to a hardening joint from
    rest overshoots its static closure by less than a linear spring's factor 2). It was 0: law
    contacts were left out. Measured: 1.24e-4 against 1.06e-4 now."""
    from rockdem.model.model import build_model
    from rockdem.solvers import make_solver

    scene = lab.dem_scene(
        "barton-bandis", BB, normal_stress=1e6, shear_displacement=8e-3, method="dda"
    )
    solver = make_solver(build_model(scene))
    assert solver.advance(0.2) == 0
    c = solver.contacts()
    closed = c["gap"] < 0.0
    assert np.any(closed)
    sizes = np.minimum(solver.size[c["block_a"]], solver.size[c["block_b"]])
    deepest = float(np.max(-c["gap"][closed] / sizes[closed]))
    largest = solver.ledger()["max_overlap_to_size"]
    assert deepest * (1 - 1e-12) <= largest <= 2.0 * deepest
