"""Checked reading of a solver's checkpoint state (the mapping ``checkpoint_state`` returned).

Every solver's ``restore_state`` starts the same way: the state must come from the same solver,
the same state layout version and a model of the same size, and each array must have the shape
and dtype the solver expects. :class:`StateReader` does those checks once and raises
:class:`~rockdem.core.errors.SolverError` naming the key, so that a corrupt or foreign checkpoint
gives one clear message instead of a broadcasting error inside numpy.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from rockdem.core.errors import SolverError


class StateReader:
    """Access to a checkpoint state after the solver, version and size checks.

    Parameters
    ----------
    state : Mapping
        The state as read from the checkpoint file (arrays and 0-d arrays).
    method : str
        The solver that must have written it (``"dem"``, ``"dda"``).
    version : int
        The state layout version the solver reads.
    sizes : dict of str to int
        Model sizes the state must match (e.g. ``n_blocks``).
    """

    def __init__(self, state: Mapping, method: str, version: int, sizes: dict[str, int]):
        self.state = state
        if self.scalar("method") != method:
            raise SolverError(
                f"checkpoint state is of solver '{self.scalar('method')}', not '{method}'"
            )
        if self.scalar("state_version") != version:
            raise SolverError(
                f"checkpoint state layout version {self.scalar('state_version')} is not "
                f"{version} (written by another rockdem version)"
            )
        for key, value in sizes.items():
            if self.scalar(key) != value:
                raise SolverError(f"checkpoint state has {key} = {self.scalar(key)}, model {value}")

    def scalar(self, key: str):
        """The Python scalar stored under ``key``."""
        if key not in self.state:
            raise SolverError(f"checkpoint state has no '{key}'")
        return np.asarray(self.state[key]).item()

    def array(self, key: str, shape, dtype) -> np.ndarray:
        """The array under ``key``, which must have exactly ``shape`` and ``dtype``."""
        if key not in self.state:
            raise SolverError(f"checkpoint state has no '{key}'")
        a = np.asarray(self.state[key])
        if a.dtype != dtype or a.shape != tuple(shape):
            raise SolverError(
                f"checkpoint array '{key}' has shape {a.shape} and dtype {a.dtype}, "
                f"expected {tuple(shape)} {np.dtype(dtype)}"
            )
        return a

    def like(self, owner, names) -> dict[str, np.ndarray]:
        """Arrays shaped and typed like ``owner``'s attributes of the same ``names``."""
        return {
            name: self.array(name, getattr(owner, name).shape, getattr(owner, name).dtype)
            for name in names
        }
