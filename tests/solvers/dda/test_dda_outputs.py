"""DDA through the runner and the CLI: summary keys, history, frames, the energy ledger,
quasi-static stop, pausing, failure messages, and the per-block stress/strain columns."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[3] / "validation"))

from dda_common import block, incline_blocks, newmark_scene, rect, scene, stack_blocks  # noqa: E402

import rockdem  # noqa: E402
from rockdem.cli import main  # noqa: E402
from rockdem.io.results import read_history_csv  # noqa: E402
from rockdem.model.model import build_model  # noqa: E402
from rockdem.solvers.dda import state as S  # noqa: E402
from rockdem.solvers.dda.driver import DdaSolver  # noqa: E402

DDA_KEYS = {
    "oci_iterations_mean", "oci_iterations_max", "dt_cuts", "penalty", "k01", "dt", "dt_ratio",
    "dt_crit", "penalty_factor", "linear_solver", "plane", "max_contacts", "contact_updates",
    "max_overlap_to_size", "max_overlap_to_length", "unbalanced_ratio", "oci_two_cycles",
    "oci_unconverged_steps", "penalty_raises", "g2", "exact_rotation",
}  # fmt: skip


def test_run_writes_summary_history_and_frames(tmp_path):
    res = rockdem.run(newmark_scene("N1", duration=0.3)[0], out=tmp_path)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["solver"] == "dda" and summary["status"] == "completed"
    assert DDA_KEYS <= set(summary)
    assert summary["k01"] == 1.0 and summary["penalty_factor"] == 50.0
    assert 1.0 <= summary["oci_iterations_mean"] <= summary["oci_iterations_max"]
    assert abs(summary["energy"]["relative_residual"]) < 1e-5
    times, names, cols = read_history_csv(tmp_path / "history.csv")
    assert names == ["base", "block"] and times[-1] == pytest.approx(0.3)
    assert list(cols) == ["x", "y", "rotation", "vx", "vy", "omega", "sxx", "syy", "sxy", "exx",
                          "eyy", "gxy", "area_ratio"]  # fmt: skip
    assert np.all(cols["area_ratio"][:, 1] > 0.999)
    assert (tmp_path / "frames" / "series.pvd").exists()
    assert res.history["base"]["vx"][-1] == pytest.approx(0.5 * 9.81 * 0.2, rel=1e-8)


def test_extra_columns_hold_stress_and_strain():
    s = DdaSolver(build_model(scene(stack_blocks(3), duration=0.2, k01=0.0)))
    s.advance(0.2)
    cols = s.extra_columns()
    assert list(cols) == ["sxx", "syy", "sxy", "exx", "eyy", "gxy", "area_ratio"]
    assert cols["syy"][1] < cols["syy"][3] < 0.0  # compression grows downwards
    assert np.all(cols["syy"][0] == 0.0)  # the rigid fixed base carries no stress
    assert np.all(np.abs(cols["area_ratio"][1:] - 1.0) < 1e-3)


def test_cli_runs_a_dda_case(tmp_path, capsys):
    case = Path(__file__).resolve().parents[3] / "cases" / "v3_n1_dda.toml"
    assert main(["run", str(case), "--out", str(tmp_path / "n1"), "--no-progress"]) == 0
    assert "completed" in capsys.readouterr().out


def test_energy_ledger_closes_for_a_sliding_block():
    res = rockdem.run(scene(list(incline_blocks(30)), friction=20, duration=1.0))
    e = res.summary["energy"]
    assert abs(e["relative_residual"]) < 1e-6
    assert e["friction_dissipated"] > 0.5 * -e["potential"]
    assert e["kinetic"] == pytest.approx(0.5 * 5000.0 * 1.81281**2, rel=2e-3)


def test_quasi_static_mode_stops_at_equilibrium():
    res = rockdem.run(scene(stack_blocks(5), duration=10.0, mode="quasi-static"))
    assert res.status == "equilibrium" and res.summary["time"] < 10.0
    assert res.summary["k01"] == 0.0 and res.summary["unbalanced_ratio"] < 1e-5


def test_pause_and_resume_give_the_same_state():
    sc = scene(list(incline_blocks(30)), friction=20, duration=0.3)
    a = DdaSolver(build_model(sc))
    a.advance(0.3)
    b = DdaSolver(build_model(sc))
    assert b.advance(0.3, pause_step=7) == S.PAUSED and b.steps == 7
    assert b.advance(0.3) == S.OK
    np.testing.assert_array_equal(a.pos, b.pos)


def test_contact_without_law_stops_with_a_message():
    sc = scene([block("a", rect(0, 0, 4, 1), fixed=True), block("b", rect(1, 1.2, 1, 1))],
               duration=0.5)  # fmt: skip
    sc.materials.append(rockdem.Material(name="ice", density=900.0, young=9e9, poisson=0.3))
    sc.blocks[1].material = "ice"
    sc.joints[0].between = ("rock", "rock")
    res = rockdem.run(sc)
    assert res.status == "unstable" and "no joint law applies" in res.summary["message"]


def test_buffers_grow_without_changing_the_result():
    sc = scene(stack_blocks(6), duration=0.05, dt=0.01)
    a = DdaSolver(build_model(sc))
    a.advance(0.05)
    b = DdaSolver(build_model(sc))
    from rockdem.contact.buffers import ContactBuffer

    b.buf, b.new = ContactBuffer.empty(1), ContactBuffer.empty(1)
    b._alloc_contact_work(1)
    b.prof = np.zeros(4)
    b.advance(0.05)
    np.testing.assert_array_equal(a.pos, b.pos)
