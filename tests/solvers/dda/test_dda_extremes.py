"""DDA extremes: a block landing from a corner onto its face (contacts flipping), a 1e-3 m
block among 1e2 m blocks, friction 0° and 89°, a stack of 20 blocks settling statically."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[3] / "validation"))

from dda_common import (  # noqa: E402
    RHO,
    G,
    block,
    rect,
    run_v1,
    scene,
    stack_blocks,
    v1_acceleration,
)

import rockdem  # noqa: E402
from rockdem.model.model import build_model  # noqa: E402
from rockdem.solvers.dda.driver import DdaSolver  # noqa: E402


def test_block_on_a_corner_falls_onto_its_face():
    """A 1 m square tilted 30° resting on its lowest corner topples onto its face: the single
    corner contact flips to a face (two contacts), through impact and rocking, and the block
    comes to rest flat (dynamic, k01 = 1)."""
    v = np.array(rect(0, 0, 1, 1, angle_deg=30))
    v[:, 1] -= v[:, 1].min()
    v[:, 0] += 2.0
    sc = scene([block("base", rect(0, -1, 5, 1), fixed=True), block("b", v.tolist())],
               duration=2.0)  # fmt: skip
    res = rockdem.run(sc, progress=False)
    s = res.summary
    assert res.status == "completed"
    h = res.history["b"]
    assert math.degrees(h["rotation"][-1]) == pytest.approx(-30.0, abs=0.1)  # face down
    assert h["y"][-1] == pytest.approx(0.5, abs=1e-4)
    assert abs(h["omega"][-1]) < 0.05 and abs(h["vy"][-1]) < 0.05
    assert s["max_contacts"] >= 2 and s["oci_unconverged_steps"] == 0
    assert s["oci_iterations_max"] <= sc.solver.max_oci_iterations
    assert abs(s["energy"]["relative_residual"]) < 0.05


def test_millimetre_block_among_hundred_metre_blocks():
    """A 1e-3 m block slides on a fixed 30° incline (φ = 20°) beside two 100 m blocks sliding
    on the same incline: each follows a = g (sin θ − cos θ tan φ) within 1 %; per-block
    rounding, tolerances and step limits keep the small block right. (The 100 m blocks are of
    a 1000× stiffer material: a 50 m thick 5 GPa block's own elastic start-up shear would be
    ~8 mm of the 36 mm slid in 0.2 s.)"""
    th = math.radians(30)
    down = np.array([math.cos(th), -math.sin(th)])
    out = np.array([math.sin(th), math.cos(th)])
    h = 1000.0 * math.tan(th)
    base = block("base", [[0, 0], [1000, 0], [0, h]], fixed=True)

    def on_slope(name, s_along, w, t, **kw):
        p0 = np.array([0.0, h]) + s_along * down
        return block(name, [list(p0), list(p0 + w * down), list(p0 + w * down + t * out),
                            list(p0 + t * out)], **kw)  # fmt: skip

    blocks = [base, on_slope("big1", 50.0, 100.0, 50.0), on_slope("big2", 300.0, 100.0, 50.0),
              on_slope("tiny", 200.0, 1e-3, 1e-3)]  # fmt: skip
    sc = scene(blocks, friction=20.0, duration=0.2, interval=0.05)
    sc.materials.append(rockdem.Material(name="hard", density=RHO, young=5e12, poisson=0.25))
    for b in sc.blocks[1:3]:
        b.material = "hard"
    res = rockdem.run(sc, progress=False)
    assert res.status == "completed"
    a = v1_acceleration(30, 20)
    for name in ("big1", "big2", "tiny"):
        hist = res.history[name]
        d = (hist["x"][-1] - hist["x"][0]) * down[0] + (hist["y"][-1] - hist["y"][0]) * down[1]
        assert d == pytest.approx(0.5 * a * 0.2**2, rel=0.01), name
    assert any("tiny" in w for w in res.summary["warnings"])  # its rounding was reduced


def test_millimetre_block_rests_on_a_hundred_metre_block():
    """Static settling (k01 = 0, to equilibrium): the small block stays on the big one's top,
    its contacts closed at a penetration far below its size, carrying exactly its weight.
    (Its outline sits |εy| × r above the big block's deformed outline: the rounding radius
    r = 0.35 m is kept while the core strains — documented.)"""
    blocks = [block("base", rect(-50, -20, 300, 20), fixed=True), block("big", rect(0, 0, 100, 50)),
              block("tiny", rect(50, 50, 1e-3, 1e-3))]  # fmt: skip
    sc = scene(blocks, duration=20.0, mode="quasi-static")  # k01 = 0 by default there
    s = DdaSolver(build_model(sc))
    assert s.advance(20.0) == 7  # equilibrium
    assert s.ledger()["k01"] == 0.0
    out = s.world_outline()
    b = s.model.blocks
    top = out[b.outline_offsets[1] : b.outline_offsets[2], 1].max()
    bottom = out[b.outline_offsets[2] : b.outline_offsets[3], 1].min()
    eyy = abs(s.extra_columns()["eyy"][1])
    assert abs(bottom - top) < eyy * s.model.blocks.rounding[1] + 1e-6
    assert abs(s.pos[2, 0] - s.pos0[2, 0]) < 1e-6
    c = s.contacts()
    tiny = ((c["block_a"] == 2) | (c["block_b"] == 2)) & (c["state"] != 0)
    assert tiny.sum() >= 2 and np.all(np.abs(c["gap"][tiny]) < 1e-6 * 1e-3)
    on_tiny = np.where(c["block_a"][tiny] == 2, 1.0, -1.0)  # force is on block A
    assert np.sum(on_tiny * c["force"][tiny, 1]) == pytest.approx(RHO * 1e-6 * G, rel=1e-3)
    assert abs(np.sum(on_tiny * c["force"][tiny, 0])) < 1e-6 * RHO * 1e-6 * G


@pytest.mark.parametrize("phi", [0.0, 89.0])
def test_friction_zero_and_eighty_nine_degrees(phi):
    d, res, _ = run_v1(30, phi, duration=1.0)
    if phi == 0.0:
        assert d == pytest.approx(0.5 * G * 0.5, rel=1e-4)
        assert res.summary["oci_iterations_mean"] < 3
    else:
        assert abs(d) < 1e-5  # sticks (elastic settlement only)
        assert res.summary["oci_iterations_max"] == 1


def test_stack_of_twenty_blocks_settles_statically():
    """k01 = 0: the column reaches equilibrium; each block's mean vertical stress is
    −(W_above + W/2) / width (average-stress theorem), within 1e-4."""
    n, w, hgt = 20, 1.0, 0.5
    sc = scene(stack_blocks(n, w, hgt), duration=1.0, k01=0.0, mode="quasi-static")
    s = DdaSolver(build_model(sc))
    status = s.advance(1.0)
    assert status == 7  # equilibrium
    syy = s.extra_columns()["syy"][1:]
    weight = RHO * w * hgt * G
    expected = -(weight * (n - 1 - np.arange(n)) + 0.5 * weight) / w
    np.testing.assert_allclose(syy, expected, rtol=1e-4)
    assert np.max(np.abs(s.vmid[1:])) < 1e-6
    led = s.ledger()
    assert led["k01"] == 0.0 and led["oci_unconverged_steps"] == 0
    assert np.max(np.abs(s.pos[1:, 0] - s.pos0[1:, 0])) < 1e-6  # no lateral drift
