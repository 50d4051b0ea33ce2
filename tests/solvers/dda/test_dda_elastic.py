"""A single deformable DDA block under equilibrated point loads reproduces the analytic
plane-stress and plane-strain strains to 1e-10 (older codes' plane strain is (1+ν)/(1−ν) too
stiff), and the block kernels (moduli, stress rotation) are right."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[3] / "validation"))

from dda_common import block, rect, scene  # noqa: E402

from rockdem.model.model import build_model  # noqa: E402
from rockdem.solvers.dda import blocks as B  # noqa: E402
from rockdem.solvers.dda.driver import DdaSolver  # noqa: E402

E, NU = 5e9, 0.25
W, H = 2.0, 1.0  # block 2 m x 1 m with its lower-left corner at (1, 3)
X0, Y0 = 1.0, 3.0


def analytic(sx, sy, txy, plane):
    """Strains (εx, εy, γxy) of a uniform stress state, plane stress or plane strain."""
    if plane == "stress":
        ex = (sx - NU * sy) / E
        ey = (sy - NU * sx) / E
    else:
        ex = ((1 - NU**2) * sx - NU * (1 + NU) * sy) / E
        ey = ((1 - NU**2) * sy - NU * (1 + NU) * sx) / E
    return np.array([ex, ey, 2 * (1 + NU) * txy / E])


def loaded_block(sx, sy, txy, plane, dt=1e3):
    """A free block with corner forces equivalent to uniform edge tractions (σx, σy, τxy)."""
    sc = scene([block("b", rect(X0, Y0, W, H))], gravity=None, duration=dt, dt=dt, k01=0.0,
               plane=plane, young=E, poisson=NU)  # fmt: skip
    s = DdaSolver(build_model(sc))
    corners = {"ll": (X0, Y0), "lr": (X0 + W, Y0), "ur": (X0 + W, Y0 + H), "ul": (X0, Y0 + H)}
    f = {k: np.zeros(2) for k in corners}
    # Right edge: traction (σx, τxy), left: −(σx, τxy), each split over its two corners.
    for k, sgn in (("lr", 1), ("ur", 1), ("ll", -1), ("ul", -1)):
        f[k] += sgn * 0.5 * H * np.array([sx, txy])
    # Top edge: traction (τxy, σy), bottom: −(τxy, σy).
    for k, sgn in (("ul", 1), ("ur", 1), ("ll", -1), ("lr", -1)):
        f[k] += sgn * 0.5 * W * np.array([txy, sy])
    for k, p in corners.items():
        s.add_point_load("b", p, f[k])
    return s


CASES = [(1e6, 0.0, 0.0), (0.0, -2e6, 0.0), (0.0, 0.0, 5e5), (3e6, -1e6, 7e5)]


@pytest.mark.parametrize("plane", ["stress", "strain"])
@pytest.mark.parametrize("stress", CASES, ids=["sx", "sy", "txy", "all"])
def test_one_static_step_gives_analytic_strains(plane, stress):
    s = loaded_block(*stress, plane)
    assert s.advance(s.dt) == 0 and s.steps == 1
    col = s.extra_columns()
    got = np.array([col["exx"][0], col["eyy"][0], col["gxy"][0]])
    want = analytic(*stress, plane)
    scale = np.max(np.abs(want))
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-10 * scale)
    np.testing.assert_allclose(
        [col["sxx"][0], col["syy"][0], col["sxy"][0]],
        stress,
        rtol=0,
        atol=1e-10 * max(map(abs, stress)),
    )
    # Equilibrated loads: no rigid motion (to round-off of the 1e3 s step's tiny inertia).
    assert np.max(np.abs(s.pos[0, :2] - s.pos0[0])) < 1e-9


def test_plane_strain_is_stiffer_than_plane_stress_by_the_right_factor():
    """Uniaxial σx: εx(strain) / εx(stress) = 1 − ν² exactly (not (1+ν)/(1−ν) stiffer)."""
    ex = {}
    for plane in ("stress", "strain"):
        s = loaded_block(1e6, 0.0, 0.0, plane)
        s.advance(s.dt)
        ex[plane] = s.extra_columns()["exx"][0]
    assert ex["strain"] / ex["stress"] == pytest.approx(1 - NU**2, rel=1e-12)


def test_repeated_static_steps_hold_the_equilibrium():
    """After the first step the accumulated stress balances the loads: later steps only add
    the geometric change of a deformed block, O(ε²). (Normal stresses only: dead loads with
    shear would turn a free deformed block.)"""
    s = loaded_block(1e6, -5e5, 0.0, "strain")
    s.advance(s.dt)
    first = np.array([s.extra_columns()[k][0] for k in ("exx", "eyy", "gxy")])
    s.advance(10 * s.dt)
    later = np.array([s.extra_columns()[k][0] for k in ("exx", "eyy", "gxy")])
    eps = np.max(np.abs(first))
    assert np.max(np.abs(later - first)) < 10 * eps * eps


def test_elastic_moduli():
    d11, d12, d33 = B.elastic_moduli(E, NU, "stress")
    assert (d11, d12, d33) == pytest.approx((E / (1 - NU**2), NU * E / (1 - NU**2), E / 2.5))
    d11, d12, d33 = B.elastic_moduli(E, NU, "strain")
    f = E / ((1 + NU) * (1 - 2 * NU))
    assert (d11, d12, d33) == pytest.approx((f * (1 - NU), f * NU, E / 2.5))


def test_update_rotates_stress_and_strain_rate():
    """The exact-rotation update turns σ by R(r0): a uniaxial σx rotated by 90° in steps is σy."""
    bs = np.zeros((1, B.N_BS))
    bs[0, B.BS_F11] = bs[0, B.BS_F22] = 1.0
    bs[0, B.BS_SXX] = 1e6
    bc = np.zeros((1, B.N_BC))
    bc[0, B.BC_MASS], bc[0, B.BC_AREA0] = 1.0, 1.0
    bc[0, B.BC_D11 : B.BC_D33 + 1] = B.elastic_moduli(E, NU, "strain")
    mw = np.zeros((1, 36))
    out = np.zeros(5)
    r0 = math.pi / 20
    dt = 1.0
    d = np.array([[0.0, 0.0, r0, 0.0, 0.0, 0.0]])
    for _ in range(10):
        bs[0, B.BS_V : B.BS_V + 6] = d[0] / dt  # a pure spin, so the update keeps it
        B.update_blocks(bs, bc, np.array([0]), d, dt, 1.0, True, mw, out)
    assert bs[0, B.BS_SYY] == pytest.approx(1e6, rel=1e-12)
    assert abs(bs[0, B.BS_SXX]) < 1e-6 and abs(bs[0, B.BS_SXY]) < 1e-6
    assert bs[0, B.BS_TH] == pytest.approx(math.pi / 2, rel=1e-14)
    f = bs[0, B.BS_F11 : B.BS_F22 + 1]
    np.testing.assert_allclose(f, [0.0, -1.0, 1.0, 0.0], atol=1e-14)
