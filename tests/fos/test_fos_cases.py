"""The slope cases of issue 6 through `rockdem fos` / `rockdem run`, against VALIDATION.md:

* V2 plane failure by strength reduction of the sliding plane: dry 1.347 ± 2 % (DDA here; DEM
  in tests/fos/test_fos.py through the CLI). Water (0.794), bolt (1.695) and both (1.000) need the
  ``[water]`` / ``[[bolt]]`` tables of the slope-physics branch: those tests are skipped only
  while ``rockdem.Scene`` has no ``water`` / ``bolts`` fields, and run as soon as it has.
* V4 Goodman–Bray: φ_crit = atan(tan 45° / F) within ± 1.5° of 38.15°, DEM and DDA.
* V4 T1–T3 modes by DEM and DDA; V3 N1, N2, N4 by DEM ± 2 %; the seismic case (run and static
  factor); the slope cut by two joint sets (bracket consistency, planar upper bound).

The builders and thresholds are those of validation/slope_stability.py (one definition).
"""

from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path

import pytest

VALIDATION_DIR = Path(__file__).resolve().parents[2] / "validation"
sys.path.insert(0, str(VALIDATION_DIR))

import rockdem  # noqa: E402
from rockdem.fos import factor_of_safety  # noqa: E402

pytestmark = pytest.mark.validation


def _load(name):
    spec = importlib.util.spec_from_file_location(f"{name}_mod", VALIDATION_DIR / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod


S = _load("slope_stability")
CASES = S.CASES


def test_tolerances_are_those_of_validation_md():
    assert (S.FOS_REL, S.PHI_ABS, S.NEWMARK_REL) == (0.02, 1.5, 0.02)
    assert S.PHI_CRIT == 38.15 and S.V2_PUBLISHED["dry"] == 1.347


def test_v2_dry_by_dda_static():
    r = factor_of_safety(CASES / "v2_planar_slide.toml", joints=["plane"], solver="dda")
    assert r.factor == pytest.approx(1.347, rel=0.02)
    assert r.bracket[1] - r.bracket[0] <= 0.01


@pytest.mark.parametrize("variant", ["water", "bolt", "water+bolt"])
def test_v2_water_and_bolt_rows_by_strength_reduction(variant):
    """Hoek & Bray: crack full of water 0.794, dry with the bolt 1.695, both 1.000 (± 2 %)."""
    assert S.v2_expected(variant) == pytest.approx(S.V2_PUBLISHED[variant], abs=5e-4)
    r = factor_of_safety(S.v2_scene(variant), joints=["plane"], solver="dem")
    assert r.factor == pytest.approx(S.V2_PUBLISHED[variant], rel=0.02)


@pytest.mark.parametrize("method", ["dem", "dda"])
def test_v4_goodman_bray_critical_friction(method):
    r = factor_of_safety(CASES / "v4_goodman_bray.toml", solver=method)
    phi = math.degrees(math.atan(math.tan(math.radians(45.0)) / r.factor))
    assert phi == pytest.approx(38.15, abs=1.5)
    # the scene file stands at φ = 45° and its factor is tan 45° / tan φ_crit
    assert r.trials[0].factor == 1.0 and r.trials[0].stable


@pytest.mark.parametrize("method", ["dem", "dda"])
@pytest.mark.parametrize("label,args,mode", S.T_MODES, ids=[t[0][:2] for t in S.T_MODES])
def test_single_block_modes(method, label, args, mode):
    psi, phi, b, h = args
    res = rockdem.run(S.single_block_scene(psi, phi, b, h, method), progress=False)
    got, deg, slip = S.block_mode(res, psi, b)
    assert got == mode, f"{label} [{method}]: rotation {deg:.3g} deg, slip {slip:.3g} m"


def test_v3_all_rows_by_dem():
    bad = [c for c in S.v3_rows() if not c.passed]
    assert not bad, [(c.case, c.obtained, c.expected) for c in bad]


def test_seismic_case_run_and_static_factor():
    rows = S.seismic_rows()
    assert [c.passed for c in rows] == [True, True], [(c.case, c.obtained) for c in rows]


@pytest.mark.parametrize("method", ["dem", "dda"])
def test_two_set_slope_bracket_and_planar_bound(method):
    """No analytic factor: the bracket is the search's own (every stable trial below every
    unstable one, width ≤ tolerance) and the factor does not exceed the planar limit-
    equilibrium factor of the admissible slab slide on J1 by more than 2 %."""
    r = factor_of_safety(CASES / "jointed_slope_fos.toml", solver=method, tolerance=0.05)
    stable = [t.factor for t in r.trials if t.stable]
    unstable = [t.factor for t in r.trials if not t.stable]
    lo, hi = r.bracket
    assert max(stable) == lo < hi == min(unstable) and hi - lo <= 0.05
    planar = math.tan(math.radians(42.0)) / math.tan(math.radians(35.0))
    assert 0.7 * planar < r.factor < 1.02 * planar
