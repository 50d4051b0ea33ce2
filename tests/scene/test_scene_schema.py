"""The field tables of the scene sections (rockdem.scene.schema): every key of every section is
checked by its table (a key added to a dataclass without a Field would go unchecked), and the
tables are well formed."""

import dataclasses
import math

import pytest

from rockdem.core.methods import METHODS
from rockdem.scene import (
    SOLVER_METHODS,
    blocks,
    joints,
    loads,
    materials,
    mesh,
    output,
    solver,
    stages,
)
from rockdem.scene import scene as scene_mod
from rockdem.scene.schema import KINDS, Field

# (section class, its field table, keys checked explicitly before the table: the names, which
# locate the table's other messages)
SECTIONS = [
    (materials.Material, materials.MATERIAL_FIELDS, {"name"}),
    (joints.JointSet, joints.JOINTSET_FIELDS, {"name", "joint"}),
    (blocks.Block, blocks.BLOCK_FIELDS, {"name"}),
    (blocks.Domain, blocks.DOMAIN_FIELDS, set()),
    (loads.Water, loads.WATER_FIELDS, set()),
    (loads.Bolt, loads.BOLT_FIELDS, {"name"}),
    (loads.Seismic, loads.SEISMIC_FIELDS, set()),
    (loads.Load, loads.LOAD_FIELDS, {"name"}),
    (mesh.Mesh, mesh.MESH_FIELDS, {"name"}),
    (mesh.Bond, mesh.BOND_FIELDS, {"name"}),
    (solver.Contact, solver.CONTACT_FIELDS, set()),
    (solver.Damping, solver.DAMPING_FIELDS, set()),
    (solver.Solver, solver.SOLVER_FIELDS + solver.DDA_FIELDS, set()),
    (output.Checkpoints, output.CHECKPOINTS_FIELDS, set()),
    (output.Output, output.OUTPUT_FIELDS, set()),
    (scene_mod.SceneInfo, scene_mod.SCENE_FIELDS, set()),
    (stages.Stage, stages.STAGE_FIELDS, {"name"}),
]


@pytest.mark.parametrize("cls, fields, explicit", SECTIONS, ids=[s[0].__name__ for s in SECTIONS])
def test_every_key_has_one_field(cls, fields, explicit):
    names = [f.name for f in fields]
    assert len(names) == len(set(names)), "a key is checked twice"
    assert set(names) | explicit == {f.name for f in dataclasses.fields(cls)}
    assert not set(names) & explicit


@pytest.mark.parametrize("cls, fields, explicit", SECTIONS, ids=[s[0].__name__ for s in SECTIONS])
def test_fields_are_well_formed(cls, fields, explicit):
    for f in fields:
        assert isinstance(f, Field) and f.kind in KINDS, f
        assert (f.kind == "custom") == (f.check is not None), f
        if f.kind == "choice":
            assert f.choices, f
        bounded = f.lo != -math.inf or f.hi != math.inf
        if bounded or f.kind == "integer":
            assert f.expect, f"{f.name}: a bound needs the text of its message"


def test_methods_come_from_the_capability_table():
    assert SOLVER_METHODS == tuple(METHODS)


def test_every_key_is_documented():
    """docs/scene-format.md names every key a field table checks."""
    from pathlib import Path

    doc = (Path(__file__).resolve().parents[2] / "docs" / "scene-format.md").read_text("utf-8")
    missing = [
        (c.__name__, f.name) for c, fields, _ in SECTIONS for f in fields if f.name not in doc
    ]
    assert not missing
