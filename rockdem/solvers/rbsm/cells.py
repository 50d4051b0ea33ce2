"""Bonds in the explicit DEM solver (dynamic RBSM): the bond tuple and its bookkeeping.

:class:`DemBonds` builds, once per run, the struct-of-arrays tuple that
:func:`rockdem.solvers.dem.step.run_chunk` hands to
:func:`rockdem.solvers.rbsm.kernels.bond_step` (one call per step, right after the contact
forces) and to the contact loop (which skips the contacts of block pairs whose bond is not yet
broken). A scene without ``[[bond]]`` gets the same tuple with zero points, so the compiled
step is the same and pays one length check per step.

It also gives the Python side of the bonds: the explicit Δt bound of the bond springs, the
checkpoint arrays, the energy terms, history columns, the summary and the bond outputs
(``bonds.csv`` table, VTK line frames). Units: SI (m, N/m, Pa, J/m per m thickness).
See docs/rbsm.md, "Dynamic RBSM".
"""

from __future__ import annotations

import io
import math
from collections.abc import Mapping

import numpy as np

from rockdem.core.errors import SolverError
from rockdem.geometry.blocks import FREE
from rockdem.solvers.rbsm import kernels as RK

#: Bond states of the outputs (per bond, as the static solver's): both Gauss points intact, one
#: broken, both broken. A broken point is carried by the pair's contacts (docs/rbsm.md).
BOND_INTACT, BOND_PARTLY_BROKEN, BOND_BROKEN = range(3)


def no_bonds():
    """The bond tuple of a scene without bonds (zero points, the same types)."""
    z2 = np.zeros((0, 2))
    zi = np.zeros(0, np.int64)
    z = np.zeros(0)
    return (
        zi,
        zi.copy(),
        z2,
        z2.copy(),
        z2.copy(),
        z,
        z.copy(),
        z.copy(),
        np.zeros((0, 5)),
        np.zeros((2, 0), np.int8),
        np.zeros((2, 0, RK.N_DEM_PHIST)),
        np.zeros((2, RK.N_BACC)),
        np.array([0, -1], np.int64),
        zi.copy(),
        np.zeros(0, np.int8),
        zi.copy(),
        np.zeros(3),
    )


class DemBonds:
    """The bonds of one explicit run.

    Parameters
    ----------
    model : Model
        ``model.bonds`` is the bond table (None: no bonds).
    """

    def __init__(self, model):
        self.model = model
        table = model.bonds
        self.table = table
        if table is None or table.n_points == 0:
            self.n_points = 0
            self.arrays = no_bonds()
            return
        b = model.blocks
        p = table.point_arrays(b.centroid)
        npt = table.n_points
        self.n_points = npt
        self.p = p
        codes, pt_pair, active = RK.pair_tables(p["a"], p["b"], b.n_blocks)
        phist = np.zeros((2, npt, RK.N_DEM_PHIST))
        phist[:, :, RK.PD_TBREAK] = np.nan

        self.arrays = (
            p["a"],
            p["b"],
            p["ra"],
            p["rb"],
            p["normal"],
            p["w"],
            p["kn"],
            p["ks"],
            p["strength"],
            np.zeros((2, npt), np.int8),
            phist,
            np.zeros((2, RK.N_BACC)),
            np.array([0, -1], np.int64),
            codes,
            active,
            pt_pair,
            np.zeros(3),
        )

    # ------------------------------------------------------------------ time step
    def critical_time_step(self) -> float:
        """Gerschgorin bound of the intact bond springs (s): λ_max(M^(-1/2) K M^(-1/2)) ≤
        max_i Σ_j |K_ij| / √(m_i m_j) over the free DOF (small-displacement stiffness of all
        points intact), Δt ≤ 2/√λ. ``inf`` without bonds."""
        if self.n_points == 0:
            return math.inf
        b = self.model.blocks
        p = self.p
        n = self.n_points
        rows = np.zeros(36 * n, np.int64)
        cols = np.zeros(36 * n, np.int64)
        vals = np.zeros(36 * n)
        state = np.zeros(n, np.int8)
        z = np.zeros(n)
        RK.assemble_coo(RK.spring_points(p), state, z, z, 1.0, rows, cols, vals)
        m3 = np.column_stack([b.mass, b.mass, b.inertia]).ravel()
        inv_sqrt = np.where(np.repeat(b.kind == FREE, 3), 1.0 / np.sqrt(m3), 0.0)
        out = np.zeros(3 * b.n_blocks)
        RK.gerschgorin_rows(rows, cols, vals, inv_sqrt, out)
        lam = float(np.max(out))
        return 2.0 / math.sqrt(lam) if lam > 0.0 else math.inf

    @staticmethod
    def combine_dt(dt_contacts: float, dt_bonds: float) -> float:
        """Bound for contacts and bonds together: Gerschgorin row sums add, so
        λ ≤ (2/Δt_c)² + (2/Δt_b)² and Δt = (Δt_c⁻² + Δt_b⁻²)^(-1/2)."""
        if not math.isfinite(dt_bonds):
            return dt_contacts
        if not math.isfinite(dt_contacts):
            return dt_bonds
        return 1.0 / math.sqrt(dt_contacts**-2 + dt_bonds**-2)

    # ------------------------------------------------------------------ committed state
    def _cur(self, steps: int) -> int:
        return int(RK.committed_buffer(self.arrays[RK.B_INT], steps))

    def state(self, steps: int):
        """Committed (pstate (np,) int8, phist (np, N_DEM_PHIST), bacc (N_BACC,))."""
        c = self._cur(steps)
        a = self.arrays
        return a[RK.B_PSTATE][c], a[RK.B_PHIST][c], a[RK.B_ACC][c]

    def checkpoint_state(self, steps: int) -> dict:
        if self.n_points == 0:
            return {}
        ps, ph, acc = self.state(steps)
        return {"bond_pstate": ps.copy(), "bond_phist": ph.copy(), "bond_acc": acc.copy()}

    def restore_state(self, state: Mapping) -> None:
        """Put the committed arrays of a checkpoint into buffer 0 (and the pair table)."""
        if self.n_points == 0:
            return
        a = self.arrays
        want = {
            "bond_pstate": a[RK.B_PSTATE][0],
            "bond_phist": a[RK.B_PHIST][0],
            "bond_acc": a[RK.B_ACC][0],
        }
        for key, target in want.items():
            if key not in state:
                raise SolverError(f"checkpoint state has no '{key}' (the scene has bonds)")
            v = np.asarray(state[key])
            if v.shape != target.shape or v.dtype != target.dtype:
                raise SolverError(
                    f"checkpoint array '{key}' has shape {v.shape} and dtype {v.dtype}, "
                    f"expected {target.shape} {target.dtype}"
                )
            target[...] = v
        a[RK.B_INT][:] = (0, -1)
        RK.pair_intact(a[RK.B_PT_PAIR], a[RK.B_PSTATE][0], a[RK.B_ACTIVE])

    # ------------------------------------------------------------------ reporting
    def energy_terms(self, steps: int) -> dict:
        """Bond terms of the energy ledger (J/m); empty without bonds."""
        if self.n_points == 0:
            return {}
        acc = self.state(steps)[2]
        return {
            "bond_elastic": float(acc[RK.BA_ELASTIC]),
            "bond_fracture_dissipated": float(acc[RK.BA_FRACTURE]),
            "bond_handover_energy": float(acc[RK.BA_HANDOVER]),
        }

    def bond_states(self, steps: int) -> np.ndarray:
        """Per bond: BOND_INTACT, BOND_PARTLY_BROKEN or BOND_BROKEN."""
        ps = self.state(steps)[0].reshape(-1, 2)
        return (ps != RK.INTACT).sum(axis=1)

    def history_columns(self, steps: int) -> dict:
        """Per block: number of broken bond points on its faces (column ``bonds_broken``)."""
        if self.n_points == 0:
            return {}
        ps = self.state(steps)[0]
        broken = ps != RK.INTACT
        nb = self.model.blocks.n_blocks
        count = np.bincount(self.p["a"][broken], minlength=nb) + np.bincount(
            self.p["b"][broken], minlength=nb
        )
        return {"bonds_broken": count.astype(np.float64)}

    def ledger(self, steps: int) -> dict:
        if self.n_points == 0:
            return {}
        ps, _ph, acc = self.state(steps)
        bs = self.bond_states(steps)
        return {
            "n_bonds": int(self.table.n_bonds),
            "n_bond_points": int(self.n_points),
            "broken_points": int(np.sum(ps != RK.INTACT)),
            "broken_points_tension": int(acc[RK.BA_N_TENSION]),
            "broken_points_shear": int(acc[RK.BA_N_SHEAR]),
            "bonds_intact": int(np.sum(bs == BOND_INTACT)),
            "bonds_partly_broken": int(np.sum(bs == BOND_PARTLY_BROKEN)),
            "bonds_broken": int(np.sum(bs == BOND_BROKEN)),
        }

    def _forces(self, steps: int):
        """Per bond: normal and shear force (N/m, compression +) = Σ w σn, Σ w τ over its two
        points (last step's stresses)."""
        ph = self.state(steps)[1]
        w = self.p["w"]
        fn = (w * ph[:, RK.PD_SN]).reshape(-1, 2).sum(axis=1)
        fs = (w * ph[:, RK.PD_TAU]).reshape(-1, 2).sum(axis=1)
        return fn, fs

    def frame(self, pos: np.ndarray, steps: int):
        """Bond lines for a VTK frame (see :func:`bond_frame_data`)."""
        ps = self.state(steps)[0].reshape(-1, 2)
        return bond_frame_data(
            self.model, pos, self.bond_states(steps), (ps != RK.INTACT).sum(axis=1),
            *self._forces(steps),
        )  # fmt: skip

    def csv_text(self, steps: int) -> str:
        """``bonds.csv``: one row per bond — blocks, face midpoint (m), length (m), law, state,
        per point the breaking time (s, empty while intact) and mode, forces (N/m)."""
        return bond_table_csv(
            self.model,
            self.bond_states(steps),
            self.state(steps)[1][:, RK.PD_TBREAK],
            self.state(steps)[1][:, RK.PD_MODE].astype(np.int64),
            *self._forces(steps),
        )


def bond_frame_data(model, pos, states, n_broken, fn, fs):
    """Bond lines for a VTK frame: (points (2 nb, 2), world m; cell data). The face ends move with
    block a (the lower index) of each bond: x = c + R(θ) (p − c0).

    Parameters
    ----------
    pos : (n_blocks, 3) — [x, y, θ] now; states : (nb,) BOND_* codes; n_broken : (nb,) broken
    Gauss points; fn, fs : (nb,) normal (compression +) and shear force of the bond (N/m).
    """
    t = model.bonds
    a = t.block[:, 0]
    c0 = model.blocks.centroid[a]
    cth = np.cos(pos[a, 2])
    sth = np.sin(pos[a, 2])

    def moved(x):
        r = x - c0
        return pos[a, :2] + np.column_stack(
            [cth * r[:, 0] - sth * r[:, 1], sth * r[:, 0] + cth * r[:, 1]]
        )

    points = np.empty((2 * t.n_bonds, 2))
    points[0::2] = moved(t.p0)
    points[1::2] = moved(t.p1)
    points += model.origin  # world coordinates (the model's are relative to its origin)
    data = {
        "state": np.asarray(states, np.int64),
        "broken_points": np.asarray(n_broken, np.int64),
        "normal_force": np.asarray(fn, np.float64),
        "shear_force": np.asarray(fs, np.float64),
        "block_a": t.block[:, 0].copy(),
        "block_b": t.block[:, 1].copy(),
    }
    return points, data


BOND_STATE_TEXT = ("intact", "partly_broken", "broken")
MODE_TEXT = ("", "tension", "shear")


def bond_table_csv(model, states, t_break, mode, fn, fs) -> str:
    """CSV text of the bond table (shared by the static and the explicit solver).

    Parameters
    ----------
    states : (nb,) int — BOND_* codes; t_break : (np,) float — time of breaking per point (NaN
    while intact); mode : (np,) int — 0 intact, 1 tension, 2 shear; fn, fs : (nb,) N/m.
    """
    t = model.bonds
    names = model.blocks.names
    mid = 0.5 * (t.p0 + t.p1) + model.origin  # world coordinates
    out = io.StringIO()
    out.write(
        "bond,block_a,block_b,x,y,length,law,state,break_time_1,mode_1,break_time_2,mode_2,"
        "normal_force,shear_force\n"
    )
    tb = ["" if not np.isfinite(v) else repr(float(v)) for v in t_break]
    for k in range(t.n_bonds):
        ia, ib = t.block[k]
        out.write(
            f"{k},{names[ia]},{names[ib]},{float(mid[k, 0])!r},{float(mid[k, 1])!r},"
            f"{float(t.length[k])!r},{t.names[t.law[k]]},{BOND_STATE_TEXT[states[k]]},"
            f"{tb[2 * k]},{MODE_TEXT[mode[2 * k]]},{tb[2 * k + 1]},{MODE_TEXT[mode[2 * k + 1]]},"
            f"{float(fn[k])!r},{float(fs[k])!r}\n"
        )
    return out.getvalue()


__all__ = ["DemBonds", "no_bonds", "bond_frame_data", "bond_table_csv", "BOND_STATE_TEXT"]
