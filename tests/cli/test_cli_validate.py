"""`rockdem validate`: one table over the validation scripts, exit code from the gating rows
(tested on the fast limit-equilibrium suite and on stand-in suites)."""

from __future__ import annotations

import math

import pytest

from rockdem import validate
from rockdem.cli import main


def test_list_names_every_suite(capsys):
    assert main(["validate", "--list"]) == 0
    out = capsys.readouterr().out
    for name in validate.SUITES:
        assert name in out
    for name, (script, _, _) in validate.SUITES.items():
        assert (validate.VALIDATION_DIR / f"{script}.py").exists(), name


def test_quick_limit_equilibrium_suite_prints_one_table_and_passes(capsys):
    assert main(["validate", "--only", "limit_equilibrium"]) == 0
    out = capsys.readouterr().out
    header = next(line for line in out.splitlines() if line.lstrip().startswith("#"))
    for column in ("case", "expected", "obtained", "error", "tolerance", "pass"):
        assert column in header
    assert "limit_equilibrium: FS dry" in out
    assert "rockdem validate: " in out and "gating rows within tolerance" in out


def _fake(rows):
    return ("limit_equilibrium", "stand-in", lambda m, full: rows(m))


def test_a_failing_row_gives_exit_1(monkeypatch, capsys):
    monkeypatch.setattr(
        validate,
        "SUITES",
        {"fake": _fake(lambda m: [m.Check("x", 1.0, 1.5, 0.01)])},
    )
    assert main(["validate"]) == 1
    assert "FAIL fake: x" in capsys.readouterr().out


def test_a_suite_that_raises_is_a_failing_row(monkeypatch, capsys):
    def boom(m):
        raise RuntimeError("kaput")

    monkeypatch.setattr(validate, "SUITES", {"fake": _fake(boom)})
    assert main(["validate"]) == 1
    assert "suite raised RuntimeError: kaput" in capsys.readouterr().out


def test_info_rows_do_not_fail(monkeypatch):
    monkeypatch.setattr(
        validate,
        "SUITES",
        {"fake": _fake(lambda m: [m.Check("skipped", 1.0, math.nan, None, "info")])},
    )
    assert main(["validate"]) == 0


def test_unknown_suite_is_an_input_error(capsys):
    assert main(["validate", "--only", "nope"]) == 2
    assert "unknown validation suite(s) nope" in capsys.readouterr().err


@pytest.mark.parametrize("full", [False, True])
def test_the_form_is_passed_to_the_scripts(monkeypatch, full):
    seen = {}

    def rows(m, f):
        seen["full"] = f
        return []

    monkeypatch.setattr(validate, "SUITES", {"fake": ("common", "stand-in", rows)})
    assert main(["validate"] + (["--full"] if full else [])) == 0
    assert seen["full"] is full
