"""DDA validation in quick form: V1 (the issue's penalty × Δt table corners and the V1 rows),
V3 N1, N2, N4 (2 %), V8 (the same scene files under DEM and DDA). The scripts in validation/
print the full tables; the tolerances are pinned here."""

from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path

import pytest

VALIDATION_DIR = Path(__file__).resolve().parents[3] / "validation"
sys.path.insert(0, str(VALIDATION_DIR))

from dda_common import expected_newmark, newmark_scene, relative_slide  # noqa: E402

import rockdem  # noqa: E402

pytestmark = pytest.mark.validation


def _load(name):
    spec = importlib.util.spec_from_file_location(f"{name}_mod", VALIDATION_DIR / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod


def _report(rows):
    return "\n".join(
        f"  {c.case}: expected {c.expected:.6g}, obtained {c.obtained:.6g}, {c.error_text()}"
        for c in rows
    )


@pytest.fixture(scope="module")
def v1():
    return _load("dda_v1").collect(quick=True)


def test_v1_penalty_and_time_step_table(v1):
    (rows,) = [r for t, r in v1.items() if t.startswith("2.")]
    assert len(rows) == 4
    assert all(c.tolerance == 0.005 for c in rows)  # the 0.5 %
    bad = [c for c in rows if not c.passed]
    assert not bad, _report(bad)


def test_v1_rows_and_stick(v1):
    (rows,) = [r for t, r in v1.items() if t.startswith("1.")]
    bad = [c for c in rows if not c.passed]
    assert not bad, _report(bad)
    assert any("30/0" in c.case for c in rows) and any("30/89" in c.case for c in rows)


def test_v1_penalty_extremes_are_reported_or_refused(v1):
    (rows,) = [r for t, r in v1.items() if t.startswith("3.")]
    for c in rows[:-1]:
        assert c.extra["warned"], c.case
    soft = rows[2]  # penalty = E on a 5 MPa rock: the penetration check raises it
    assert soft.extra["raised"] >= 1 and "penalty raised" in soft.note
    assert rows[-1].passed and "ill-conditioned" in rows[-1].note


@pytest.mark.parametrize("case", ["N1", "N2", "N4"])
def test_v3_newmark_by_dda(case):
    sc, along = newmark_scene(case)
    res = rockdem.run(sc, progress=False)
    assert res.status == "completed"
    d = float(relative_slide(res, along)[-1])
    published, sampled = expected_newmark(case)
    assert d == pytest.approx(published, rel=0.02)
    assert d == pytest.approx(sampled, rel=0.01)
    if case != "N4":  # sliding stops at t0 A / N
        n = 0.2 if case == "N1" else math.cos(math.radians(20)) * math.tan(math.radians(30))
        n -= 0.0 if case == "N1" else math.sin(math.radians(20))
        t_stop = 0.2 * 0.5 / n
        t = res.history.time
        slide = relative_slide(res, along)
        assert abs(slide[t >= t_stop + 0.02][0] - slide[-1]) < 1e-3 * d


def test_v8_same_files_under_dem_and_dda():
    rows = _load("dda_v8").collect(quick=True)
    assert {c.case.split("[")[1] for c in rows} == {"DEM]", "DDA]"}
    bad = [c for c in rows if not c.passed]
    assert not bad, _report(bad)
    for c in rows:
        assert c.extra["wall s"] > 0 and c.extra["steps"] > 0
