"""Rate-and-state friction: velocity steps (one and two state variables, aging and slip laws),
spring-slider stability at kc = σn (b − a)/Dc, vanishing slip rate, extremes."""

from __future__ import annotations

import math

import numpy as np
import pytest

import rockdem.lab as lab
from rockdem.core.errors import SceneError
from rockdem.core.layout import N_CFLAG, N_CHIST
from rockdem.laws import get_law
from rockdem.laws.rate_state import S_THETA, S_V, friction, rate_state_update

SIG = 10e6
A, B, DC, V0 = 0.010, 0.015, 1e-5, 1e-6
RS = dict(kn=1e12, ks=1e12, mu0=0.6, a=A, b=B, dc=DC, v0=V0)
KC = SIG * (B - A) / DC  # 5e9 Pa/m


def _row(**kw):
    law = get_law("rate-state")
    return law.pack(law.validate({**RS, **kw}, "[[joint]] 'rs'"))


def _velocity_step(v1, v2, slip=40 * DC, n=4000, **kw):
    """Shear at v1 over ``slip`` then at v2 over ``slip``; return the result and n."""
    u1 = np.linspace(0.0, slip, n + 1)[1:]
    t1 = u1 / v1
    u = np.concatenate([u1, slip + u1])
    t = np.concatenate([t1, t1[-1] + u1 / v2])
    r = lab.direct_shear("rate-state", SIG, u, time=t, **{**RS, **kw})
    return r, n


@pytest.mark.parametrize("evolution", ["aging", "slip"])
@pytest.mark.parametrize("v1,v2", [(1e-6, 1e-5), (1e-5, 1e-7)])
def test_steady_state_friction_changes_by_a_minus_b_ln_v2_over_v1(evolution, v1, v2):
    """VALIDATION.md V6: Δμss = (a − b) ln(V2/V1) after a velocity step (± 1 %)."""
    r, n = _velocity_step(v1, v2, evolution=evolution)
    mu = r.shear_stress / r.normal_stress
    expected = (A - B) * math.log(v2 / v1)
    assert mu[-1] - mu[n] == pytest.approx(expected, rel=0.01)
    assert mu[-1] - mu[n] == pytest.approx(expected, rel=1e-6)  # the actual accuracy
    assert r.state[-1, S_V - 4] == pytest.approx(v2, rel=1e-6)  # slides at the load rate
    assert r.state[-1, S_THETA - 4] == pytest.approx(DC / v2, rel=1e-6)  # θss = Dc/V


def test_direct_effect_then_evolution_after_the_step():
    """A stiff system shows the direct effect: friction first jumps by ≈ a ln(V2/V1), then
    evolves over a few Dc to the new steady state (aging law)."""
    r, n = _velocity_step(1e-6, 1e-5, evolution="aging", ks=1e14, kn=1e14, n=40000)
    mu = r.shear_stress / r.normal_stress
    jump = np.max(mu[n:]) - mu[n]
    assert jump == pytest.approx(A * math.log(10.0), rel=0.05)
    k_peak = n + int(np.argmax(mu[n:]))
    assert r.shear_displacement[k_peak] - r.shear_displacement[n] < 0.5 * DC


def test_two_state_variables_steady_state():
    """Two state variables: Δμss = (a − b − b2) ln(V2/V1)."""
    b2, dc2 = 0.004, 4 * DC
    r, n = _velocity_step(1e-6, 1e-5, slip=200 * DC, n=8000, b2=b2, dc2=dc2)
    mu = r.shear_stress / r.normal_stress
    assert mu[-1] - mu[n] == pytest.approx((A - B - b2) * math.log(10.0), rel=0.01)
    assert r.state[-1, 1] == pytest.approx(dc2 / 1e-5, rel=1e-6)


def _spring_slider(k_ratio, evolution, slip=400 * DC, n=40000, v=V0):
    """Quasi-static spring-slider: the law's elastic spring is the machine (k = ks), the load
    point advances at v, the slider's velocity is the law's slip rate."""
    u = np.linspace(0.0, slip, n + 1)[1:]
    r = lab.direct_shear(
        "rate-state", SIG, u, velocity=v, evolution=evolution, **{**RS, "ks": k_ratio * KC}
    )
    return r.state[:, S_V - 4] / v, r.shear_stress / SIG


def _windows(vr, n_win=10):
    """Peak-to-peak of V/V_load in equal windows, from the window where sliding starts (the
    spring first loads the locked slider to μ ≈ μ0: ~100 Dc here)."""
    w = np.array_split(vr, n_win)
    amp = np.array([np.ptp(x) for x in w])
    onset = int(np.argmax([np.max(x) > 0.5 for x in w]))
    return amp[onset:]


@pytest.mark.parametrize("evolution", ["aging", "slip"])
def test_spring_slider_is_stable_above_kc(evolution):
    """k = 1.2 kc: after the loading transient the oscillation decays (every window smaller
    than the one before, by > 1000 over the run) and the slider ends sliding steadily at the
    load-point rate with μ = μss(V) = μ0."""
    vr, mu = _spring_slider(1.2, evolution)
    amp = _windows(vr)
    assert len(amp) >= 6
    assert np.all(np.diff(amp[1:]) < 0.0)
    assert amp[-1] < 1e-3 * amp[0]
    assert np.max(np.abs(vr[-len(vr) // 20 :] - 1.0)) < 1e-3
    assert mu[-1] == pytest.approx(0.6, abs=1e-5)


@pytest.mark.parametrize("evolution", ["aging", "slip"])
def test_spring_slider_stick_slips_below_kc(evolution):
    """k = 0.8 kc: the oscillation grows into sustained stick-slip — slip bursts far above the
    load rate separated by near-locked phases, with no decay to the end of the run."""
    vr, mu = _spring_slider(0.8, evolution)
    amp = _windows(vr)
    assert len(amp) >= 5
    assert np.min(amp) > 50.0  # (the first event overshoots, then a limit cycle)
    assert amp[-1] > 0.5 * amp[1]
    n = len(vr)
    late = vr[3 * n // 4 :]
    assert np.min(late) < 0.2
    assert np.ptp(mu[3 * n // 4 :]) > 0.01
    bursts = np.sum((late[1:] > 10.0) & (late[:-1] <= 10.0))
    assert bursts >= 2  # several events in the last quarter, not one transient


@pytest.mark.parametrize("k_ratio,grows", [(0.95, True), (1.05, False)])
def test_steady_sliding_is_linearly_unstable_just_below_kc(k_ratio, grows):
    """Started at steady sliding (τ = σn μ0 at V0, θ 1 % above θss), the perturbation grows
    for k = 0.95 kc and decays for 1.05 kc: the threshold is kc to within 5 %."""
    u = np.linspace(0.0, 400 * DC, 40001)[1:]
    r = lab.direct_shear(
        "rate-state",
        SIG,
        u,
        velocity=V0,
        initial_shear_stress=0.6 * SIG,
        **{**RS, "ks": k_ratio * KC, "theta0": 1.01 * DC / V0},
    )
    w = np.array_split(r.state[1:, S_V - 4] / V0, 8)
    ratio = np.ptp(w[-1]) / np.ptp(w[1])
    assert (ratio > 2.0) if grows else (ratio < 0.5), ratio


# --------------------------------------------------------------------------- vanishing rate
def test_regularised_friction_is_finite_and_odd_at_vanishing_slip_rate():
    prm = _row()
    theta = DC / V0
    assert friction(prm, 0.0, theta, theta) == 0.0
    # the regularisation acts below V ~ 2 V0 exp(−Ψ/a) (≈ 2e-32 m/s here): μ → 0 linearly,
    # where the logarithmic law would give μ → −∞ (−6.3 at 1e-300 m/s)
    mus = [friction(prm, v, theta, theta) for v in (1e-300, 1e-200, 1e-100, 1e-40, 1e-30)]
    assert all(math.isfinite(m) and m > 0.0 for m in mus)
    assert np.all(np.diff(mus) > 0.0)
    assert mus[0] < 1e-250 and mus[0] / mus[1] == pytest.approx(1e-100, rel=1e-9)
    for v in (1e-300, 1e-30):
        assert friction(prm, -v, theta, theta) == -friction(prm, v, theta, theta)
    # equals the logarithmic law at ordinary rates
    for v in (1e-9, 1e-6, 1e-3, 1.0):
        log_law = 0.6 + A * math.log(v / V0)
        assert friction(prm, v, theta, theta) == pytest.approx(log_law, rel=1e-12)


def test_hold_relaxes_without_nan_and_heals():
    """A hold (Δus = 0, time running): the spring relaxes by creep at a vanishing slip rate, τ
    falls monotonically and stays finite; the aging law heals θ ≈ θ + t, the slip law only
    through the creep slip (dθ/dt ∝ V: little)."""
    for evolution, heals in (("aging", True), ("slip", False)):
        u = np.concatenate([np.linspace(0.0, 20 * DC, 2001)[1:], np.full(2000, 20 * DC)])
        t_slide = 20 * DC / V0
        t = np.concatenate(
            [np.linspace(0, t_slide, 2001)[1:], t_slide + np.geomspace(1, 1e6, 2000)]
        )
        r = lab.direct_shear("rate-state", SIG, u, time=t, evolution=evolution, **RS)
        hold = slice(2001, None)
        assert np.all(np.isfinite(r.shear_stress)) and np.all(np.isfinite(r.state[:, :3]))
        assert np.all(np.diff(r.shear_stress[hold]) <= 0.0)
        v = r.state[hold, 2]
        assert np.all(v >= 0.0) and np.all(np.diff(v) <= 0.0) and v[-1] < 1e-6 * V0
        theta = r.state[:, 0]
        if heals:
            assert theta[-1] == pytest.approx(theta[2000] + 1e6, rel=1e-2)
        else:  # heals only through the creep slip itself: far less than t
            assert theta[2000] <= theta[-1] < theta[2000] + 1e-4 * 1e6


def test_first_update_from_rest_and_zero_time_step():
    prm = _row()
    chist = np.zeros((1, N_CHIST))
    cflag = np.zeros((1, N_CFLAG), np.int8)
    d = rate_state_update(prm, chist, cflag, 0, SIG / 1e12, 0.0, 0.0)
    assert d == 0.0 and chist[0, 1] == 0.0 and chist[0, S_THETA] == DC / V0
    d = rate_state_update(prm, chist, cflag, 0, SIG / 1e12, 1e-7, 0.0)  # Δt = 0: elastic
    assert chist[0, 1] == pytest.approx(1e12 * 1e-7) and d == pytest.approx(0.0, abs=1e-12)
    d = rate_state_update(prm, chist, cflag, 0, -1e-9, 0.0, 1.0)  # opens
    assert cflag[0, 0] == 0 and chist[0, 1] == 0.0
    assert d == pytest.approx(0.5 * (1e5) ** 2 / 1e12, rel=1e-12)


@pytest.mark.parametrize("sigma_n", [1e-6, 1.0])
def test_vanishing_normal_stress(sigma_n):
    r = lab.direct_shear("rate-state", sigma_n, 10 * DC, steps=500, **RS)
    assert np.all(np.isfinite(r.shear_stress))
    assert r.shear_stress[-1] / r.normal_stress[-1] == pytest.approx(0.6, abs=1e-3)


def test_energy_ledger_closes():
    r, _ = _velocity_step(1e-6, 1e-5)
    assert np.max(np.abs(r.energy_residual)) <= 1e-10 * r.work[-1]
    assert np.all(np.diff(r.dissipated) >= -1e-12 * r.work[-1])


# --------------------------------------------------------------------------- parameters
@pytest.mark.parametrize(
    "key,value",
    [
        ("a", 0.0),
        ("a", -0.01),
        ("b", -0.01),
        ("dc", 0.0),
        ("dc", -1e-5),
        ("v0", 0.0),
        ("mu0", -0.1),
        ("ks", -1.0),
        ("kn", 0.0),
        ("theta0", -1.0),
        ("evolution", "fast"),
        ("evolution", 1.0),
    ],
)
def test_bad_parameters_are_refused_naming_the_key(key, value):
    with pytest.raises(SceneError, match=key):
        get_law("rate-state").validate({**RS, key: value}, "[[joint]] 'rs'")


@pytest.mark.parametrize("key", ["kn", "ks", "mu0", "a", "b", "dc"])
def test_missing_parameters_are_refused_naming_the_key(key):
    with pytest.raises(SceneError, match=f"missing key '{key}'"):
        get_law("rate-state").validate({k: v for k, v in RS.items() if k != key}, "t")


def test_second_state_variable_needs_its_distance():
    with pytest.raises(SceneError, match="missing key 'dc2'"):
        get_law("rate-state").validate({**RS, "b2": 0.01}, "t")


def test_evolution_choice_is_read_by_name():
    law = get_law("rate-state")
    assert law.validate({**RS, "evolution": "slip"}, "t")["evolution"] == 1.0
    assert law.validate(RS, "t")["evolution"] == 0.0


def test_dda_refuses_rate_state_naming_the_law_the_solver_and_the_reason():
    """DDA cannot use the rate-and-state law (its implicit, dissipative step would suppress
    the stick-slip instability the law exists for): refused at build time with the joint, the
    law, the solver and the reason; the same scene with DEM builds."""
    from rockdem.model.model import build_model

    prm = dict(kn=1e10, ks=1e10, mu0=0.6, a=0.01, b=0.015, dc=1e-5)
    with pytest.raises(SceneError, match="'rate-state' cannot be used by the 'dda' solver") as e:
        build_model(lab.dem_scene("rate-state", prm, method="dda"))
    msg = str(e.value)
    assert "[[joint]] 'joint'" in msg and "stick-slip" in msg and 'method = "dem"' in msg
    assert build_model(lab.dem_scene("rate-state", prm, method="dem")).joint_law.size == 2
