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


def solver_class(name: str, dim: int = 2) -> type:
    """The solver class of the ``[solver] method`` ``name`` for ``dim`` = 2 or 3 (imported on
    first use).

    Raises
    ------
    SolverError
        ``name`` is not a method of :data:`~rockdem.core.methods.METHODS`, or it does not run
        ``dim``-dimensional scenes.
    """
    method = METHODS.get(name)
    if method is None:
        raise SolverError(f"solver method {name!r} is not available; known: {sorted(METHODS)}")
    where = method.solver_class if dim == 2 else method.solver_class_3d
    if where is None or dim not in (2, 3):
        runs = [m.name for m in METHODS.values() if dim in m.dims]
        raise SolverError(
            f"solver method {name!r} does not run {dim}D scenes; methods that do: {runs}"
        )
    module, _, cls = where.partition(":")
    return getattr(importlib.import_module(module), cls)


def make_solver(model):
    """The solver object for the scene's ``[solver] method``."""
    return solver_class(model.scene.solver.method, model.blocks.dim)(model)


__all__ = ["make_solver", "solver_class"]
