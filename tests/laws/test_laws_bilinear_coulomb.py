"""Bilinear Mohr–Coulomb with residual envelopes: both peak lines, the residual drop, dilation
only on the low-stress line, tension, parameter checks."""

from __future__ import annotations

import math

import numpy as np
import pytest

import rockdem.lab as lab
from rockdem.core.errors import SceneError
from rockdem.laws import get_law
from rockdem.laws.bilinear_coulomb import envelope

T = math.tan
R = math.radians
BL = dict(kn=1e10, ks=1e10, friction=45.0, friction_high=30.0, transition_stress=2e6)


def _peak_and_end(sigma_n, **kw):
    r = lab.direct_shear("bilinear-coulomb", sigma_n, 0.004, steps=2000, **{**BL, **kw})
    return r.peak()[1], r.shear_stress[-1], r


@pytest.mark.parametrize("sigma_n", [0.5e6, 1e6, 2e6, 4e6, 8e6])
def test_peak_follows_the_lower_of_the_two_lines(sigma_n):
    """τp = min(σn tan φ1, c2 + σn tan φ2), c2 = σt (tan φ1 − tan φ2): continuous at σt."""
    peak, end, _ = _peak_and_end(sigma_n)
    c2 = 2e6 * (T(R(45.0)) - T(R(30.0)))
    expected = min(sigma_n * T(R(45.0)), c2 + sigma_n * T(R(30.0)))
    # the largest stress held is the last elastic one below the peak (ks Δu = 2e4 Pa steps)
    assert expected - 1e10 * 2e-6 <= peak <= expected * (1 + 1e-12)
    # default residual: a single line at φ2 through the origin
    assert end == pytest.approx(sigma_n * T(R(30.0)), rel=1e-12)


def test_residual_envelope_is_bilinear_too():
    kw = dict(
        cohesion=1e5,
        residual_friction=35.0,
        residual_friction_high=25.0,
        residual_transition_stress=3e6,
        residual_cohesion=2e4,
    )
    prm = lab.law_row("bilinear-coulomb", **BL, **kw)
    for s in (1e6, 3e6, 6e6):
        c_r2 = 2e4 + 3e6 * (T(R(35.0)) - T(R(25.0)))
        expected = min(2e4 + s * T(R(35.0)), c_r2 + s * T(R(25.0)))
        assert envelope(prm, s, 1)[0] == pytest.approx(expected, rel=1e-12)
        _, end, _ = _peak_and_end(s, **kw)
        assert end == pytest.approx(expected, rel=1e-12)


def test_dilation_only_on_the_low_stress_line():
    _, _, low = _peak_and_end(1e6, dilation=10.0)
    _, _, high = _peak_and_end(4e6, dilation=10.0)
    assert low.normal_displacement[-1] > 1e-4
    assert np.max(np.abs(high.normal_displacement)) < 1e-15


def test_tension_cutoff_and_residual_tension():
    r = lab.direct_shear("bilinear-coulomb", 0.0, 1e-4, steps=10, **BL, tension=1e5)
    assert np.all(r.shear_stress == 0.0)
    prm = lab.law_row("bilinear-coulomb", **BL, tension=1e5, cohesion=1e5)
    assert envelope(prm, -5e4, 0)[0] == pytest.approx(1e5 - 5e4 * T(R(45.0)))
    assert envelope(prm, -5e4, 1)[0] == 0.0  # residual: no cohesion, clipped at 0


def test_single_line_defaults_reduce_to_coulomb():
    """friction_high and transition_stress omitted: the same curve as the Coulomb law."""
    a = lab.direct_shear("bilinear-coulomb", 1e6, 0.002, steps=500, kn=1e10, ks=1e10, friction=33.0)
    b = lab.direct_shear("coulomb", 1e6, 0.002, steps=500, kn=1e10, ks=1e10, friction=33.0)
    np.testing.assert_array_equal(a.shear_stress, b.shear_stress)
    np.testing.assert_array_equal(a.dissipated, b.dissipated)


@pytest.mark.parametrize(
    "key,value",
    [
        ("kn", 0.0),
        ("ks", -1.0),
        ("friction", -1.0),
        ("friction_high", 50.0),  # above friction: not concave
        ("transition_stress", -1e6),
        ("cohesion", -1.0),
        ("residual_friction_high", 40.0),  # above residual_friction (= φ2 = 30 by default)
        ("tension", -5.0),
    ],
)
def test_bad_parameters_are_refused_naming_the_key(key, value):
    with pytest.raises(SceneError, match=key):
        get_law("bilinear-coulomb").validate({**BL, key: value}, "[[joint]] 'j'")


@pytest.mark.parametrize("key", ["kn", "ks", "friction"])
def test_missing_parameters_are_refused_naming_the_key(key):
    with pytest.raises(SceneError, match=f"missing key '{key}'"):
        get_law("bilinear-mohr-coulomb").validate(
            {k: v for k, v in BL.items() if k != key}, "[[joint]] 'j'"
        )
