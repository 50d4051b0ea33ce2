"""Hoek & Bray wedge by limit equilibrium (rockdem.analysis.wedge) against VALIDATION.md V5."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rockdem.analysis._checks import AnalysisError
from rockdem.analysis.wedge import (
    plane_normal,
    wedge_factor_of_safety,
    wedge_geometry,
    wedge_sliding_acceleration,
)

#: VALIDATION.md V5: planes 45/105 and 70/235, face 65/185, top 12/195, H = 40 m, γ = 25 kN/m³.
V5 = dict(plane1=(45.0, 105.0), plane2=(70.0, 235.0), face=(65.0, 185.0), top=(12.0, 195.0))
V5_VERTICES = np.array(
    [
        [0.0, 0.0, 0.0],
        [-25.0311, 61.1307, 40.0],
        [-27.3546, 16.7962, 30.7697],
        [3.9803, 14.6559, 32.0541],
    ]
)


@pytest.fixture(scope="module")
def geometry():
    return wedge_geometry(**V5, height=40.0)


def test_geometry_is_the_published_wedge(geometry):
    """Vertices to the published 4 decimals, volume 6698.165 m³ (±0.01 %: the published value
    comes from the rounded vertices)."""
    assert np.allclose(geometry.vertices, V5_VERTICES, atol=1e-4)
    assert geometry.volume == pytest.approx(6698.165, rel=1e-4)
    # every vertex lies on the three planes that define it
    n1, n2, nf, nt = geometry.normals
    o, a, b, c = geometry.vertices
    for n, pts in ((n1, (o, a, b)), (n2, (o, a, c)), (nf, (o, b, c))):
        assert all(abs(n @ p) < 1e-9 for p in pts)
    assert np.ptp([nt @ p for p in (a, b, c)]) < 1e-9


@pytest.mark.parametrize(
    ("kw", "expected"),
    [
        (dict(friction1=35.0, friction2=35.0), 1.7407),
        (dict(friction1=20.0, friction2=30.0, cohesion1=24e3, cohesion2=48e3), 1.8452),
        (dict(friction1=35.0, friction2=35.0, water=True), 0.8025),
    ],
    ids=["dry", "cohesion", "water"],
)
def test_factor_of_safety_matches_hoek_and_bray(geometry, kw, expected):
    """V5 tolerance ±1 %; the published values carry four decimals, which we meet."""
    result = wedge_factor_of_safety(geometry, 25e3, **kw)
    assert result.mode == "both planes"
    assert result.fs == pytest.approx(expected, abs=5e-5)
    assert result.fs == pytest.approx(expected, rel=0.01)


def test_factor_of_safety_is_invariant_under_a_rotation_about_the_vertical():
    """Adding 37° to every dip direction turns the wedge about z: same FS, same volume."""
    base = wedge_geometry(**V5, height=40.0)
    turned = wedge_geometry(**{k: (d, a + 37.0) for k, (d, a) in V5.items()}, height=40.0)
    assert turned.volume == pytest.approx(base.volume, rel=1e-12)
    assert turned.trend == pytest.approx((base.trend + 37.0) % 360.0, abs=1e-9)
    for kw in (dict(friction1=35.0, friction2=35.0), dict(friction1=20.0, friction2=30.0)):
        assert wedge_factor_of_safety(turned, 25e3, **kw).fs == pytest.approx(
            wedge_factor_of_safety(base, 25e3, **kw).fs, rel=1e-12
        )


def test_sliding_acceleration_is_the_force_balance_along_the_line(geometry):
    """a = g (sin ψi − (N1 tan φ1 + N2 tan φ2)/W); with φ = 0 it is g sin ψi (plunge ψi), and
    a = g sin ψi (1 − FS) holds for any φ (FS is linear in tan φ when dry)."""
    plunge = math.radians(geometry.plunge)
    assert wedge_sliding_acceleration(geometry, 0.0, 0.0) == pytest.approx(
        9.81 * math.sin(plunge), rel=1e-12
    )
    fs = wedge_factor_of_safety(geometry, 25e3, 20.0, 20.0).fs
    assert fs < 1.0
    assert wedge_sliding_acceleration(geometry, 20.0, 20.0) == pytest.approx(
        9.81 * math.sin(plunge) * (1.0 - fs), rel=1e-12
    )
    assert wedge_sliding_acceleration(geometry, 35.0, 35.0) == 0.0  # FS 1.74: it holds


def test_a_wedge_that_lifts_off_one_plane_slides_on_the_other():
    """Plane 1 (27°/207°) dips away from plane 2 (56°/176°): sliding down plane 1's own dip
    leaves plane 2, whose reaction would be tensile. Then planar sliding on plane 1: FS =
    tan φ / tan δ1 when dry and cohesionless, and N1 = W cos δ1."""
    g = wedge_geometry((27.0, 207.0), (56.0, 176.0), (70.0, 180.0), (5.0, 180.0), 20.0)
    r = wedge_factor_of_safety(g, 26e3, 20.0, 30.0)
    assert r.mode == "plane 1"
    assert r.normal2 == 0.0
    assert r.normal1 == pytest.approx(r.weight * math.cos(math.radians(27.0)), rel=1e-12)
    assert r.fs == pytest.approx(
        math.tan(math.radians(20.0)) / math.tan(math.radians(27.0)), rel=1e-12
    )


def test_normal_of_a_plane_follows_the_convention():
    assert np.allclose(plane_normal(30.0, 90.0), [0.5, 0.0, math.cos(math.radians(30.0))])
    assert np.allclose(plane_normal(90.0, 180.0), [0.0, -1.0, 0.0], atol=1e-15)


@pytest.mark.parametrize(
    ("planes", "message"),
    [
        (dict(V5, plane2=(45.0, 105.0)), "parallel"),
        (dict(V5, face=(30.0, 185.0)), "does not daylight"),
        (dict(V5, plane1=(95.0, 105.0)), "plane1 dip"),
        (dict(V5, top="flat"), "top"),
    ],
)
def test_bad_wedges_are_refused_with_one_clear_error(planes, message):
    with pytest.raises(AnalysisError, match=message):
        wedge_geometry(**planes, height=40.0)
