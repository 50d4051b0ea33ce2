"""Strength reduction (rockdem.fos, `rockdem fos`): reduction rules, the search, refusals,
outputs.

The analytic check: a rigid block on a plane dipping θ with friction φ and no cohesion stands
while tan φ / F ≥ tan θ, so its factor of safety is F = tan φ / tan θ exactly (rigid-plastic
sliding; the elastic contact settles without changing the ratio τ/σ).
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "validation"))

from dda_common import incline_blocks  # noqa: E402
from dda_common import scene as dda_scene  # noqa: E402

import rockdem  # noqa: E402
from rockdem.cli import main  # noqa: E402
from rockdem.core.errors import RockdemError  # noqa: E402
from rockdem.fos import (  # noqa: E402
    FosError,
    FosSettings,
    factor_of_safety,
    reduced_params,
    trial_scene,
)

THETA, PHI = 30.0, 40.0
F_INCLINE = math.tan(math.radians(PHI)) / math.tan(math.radians(THETA))  # 1.4532


def incline(method="dem", **joint):
    from dda_common import coulomb

    sc = dda_scene(list(incline_blocks(THETA)), friction=PHI, method=method, name="incline")
    if joint:
        sc.joints = [coulomb(PHI, **joint)]
    return sc


def test_reduced_params_divide_strength_only():
    p = rockdem.Joint(
        name="j",
        law="coulomb",
        params=dict(kn=1e9, ks=2e9, friction=30.0, cohesion=1e5, tension=4e4, dilation=5.0),
    ).params
    r = reduced_params("coulomb", p, 2.0)
    assert math.tan(math.radians(r["friction"])) == pytest.approx(math.tan(math.radians(30)) / 2)
    assert (r["cohesion"], r["tension"]) == (5e4, 2e4)
    assert (r["kn"], r["ks"], r["dilation"]) == (1e9, 2e9, 5.0)  # not strength
    assert r["residual_friction"] is None  # the law's default (= φ, reduced) still applies
    assert reduced_params("coulomb", p, 1e-6)["friction"] <= 89.9  # strengthened: capped


def test_bilinear_envelope_is_divided_exactly():
    """τ(σn)/F for the whole bilinear envelope: both lines' tan φ and the intercept."""
    from rockdem.laws import get_law

    p = rockdem.Joint(
        name="j",
        law="bilinear-coulomb",
        params=dict(kn=1e9, ks=1e9, friction=40.0, friction_high=25.0, cohesion=2e4,
                    transition_stress=1e6),
    ).params  # fmt: skip
    r = reduced_params("bilinear-coulomb", p, 1.6)
    assert r["transition_stress"] == 1e6
    t1, t2 = (math.tan(math.radians(r[k])) for k in ("friction", "friction_high"))
    assert t1 == pytest.approx(math.tan(math.radians(40)) / 1.6)
    assert t2 == pytest.approx(math.tan(math.radians(25)) / 1.6)
    assert r["cohesion"] == pytest.approx(2e4 / 1.6)
    given = {k: v for k, v in r.items() if v is not None}
    get_law("bilinear-coulomb").validate(given, "reduced")  # still a valid parameter set


@pytest.mark.parametrize("method", ["dem", "dda"])
def test_block_on_incline_factor_is_tan_ratio(method):
    r = factor_of_safety(incline(method), solver=method, tolerance=0.01)
    assert r.factor == pytest.approx(F_INCLINE, rel=0.01)
    lo, hi = r.bracket
    assert hi - lo <= 0.01 and r.converged
    stable = [t.factor for t in r.trials if t.stable]
    unstable = [t.factor for t in r.trials if not t.stable]
    assert max(stable) == lo < hi == min(unstable)  # the bracket is the search's own
    assert lo <= F_INCLINE * 1.002 and hi >= F_INCLINE * 0.998
    assert all(t.verdict == "at rest" for t in r.trials if t.stable)
    if method == "dem":  # weakening mid-run keeps the energy ledger closed (measured ≤ 1e-5:
        # the damped start under gravity; a trial that slides is no worse than one at rest)
        assert max(abs(t.energy_residual) for t in r.trials) < 1e-4


def test_cohesion_enters_divided():
    """With cohesion c on the 2 m contact: F solves (c L / F + N tan φ / F) = W sin θ, i.e.
    F = (c L + W cos θ tan φ) / (W sin θ)."""
    c = 2e3  # Pa
    sc = incline(cohesion=c, residual_cohesion=c)
    w = 2500.0 * 2.0 * 9.81
    th, ph = math.radians(THETA), math.radians(PHI)
    expected = (c * 2.0 + w * math.cos(th) * math.tan(ph)) / (w * math.sin(th))
    r = factor_of_safety(sc, tolerance=0.01)
    assert r.factor == pytest.approx(expected, rel=0.01)


def test_no_factor_in_range_is_reported_not_invented():
    r = factor_of_safety(incline(), settings=FosSettings(f_max=1.3))
    assert r.factor is None and r.bracket == (1.3, None) and not r.converged
    assert all(t.stable for t in r.trials)
    assert "no factor of safety found: stable up to F = 1.3" in r.headline()


def test_trial_scene_records_what_it_changes():
    sc = rockdem.load_scene(ROOT / "cases" / "seismic_newmark.toml")
    dem, notes = trial_scene(sc, "dem", FosSettings())
    assert dem.blocks[0].fixed and dem.blocks[0].motion is None
    assert dem.solver.local_damping == 0.8 and dem.solver.mode == "dynamic"
    assert any("prescribed motion replaced" in n for n in notes)
    assert sc.blocks[0].motion is not None  # the caller's scene is untouched
    dda, notes = trial_scene(sc, "dda", FosSettings())
    assert dda.solver.k01 == 0.0


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (dict(joints=["nope"]), "joint 'nope' (--joints) is not defined; defined joints: j"),
        (dict(solver="rbsm"), "strength reduction runs with solver 'dem' or 'dda'"),
        (dict(tolerance=0.0), "fos setting 'tolerance' = 0.0; expected a finite number > 0"),
    ],
)
def test_bad_requests_are_refused(change, message):
    with pytest.raises(RockdemError, match=message.replace("(", r"\(").replace(")", r"\)")):
        factor_of_safety(incline(), **change)


def test_laws_without_a_strength_factor_are_refused():
    sc = incline()
    sc.joints = [
        rockdem.Joint(
            name="rough",
            law="barton-bandis",
            params=dict(jrc=10.0, jcs=50e6, residual_friction=30.0, kni=1e10, vm=1e-3, ks=1e10),
        )
    ]
    with pytest.raises(FosError, match="'rough' uses law 'barton-bandis'.*--joints"):
        factor_of_safety(sc)


def test_scene_without_gravity_is_refused():
    sc = incline()
    sc.scene.gravity = None
    with pytest.raises(FosError, match="gravity is not set"):
        factor_of_safety(sc)


def test_settings_are_checked():
    with pytest.raises(FosError, match="'step' = 1.0"):
        FosSettings(step=1.0)
    with pytest.raises(FosError, match="'trial_windows' = 2; expected an integer >= 3"):
        FosSettings(trial_windows=2)


def test_cli_fos_v2_dry_writes_factor_table_json_and_figure(tmp_path, capsys):
    """`rockdem fos` on the V2 case: the dry Hoek & Bray factor 1.347 within 2 % (VALIDATION.md
    V2), with the bracket, the trial table, fos.json and the figure."""
    out = tmp_path / "fos"
    code = main(
        ["fos", str(ROOT / "cases" / "v2_planar_slide.toml"), "--joints", "plane",
         "--out", str(out)]
    )  # fmt: skip
    text = capsys.readouterr().out
    assert code == 0
    assert "factor of safety F = " in text and "bracket" in text and "verdict" in text
    data = json.loads((out / "fos.json").read_text())
    assert data["factor"] == pytest.approx(1.347, rel=0.02)
    lo, hi = data["bracket"]
    assert lo < data["factor"] < hi and hi - lo <= 0.01
    assert data["joints"] == ["plane"] and data["solver"] == "dem"
    assert data["n_trials"] == len(data["trials"]) >= 3
    assert (out / "fos.png").stat().st_size > 5000


def test_cli_fos_input_error_is_one_line(tmp_path, capsys):
    code = main(
        ["fos", str(ROOT / "cases" / "v2_planar_slide.toml"), "--joints", "plan",
         "--out", str(tmp_path)]
    )  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2
    assert err.startswith("error: ") and "joint 'plan'" in err and err.count("\n") == 1
