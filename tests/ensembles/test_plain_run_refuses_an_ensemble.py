"""`rockdem run` (and rockdem.load_scene) on an ensemble scene: one message that names the
distribution or the [ensemble] table and says which command runs it, exit code 2."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

import rockdem
from rockdem.cli import main
from rockdem.core.errors import SceneError
from rockdem.scene import scene_from_dict

CASE = Path(__file__).resolve().parents[2] / "cases" / "ensembles" / "planar_ensemble.toml"


def test_the_shipped_ensemble_case_is_refused_by_run_with_the_command_to_use(tmp_path, capsys):
    assert main(["run", str(CASE), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("error:") == 1 and "rockdem ensemble" in err
    assert not (tmp_path / "out").exists()


def test_load_scene_names_the_ensemble_table(tmp_path):
    with pytest.raises(SceneError, match=r"\[ensemble\] describes an ensemble") as info:
        rockdem.load_scene(CASE)
    assert "rockdem ensemble FILE --samples N --out DIR" in str(info.value)


def test_a_distribution_alone_is_named_by_its_table_block_and_key():
    data = tomllib.loads(CASE.read_text())
    del data["ensemble"]
    with pytest.raises(SceneError, match=r"\[\[joint\]\] 'plane': key 'friction' is a distri"):
        scene_from_dict(data, "planar_ensemble.toml")
