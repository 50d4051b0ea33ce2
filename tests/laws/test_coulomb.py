"""The Coulomb slip law, evaluated directly (one contact, prescribed displacements)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rockdem.core.errors import SceneError
from rockdem.core.layout import CH_LAW, N_CFLAG, N_CHIST
from rockdem.laws import get_law
from rockdem.laws.coulomb import STATE_OPEN, STATE_SLIP, STATE_STICK, coulomb_update


def _law(**kw):
    base = dict(kn=1e9, ks=5e8, friction=30.0)
    base.update(kw)
    law = get_law("coulomb")
    return law.pack(law.validate(base, "[[joint]] 'j'"))


def _shear(prm, sigma_n, steps, du, failed=0):
    """Shear one contact at constant overlap σn/kn by `steps` increments of `du` (m)."""
    chist = np.zeros((1, N_CHIST))
    cflag = np.zeros((1, N_CFLAG), np.int8)
    cflag[0, 1] = failed
    overlap = sigma_n / prm[0]
    tau, dil, work = [], [], 0.0
    for _ in range(steps):
        work += coulomb_update(prm, chist, cflag, 0, overlap, du)
        tau.append(chist[0, 1])
        dil.append(chist[0, CH_LAW])
    return np.array(tau), np.array(dil), work, chist, cflag


def test_elastic_then_frictional_plateau_and_dissipation():
    """τ rises as ks·us, then holds τ_max = σn tan φ; the dissipated energy equals τ_max × the
    plastic slip, up to the trapezoid rule on the single step that crosses the yield point
    (≤ ½ ks Δu² = 0.025 J/m² of 2300: 1e-5 relative)."""
    prm = _law()
    sn = 1e6
    tau, _, work, chist, cflag = _shear(prm, sn, 400, 1e-5)
    tmax = sn * math.tan(math.radians(30))
    us_elastic = tmax / 5e8
    np.testing.assert_allclose(tau[:100], 5e8 * 1e-5 * np.arange(1, 101), rtol=1e-12)
    assert tau[-1] == pytest.approx(tmax, rel=1e-12)
    assert cflag[0, 0] == STATE_SLIP
    assert work == pytest.approx(tmax * (400 * 1e-5 - us_elastic), rel=2e-5)
    assert chist[0, 2] == pytest.approx(400 * 1e-5, rel=1e-12)


def test_cohesion_then_residual_after_first_failure():
    """Peak τ = c + σn tan φ; after the first slip the strength drops to the residual envelope
    c_r + σn tan φ_r for good, also on reversal."""
    prm = _law(cohesion=2e5, residual_friction=25.0, residual_cohesion=1e4)
    sn = 1e6
    tau, _, _, chist, cflag = _shear(prm, sn, 300, 2e-5)
    peak = 2e5 + sn * math.tan(math.radians(30))
    resid = 1e4 + sn * math.tan(math.radians(25))
    # The largest stress held is the last elastic one below the peak (increments ks Δu = 1e4 Pa).
    assert peak - 5e8 * 2e-5 <= tau.max() <= peak
    assert tau[-1] == pytest.approx(resid, rel=1e-12)
    assert cflag[0, 1] == 1
    # Reverse: slips again at −residual (never back to the peak).
    for _ in range(300):
        coulomb_update(prm, chist, cflag, 0, sn / prm[0], -2e-5)
    assert chist[0, 1] == pytest.approx(-resid, rel=1e-12)


def test_tension_cutoff_breaks_bond_and_opens():
    """A bonded contact carries tension up to T, then opens (σn = τ = 0) and stays broken:
    re-closing gives no tensile strength (residual T_r = 0)."""
    prm = _law(tension=1e5, cohesion=1e5)
    chist = np.zeros((1, N_CHIST))
    cflag = np.zeros((1, N_CFLAG), np.int8)
    kn = prm[0]
    coulomb_update(prm, chist, cflag, 0, -0.9e5 / kn, 0.0)
    assert chist[0, 0] == pytest.approx(-0.9e5) and cflag[0, 0] == STATE_STICK
    coulomb_update(prm, chist, cflag, 0, -1.1e5 / kn, 0.0)
    assert chist[0, 0] == 0.0 and cflag[0, 0] == STATE_OPEN and cflag[0, 1] == 1
    coulomb_update(prm, chist, cflag, 0, -0.5e5 / kn, 0.0)
    assert cflag[0, 0] == STATE_OPEN


def test_dilation_until_zero_dilation_displacement():
    """While slipping, u_dil grows as |Δus_p| tan ψ and stops once |us| ≥ u_cs; the dissipated
    energy excludes the work stored against the normal stress."""
    prm = _law(dilation=10.0, dilation_limit=2e-3)
    sn = 1e6
    tau, dil, _, chist, _ = _shear(prm, sn, 500, 1e-5)  # us up to 5 mm
    us_el = sn * math.tan(math.radians(30)) / 5e8
    # At constant overlap σn rises with u_dil, so τ_max rises too: each increment splits into
    # elastic Δτ/ks and plastic slip with Δτ = kn tanψ tanφ Δu_p, i.e. Δu_p = Δus / (1 + kn tanψ
    # tanφ / ks). Dilation = tan ψ × plastic slip accumulated between yield and u_cs.
    tan_psi, tan_phi = math.tan(math.radians(10)), math.tan(math.radians(30))
    expected_max = (2e-3 - us_el) / (1 + 1e9 * tan_psi * tan_phi / 5e8) * tan_psi
    assert dil[-1] == pytest.approx(expected_max, rel=0.02)
    assert dil[-1] == dil[-100]  # no dilation after u_cs
    assert chist[0, 0] == pytest.approx(sn + prm[0] * dil[-1], rel=1e-12)


@pytest.mark.parametrize(
    "key,value",
    [("kn", 0.0), ("ks", -1.0), ("friction", 95.0), ("cohesion", -5.0), ("dilation", 90.0)],
)
def test_parameter_ranges_are_refused(key, value):
    law = get_law("coulomb")
    params = dict(kn=1e9, ks=1e9, friction=30.0)
    params[key] = value
    with pytest.raises(SceneError, match=key):
        law.validate(params, "[[joint]] 'j'")
