"""Hoek & Bray plane failure (rockdem.analysis.planar) against the published worked example.

VALIDATION.md V2: dry 1.347, crack full of water 0.794, dry with a bolt T = 1000 kN/m at
θT = 36° from the plane's normal 1.695, full crack with that bolt 1.000. The LE utility must
match to 4 significant figures: |FS − published| ≤ 0.0005.
"""

from __future__ import annotations

import math

import pytest

from rockdem.analysis import (
    HOEK_BRAY_BOLT,
    HOEK_BRAY_PLANE,
    AnalysisError,
    bolt_angle_from_plunge,
    factor_of_safety,
    plane_failure,
    plane_geometry,
    water_forces,
)
from rockdem.core.errors import RockdemError

EX = dict(HOEK_BRAY_PLANE)
Z = 14.8038  # m, published crack depth
FOUR_SIG = 5e-4  # half a unit in the 4th significant figure of an FS ~ 1


def full_crack():
    return plane_geometry(30.0, 60.0, 30.0, 9.0).crack_depth


@pytest.mark.parametrize(
    "water, bolt, expected",
    [(False, False, 1.347), (True, False, 0.794), (False, True, 1.695), (True, True, 1.000)],
    ids=["dry", "full crack", "dry + bolt", "full crack + bolt"],
)
def test_hoek_bray_worked_example(water, bolt, expected):
    kw = dict(EX)
    if water:
        kw["water_depth"] = full_crack()
    if bolt:
        kw.update(HOEK_BRAY_BOLT)
    fs = plane_failure(**kw).fs
    assert abs(fs - expected) <= FOUR_SIG, fs


def test_published_geometry():
    g = plane_geometry(30.0, 60.0, 30.0, 9.0)
    assert g.crack_depth == pytest.approx(Z, abs=5e-5)
    assert g.plane_length == pytest.approx(30.3923, abs=5e-5)
    assert g.weight(25.5e3) / 1e3 == pytest.approx(8410.47, abs=5e-3)
    assert g.vertices[1] == pytest.approx((26.3205, 15.1962), abs=5e-5)
    assert g.vertices[2] == pytest.approx((26.3205, 30.0), abs=5e-5)
    assert g.vertices[3] == pytest.approx((17.3205, 30.0), abs=5e-5)
    assert not g.crack_in_face


def test_geometry_matches_hoek_bray_closed_forms():
    """Area from the polygon = Hoek & Bray's W/γ formulas for both crack positions."""
    H, pf, pp = 30.0, 60.0, 30.0
    cot = lambda d: 1.0 / math.tan(math.radians(d))  # noqa: E731
    g = plane_geometry(H, pf, pp, 9.0)
    z = g.crack_depth
    assert g.area == pytest.approx(0.5 * H**2 * ((1 - (z / H) ** 2) * cot(pp) - cot(pf)))
    assert g.plane_length == pytest.approx((H - z) / math.sin(math.radians(pp)))
    # crack in the face: Hoek & Bray measure z from the crest level
    gf = plane_geometry(H, pf, pp, -5.0)
    zf = gf.depth_below_crest
    assert gf.crack_in_face
    expect = 0.5 * H**2 * (1 - zf / H) ** 2 * cot(pp) * (cot(pp) * math.tan(math.radians(pf)) - 1)
    assert gf.area == pytest.approx(expect)
    assert gf.plane_length == pytest.approx((H - zf) / math.sin(math.radians(pp)))
    # no crack: the plane reaches the upper surface, triangle toe-outcrop-crest
    g0 = plane_geometry(H, pf, pp, None)
    assert g0.crack_depth == 0.0
    assert g0.area == pytest.approx(0.5 * H**2 * (cot(pp) - cot(pf)))


def test_crack_depth_falls_to_zero_at_the_outcrop():
    b_max = 30.0 / math.tan(math.radians(30.0)) - 30.0 / math.tan(math.radians(60.0))
    g = plane_geometry(30.0, 60.0, 30.0, b_max * (1 - 1e-9))
    assert g.crack_depth == pytest.approx(0.0, abs=1e-6)
    with pytest.raises(AnalysisError, match="crack_offset"):
        plane_geometry(30.0, 60.0, 30.0, b_max)


def test_upper_slope_raises_the_crack_top():
    flat = plane_geometry(30.0, 60.0, 30.0, 9.0)
    up = plane_geometry(30.0, 60.0, 30.0, 9.0, upper_angle=10.0)
    assert up.crack_depth == pytest.approx(flat.crack_depth + 9.0 * math.tan(math.radians(10)))
    assert up.area > flat.area


def test_water_forces():
    U, V = water_forces(10.0, 30.0, 9.81e3)
    assert U == pytest.approx(0.5 * 9.81e3 * 10 * 30)
    assert V == pytest.approx(0.5 * 9.81e3 * 100)


def test_fs_linear_in_cohesion_and_tan_phi():
    """FS = (c A + N' tan φ) / D: linear in c at fixed φ and in tan φ at fixed c."""
    base = dict(EX, water_depth=7.0, **HOEK_BRAY_BOLT)
    r0 = plane_failure(**{**base, "cohesion": 0.0})
    r1 = plane_failure(**base)
    r2 = plane_failure(**{**base, "cohesion": 2 * base["cohesion"]})
    assert r2.fs - r1.fs == pytest.approx(r1.fs - r0.fs)
    # strength reduction by F on c and tan φ divides FS by F
    F = 1.37
    phi_r = math.degrees(math.atan(math.tan(math.radians(30.0)) / F))
    rr = plane_failure(**{**base, "cohesion": base["cohesion"] / F, "friction_angle": phi_r})
    assert rr.fs == pytest.approx(r1.fs / F, rel=1e-12)


def test_fs_monotonic_in_water_bolt_and_seismic():
    z = full_crack()
    fs_w = [plane_failure(**EX, water_depth=zw).fs for zw in (0.0, 0.25 * z, 0.5 * z, z)]
    assert all(a > b for a, b in zip(fs_w, fs_w[1:], strict=False))
    fs_t = [plane_failure(**EX, bolt_force=t, bolt_angle=36.0).fs for t in (0, 5e5, 1e6)]
    assert all(a < b for a, b in zip(fs_t, fs_t[1:], strict=False))
    fs_a = [plane_failure(**EX, seismic=a).fs for a in (0.0, 0.1, 0.2)]
    assert all(a > b for a, b in zip(fs_a, fs_a[1:], strict=False))


def test_seismic_term_matches_formula():
    g = plane_geometry(30.0, 60.0, 30.0, 9.0)
    W, A, a = g.weight(25.5e3), g.plane_length, 0.15
    s, c = math.sin(math.radians(30)), math.cos(math.radians(30))
    expect = (48e3 * A + W * (c - a * s) * math.tan(math.radians(30))) / (W * (s + a * c))
    assert plane_failure(**EX, seismic=a).fs == pytest.approx(expect, rel=1e-12)


def test_bolt_angle_convention():
    """θT from the plane's normal; measured from the plane it would give 1.768, not 1.695."""
    assert bolt_angle_from_plunge(24.0, 30.0) == pytest.approx(36.0)
    g = plane_geometry(30.0, 60.0, 30.0, 9.0)
    W, A = g.weight(25.5e3), g.plane_length
    wrong = factor_of_safety(W, A, 30.0, 48e3, 30.0, bolt_force=1e6, bolt_angle=90.0 - 36.0)
    assert abs(wrong.fs - 1.695) > 0.05
    # tilting the bolt force up-dip from the normal raises FS (dFS/dθT > 0 at θT = 0)
    f0 = factor_of_safety(W, A, 30.0, 48e3, 30.0, bolt_force=1e6, bolt_angle=0.0).fs
    f1 = factor_of_safety(W, A, 30.0, 48e3, 30.0, bolt_force=1e6, bolt_angle=20.0).fs
    assert f1 > f0


def test_zero_driving_gives_infinite_fs_and_lift_off_is_flagged():
    r = factor_of_safety(1e5, 10.0, 30.0, 0.0, 30.0, bolt_force=1e7, bolt_angle=90.0)
    assert r.fs == math.inf
    lifted = factor_of_safety(1e5, 10.0, 30.0, 0.0, 30.0, uplift=2e5)
    assert lifted.lift_off and lifted.normal_force < 0
    assert not factor_of_safety(1e5, 10.0, 30.0, 0.0, 30.0).lift_off


@pytest.mark.parametrize(
    "kw, match",
    [
        (dict(height=-1.0), "height"),
        (dict(face_angle=25.0), "face_angle"),
        (dict(plane_angle=0.0), "plane_angle"),
        (dict(crack_offset=40.0), "crack_offset"),
        (dict(crack_offset=-20.0), "crack_offset"),
        (dict(unit_weight=0.0), "unit_weight"),
        (dict(cohesion=-1.0), "cohesion"),
        (dict(friction_angle=90.0), "friction_angle"),
        (dict(friction_angle=float("nan")), "friction_angle"),
        (dict(water_depth=20.0), "water_depth"),
        (dict(bolt_force=-5.0), "bolt_force"),
        (dict(bolt_angle=120.0), "bolt_angle"),
        (dict(seismic=-0.1), "seismic"),
        (dict(height="thirty"), "height"),
    ],
)
def test_bad_input_refused(kw, match):
    with pytest.raises(AnalysisError, match=match) as info:
        plane_failure(**{**EX, **kw})
    assert isinstance(info.value, RockdemError) and isinstance(info.value, ValueError)


def test_water_without_crack_refused():
    with pytest.raises(AnalysisError, match="no tension crack"):
        plane_failure(**{**EX, "crack_offset": None, "water_depth": 1.0})
