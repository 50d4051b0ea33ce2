"""DDA scene keys: defaults, strict validation, refusals with clear messages."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[3] / "validation"))

from dda_common import block, incline_blocks, rect, scene  # noqa: E402

import rockdem  # noqa: E402
from rockdem.core.methods import METHODS  # noqa: E402
from rockdem.scene import SOLVER_METHODS  # noqa: E402
from rockdem.scene.toml import scene_from_dict  # noqa: E402


def test_dda_is_a_registered_method():
    assert "dda" in SOLVER_METHODS and "dda" in METHODS


def test_defaults():
    s = rockdem.Solver(method="dda", duration=1.0)
    assert (s.k01, s.penalty, s.shear_ratio, s.g2, s.max_oci_iterations) == (
        None,
        50.0,
        0.4,
        0.05,
        10,
    )
    assert (s.linear_solver, s.plane, s.exact_rotation, s.fixed_blocks) == (
        "direct", "strain", True, "rigid",
    )  # fmt: skip


@pytest.mark.parametrize(
    "key, value, fragment",
    [
        ("k01", 1.5, "0 <= k01 <= 1"),
        ("k01", -0.1, "expected >= 0"),
        ("penalty", 0.0, "expected > 0"),
        ("penalty", 1e12, "ill-conditioned"),
        ("penalty", "big", "must be a number"),
        ("shear_ratio", 2.0, "ks/p"),
        ("g2", 0.0, "expected > 0"),
        ("g2", 0.9, "0 < g2 <= 0.5"),
        ("max_penetration", 0.8, "penetration / block size"),
        ("max_oci_iterations", 1, "integer 2"),
        ("max_oci_iterations", 2.5, "integer 2"),
        ("linear_solver", "lu", '"direct", "cg", "splu"'),
        ("plane", "3d", '"strain", "stress"'),
        ("fixed_blocks", "glued", '"rigid", "points"'),
        ("exact_rotation", "yes", "true or false"),
        ("cg_tolerance", 0.5, "< 1e-2"),
        ("cg_preconditioner", "ilu", '"jacobi", "sgs"'),
    ],
)
def test_bad_values_are_refused(key, value, fragment):
    with pytest.raises(rockdem.SceneError) as err:
        rockdem.Solver(method="dda", duration=1.0, **{key: value})
    msg = str(err.value)
    assert "[solver]" in msg and key in msg and fragment in msg


def test_unknown_solver_key_in_a_file_is_refused():
    table = {
        "solver": {"method": "dda", "duration": 1.0, "penalti": 50.0},
        "material": [{"name": "rock", "density": 2500.0, "young": 5e9, "poisson": 0.25}],
        "joint": [{"name": "j", "law": "coulomb", "kn": 1e9, "ks": 1e9, "friction": 30.0}],
        "block": [{"name": "b", "material": "rock", "vertices": rect(0, 0, 1, 1)}],
    }
    with pytest.raises(rockdem.SceneError, match="did you mean 'penalty'"):
        scene_from_dict(table, "t.toml")


@pytest.mark.parametrize("missing", ["young", "poisson"])
def test_material_without_elastic_constants_is_refused(missing):
    sc = scene(list(incline_blocks(30)), friction=20)
    setattr(sc.materials[0], missing, None)
    with pytest.raises(rockdem.SceneError) as err:
        rockdem.run(sc)
    msg = str(err.value)
    assert "[[material]] 'rock'" in msg and missing in msg and 'method = "dda"' in msg


def test_dem_runs_the_same_scene_ignoring_dda_keys():
    sc = scene(list(incline_blocks(30)), friction=20, duration=0.01, method="dem", penalty=10.0)
    assert rockdem.run(sc).status == "completed"


def test_penalty_at_or_below_e_is_reported():
    res = rockdem.run(scene(list(incline_blocks(30)), friction=20, duration=0.02, penalty=1.0))
    assert any("penalty = 1 × E" in w for w in res.summary["warnings"])


def test_touching_blocks_without_a_law_are_refused():
    sc = scene([block("a", rect(0, 0, 1, 1), fixed=True), block("b", rect(0, 1, 1, 1))])
    sc.materials.append(rockdem.Material(name="ice", density=900.0, young=9e9, poisson=0.3))
    sc.blocks[1].material = "ice"
    sc.joints[0].between = ("rock", "rock")
    with pytest.raises(rockdem.SceneError, match="no joint law applies"):
        rockdem.run(sc)


def test_shipped_dda_cases_load():
    root = Path(__file__).resolve().parents[3] / "cases"
    for name in ("v1_incline_dda", "v3_n1_dda", "v3_n2_dda", "v3_n4_dda"):
        sc = rockdem.load_scene(root / f"{name}.toml")
        assert sc.solver.method == "dda" and all(m.young for m in sc.materials)
