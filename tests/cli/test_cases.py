"""The shipped cases run (each in a quick form) through the CLI and the Python API."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

import rockdem
from rockdem.cli import main
from rockdem.io.results import read_history_csv

CASES = sorted((Path(__file__).resolve().parents[2] / "cases").glob("*.toml"))
SUMMARY_KEYS = {
    "solver",
    "steps",
    "wall_time_s",
    "dt",
    "dt_ratio",
    "n_blocks",
    "max_contacts",
    "energy",
    "status",
}


def test_cases_exist():
    assert {p.name for p in CASES} >= {
        "sliding_block.toml",
        "jointed_slope.toml",
        # issue 6 slope cases (tests/fos/test_fos_cases.py runs `rockdem fos` on each)
        "v2_planar_slide.toml",
        "v4_goodman_bray.toml",
        "jointed_slope_fos.toml",
        "seismic_newmark.toml",
    }


def test_goodman_bray_case_file_is_the_generator_output():
    """cases/v4_goodman_bray.toml is exactly what validation/v4_cases.py writes."""
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "validation"))
    from v4_cases import GB_CASE, goodman_bray_toml

    assert GB_CASE.read_text() == goodman_bray_toml()


@pytest.mark.parametrize("path", CASES, ids=lambda p: p.stem)
def test_case_runs_quick_form(path, tmp_path):
    """Every case loads, runs 0.05 s and writes the contracted outputs."""
    scene = rockdem.load_scene(path)
    scene.solver.duration = 0.05
    scene.output.interval = 0.01
    scene.output.figure = False
    for stage in scene.stages:  # a staged case: every stage 0.05 s, in its own folder
        stage.duration, stage.output = 0.05, {}
    result = rockdem.run(scene, out=tmp_path)
    assert result.status in ("completed", "equilibrium")
    if scene.stages:
        top = json.loads((tmp_path / "summary.json").read_text())
        assert top["stages_run"] == len(scene.stages)
        tmp_path = tmp_path / top["stages"][-1]["folder"]  # the last stage's run folder
        result = result.stages[-1]
    assert (tmp_path / "history.csv").exists()
    assert (tmp_path / "frames" / "series.pvd").exists()
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert SUMMARY_KEYS <= set(summary)
    assert abs(summary["energy"]["relative_residual"]) < 1e-2
    times, names, cols = read_history_csv(tmp_path / "history.csv")
    np.testing.assert_allclose(times, [0.0, 0.01, 0.02, 0.03, 0.04, 0.05], atol=1e-12)
    if scene.scene.dim == 3:  # docs/scene-format.md, 3D outputs
        assert list(cols)[:13] == "x y z qw qx qy qz vx vy vz wx wy wz".split()
    else:
        assert list(cols)[:6] == ["x", "y", "rotation", "vx", "vy", "omega"]
    assert names == result.history.names


def test_sliding_block_cli_full_case(tmp_path, capsys):
    """The README's quick-start case through the CLI: exit 0, and the block slides
    d(2 s) = ½ g (sin 30° − cos 30° tan 20°) 4 = 3.62563 m within 1 % (V1)."""
    out = tmp_path / "sb"
    assert (
        main(
            [
                "run",
                str(CASES[[p.stem for p in CASES].index("sliding_block")]),
                "--out",
                str(out),
                "--no-progress",
            ]
        )
        == 0
    )
    assert "completed" in capsys.readouterr().out
    times, names, cols = read_history_csv(out / "history.csv")
    k = names.index("block")
    d = math.hypot(cols["x"][-1, k] - cols["x"][0, k], cols["y"][-1, k] - cols["y"][0, k])
    assert times[-1] == 2.0
    assert d == pytest.approx(3.62563, rel=0.01)
    assert (out / "figure.png").stat().st_size > 1000


def test_jointed_slope_moves_only_above_daylighting_joints(tmp_path):
    """In the jointed slope, the fixed blocks never move, the blocks resting on the back wall
    barely move, and the blocks moving fastest move down the slope (x decreasing, y
    decreasing). Started from equilibrium (the default) the sliding blocks accelerate from rest
    without the sudden-load kick of an as-placed start: 9.6 mm in 0.3 s, so 0.4 s is run."""
    scene = rockdem.load_scene(CASES[[p.stem for p in CASES].index("jointed_slope")])
    scene.solver.duration = 0.4
    scene.output.figure = False
    r = rockdem.run(scene)
    h = r.history
    assert np.all(h["base"]["x"] == h["base"]["x"][0])
    disp = np.array([h.displacement(n)[-1] for n in h.names])
    fastest = h.names[int(np.argmax(disp))]
    assert disp.max() > 0.01
    assert h[fastest]["x"][-1] < h[fastest]["x"][0]
    assert h[fastest]["y"][-1] < h[fastest]["y"][0]
