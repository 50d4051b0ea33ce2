"""Newmark sliding block (rockdem.analysis.newmark) against VALIDATION.md V3.

N1: flat base, μ = N = 0.2, pulse 0.5 g for 0.2 s → 0.14715 m, stops at 0.50 s.
Incline θ = 20°, φ = 30°, up-slope base acceleration parallel to the plane: N = 0.20051.
N2: pulse 0.5 g for 0.2 s → 0.14652 m, stops at 0.4987 s.
N4: 0.4 g sin(2π t), 5 cycles → 0.12512 m per cycle, 0.62562 m total.
Tolerance for the LE/numerical utility: ± 0.1 % (VALIDATION.md allows ± 2 % for the DEM runs).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from rockdem.analysis import (
    AnalysisError,
    incline_yield,
    incline_yield_upslope,
    newmark_pulse,
    newmark_record,
    newmark_sinusoid,
    read_acceleration_csv,
)
from rockdem.core.errors import SceneError

G = 9.81
REL = 1e-3
N_INCLINE = incline_yield(20.0, 30.0)


def pulse_record(A, t0, t_after=1.0):
    return [0.0, t0, t0, t0 + t_after], [A * G, A * G, 0.0, 0.0]


def test_incline_yield():
    assert N_INCLINE == pytest.approx(0.20051, abs=5e-6)
    assert incline_yield_upslope(20.0, 30.0) == pytest.approx(
        math.cos(math.radians(20)) * math.tan(math.radians(30)) + math.sin(math.radians(20))
    )
    with pytest.raises(AnalysisError, match="gravity alone"):
        incline_yield(30.0, 25.0)


@pytest.mark.parametrize(
    "N, d, t_stop",
    [(0.2, 0.14715, 0.50), (N_INCLINE, 0.14652, 0.4987)],
    ids=["N1 flat", "N2 incline"],
)
def test_pulse_closed_form_and_record(N, d, t_stop):
    r = newmark_pulse(0.5, 0.2, N)
    assert r.displacement == pytest.approx(d, rel=REL)
    assert r.stop_time == pytest.approx(t_stop, abs=5e-5)
    assert r.max_velocity == pytest.approx((0.5 - N) * G * 0.2)
    # the same pulse as a record (a repeated time is the jump) integrates to the closed form
    rec = newmark_record(*pulse_record(0.5, 0.2), N)
    assert rec.displacement == pytest.approx(r.displacement, rel=1e-12)
    assert rec.stop_time == pytest.approx(r.stop_time, rel=1e-12)
    assert rec.max_velocity == pytest.approx(r.max_velocity, rel=1e-12)
    # a record that ends while the block slides: run-out included
    short = newmark_record([0.0, 0.2, 0.2, 0.25], [0.5 * G, 0.5 * G, 0.0, 0.0], N)
    assert short.displacement == pytest.approx(r.displacement, rel=1e-12)
    assert short.stop_time == pytest.approx(r.stop_time, rel=1e-12)


def test_sinusoid_n4():
    r = newmark_sinusoid(0.4, 1.0, 5, N_INCLINE)
    assert len(r.episodes) == 5
    for e in r.episodes:
        assert e.displacement == pytest.approx(0.12512, rel=REL)
    assert r.displacement == pytest.approx(0.62562, rel=REL)
    # each episode starts where K sin ωt = N and ends inside the same cycle
    for k, e in enumerate(r.episodes):
        assert 0.4 * math.sin(2 * math.pi * e.start) == pytest.approx(N_INCLINE)
        assert k < e.end < k + 1


def test_sinusoid_as_sampled_record_converges():
    exact = newmark_sinusoid(0.4, 1.0, 5, N_INCLINE).displacement
    errs = []
    for dt in (1e-2, 1e-3):
        t = np.linspace(0.0, 5.0, round(5.0 / dt) + 1)
        r = newmark_record(t, 0.4 * G * np.sin(2 * np.pi * t), N_INCLINE)
        errs.append(abs(r.displacement / exact - 1))
        assert len(r.episodes) == 5
    assert errs[1] < REL and errs[1] < errs[0] / 50  # second order in dt


def test_sinusoid_ending_mid_episode_runs_out():
    # 0.25 cycle: the input stops while the block slides; it decelerates at N g afterwards
    r = newmark_sinusoid(0.4, 1.0, 0.25, N_INCLINE)
    t = np.linspace(0.0, 0.25, 20001)
    rec = newmark_record(t, 0.4 * G * np.sin(2 * np.pi * t), N_INCLINE)
    assert r.displacement == pytest.approx(rec.displacement, rel=1e-6)
    assert r.stop_time > 0.25


@pytest.mark.parametrize("A", [0.0, 0.1, 0.2])
def test_no_sliding_when_input_below_yield(A):
    assert newmark_pulse(A, 0.5, 0.2).displacement == 0.0
    assert newmark_sinusoid(A, 2.0, 3, 0.2).displacement == 0.0
    t = np.linspace(0, 3, 301)
    r = newmark_record(t, A * G * np.sin(2 * np.pi * t), 0.2)
    assert r.displacement == 0.0 and r.episodes == () and math.isnan(r.stop_time)


def test_displacement_scaling_invariants():
    # d grows with the pulse and falls with the yield coefficient
    d = [newmark_pulse(A, 0.2, 0.2).displacement for A in (0.3, 0.5, 1.0)]
    assert d[0] < d[1] < d[2]
    d = [newmark_pulse(0.5, 0.2, N).displacement for N in (0.1, 0.2, 0.4)]
    assert d[0] > d[1] > d[2]
    # scaling time by s scales displacements by s² (a fixed, in m/s²)
    t, a = pulse_record(0.5, 0.2)
    r1 = newmark_record(t, a, 0.2)
    r2 = newmark_record(np.array(t) * 3.0, a, 0.2)
    assert r2.displacement == pytest.approx(9.0 * r1.displacement)


def test_one_way_versus_two_way():
    t = np.linspace(0.0, 4.0, 40001)
    a = 0.4 * G * np.sin(2 * np.pi * t)
    one = newmark_record(t, a, 0.2)
    two = newmark_record(t, a, 0.2, reverse_yield=0.2)
    assert one.displacement > 0 and all(e.displacement > 0 for e in one.episodes)
    assert any(e.displacement < 0 for e in two.episodes)
    assert abs(two.displacement) < one.displacement
    # the negative of a record with one-way sliding never moves the block
    none = newmark_record(t, -np.abs(a), 0.2)
    assert none.displacement == 0.0


def test_gradual_onset_inside_a_segment():
    # a ramp from 0 to 1 g over 1 s, then held: onset at t = N exactly
    r = newmark_record([0.0, 1.0, 1.0, 2.0], [0.0, G, 0.0, 0.0], 0.25)
    assert r.episodes[0].start == pytest.approx(0.25)
    # exact: relative acceleration g (t − 0.25) up to 1 s, then −0.25 g
    v1 = 0.5 * G * 0.75**2
    d1 = G * 0.75**3 / 6
    assert r.displacement == pytest.approx(d1 + v1 * v1 / (2 * 0.25 * G))


@pytest.mark.parametrize(
    "args, match",
    [
        ((-0.5, 0.2, 0.2), "amplitude"),
        ((0.5, 0.0, 0.2), "duration"),
        ((0.5, 0.2, 0.0), "yield_coefficient"),
        ((0.5, 0.2, float("inf")), "yield_coefficient"),
    ],
)
def test_pulse_bad_input(args, match):
    with pytest.raises(AnalysisError, match=match):
        newmark_pulse(*args)


def test_sinusoid_and_record_bad_input():
    with pytest.raises(AnalysisError, match="frequency"):
        newmark_sinusoid(0.4, 0.0, 5, 0.2)
    with pytest.raises(AnalysisError, match="cycles"):
        newmark_sinusoid(0.4, 1.0, -1, 0.2)
    with pytest.raises(AnalysisError, match="time decreases at sample 2"):
        newmark_record([0.0, 1.0, 0.5], [0.0, 1.0, 0.0], 0.2)
    with pytest.raises(AnalysisError, match="same length"):
        newmark_record([0.0, 1.0], [0.0], 0.2)
    with pytest.raises(AnalysisError, match="not finite"):
        newmark_record([0.0, 1.0], [0.0, float("nan")], 0.2)
    with pytest.raises(AnalysisError, match="reverse_yield"):
        newmark_record([0.0, 1.0], [0.0, 1.0], 0.2, reverse_yield=-1.0)


def test_read_csv(tmp_path):
    p = tmp_path / "rec.csv"
    p.write_text("# a record in g\ntime, acceleration\n0, 0\n0.1, 0.5\n\n0.2, -0.25\n")
    t, a = read_acceleration_csv(p, unit="g")
    assert t.tolist() == [0.0, 0.1, 0.2]
    assert a.tolist() == pytest.approx([0.0, 0.5 * G, -0.25 * G])
    t2, a2 = read_acceleration_csv(p, unit="m/s2")
    assert a2.tolist() == pytest.approx([0.0, 0.5, -0.25])
    # a pulse written as a CSV gives the V3 result
    q = tmp_path / "pulse.csv"
    q.write_text("0,0.5\n0.2,0.5\n0.2,0\n1.0,0\n")
    r = newmark_record(*read_acceleration_csv(q, unit="g"), 0.2)
    assert r.displacement == pytest.approx(0.14715, rel=1e-9)


@pytest.mark.parametrize(
    "text, match",
    [
        ("0,0\n0.1,abc\n", r"line 2: acceleration value 'abc' is not a number"),
        ("t,a\n0,0\nx,1\n", r"line 3: time value 'x' is not a number"),
        ("0,0\n0.1,1,2\n", r"line 2: 3 column\(s\)"),
        ("0,0\n0.2,1\n0.1,1\n", r"line 3: time 0.1 s is before"),
        ("0,0\n0.1,nan\n", r"line 2: non-finite value"),
        ("t,a\n0,0\n", r"1 sample\(s\)"),
    ],
)
def test_read_csv_errors_name_file_and_line(tmp_path, text, match):
    p = tmp_path / "bad.csv"
    p.write_text(text)
    with pytest.raises(SceneError, match=match) as info:
        read_acceleration_csv(p, unit="g")
    assert str(p) in str(info.value)


def test_read_csv_unit_and_missing_file(tmp_path):
    p = tmp_path / "x.csv"
    p.write_text("0,0\n1,1\n")
    with pytest.raises(SceneError, match="unit"):
        read_acceleration_csv(p, unit="gal")
    with pytest.raises(TypeError):
        read_acceleration_csv(p)  # the unit is required
    with pytest.raises(SceneError, match="cannot read"):
        read_acceleration_csv(tmp_path / "missing.csv", unit="g")
