"""Solvers, one sub-package per ``[solver] method`` (``dem/``, ``dda/``, ``rbsm/``).

Each solver is a class built from a :class:`~rockdem.model.model.Model` that implements the
protocol of :class:`rockdem.solvers.base.Solver` (the interface the runner, the staged analysis
and ``rockdem fos`` use; docs/architecture.md, "Solver interface"). The methods and their
capabilities are declared once in :data:`rockdem.core.methods.METHODS`; :func:`solver_class`
imports a method's class from there, lazily (reading a capability imports no solver).
"""

from __future__ import annotations

import importlib

from rockdem.core.errors import SolverError
from rockdem.core.methods import METHODS


def solver_class(name: str) -> type:
    """The solver class of the ``[solver] method`` ``name`` (imported on first use).

    Raises
    ------
    SolverError
        ``name`` is not a method of :data:`~rockdem.core.methods.METHODS`.
    """
    method = METHODS.get(name)
    if method is None:
        raise SolverError(f"solver method {name!r} is not available; known: {sorted(METHODS)}")
    module, _, cls = method.solver_class.partition(":")
    return getattr(importlib.import_module(module), cls)


def make_solver(model):
    """The solver object for the scene's ``[solver] method``."""
    return solver_class(model.scene.solver.method)(model)


__all__ = ["make_solver", "solver_class"]
