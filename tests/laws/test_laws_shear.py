"""The shear-vector interface of the joint laws (rockdem/laws/shear.py): the history layout, the
increment given as a float or 1-tuple (2D) or a 2-tuple on a 3D row (layout3d), and the radial
return."""

from __future__ import annotations

import numpy as np
import pytest
from numba.core.errors import TypingError
from test_laws_common import PARAMS

from rockdem.core import layout
from rockdem.core.layout import CF_STATE, CH_LAW, CH_SN, CH_TS, CH_US, N_CFLAG, N_CHIST, N_SHEAR
from rockdem.core.layout3d import CH3_TS2, CH3_US2, N_CHIST3
from rockdem.laws import LAWS, get_law
from rockdem.laws.dispatch import tangent_stiffness, update_traction
from rockdem.laws.shear import shear_component


def test_layout_blocks_and_2d_column_values():
    """The shear blocks follow from DIM; in 2D the columns are those of every checkpoint
    written before the vector interface (0 σn, 1 τ, 2 us, 3 σ_v, 4… law state, width 8)."""
    assert layout.N_SHEAR == layout.DIM - 1
    assert layout.CH_US == layout.CH_TS + layout.N_SHEAR
    assert layout.CH_SV == layout.CH_US + layout.N_SHEAR
    assert layout.N_CHIST == layout.CH_LAW + layout.STATE_WIDTH
    if layout.DIM == 2:
        assert (layout.CH_SN, layout.CH_TS, layout.CH_US, layout.CH_SV, layout.CH_LAW) == (
            0,
            1,
            2,
            3,
            4,
        )
        assert layout.N_CHIST == 8


def test_shear_component_python_form():
    assert shear_component((1.5, 2.5), 1) == 2.5
    assert shear_component(3.0, 0) == 3.0


def _drive(law_id, prm, as_tuple):
    rng = np.random.default_rng(7)
    chist = np.zeros((1, N_CHIST))
    cflag = np.zeros((1, N_CFLAG), np.int8)
    rows = []
    for k in range(400):
        ov, du = _path(k, rng)
        dus = (du,) * N_SHEAR if as_tuple else du
        d = update_traction(law_id, prm, chist, cflag, 0, ov, dus, 1e-4, 0.5)
        rows.append(np.concatenate([[d], chist[0], cflag[0]]))
    return np.array(rows)


@pytest.mark.skipif(N_SHEAR != 1, reason="a float increment is the 2D form")
@pytest.mark.parametrize("name", sorted(PARAMS))
def test_tuple_and_float_increments_give_the_same_bits(name):
    law = get_law(name)
    prm = law.pack(law.validate(dict(PARAMS[name]), "test"))
    a = _drive(law.law_id, prm, as_tuple=False)
    b = _drive(law.law_id, prm, as_tuple=True)
    assert np.array_equal(a.view(np.int64), b.view(np.int64))
    states = set(a[:, -2].astype(int))
    assert {0, 1} <= states, states  # the path opens and sticks (and slips for most laws)


@pytest.mark.parametrize("name", ["coulomb", "bilinear-coulomb"])
def test_radial_return_puts_the_traction_on_the_yield_surface(name):
    """Sliding: |τ| is the strength, τ points along the trial (along the increment from rest)."""
    law = get_law(name)
    # without dilation the strength of the tangent at this overlap is the one the update used
    prm = law.pack(law.validate(dict(PARAMS[name], dilation=0.0), "test"))
    chist = np.zeros((1, N_CHIST))
    cflag = np.zeros((1, N_CFLAG), np.int8)
    cflag[0, 1] = 1  # residual envelope: no peak drop
    ov = 1e-4
    for _ in range(50):
        update_traction(law.law_id, prm, chist, cflag, 0, ov, (-1e-5,) * N_SHEAR, 1e-4, 1.0)
    assert cflag[0, CF_STATE] == 2
    tau = chist[0, CH_TS : CH_TS + N_SHEAR]
    strength = tangent_stiffness(law.law_id, prm, chist, cflag, 0, ov)[2]
    assert np.linalg.norm(tau) == pytest.approx(strength, rel=1e-12)
    assert np.all(tau < 0.0)
    assert np.all(chist[0, CH_US : CH_US + N_SHEAR] == pytest.approx(-50e-5))


def test_an_increment_of_the_wrong_dimension_is_refused():
    law = LAWS["coulomb"]
    prm = law.pack(law.validate(dict(PARAMS["coulomb"]), "test"))
    chist = np.zeros((1, N_CHIST))
    cflag = np.zeros((1, N_CFLAG), np.int8)
    with pytest.raises(TypingError, match="1 or 2 components"):
        update_traction(law.law_id, prm, chist, cflag, 0, 1e-5, (0.0, 0.0, 0.0), 1.0, 1.0)


def _path(k, rng):
    """Overlap (m) and in-plane shear increment magnitude (m, signed) of step ``k`` of the
    reference path of :func:`_drive`: loading, reversals, a few openings."""
    ov = 2e-5 + 1e-7 * rng.standard_normal() if k % 50 != 49 else -1e-3
    du = 3e-6 * (1.0 if (k // 60) % 2 else -1.0) * rng.random() if k % 17 else 0.0
    return ov, du


def _drive_3d(law_id, prm, angle):
    """The path of :func:`_drive` in 3D: each increment along the in-plane direction ``angle``
    (rad) of the (t1, t2) basis, on a 3D history row. Rows: dissipated, σn, |τ|, |us|, the
    traction's angle, |law state| and the flags."""
    rng = np.random.default_rng(7)
    chist = np.zeros((1, N_CHIST3))
    cflag = np.zeros((1, N_CFLAG), np.int8)
    c, s = np.cos(angle), np.sin(angle)
    rows = []
    for k in range(400):
        ov, du = _path(k, rng)
        d = update_traction(law_id, prm, chist, cflag, 0, ov, (du * c, du * s), 1e-4, 0.5)
        tau = np.hypot(chist[0, CH_TS], chist[0, CH3_TS2])
        us = np.hypot(chist[0, CH_US], chist[0, CH3_US2])
        rows.append([d, chist[0, CH_SN], tau, us, *np.abs(chist[0, CH_LAW:N_CHIST]), *cflag[0]])
        if tau > 0.0:  # τ stays on the line of the path (either sense)
            cross = chist[0, CH_TS] * s - chist[0, CH3_TS2] * c
            assert abs(cross) <= 1e-12 * tau
    return np.array(rows)


@pytest.mark.parametrize("name", sorted(PARAMS))
def test_a_3d_row_sheared_along_any_in_plane_direction_reproduces_2d(name):
    """A law on a 3D row (two shear components), driven along a fixed in-plane direction,
    gives the 2D path's σn, |τ|, |us|, law state and dissipation to 1e-12 (the 2D row runs
    the one-component arithmetic, the 3D row the vector arithmetic with radial return)."""
    law = get_law(name)
    prm = law.pack(law.validate(dict(PARAMS[name]), "test"))
    ref = _drive(law.law_id, prm, as_tuple=False)
    ref = np.column_stack(
        [ref[:, :2], np.abs(ref[:, 1 + CH_TS]), np.abs(ref[:, 1 + CH_US]),
         np.abs(ref[:, 1 + CH_LAW : 1 + N_CHIST]), ref[:, 1 + N_CHIST :]]
    )  # fmt: skip
    for angle in (0.0, np.radians(40.0), np.radians(-125.0)):
        got = _drive_3d(law.law_id, prm, angle)
        scale = np.maximum(np.abs(ref).max(axis=0), 1e-300)
        assert np.all(np.abs(got - ref) <= 1e-12 * scale), (name, angle)
