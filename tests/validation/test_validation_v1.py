"""V1 validation (block sliding on an incline): the quick form of validation/sliding_block.py.

Runs the script's quick tables once (a few seconds) and asserts every gating row within the
tolerance the script states; the tolerances themselves are pinned to VALIDATION.md here, so a
row can never be made to pass by loosening it. ``ROCKDEM_FULL=1`` runs the full form instead.
"""

from __future__ import annotations

import importlib.util
import math
import os
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.validation

VALIDATION_DIR = Path(__file__).resolve().parents[2] / "validation"


def _load_script():
    sys.path.insert(0, str(VALIDATION_DIR))
    spec = importlib.util.spec_from_file_location(
        "v1_sliding_block", VALIDATION_DIR / "sliding_block.py"
    )
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # dataclasses look their module up while the class is built
    spec.loader.exec_module(mod)
    return mod


sb = _load_script()
QUICK = os.environ.get("ROCKDEM_FULL", "") in ("", "0")


@pytest.fixture(scope="module")
def tables():
    return sb.collect(quick=QUICK)


def _section(tables, fn):
    (title,) = [t for t, f in sb.SECTIONS if f is fn]
    return tables[title]


def _report(rows):
    return "\n" + "\n".join(
        f"  {c.case}: expected {c.expected:.6g}, obtained {c.obtained:.6g} {c.unit}, "
        f"error {c.error_text()}, tolerance {c.tolerance_text()}"
        for c in rows
    )


def _assert_gating(rows):
    bad = [c for c in rows if c.gate and c.passed is not True]
    assert not bad, "rows outside their tolerance:" + _report(bad)


# ----------------------------------------------------------------------------- expectations
def test_formula_reproduces_validation_table():
    sb.check_expectations()
    assert sb.acceleration(30, 35) == 0.0
    assert math.isclose(sb.MASS, 5000.0) and math.isclose(sb.AREA, 2.0)


def test_geometry_is_exact_and_published_gap_is_known():
    base, block = sb.incline_geometry(30.0)
    (x0, y0), (x1, y1) = base[2], base[1]
    for px, py in block[:2]:
        # lower corners on the slope line to round-off
        assert (
            abs((px - x0) * (y1 - y0) - (py - y0) * (x1 - x0)) / math.hypot(x1 - x0, y1 - y0)
            < 1e-12
        )
    assert max(sb.published_gaps()) > 1e-5  # the 4-decimal table leaves the corner hanging


def test_tolerances_are_those_of_validation_md():
    assert sb.REL_TOL == 0.01 and sb.SMALL_D == 0.5
    assert sb.ABS_TOL == pytest.approx(5e-3)
    assert sb.CREEP_LIMIT == 1e-3 and sb.CREEP_WINDOW == 5.0
    assert sb.stick_window(True) == (1.0, pytest.approx(2e-4))
    assert sb.stick_window(False) == (5.0, 1e-3)
    assert sb.tolerance_for(0.9) == ("rel", 0.01)
    assert sb.tolerance_for(0.4) == ("abs", pytest.approx(5e-3))


# ----------------------------------------------------------------------------- runs
def test_v1_rows(tables):
    rows = _section(tables, sb.v1_rows)
    cases = {c.case for c in rows}
    for theta, phi in sb.SLIDE_ROWS:
        assert f"{theta:g}/{phi:g} d(1 s)" in cases
    assert any("stick" in c for c in cases) and any("as published" in c for c in cases)
    for c in rows:
        if c.kind == "rel":
            assert c.tolerance == sb.REL_TOL and c.expected > sb.SMALL_D
        elif c.kind == "abs":
            assert c.tolerance == pytest.approx(sb.ABS_TOL) and c.expected <= sb.SMALL_D
        else:
            assert c.kind == "max" and c.tolerance == pytest.approx(sb.stick_window(QUICK)[1])
        assert c.extra["dt/dt_crit"] <= 1.0
    _assert_gating(rows)


def test_convergence_rows(tables):
    rows = _section(tables, sb.convergence_rows)
    assert len(rows) >= 2
    assert all(c.kind == "rel" and c.tolerance == sb.REL_TOL for c in rows)
    _assert_gating(rows)


def test_cohesion_rows(tables):
    rows = _section(tables, sb.cohesion_rows)
    assert any(c.kind == "max" for c in rows) and any(c.kind == "rel" for c in rows)
    _assert_gating(rows)


def test_diagnostics_do_not_gate(tables):
    rows = _section(tables, sb.diagnostic_rows)
    assert rows and not any(c.gate for c in rows)


def test_v1_stick_row_with_zero_damping(tables):
    """The V1 stick row with zero damping (issue 12): the default start settles the placed
    block, so nothing rings and the block does not creep (it was a strict xfail: 5.1 mm over
    5 s started as placed)."""
    (row,) = [c for c in _section(tables, sb.v1_rows) if c.case.startswith("30/35 stick, zero")]
    assert row.gate and row.passed is True, _report([row])
