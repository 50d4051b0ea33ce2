"""validation/limit_equilibrium.py (V2–V5 LE utilities) runs and every gating row passes.

The tolerances are pinned here too, so a row cannot be made to pass by loosening it in the
script: 4 significant figures on the Hoek & Bray factors of safety, 0.1 % on Newmark, the
published φ_crit = 38.15° within 0.02° (exactly evaluated: 38.134°, see the script's doc).
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

VALIDATION_DIR = Path(__file__).resolve().parents[2] / "validation"


def _load():
    sys.path.insert(0, str(VALIDATION_DIR))
    spec = importlib.util.spec_from_file_location(
        "le_validation", VALIDATION_DIR / "limit_equilibrium.py"
    )
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod


le = _load()


def test_tolerances_pinned():
    assert le.FS_TOL == 5e-4
    assert le.NEWMARK_REL == 1e-3
    assert le.PHI_PUBLISHED == 38.15 and le.PHI_TOL == 0.02
    assert le.P0_REL_LIMIT == 0.005


def test_every_gating_row_passes(capsys):
    assert le.main([]) == 0
    out = capsys.readouterr().out
    assert "32/32 gating rows within tolerance" in out  # V2–V4: 27, V5 wedge: 5
    tables = le.collect()
    rows = [c for v in tables.values() for c in v]
    bad = [c for c in rows if c.gate and c.passed is not True and c.kind != "info"]
    assert not bad, [(c.case, c.obtained) for c in bad]
    assert {c.case for c in rows} >= {"FS dry", "N4 total, 5 cycles"}
