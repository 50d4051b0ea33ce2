"""Continuously yielding joint law (Cundall & Hart 1984): bounding-strength decay, reversal,
dilation, stress-dependent stiffness, extremes."""

from __future__ import annotations

import math

import numpy as np
import pytest

import rockdem.lab as lab
from rockdem.core.errors import SceneError
from rockdem.core.layout import N_CFLAG, N_CHIST
from rockdem.laws import get_law
from rockdem.laws.continuously_yielding import S_UP, cy_update

KS = 1e10
CY = dict(kn=1e10, ks=KS, friction=30.0, initial_friction=45.0, roughness=2e-3)
PHI, PHI0, R = 30.0, 45.0, 2e-3


def _bounding_friction_from_curve(r):
    """φm (deg) observed from the τ–us curve alone, with up = us − τ/ks at the step's start.

    Between two samples Δτ = F ks Δus with F = 1 − τ/τm (first loading, r = 0), so
    τm = τ/(1 − F); on steps where τ rides on the bound (F clipped at 0) τ_new = τm itself."""
    us, tau, sig = r.shear_displacement, r.shear_stress, r.normal_stress
    f = np.diff(tau) / (KS * np.diff(us))
    tau0, tau1, s1 = tau[:-1], tau[1:], sig[1:]
    up = (us - tau / KS)[:-1]
    on_bound = f <= 0.0
    use = on_bound | (f < 0.9)
    tm = np.where(on_bound, tau1, tau0 / np.where(on_bound, 1.0, 1.0 - np.minimum(f, 0.99)))
    return np.degrees(np.arctan(tm[use] / s1[use])), up[use]


def test_bounding_friction_decays_exponentially_with_plastic_displacement():
    """φm − φ = (φm0 − φ) exp(−up/R) (VALIDATION.md V6, ± 1 %), with φm and up both measured
    from the shear curve (not read from the law's state), over up ≤ 5 R."""
    r = lab.direct_shear(
        "continuously-yielding", normal_stress=1e6, shear_displacement=0.02, steps=4000, **CY
    )
    phi_m, up = _bounding_friction_from_curve(r)
    keep = up < 5 * R
    assert keep.sum() > 500
    expected = (PHI0 - PHI) * np.exp(-up[keep] / R)
    rel = (phi_m[keep] - PHI) / expected - 1.0
    assert np.max(np.abs(rel)) <= 0.01, np.max(np.abs(rel))
    # The law's own up agrees with us − τ/ks (constant ks, monotonic loading).
    np.testing.assert_allclose(
        r.state[:, S_UP - 4], r.shear_displacement - r.shear_stress / KS, atol=1e-15
    )
    # Late in the test the joint slides at the basic friction.
    assert r.shear_stress[-1] / 1e6 == pytest.approx(math.tan(math.radians(PHI)), rel=1e-3)


def test_dilation_angle_is_phi_m_minus_phi():
    r = lab.direct_shear("continuously-yielding", 1e6, 0.01, steps=4000, **CY)
    du = np.diff(r.state[:, 1])  # plastic displacement increments
    dv = np.diff(r.normal_displacement)
    phi_m, _ = _bounding_friction_from_curve(r)
    k = np.nonzero(du > 0.5 * 2.5e-6)[0][50:60]
    # dilation of step k uses φm at the start of step k: recompute it from the state
    up0 = r.state[k, 1]
    i = np.radians(PHI0 - PHI) * np.exp(-up0 / R)
    # the overlap adjusts one step later (the normal stress of step k+1 sees it)
    np.testing.assert_allclose(dv[k + 1], np.tan(i) * du[k], rtol=1e-6)


def test_reversal_restarts_elastically():
    """After a reversal F = 1: the first reversed increment has the full stiffness ks, and the
    stiffness then falls as τ approaches the bound in the new direction."""
    a = 0.004
    path = np.concatenate([np.linspace(0, a, 1001)[1:], np.linspace(a, -a, 2001)[1:]])
    r = lab.direct_shear("continuously-yielding", 1e6, path, **CY)
    tau, us = r.shear_stress, r.shear_displacement
    k = 1000
    before = (tau[k] - tau[k - 1]) / (us[k] - us[k - 1])
    after = (tau[k + 1] - tau[k]) / (us[k + 1] - us[k])
    assert before < 0.2 * KS
    assert after == pytest.approx(KS, rel=1e-9)
    slopes = np.diff(tau[k:]) / np.diff(us[k:])
    rising = slopes[: int(np.argmax(slopes <= 0.0))]  # until τ rides on the (decaying) bound
    assert len(rising) > 100
    assert np.all(np.diff(rising) < 0.0)  # the stiffness falls continuously from ks
    assert tau[-1] < 0 and abs(tau[-1]) < 1e6 * math.tan(math.radians(PHI0))
    # the reversal factor is set to τ/τm of the new direction (≤ 0)
    assert r.state[k + 1, 2] < 0.0


def test_stress_dependent_stiffness_and_its_cap():
    """kn = kn (σn/p)^en integrated exactly: closure ΔV = p (σ/p)^(1−en)/((1−en) kn), capped at
    kn_max; ks = ks (σn/p)^es. Columns 0 and 1 are kn_max and ks_max."""
    p = 1e6
    law = get_law("continuously-yielding")
    params = {**CY, "normal_exponent": 0.5, "kn_max": 1e11, "shear_exponent": 0.5, "ks_max": 5e10}
    prm = law.pack(law.validate(params, "t"))
    assert prm[0] == 1e11 and prm[1] == 5e10
    s = np.array([1e4, 1e5, 1e6, 1e7])
    c = lab.normal_closure("continuously-yielding", s, **params)
    np.testing.assert_allclose(c.closure, p * (s / p) ** 0.5 / (0.5 * 1e10), rtol=1e-10)
    s_cap = p * (1e11 / 1e10) ** 2  # kn reaches kn_max at 100 MPa
    d = lab.normal_closure("continuously-yielding", [s_cap, s_cap + 1e6], **params)
    assert d.closure[1] - d.closure[0] == pytest.approx(1e6 / 1e11, rel=1e-8)
    r = lab.direct_shear("continuously-yielding", 4e6, 2e-6, steps=4, **params)
    ks_eff = (r.shear_stress[1] - r.shear_stress[0]) / (r.shear_displacement[1])
    assert ks_eff == pytest.approx(1e10 * 2.0, rel=1e-9)  # (4 MPa / 1 MPa)^0.5 = 2, F = 1


def test_energy_ledger_closes_with_hypoelastic_shear_spring():
    """With ks(σn) the law books the spring's non-conservative part as dissipation: along a path
    where σn varies while the joint shears back and forth, the work of the tractions (trapezoid,
    as the leapfrog counts it) = Δ elastic_energy_density + Σ dissipated, to round-off."""
    from rockdem.laws.dispatch import elastic_energy_density, update_traction

    law = get_law("continuously-yielding")
    prm = law.pack(
        law.validate({**CY, "initial_friction": PHI, "shear_exponent": 0.7, "ks_max": 1e12}, "t")
    )
    chist = np.zeros((1, N_CHIST))
    cflag = np.zeros((1, N_CFLAG), np.int8)
    n = 4000
    t = np.linspace(0.0, 1.0, n + 1)
    overlap = 1e-4 * (1.0 + 0.5 * np.sin(7 * t))
    us = 2e-4 * np.sin(3 * t * 2 * np.pi)
    update_traction(law.law_id, prm, chist, cflag, 0, overlap[0], 0.0, 1.0, 1.0)
    e0 = elastic_energy_density(law.law_id, prm, chist[0, 0], chist[0, 1])
    work = dissipated = 0.0
    slipped = False
    for k in range(1, n + 1):
        s0, t0 = chist[0, 0], chist[0, 1]
        dissipated += update_traction(
            law.law_id, prm, chist, cflag, 0, overlap[k], us[k] - us[k - 1], 1.0, 1.0
        )
        work += 0.5 * (t0 + chist[0, 1]) * (us[k] - us[k - 1])
        work += 0.5 * (s0 + chist[0, 0]) * (overlap[k] - overlap[k - 1])
        slipped |= cflag[0, 0] == 2
    e1 = elastic_energy_density(law.law_id, prm, chist[0, 0], chist[0, 1])
    assert slipped and dissipated > 0.0
    assert work == pytest.approx(e1 - e0 + dissipated, rel=1e-12, abs=1e-12 * abs(work))


def test_vanishing_normal_stress_and_open_joint():
    r = lab.direct_shear("continuously-yielding", 0.0, 1e-3, steps=100, **CY)
    assert np.all(r.shear_stress == 0.0)
    r = lab.direct_shear("continuously-yielding", 1e-3, 1e-3, steps=100, **CY)
    assert np.all(np.isfinite(r.shear_stress))
    assert np.max(r.shear_stress) <= 1e-3 * math.tan(math.radians(PHI0)) * (1 + 1e-12)
    chist = np.zeros((1, N_CHIST))
    cflag = np.zeros((1, N_CFLAG), np.int8)
    law = get_law("cy")
    prm = law.pack(law.validate(CY, "t"))
    cy_update(prm, chist, cflag, 0, 1e-4, 1e-5)
    tau = chist[0, 1]
    d = cy_update(prm, chist, cflag, 0, -1e-6, 0.0)
    assert cflag[0, 0] == 0 and chist[0, 1] == 0.0
    assert d == pytest.approx(0.5 * tau * tau / KS, rel=1e-12)


def test_unmated_contact_slides_at_basic_friction_without_dilation():
    r = lab.direct_shear("continuously-yielding", 1e6, 0.01, steps=2000, failed=True, **CY)
    assert r.shear_stress[-1] / 1e6 == pytest.approx(math.tan(math.radians(PHI)), rel=1e-6)
    assert np.max(r.normal_displacement) < 1e-12


@pytest.mark.parametrize(
    "key,value",
    [
        ("kn", -1.0),
        ("ks", 0.0),
        ("friction", -5.0),
        ("roughness", 0.0),
        ("roughness", -1e-3),
        ("initial_friction", 20.0),  # below friction
        ("normal_exponent", 1.0),
        ("normal_exponent", -0.1),
        ("reference_stress", -1.0),
    ],
)
def test_bad_parameters_are_refused_naming_the_key(key, value):
    with pytest.raises(SceneError, match=key):
        get_law("continuously-yielding").validate({**CY, key: value}, "[[joint]] 'j'")


@pytest.mark.parametrize("key", ["kn", "ks", "friction", "roughness"])
def test_missing_parameters_are_refused_naming_the_key(key):
    with pytest.raises(SceneError, match=f"missing key '{key}'"):
        get_law("continuously-yielding").validate(
            {k: v for k, v in CY.items() if k != key}, "[[joint]] 'j'"
        )


def test_stress_dependent_stiffness_needs_its_cap():
    with pytest.raises(SceneError, match="missing key 'kn_max'"):
        get_law("continuously-yielding").validate({**CY, "normal_exponent": 0.3}, "t")
    with pytest.raises(SceneError, match="missing key 'ks_max'"):
        get_law("continuously-yielding").validate({**CY, "shear_exponent": 0.3}, "t")
    with pytest.raises(SceneError, match="kn_max"):
        get_law("continuously-yielding").validate(
            {**CY, "normal_exponent": 0.3, "kn_max": 1e9}, "t"
        )
