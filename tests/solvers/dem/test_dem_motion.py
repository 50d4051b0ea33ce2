"""Prescribed motions (time tables), base excitation, and buffer growth during a run."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import block, coulomb, rect, scene

import rockdem
from rockdem.contact.buffers import ContactBuffer
from rockdem.core import codes
from rockdem.model.model import build_model
from rockdem.solvers.dem import state as S
from rockdem.solvers.dem.driver import DemSolver

G = 9.81


def _driven(motion, duration=1.0):
    blocks = [block("plate", rect(0, 0, 1, 0.2), motion=motion)]
    return rockdem.run(scene(blocks, duration=duration, interval=0.1, gravity=None))


def test_velocity_table_is_followed_exactly():
    """x(t) = ∫ v dt of the piecewise-linear table: v ramps 0 → 2 m/s over 0.5 s then holds,
    so x(1) = 0.5 + 1.0 = 1.5 m (the midpoint rule is exact for a linear velocity)."""
    r = _driven({"velocity": [[0.0, 0.0, 0.0], [0.5, 2.0, 0.0]]})
    h = r.history["plate"]
    assert h["x"][-1] - h["x"][0] == pytest.approx(1.5, rel=1e-9)
    assert h["vx"][-1] == pytest.approx(2.0, rel=1e-12)
    np.testing.assert_allclose(h["y"], h["y"][0], atol=0)


def test_acceleration_table_is_integrated():
    """a = 2 m/s² for 0.6 s then 0 (table ends): v = 1.2 m/s afterwards, x(1) = 0.36 + 0.48 m."""
    r = _driven({"acceleration": [[0.0, 2.0, 0.0], [0.6, 2.0, 0.0]]})
    h = r.history["plate"]
    assert h["x"][-1] - h["x"][0] == pytest.approx(0.84, rel=1e-6)
    assert h["vx"][-1] == pytest.approx(1.2, rel=1e-9)


def test_newmark_rectangular_pulse_v3_n1():
    """V3 N1: a block on a flat base with μ = 0.2; the base accelerates at A g = 0.5 g for
    t0 = 0.2 s. Newmark: permanent relative displacement V²/(2 g N) (1 − N/A) = 0.14715 m,
    sliding stops at t0 A / N = 0.5 s. Tolerance 2 % (VALIDATION.md)."""
    mu, A, t0 = 0.2, 0.5, 0.2
    pulse = [[0.0, A * G, 0.0], [t0, A * G, 0.0], [t0 + 1e-9, 0.0, 0.0], [2.0, 0.0, 0.0]]
    blocks = [
        block("base", rect(-2.0, -1.0, 6.0, 1.0), motion={"acceleration": pulse}),
        block("block", rect(0.0, 0.0, 1.0, 0.5)),
    ]
    sc = scene(
        blocks,
        duration=1.0,
        interval=0.01,
        joints=[coulomb(friction=math.degrees(math.atan(mu)), kn=1e9, ks=1e9)],
    )
    r = rockdem.run(sc)
    rel = r.history["block"]["x"] - r.history["base"]["x"]
    rel -= rel[0]
    V = A * G * t0
    expected = V**2 / (2 * G * mu) * (1 - mu / A)
    assert -rel[-1] == pytest.approx(expected, rel=0.02)
    # Relative sliding has stopped by 0.5 s (+ 2 output intervals).
    t = r.history.time
    assert abs(rel[t >= 0.52][0] - rel[-1]) < 1e-3 * expected


def test_buffer_overflow_is_recovered_identically():
    """Starting with contact and pair buffers far too small, the run grows them between chunks
    and gives bit-identical positions to a run with ample buffers."""
    blocks = [block("base", rect(-1, -1, 4, 1), fixed=True)]
    blocks += [block(f"b{k}", rect(0.5 * (k % 4), 0.5 * (k // 4), 0.5, 0.5)) for k in range(8)]
    sc = scene(blocks, duration=0.05)
    ample = DemSolver(build_model(sc))
    tiny = DemSolver(build_model(sc))
    tiny.buf = ContactBuffer.empty(1)
    tiny.new = ContactBuffer.empty(1)
    tiny.pairs = np.zeros((1, 2), np.int64)
    tiny.scratch = np.zeros((1, 4), np.int64)
    assert ample.advance(0.05) == codes.OK
    assert tiny.advance(0.05) == codes.OK
    assert tiny.buf.capacity >= ample.isim[S.I_MAXCONT] > 10
    np.testing.assert_array_equal(tiny.pos, ample.pos)
