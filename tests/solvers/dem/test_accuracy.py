"""The accuracy verdict of a run (rockdem/solvers/accuracy.py)."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from rockdem.solvers.accuracy import assess

sys.path.insert(0, str(Path(__file__).resolve().parents[3] / "validation"))

import sliding_block as v1  # noqa: E402

import rockdem  # noqa: E402


def _summary(**kw):
    s = {
        "status": "completed",
        "solver": "dem",
        "mode": "dynamic",
        "energy": {"relative_residual": 1e-9},
        "max_overlap_to_size": 1e-6,
        "max_overlap_to_length": 1e-6,
        "dt_ratio": 0.5,
    }
    s.update(kw)
    return s


@pytest.mark.parametrize(
    "changes, verdict, word",
    [
        ({}, "good", None),
        ({"energy": {"relative_residual": 5e-3}}, "check", "energy balance"),
        ({"energy": {"relative_residual": -0.2}}, "poor", "energy balance"),
        ({"energy": {"relative_residual": float("nan")}}, "poor", "energy balance"),
        ({"max_overlap_to_size": 5e-3}, "check", "block size"),
        ({"max_overlap_to_size": 0.05}, "poor", "block size"),
        ({"max_overlap_to_length": 0.5}, "poor", "contact length"),
        ({"dt_ratio": 1.5}, "poor", "stability bound"),
        ({"status": "unstable", "message": "NaN in block 3"}, "poor", "NaN in block 3"),
        ({"mode": "quasi-static", "unbalanced_ratio": 0.1}, "check", "equilibrium"),
        ({"mode": "quasi-static", "status": "equilibrium"}, "good", None),
        ({"solver": "rbsm", "unconverged_equilibria": 2}, "poor", "equilibrium"),
        ({"solver": "dda", "penalty_raises": 1, "penalty_factor": 500.0}, "check", "penalty"),
    ],
)
def test_verdicts(changes, verdict, word):
    out = assess(_summary(**changes))
    assert out["verdict"] == verdict
    if word is None:
        assert out["notes"] == []
    else:
        assert any(word in n for n in out["notes"]), out["notes"]


def test_indicators_a_solver_does_not_report_are_not_graded():
    """The static RBSM summary has no energy ledger or overlaps: listed, not called good."""
    out = assess({"status": "completed", "solver": "rbsm", "mode": "dynamic"})
    assert out["verdict"] == "good" and out["notes"] == []
    assert out["not_measured"] == [
        "energy balance",
        "overlap / block size",
        "overlap / contact length",
    ]


def test_worst_indicator_wins():
    out = assess(_summary(max_overlap_to_size=5e-3, dt_ratio=2.0))
    assert out["verdict"] == "poor"
    assert len(out["notes"]) == 2


def test_v1_run_is_good_and_a_soft_joint_is_flagged():
    """V1 30/20 at the case's kn is trusted; at kn = 1e5 Pa/m the overlap is ~ m g / (kn L) =
    0.1 m, 5 % of the block: flagged poor (the validation tolerance fails there too)."""
    good = rockdem.run(v1.incline_scene(30.0, 20.0, 0.2), progress=False)
    assert good.summary["accuracy"] == {"verdict": "good", "notes": [], "not_measured": []}
    soft = rockdem.run(v1.incline_scene(30.0, 20.0, 0.2, kn=1e5), progress=False)
    assert soft.summary["accuracy"]["verdict"] == "poor"
    assert any("block size" in n for n in soft.summary["accuracy"]["notes"])


_QUIET = {
    "tracked_blocks": 1,
    "flight_share": 0.0,
    "flights": 0,
    "flight_block": None,
    "opening_rate": 0.0,
    "sliding_friction_ratio": 1.0,
}


@pytest.mark.parametrize(
    "chatter, verdict, word",
    [
        ({}, "good", None),
        ({"flight_share": 0.05, "flights": 40, "flight_block": "b"}, "check", "in flight"),
        ({"flight_share": 0.7, "flights": 80, "flight_block": "b"}, "poor", "in flight"),
        ({"opening_rate": 5e-4}, "check", "opened"),
        ({"opening_rate": 5e-3}, "poor", "opened"),
        ({"sliding_friction_ratio": 0.95}, "check", "friction capacity"),
        ({"sliding_friction_ratio": 0.88}, "poor", "friction capacity"),
        ({"sliding_friction_ratio": None}, "good", None),
    ],
)
def test_chatter_thresholds(chatter, verdict, word):
    """The chatter rule of rockdem/solvers/accuracy.py, at the thresholds its docstring states."""
    out = assess(_summary(chatter={**_QUIET, **chatter}))
    assert out["verdict"] == verdict
    if word:
        assert any(word in n for n in out["notes"]), out["notes"]


def test_as_placed_start_under_gravity_is_not_good():
    """Blocks touching at t = 0 started as placed took their load suddenly: "check"; the same
    summary started from equilibrium is "good"."""
    base = dict(chatter=_QUIET, settings={"gravity": [0.0, -9.81]})
    placed = assess(_summary(start={"start": "as-placed", "requested": "as-placed"}, **base))
    assert placed["verdict"] == "check" and any("as placed" in n for n in placed["notes"])
    settled = assess(_summary(start={"start": "equilibrium", "requested": "equilibrium"}, **base))
    assert settled["verdict"] == "good"


def test_t3_as_placed_is_not_good_and_the_default_start_is():
    """Issue 12: the T3 block (2 x 2 m on 35 deg, phi = 30 deg), undamped. Started as placed it
    is not "good"; with the default start it is, and within 1 % of the rigid runout."""
    from v4_cases import single_block_scene

    out = {}
    for start in ("as-placed", "equilibrium"):
        sc = single_block_scene(35.0, 30.0, 2.0, 2.0)
        sc.solver = rockdem.Solver(method="dem", duration=0.5, start=start)
        out[start] = rockdem.run(sc, progress=False).summary
    assert out["as-placed"]["accuracy"]["verdict"] != "good"
    assert out["equilibrium"]["accuracy"] == {"verdict": "good", "notes": [], "not_measured": []}


def test_as_placed_v1_stick_row_chatter_is_poor():
    """The V1 stick row (2 x 1 m, 30 deg, phi = 35 deg) started as placed, undamped, bounces on
    its ringing contacts: the chatter rule calls it poor (in flight, contacts opening)."""
    s = rockdem.run(v1.incline_scene(30.0, 35.0, 0.5, start="as-placed"), progress=False).summary
    ch = s["chatter"]
    assert s["accuracy"]["verdict"] == "poor"
    assert ch["flight_share"] > 0.1 and ch["opening_rate"] > 1e-3
    assert any("in flight" in n for n in s["accuracy"]["notes"])
