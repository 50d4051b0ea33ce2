"""The solver protocol (rockdem.solvers.base.Solver) and the registry (rockdem.core.methods):
every method's class imports lazily, derives from the base, carries its table entry as its
capabilities, and a scene asking a method for something it cannot do is refused with the
message it always had."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "validation"))

from dda_common import incline_blocks  # noqa: E402
from dda_common import scene as dda_scene  # noqa: E402

from rockdem.core.errors import SceneError, SolverError  # noqa: E402
from rockdem.core.methods import METHODS, methods_with  # noqa: E402
from rockdem.solvers import make_solver, solver_class  # noqa: E402
from rockdem.solvers.base import Solver  # noqa: E402


@pytest.mark.parametrize("name", list(METHODS))
def test_every_method_imports_and_implements_the_protocol(name):
    cls = solver_class(name)
    assert issubclass(cls, Solver)
    assert cls.method == name
    assert cls.capabilities is METHODS[name]
    module, _, cls_name = METHODS[name].solver_class.partition(":")
    assert (cls.__module__, cls.__name__) == (module, cls_name)
    for required in ("advance", "state_columns", "contacts", "energy", "ledger", "failure_message"):
        assert callable(getattr(cls, required)), (name, required)


def test_checkpoint_support_is_what_the_class_implements():
    for name in METHODS:
        cls = solver_class(name)
        implements = (
            cls.checkpoint_state is not Solver.checkpoint_state
            and cls.restore_state is not Solver.restore_state
        )
        assert cls.supports_checkpoint is implements
    assert solver_class("dem").supports_checkpoint and solver_class("dda").supports_checkpoint
    assert not solver_class("rbsm").supports_checkpoint


def test_unknown_method_message():
    with pytest.raises(SolverError) as err:
        solver_class("fem")
    assert str(err.value).endswith(
        "solver method 'fem' is not available; known: ['dda', 'dem', 'rbsm']"
    )


def test_optional_parts_have_defaults():
    class Bare(Solver):
        method = "dem"

    assert Bare.capabilities is METHODS["dem"]
    assert Bare.supports_checkpoint is False
    s = Bare()
    s.pos = np.array([[1.0, 2.0, 0.3]])
    s.pos0 = np.array([[1.0, 1.5]])
    assert s.prepare_start() is None
    assert s.world_outline() is None and s.bond_frame() is None and s.bond_table() is None
    assert s.displacement_start() is s.pos0
    assert s.start_positions().tolist() == [[1.0, 1.5, 0.0]]
    with pytest.raises(NotImplementedError):
        s.checkpoint_state()


def test_unbalanced_ratio_and_joint_params_through_the_protocol():
    from rockdem.model.model import build_model

    for method in methods_with("strength_reduction"):
        sc = dda_scene(list(incline_blocks(30.0)), friction=40.0, method=method, name="p")
        sc.solver.duration = 0.02
        model = build_model(sc)
        solver = make_solver(model)
        solver.advance(0.01)
        assert solver.unbalanced_ratio() == solver.ledger()["unbalanced_ratio"]
        table = model.params.copy()
        table[:, 2:] *= 0.5
        solver.set_joint_params(table)
        assert np.array_equal(solver.model.params, table)
    rbsm = solver_class("rbsm").__new__(solver_class("rbsm"))
    with pytest.raises(NotImplementedError, match="keeps no unbalanced-force ratio"):
        rbsm.unbalanced_ratio()


def test_methods_lacking_a_capability_are_refused_with_the_old_messages():
    from rockdem.cli import _parser
    from rockdem.fos import FosError, factor_of_safety
    from rockdem.model.model import build_model

    sc = dda_scene(list(incline_blocks(30.0)), friction=40.0, method="dem", name="p")
    # strength_reduction: not the static RBSM.
    with pytest.raises(FosError, match=r"runs with solver 'dem' or 'dda', not 'rbsm'$"):
        factor_of_safety(sc, solver="rbsm")
    fos = _parser().subcommand_parsers["fos"]
    solver_opt = next(a for a in fos._actions if a.dest == "solver")
    assert tuple(solver_opt.choices) == ("dem", "dda") == methods_with("strength_reduction")
    # needs_joints: a DEM or DDA scene without a joint law.
    for method in methods_with("needs_joints"):
        bare = dda_scene(list(incline_blocks(30.0)), friction=40.0, method=method, name="p")
        bare.joints = []
        with pytest.raises(SceneError, match=r"the scene defines no \[\[joint\]\]"):
            build_model(bare)
    # law_interface: DDA needs the tangent evaluation; DEM the traction update.
    assert METHODS["dda"].law_interface == "tangent"
    assert METHODS["dem"].law_interface == "traction"
