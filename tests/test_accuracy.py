"""The accuracy verdict of a run (rockdem/accuracy.py)."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from rockdem.accuracy import assess

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "validation"))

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
