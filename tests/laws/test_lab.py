"""The laboratory driver rockdem.lab: constant normal load and stiffness, paths, normal closure,
input checks — and that it runs the solvers' own compiled law update."""

from __future__ import annotations

import math

import numpy as np
import pytest

import rockdem.lab as lab
from rockdem.core.errors import SceneError
from rockdem.core.layout import N_CFLAG, N_CHIST
from rockdem.laws import dispatch, get_law

C = dict(kn=1e10, ks=5e9, friction=30.0)
TAN30 = math.tan(math.radians(30.0))


def test_driver_calls_the_dispatch_the_dem_kernel_calls():
    import rockdem.lab.driver as driver
    import rockdem.solvers.dem.forces as forces

    assert driver.update_traction is dispatch.update_traction is forces.update_traction
    # One lab step equals one direct call at the same overlap and increment.
    r = lab.direct_shear("coulomb", 1e6, [1e-5], **C)
    prm = lab.law_row("coulomb", **C)
    chist = np.zeros((1, N_CHIST))
    cflag = np.zeros((1, N_CFLAG), np.int8)
    dispatch.update_traction(0, prm, chist, cflag, 0, r.overlap[0], 0.0, 0.0, 1.0)
    dispatch.update_traction(0, prm, chist, cflag, 0, r.overlap[1], 1e-5, 10.0, 1.0)
    assert chist[0, 1] == r.shear_stress[1] and chist[0, 0] == r.normal_stress[1]


def test_constant_normal_load_coulomb_plateau():
    r = lab.direct_shear("coulomb", normal_stress=2e6, shear_displacement=2e-3, steps=400, **C)
    assert len(r.shear_displacement) == 401 and r.shear_displacement[0] == 0.0
    np.testing.assert_allclose(r.normal_stress, 2e6, rtol=1e-12)
    assert r.overlap[0] == pytest.approx(2e6 / 1e10, rel=1e-12)
    assert r.shear_stress[-1] == pytest.approx(2e6 * TAN30, rel=1e-12)
    np.testing.assert_allclose(r.shear_stress[1:40], 5e9 * r.shear_displacement[1:40], rtol=1e-12)
    assert np.all(r.normal_displacement == 0.0)
    assert r.peak()[1] == pytest.approx(2e6 * TAN30)  # first reached at the yield point
    assert r["shear_stress"] is r.shear_stress and "normal_displacement" in r.keys()
    assert set(r.as_dict()) >= {"shear_displacement", "shear_stress", "law", "params"}


def test_constant_normal_stiffness_raises_the_normal_stress_with_dilation():
    """CNS: σn = σn0 + K v. A dilating Coulomb joint: v grows by tan ψ per unit plastic slip
    and τ = σn tan φ follows the rising σn."""
    k = 2e9
    r = lab.direct_shear("coulomb", 1e6, 4e-3, normal_stiffness=k, steps=2000, dilation=10.0, **C)
    v = r.normal_displacement
    np.testing.assert_allclose(r.normal_stress, 1e6 + k * v, rtol=1e-10)
    assert v[-1] > 1e-4
    sliding = r.flags[:, 0] == 2
    np.testing.assert_allclose(r.shear_stress[sliding], r.normal_stress[sliding] * TAN30, rtol=1e-9)
    cnl = lab.direct_shear("coulomb", 1e6, 4e-3, steps=2000, dilation=10.0, **C)
    assert r.shear_stress[-1] > cnl.shear_stress[-1]
    assert np.all(cnl.normal_stress == pytest.approx(1e6))


def test_scalar_and_array_paths_and_time():
    a = lab.direct_shear("coulomb", 1e6, 1e-3, steps=100, **C)
    b = lab.direct_shear("coulomb", 1e6, np.linspace(0, 1e-3, 101)[1:], **C)
    np.testing.assert_array_equal(a.shear_stress, b.shear_stress)
    assert a.time[-1] == pytest.approx(1e-3 / 1e-6)
    c = lab.direct_shear("coulomb", 1e6, [1e-4, 2e-4], time=[1.0, 5.0], **C)
    np.testing.assert_allclose(c.time, [0.0, 1.0, 5.0])
    d = lab.direct_shear("coulomb", 1e6, [1e-3, -1e-3, 0.0], **C)
    assert d.shear_stress[2] == pytest.approx(-1e6 * TAN30)


def test_parameters_by_keyword_or_dict_or_law_object():
    law = get_law("coulomb")
    a = lab.direct_shear(law, 1e6, 1e-3, params=dict(kn=1e10, ks=5e9), friction=30.0)
    b = lab.direct_shear("coulomb", 1e6, 1e-3, params=C)
    np.testing.assert_array_equal(a.shear_stress, b.shear_stress)
    assert a.law == "coulomb" and a.params["friction"] == 30.0


def test_born_failed_contact_uses_the_residual_envelope():
    kw = dict(C, cohesion=1e6, residual_cohesion=0.0)
    intact = lab.direct_shear("coulomb", 1e6, 1e-3, steps=200, **kw)
    failed = lab.direct_shear("coulomb", 1e6, 1e-3, steps=200, failed=True, **kw)
    assert intact.peak()[1] > 1.8e6 * TAN30
    assert failed.peak()[1] == pytest.approx(1e6 * TAN30, rel=1e-12)


def test_normal_closure_loading_and_unloading():
    s = [1e5, 1e6, 5e6, 1e6, 0.0]
    c = lab.normal_closure("coulomb", s, **C)
    np.testing.assert_allclose(c.closure[:4], np.array(s[:4]) / 1e10, rtol=1e-12)
    assert c.closure[4] <= 0.0 and c.normal_stress[4] == 0.0
    assert c.mechanical_aperture is None
    d = lab.normal_closure("coulomb", 1e6, **C)
    assert len(d.closure) == 100 and d.normal_stress[-1] == pytest.approx(1e6)


@pytest.mark.parametrize(
    "kwargs,error,match",
    [
        (dict(normal_stress=-1.0), ValueError, "normal_stress"),
        (dict(normal_stress=math.nan), ValueError, "normal_stress"),
        (dict(normal_stiffness=-1.0), ValueError, "normal_stiffness"),
        (dict(shear_displacement=[[1e-3]]), ValueError, "shear_displacement"),
        (dict(shear_displacement=[math.inf]), ValueError, "shear_displacement"),
        (dict(time=[1.0]), ValueError, "time"),
        (dict(velocity=0.0), ValueError, "velocity"),
        (dict(friction=-1.0), SceneError, "friction"),
        (dict(friction=None), SceneError, "friction"),
        (dict(colour=1.0), SceneError, "colour"),
    ],
)
def test_bad_input_is_refused(kwargs, error, match):
    args = dict(normal_stress=1e6, shear_displacement=[1e-4, 2e-4], **C)
    args.update(kwargs)
    with pytest.raises(error, match=match):
        lab.direct_shear("coulomb", **args)


def test_unknown_law_and_missing_parameter():
    with pytest.raises(SceneError, match="unknown joint law"):
        lab.direct_shear("mohr", 1e6, 1e-3)
    with pytest.raises(SceneError, match="missing key 'ks'"):
        lab.normal_closure("coulomb", 1e6, kn=1e10, friction=30.0)
