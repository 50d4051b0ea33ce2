"""Blocks at rest (issue 12): the quick form of validation/blocks_at_rest.py.

Runs the script's quick tables (T3 both slope directions, the V1 30/20 row both directions,
the V1 stick row with zero damping over 1 s, the active–passive pair at 1 s; ~5 s) and asserts
every gating row within the tolerance the script states; the tolerances are pinned here.
``ROCKDEM_FULL=1`` runs the full form (all three squat blocks, every V1 row, 1 s and 2 s).
"""

from __future__ import annotations

import importlib.util
import os
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.validation

VALIDATION_DIR = Path(__file__).resolve().parents[2] / "validation"
sys.path.insert(0, str(VALIDATION_DIR))
_spec = importlib.util.spec_from_file_location(
    "blocks_at_rest", VALIDATION_DIR / "blocks_at_rest.py"
)
br = importlib.util.module_from_spec(_spec)
sys.modules[_spec.name] = br
_spec.loader.exec_module(br)
QUICK = os.environ.get("ROCKDEM_FULL", "") in ("", "0")


@pytest.fixture(scope="module")
def tables():
    return br.collect(quick=QUICK)


def test_tolerances_are_those_of_issue_12():
    assert br.REL_TOL == 0.01 and br.AP_TOL == 0.02


def test_active_passive_force_balance():
    """The analytic pair: the joint's friction matters (+12 % without it), all forces are
    compressive, and the constraint a_B cos ψB = a_A cos ψA holds."""
    import math

    a, b, _, _ = br.active_passive_geometry()
    ma, mb = br.RHO * br.polygon_area(a), br.RHO * br.polygon_area(b)
    aa, ab, p, na, nb = br.active_passive(**br.AP, m_a=ma, m_b=mb)
    assert aa > 0 and p > 0 and na > 0 and nb > 0
    assert ab * math.cos(math.radians(br.AP["psi_b"])) == pytest.approx(
        aa * math.cos(math.radians(br.AP["psi_a"]))
    )
    frictionless = br.active_passive(**{**br.AP, "phi_i": 0.0}, m_a=ma, m_b=mb)[0]
    assert frictionless / aa - 1 > 5 * br.AP_TOL


@pytest.mark.parametrize("title", [t for t, _ in br.SECTIONS if "diagnostics" not in t])
def test_gating_rows(tables, title):
    rows = tables[title]
    assert rows
    bad = [c for c in rows if c.gate and c.passed is not True]
    assert not bad, "\n".join(
        f"{c.case}: expected {c.expected:.6g}, obtained {c.obtained:.6g}" for c in bad
    )
    for c in rows:
        if "settle steps" in c.extra:
            assert c.extra["start"] == "equilibrium"
            assert c.extra["verdict"] == "good", c.case
