"""V6 joint-law validation: the quick form of validation/joint_laws.py (every gating row within
its tolerance, figures written)."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.validation

VALIDATION_DIR = Path(__file__).resolve().parents[2] / "validation"


def _load_script():
    sys.path.insert(0, str(VALIDATION_DIR))
    spec = importlib.util.spec_from_file_location("v6_joint_laws", VALIDATION_DIR / "joint_laws.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod


def test_joint_law_validation_quick(tmp_path):
    jl = _load_script()
    figs: dict = {}
    tables = jl.collect(quick=True, figs=figs)
    bad = [
        f"{title}: {c.case}: expected {c.expected:.6g}, obtained {c.obtained:.6g} {c.unit}"
        for title, rows in tables.items()
        for c in rows
        if c.gate and c.passed is False
    ]
    assert not bad, "\n".join(bad)
    written = jl.write_figures(tmp_path, figs)
    names = {p.name for p in written}
    assert {"bb_cyclic.png", "bb_dem_vs_lab.png", "rs_spring_slider.png"} <= names
    assert all(p.stat().st_size > 1000 for p in written)
