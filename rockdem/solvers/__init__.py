"""Solvers. Each one is a class built from a :class:`~rockdem.model.model.Model` that implements the
solver interface used by :mod:`rockdem.runner.runner` (see docs/architecture.md, "Solver
interface"):

``method`` (str), ``advance(t_target) -> status``, ``time``, ``steps``, ``dt``,
``pos`` (n_blocks, 3) [x, y, θ], ``pos0`` (n_blocks, 2), ``vmid`` (n_blocks, 3),
``state_columns() -> dict``, ``contacts() -> dict``, ``energy() -> dict``, ``ledger() -> dict``,
``failure_message(status) -> str``, ``compute_seconds``.

Solvers register here by ``[solver] method`` name.
"""

from __future__ import annotations

from rockdem.core.errors import SolverError


def _dem():
    from rockdem.solvers.dem.driver import DemSolver

    return DemSolver


def _rbsm():
    from rockdem.solvers.rbsm.driver import RbsmSolver

    return RbsmSolver


def _dda():
    from rockdem.solvers.dda.driver import DdaSolver

    return DdaSolver


#: method name -> zero-argument callable returning the solver class (imported lazily).
SOLVERS = {"dem": _dem, "rbsm": _rbsm, "dda": _dda}


def make_solver(model):
    """The solver object for the scene's ``[solver] method``."""
    method = model.scene.solver.method
    if method not in SOLVERS:
        raise SolverError(f"solver method {method!r} is not available; known: {sorted(SOLVERS)}")
    return SOLVERS[method]()(model)
