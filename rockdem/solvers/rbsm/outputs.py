"""Outputs of the static RBSM solver: reactions, bond states and tables, history columns,
contacts (the bond Gauss points), energy and ledger.

:class:`RbsmOutputs` is a mixin of :class:`rockdem.solvers.rbsm.driver.RbsmSolver`; it only
reads the solver's committed state:

``model``, ``pos`` (n_blocks, 3) [x, y, θ] (m, rad), ``vmid`` (n_blocks, 3), ``u`` (n_blocks, 3)
displacements (m, rad), ``F`` and ``_P`` (n_blocks, 3) external and carried load (N/m, N·m/m),
``p`` (the bond point arrays), ``n_points``, ``pstate`` (np,) int8, ``sn``, ``ts`` (np,) Pa,
``dn``, ``ds`` (np,) m, ``break_time`` (np,) s, ``events`` (list of dict), ``dt``, ``_solves``,
``_active_iters``, ``_unconverged``, ``_work`` (J/m).
"""

from __future__ import annotations

import numpy as np

from rockdem.geometry.blocks import FREE
from rockdem.solvers.rbsm import kernels as RK
from rockdem.solvers.rbsm.cells import (
    BOND_BROKEN,
    BOND_INTACT,
    BOND_PARTLY_BROKEN,
    bond_frame_data,
    bond_table_csv,
)

#: contacts()["state"] of a bond point (DEM codes 0 open, 1 stick, 2 slip; 3 intact).
_CONTACT_STATE = np.array([3, 0, 1, 2, 0], np.int64)


class RbsmOutputs:
    """Reporting methods of the static RBSM solver (see the module docstring)."""

    def reactions(self) -> np.ndarray:
        """Force [Fx, Fy, M] the supports apply to every block (zero on free blocks), (n, 3)."""
        R = self._P - self.F
        R[self.model.blocks.kind == FREE] = 0.0
        return R

    def bond_states(self) -> np.ndarray:
        """Per bond: BOND_INTACT, BOND_PARTLY_BROKEN (one Gauss point broken) or BOND_BROKEN."""
        broken = (self.pstate != RK.INTACT).reshape(-1, 2).sum(axis=1)
        return np.where(broken == 0, BOND_INTACT, np.where(broken == 1, BOND_PARTLY_BROKEN, 2))

    def _bond_outputs(self):
        """Per bond: state, broken points, normal and shear force (N/m, Σ w σ over its points)."""
        w = self.p["w"]
        fn = (w * self.sn).reshape(-1, 2).sum(axis=1)
        fs = (w * self.ts).reshape(-1, 2).sum(axis=1)
        broken = (self.pstate != RK.INTACT).reshape(-1, 2).sum(axis=1)
        return self.bond_states(), broken, fn, fs

    def bond_frame(self):
        """Bond lines for a VTK frame (rockdem.solvers.rbsm.cells.bond_frame_data)."""
        states, broken, fn, fs = self._bond_outputs()
        return bond_frame_data(self.model, self.pos, states, broken, fn, fs)

    def bond_table(self) -> str:
        """Text of bonds.csv (rockdem.solvers.rbsm.cells.bond_table_csv)."""
        mode = np.zeros(self.n_points, np.int64)
        for e in self.events:
            mode[e["point"]] = 1 if e["mode"] == "tension" else 2
        states, _broken, fn, fs = self._bond_outputs()
        return bond_table_csv(self.model, states, self.break_time, mode, fn, fs)

    def state_columns(self) -> dict:
        return {
            "x": self.pos[:, 0].copy(),
            "y": self.pos[:, 1].copy(),
            "rotation": self.pos[:, 2].copy(),
            "vx": self.vmid[:, 0].copy(),
            "vy": self.vmid[:, 1].copy(),
            "omega": self.vmid[:, 2].copy(),
            "bonds_broken": self._broken_per_block(),
        }

    def _broken_per_block(self) -> np.ndarray:
        """Broken bond points on each block's faces (history column ``bonds_broken``)."""
        broken = self.pstate != RK.INTACT
        nb = self.model.blocks.n_blocks
        p = self.p
        count = np.bincount(p["a"][broken], minlength=nb) + np.bincount(
            p["b"][broken], minlength=nb
        )
        return count.astype(np.float64)

    def contacts(self) -> dict:
        """The bond Gauss points (current positions), with bond state and stresses."""
        p = self.p
        bonds = self.model.bonds
        u = self.u
        a = p["a"]
        point = (
            bonds.pt_xy + u[a, :2] + u[a, 2:3] * np.column_stack([-p["ra"][:, 1], p["ra"][:, 0]])
        )
        n = p["normal"]
        t = np.column_stack([-n[:, 1], n[:, 0]])
        force_a = -(p["w"][:, None] * (self.sn[:, None] * n - self.ts[:, None] * t))
        return {
            "point": point,
            "normal": -n.copy(),  # from b to a, like the DEM contacts
            "gap": self.dn.copy(),
            "length": p["w"].copy(),
            "force": force_a,
            "state": _CONTACT_STATE[self.pstate],
            "block_a": a.copy(),
            "block_b": p["b"].copy(),
            "normal_stress": self.sn.copy(),
            "shear_stress": self.ts.copy(),
            "shear_displacement": self.ds.copy(),
        }

    def energy(self) -> dict:
        p = self.p
        closed = self.pstate != RK.OPEN
        elastic = float(
            np.sum(
                p["w"][closed]
                * (
                    0.5 * self.sn[closed] ** 2 / p["kn"][closed]
                    + 0.5 * self.ts[closed] ** 2 / p["ks"][closed]
                )
            )
        )
        return {
            "elastic": elastic,
            "external_work": self._work,
            "dissipated": self._work - elastic,
        }

    def ledger(self) -> dict:
        bonds = self.model.bonds
        bs = self.bond_states()
        modes = [e["mode"] for e in self.events]
        return {
            "dt": self.dt,
            "solves": self._solves,
            "active_set_iterations": self._active_iters,
            "unconverged_equilibria": self._unconverged,
            "n_bonds": int(bonds.n_bonds),
            "n_bond_points": int(self.n_points),
            "broken_points": int(np.sum(self.pstate != RK.INTACT)),
            "broken_points_tension": modes.count("tension"),
            "broken_points_shear": modes.count("shear"),
            "bonds_intact": int(np.sum(bs == BOND_INTACT)),
            "bonds_partly_broken": int(np.sum(bs == BOND_PARTLY_BROKEN)),
            "bonds_broken": int(np.sum(bs == BOND_BROKEN)),
            "break_events": self.events[:10000],
            "max_displacement": float(np.max(np.abs(self.u[:, :2]))) if len(self.u) else 0.0,
        }
