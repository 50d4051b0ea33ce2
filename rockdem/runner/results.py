"""Results of a run: per-block history arrays and the summary (accuracy ledger)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

#: History columns written for every 2D block, in order (after time and block).
HISTORY_COLUMNS_2D = ("x", "y", "rotation", "vx", "vy", "omega")
#: History columns written for every 3D block, in order: the centroid (m), the unit quaternion
#: (w, x, y, z) of the body frame → world, the velocity (m/s) and the angular velocity (rad/s,
#: world frame).
HISTORY_COLUMNS_3D = ("x", "y", "z", "qw", "qx", "qy", "qz", "vx", "vy", "vz", "wx", "wy", "wz")


@dataclass
class History:
    """Time series of every block.

    Attributes
    ----------
    time : (n_times,) float64
        Output times (s), including 0 and the final time.
    names : list of str
        Block names, (n_blocks,).
    columns : dict of str -> (n_times, n_blocks) float64
        ``x``, ``y`` centroid (m); ``rotation`` (rad, counter-clockwise from the initial
        orientation); ``vx``, ``vy`` (m/s); ``omega`` (rad/s); solvers may add more.
        3D: :data:`HISTORY_COLUMNS_3D`.
    """

    time: np.ndarray
    names: list
    columns: dict = field(default_factory=dict)

    def __getitem__(self, name: str) -> dict:
        """Arrays of one block: ``history["b1"]["x"]`` is its x(t); ``["time"]`` the times."""
        k = self.names.index(name)
        out = {"time": self.time}
        out.update({c: v[:, k] for c, v in self.columns.items()})
        return out

    def displacement(self, name: str) -> np.ndarray:
        """Centroid displacement magnitude of block ``name`` from t = 0 (m), (n_times,)."""
        b = self[name]
        if "z" in b and "qw" in b:  # a 3D history
            return np.sqrt(sum((b[c] - b[c][0]) ** 2 for c in ("x", "y", "z")))
        return np.hypot(b["x"] - b["x"][0], b["y"] - b["y"][0])


@dataclass
class Result:
    """What :func:`rockdem.run` returns: the history and the summary dictionary (as written to
    ``summary.json``), plus the final state arrays for scripting."""

    history: History
    summary: dict
    final_positions: np.ndarray | None = None
    out: str | None = None

    @property
    def status(self) -> str:
        return self.summary["status"]
