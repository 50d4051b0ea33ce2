"""What a DDA run reports: failure messages, the energy ledger, the summary, the history
columns, the contacts, bolts and bonds (outputs of :class:`~rockdem.solvers.dda.driver.DdaSolver`).

:class:`DdaReport` holds the methods; ``DdaSolver`` inherits them, so that the driver module
keeps the state and the stepping. They only read the solver's arrays (``bs``, ``sim``,
``isim``, ``acc``, ``buf``, ``bolt_state``, ``bond_state``, ``bd``) and the model.
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from rockdem.core.layout import CI_BLOCK_A, CI_BLOCK_B
from rockdem.geometry.blocks import FREE
from rockdem.solvers.common import bolt_force_table, close_ledger, contact_arrays
from rockdem.solvers.dda import blocks as B
from rockdem.solvers.dda import interactions as W
from rockdem.solvers.dda import setup as U
from rockdem.solvers.dda import state as S


class DdaReport:
    """Reporting methods of the DDA solver (mixed into
    :class:`~rockdem.solvers.dda.driver.DdaSolver`; see the module doc)."""

    def failure_message(self, status: int) -> str:
        b = self.model.blocks
        bad = int(self.isim[S.I_BAD])
        t = self.time
        if status == S.NO_LAW:
            ia = self.buf.cint[bad, CI_BLOCK_A]
            ib = self.buf.cint[bad, CI_BLOCK_B]
            ma = self.model.material_names[b.material[ia]]
            mb = self.model.material_names[b.material[ib]]
            return (
                f"at t = {t:.6g} s blocks '{b.names[ia]}' (material '{ma}') and "
                f"'{b.names[ib]}' (material '{mb}') came into contact but no joint law "
                f"applies: add a [[joint]] with between = ['{ma}', '{mb}'] or a default joint"
            )
        when = f"at t = {t:.6g} s (step {self.steps})"
        dt_try = f"dt = {self.sim[S.S_DT_TRY]:.3g} s"
        if status == S.UNSTABLE_NAN:
            k = int(self.isim[S.I_BAD_BLOCK])
            bad_rows = np.nonzero(~np.all(np.isfinite(self.bs), axis=1))[0]
            if len(bad_rows):
                k = int(bad_rows[0])
                row = self.bs[k]
                parts = {
                    "position": row[B.BS_X : B.BS_TH + 1],
                    "deformation": row[B.BS_F11 : B.BS_F22 + 1],
                    "velocity": row[B.BS_V : B.BS_V + 6],
                    "stress": row[B.BS_SXX : B.BS_SXY + 1],
                    "strain": row[B.BS_EXX : B.BS_GXY + 1],
                }
                what = ", ".join(n for n, v in parts.items() if not np.all(np.isfinite(v)))
                return (
                    f"{when} the {what} of block '{b.names[k]}' is not finite: the run is "
                    "numerically unstable"
                )
            who = f" (block '{b.names[k]}')" if 0 <= k < b.n_blocks else ""
            return (
                f"{when} the DDA system could not be solved{who} even after {U.MAX_CUTS} "
                f"time-step cuts ({dt_try}): not positive definite or not finite — check the "
                "penalty and the materials"
            )
        if status == S.UNSTABLE_OVERLAP:
            ia = self.buf.cint[bad, CI_BLOCK_A]
            ib = self.buf.cint[bad, CI_BLOCK_B]
            ratio = float(self.sim[S.S_BAD_VALUE])
            head = (
                f"{when} the penetration between blocks '{b.names[ia]}' and '{b.names[ib]}' "
                f"reached {ratio:.3g} of the smaller block's size (limit {U.OVERLAP_LIMIT:g})"
            )
            if self.steps == 0:
                return (
                    f"{head} at the start: the blocks were placed inside one another (the "
                    "[contact] max_initial_overlap let it through); move them apart"
                )
            return (
                f"{head} with the penalty at its cap ({self.sim[S.S_PENALTY]:.3g} x E): the "
                "contact penalty is far too low for the loads"
            )
        if status == S.UNSTABLE_ENERGY:
            k = int(self.isim[S.I_BAD_BLOCK])
            who = f"; block '{b.names[k]}' moves fastest" if 0 <= k < b.n_blocks else ""
            return (
                f"{when} the kinetic energy reached "
                f"{self.sim[S.S_BAD_VALUE]:.4g} J/m, more than {U.KE_FACTOR:g} x the energy "
                "available (initial kinetic + potential energy released + boundary and "
                f"penalty-raise work, limit {self.sim[S.S_BAD_LIMIT]:.4g} J/m){who}: the run is "
                f"numerically unstable ({dt_try})"
            )
        if status == S.UNSTABLE_OCI:
            who = ""
            if 0 <= bad < int(self.isim[S.I_NCONT]):
                ia = self.buf.cint[bad, CI_BLOCK_A]
                ib = self.buf.cint[bad, CI_BLOCK_B]
                who = f" (e.g. the contact between blocks '{b.names[ia]}' and '{b.names[ib]}')"
            if self.sim[S.S_BAD_VALUE] < 0.0:
                return (
                    f"{when} the open-close iteration did not converge: a sliding contact{who} "
                    "still slips against its friction force (accepting it would create energy) "
                    f"after {U.MAX_CUTS} time-step cuts ({dt_try}); raise [solver] "
                    "max_oci_iterations or lower dt"
                )
            return (
                f"{when} the open-close iteration did not converge: contacts still open and "
                f"close{who} after {self.model.scene.solver.max_oci_iterations} iterations "
                f"and {U.MAX_CUTS} time-step cuts ({dt_try}); raise [solver] "
                "max_oci_iterations or lower dt"
            )
        return f"{when} status {status}"

    def energy(self) -> dict:
        """Energy ledger (J per m thickness) at the last accepted step.

        ``algorithmic_dissipated`` is the β = ½, γ = 1 scheme's own dissipation, ½ Dᵀ K D of the
        springs and the block elasticity per step; with it the balance closes up to the
        geometric non-linearity of a step (large rotations, sliding along a contact).
        """
        a = self.acc
        elastic = float(a[S.A_STRAIN] + a[S.A_SPRING] + a[S.A_FIXED])
        terms = {
            "kinetic": float(a[S.A_KINETIC]) if self.steps else self.kinetic0,
            "potential": float(a[S.A_POTENTIAL]),
            "elastic": elastic,
            "strain_energy": float(a[S.A_STRAIN]),
            "contact_spring_energy": float(a[S.A_SPRING] + a[S.A_FIXED]),
            "friction_dissipated": float(a[S.A_FRICTION]),
            "damping_dissipated": float(a[S.A_DAMPING]),
            "contact_damping_dissipated": 0.0,
            "algorithmic_dissipated": float(a[S.A_ALGO]),
            "boundary_work": float(a[S.A_BOUNDARY]),
            "penalty_change_work": float(a[S.A_PENALTY_WORK]),
            "initial_kinetic": self.kinetic0,
            # Springs of the Coulomb contacts closed at the start (blocks placed overlapping).
            "initial_elastic": float(a[S.A_ELASTIC0]),
        }
        residual = (
            terms["kinetic"]
            + terms["potential"]
            + elastic
            + terms["friction_dissipated"]
            + terms["damping_dissipated"]
            + terms["algorithmic_dissipated"]
            - terms["boundary_work"]
            - terms["penalty_change_work"]
            - self.kinetic0
            - terms["initial_elastic"]
        )
        residual += self._interaction_terms(terms)
        return close_ledger(terms, residual)

    def _interaction_terms(self, terms: dict) -> float:
        """Water and bolt terms of the ledger (added to ``terms``); their share of the residual.

        ``water_work`` is the work of the water loads, Σ Fwᵀ D over the steps (an input, like
        boundary work); ``bolt_elastic`` N²/(2 k_a) + ½ k_s |s|², ``bolt_plastic_dissipated``
        Σ N_y |Δδp|, ``bolt_algorithmic_dissipated`` the implicit scheme's ½ Dᵀ K D of the bolt
        springs; ``initial_bolt_elastic`` the pretension's energy Σ T0²/(2 k_a).
        """
        a = self.acc
        extra = 0.0
        if self.model.water is not None:
            terms["water_work"] = float(a[S.A_WATER_WORK])
            extra -= terms["water_work"]
        if len(self.bolt_state):
            el = float(a[S.A_BOLT_ELASTIC]) if self.steps else self.bolt_elastic0
            terms["bolt_elastic"] = el
            terms["bolt_plastic_dissipated"] = float(a[S.A_BOLT_PLASTIC])
            terms["bolt_algorithmic_dissipated"] = float(a[S.A_BOLT_ALGO])
            terms["initial_bolt_elastic"] = self.bolt_elastic0
            extra += el + float(a[S.A_BOLT_PLASTIC] + a[S.A_BOLT_ALGO]) - self.bolt_elastic0
        if len(self.bond_state):
            terms["bond_elastic"] = float(a[S.A_BOND_ELASTIC])
            terms["bond_fracture_dissipated"] = float(a[S.A_BOND_FRACTURE])
            terms["bond_algorithmic_dissipated"] = float(a[S.A_BOND_ALGO])
            extra += float(a[S.A_BOND_ELASTIC] + a[S.A_BOND_FRACTURE] + a[S.A_BOND_ALGO])
        return extra

    def bond_stresses(self) -> dict:
        """Per bond Gauss point: normal stress ``sn`` (Pa, compression positive), shear stress
        ``tau`` (Pa) of the intact points (0 once broken), ``state`` (0 intact, 1 broken in
        tension, 2 in shear) and ``t_break`` (s, NaN while intact)."""
        bd, bs = self.bd, self.bs
        if not len(self.bond_state):
            z = np.zeros(0)
            return {"sn": z, "tau": z.copy(), "state": z.astype(np.int64), "t_break": z.copy()}

        def moved(blk, r):
            f = bs[blk, B.BS_F11 : B.BS_F22 + 1].reshape(-1, 2, 2)
            return bs[blk, B.BS_UX : B.BS_UY + 1] + np.einsum("kij,kj->ki", f, r) - r

        d = moved(bd["b"], bd["rb"]) - moved(bd["a"], bd["ra"])
        n = bd["normal"]
        dn = np.sum(d * n, axis=1)
        ds = -d[:, 0] * n[:, 1] + d[:, 1] * n[:, 0]
        intact = self.bond_state[:, W.BD_STATE] == W.BOND_INTACT
        return {
            "sn": np.where(intact, -bd["kn"] * dn, 0.0),
            "tau": np.where(intact, bd["ks"] * ds, 0.0),
            "state": self.bond_state[:, W.BD_STATE].astype(np.int64),
            "t_break": self.bond_state[:, W.BD_TBREAK].copy(),
        }

    def _bond_output(self):
        """(stresses per point, BOND_* state per bond, broken points per bond, normal and shear
        force per bond in N/m) for the bond outputs; the points are the bond table's, two per
        bond in order."""
        st = self.bond_stresses()
        w = self.bd["w"]
        fn = (st["sn"] * w).reshape(-1, 2).sum(axis=1)
        fs = (st["tau"] * w).reshape(-1, 2).sum(axis=1)
        broken = (st["state"] != W.BOND_INTACT).reshape(-1, 2).sum(axis=1)
        # BOND_INTACT / BOND_PARTLY_BROKEN / BOND_BROKEN are 0 / 1 / 2 broken points.
        return st, broken.astype(np.int64), broken, fn, fs

    def bond_frame(self):
        """Bond lines for a VTK frame (None without bonds): the faces moved rigidly with the
        bond's first cell (the cells are near-rigid), cell data as for DEM."""
        if not len(self.bond_state):
            return None
        from rockdem.solvers.rbsm.cells import bond_frame_data

        _st, states, broken, fn, fs = self._bond_output()
        return bond_frame_data(self.model, self.pos, states, broken, fn, fs)

    def bond_table(self):
        """Text of bonds.csv (None without bonds), the columns of the DEM and static solvers."""
        if not len(self.bond_state):
            return None
        from rockdem.solvers.rbsm.cells import bond_table_csv

        st, states, _broken, fn, fs = self._bond_output()
        return bond_table_csv(self.model, states, st["t_break"], st["state"], fn, fs)

    def bond_ledger(self) -> dict:
        """Bond counts of the summary: points, broken points (in tension, in shear)."""
        st = self.bond_state[:, W.BD_STATE]
        return {
            "bond_points": int(len(st)),
            "broken_points": int(np.sum(st != W.BOND_INTACT)),
            "broken_points_tension": int(np.sum(st == W.BOND_TENSION)),
            "broken_points_shear": int(np.sum(st == W.BOND_SHEAR)),
        }

    def bolt_forces(self) -> dict:
        """Per bolt (by name): axial and shear force (N per bolt) and plastic elongation (m)."""
        st = self.bolt_state
        return bolt_force_table(self.model.bolts, st[:, W.BT_N], st[:, W.BT_S], st[:, W.BT_DP])

    def state_columns(self) -> dict:
        """History columns (one value per block): DEM's six, then :meth:`extra_columns`."""
        return {
            "x": self.bs[:, B.BS_X].copy(),
            "y": self.bs[:, B.BS_Y].copy(),
            "rotation": self.bs[:, B.BS_TH].copy(),
            "vx": self.bs[:, B.BS_V].copy(),
            "vy": self.bs[:, B.BS_V + 1].copy(),
            "omega": self.bs[:, B.BS_V + 2].copy(),
            **self.extra_columns(),
            **self._bond_columns(),
        }

    def _bond_columns(self) -> dict:
        """Per block: broken bond points on its faces (``bonds_broken``; only with bonds)."""
        if not len(self.bond_state):
            return {}
        broken = self.bond_state[:, W.BD_STATE] != W.BOND_INTACT
        nb = self.model.blocks.n_blocks
        count = np.bincount(self.bd["a"][broken], minlength=nb) + np.bincount(
            self.bd["b"][broken], minlength=nb
        )
        return {"bonds_broken": count.astype(np.float64)}

    def extra_columns(self) -> dict:
        """DDA's further per-block columns: stresses (Pa, tension positive), accumulated strains
        (γ engineering shear) and the area ratio S/S0."""
        f = self.bs[:, B.BS_F11 : B.BS_F22 + 1]
        return {
            "sxx": self.bs[:, B.BS_SXX].copy(),
            "syy": self.bs[:, B.BS_SYY].copy(),
            "sxy": self.bs[:, B.BS_SXY].copy(),
            "exx": self.bs[:, B.BS_EXX].copy(),
            "eyy": self.bs[:, B.BS_EYY].copy(),
            "gxy": self.bs[:, B.BS_GXY].copy(),
            "area_ratio": f[:, 0] * f[:, 3] - f[:, 1] * f[:, 2],
        }

    def world_outline(self) -> np.ndarray:
        """World coordinates of every block outline (deformed), (n_outline, 2)."""
        b = self.model.blocks
        out = np.empty_like(b.outline_vertices)
        for k in range(b.n_blocks):
            s, e = b.outline_offsets[k], b.outline_offsets[k + 1]
            f = self.bs[k, B.BS_F11 : B.BS_F22 + 1].reshape(2, 2)
            out[s:e] = self.bs[k, B.BS_X : B.BS_Y + 1] + b.outline_vertices[s:e] @ f.T
        return out

    def contacts(self) -> dict:
        """Current contacts as arrays (point, normal, force, gap, length, state)."""
        return contact_arrays(self.buf, int(self.isim[S.I_NCONT]))

    def ledger(self) -> dict:
        """Solver-specific part of the summary: the foundation's keys and DDA's own."""
        s = self.model.scene.solver
        i, sim = self.isim, self.sim
        steps = max(self.steps, 1)
        e_max = self.settings["e_max"]
        p = float(sim[S.S_PENALTY]) * e_max
        free = self.model.blocks.kind == FREE
        m_min = float(np.min(self.model.blocks.mass[free])) if np.any(free) else math.inf
        dt_crit = 2.0 / math.sqrt(4.0 * p / m_min) if math.isfinite(m_min) else math.inf
        dt_mean = float(sim[S.S_DT_SUM]) / steps
        out = {
            "dt": self.dt,
            "dt_mean": dt_mean,
            "dt_min": float(sim[S.S_DT_MIN_USED]) if self.steps else self.dt,
            "dt_max_used": float(sim[S.S_DT_MAX_USED]),
            "dt_crit": dt_crit,
            "dt_ratio": dt_mean / dt_crit if math.isfinite(dt_crit) else 0.0,
            "dt_cuts": int(i[S.I_DT_CUTS]),
            "dt_cuts_open_close": int(i[S.I_OCI_CUTS]),
            "dt_cuts_g2": int(i[S.I_G2_CUTS]),
            "oci_iterations_mean": float(i[S.I_OCI_TOTAL]) / steps,
            "oci_iterations_max": int(i[S.I_OCI_MAX]),
            "oci_two_cycles": int(i[S.I_2CYCLES]),
            "oci_unconverged_steps": int(i[S.I_UNCONVERGED]),
            "oci_capped_friction_steps": int(i[S.I_SLIP_CAPPED]),
            "dt_cuts_reversed_slip": int(i[S.I_REVERSED]),
            "solves": int(i[S.I_SOLVES]),
            "linear_solver": s.linear_solver,
            "cg_iterations_mean": float(i[S.I_CG_ITERS]) / max(int(i[S.I_SOLVES]), 1),
            "cg_iterations_max": int(i[S.I_CG_MAX]),
            "penalty": p,
            "penalty_factor": p / e_max,
            "penalty_requested": s.penalty,
            "penalty_raises": int(i[S.I_PEN_RAISES]),
            "penalty_precision_capped_max": int(i[S.I_CAPPED]),
            "shear_stiffness": s.shear_ratio * p,
            "k01": self.settings["k01"],
            "g2": s.g2,
            "plane": s.plane,
            "exact_rotation": s.exact_rotation,
            "max_penetration_to_limit": float(sim[S.S_WORST_RATIO]),
            "max_contacts": int(i[S.I_MAXCONT]),
            "contact_updates": int(i[S.I_UPDATES]),
            "pair_rebuilds": int(i[S.I_NREBUILDS]),
            "max_overlap_to_size": float(self.acc[S.A_MAX_OVL_SIZE]),
            "max_overlap_to_length": float(self.acc[S.A_MAX_OVL_LEN]),
            "unbalanced_ratio": float(self.acc[S.A_RATIO]),
        }
        # [solver] start: DDA's implicit first step solves the placed contacts' compression
        # (docs/architecture.md, "Blocks at rest"), whichever start is asked for.
        out["start"] = {
            "start": "equilibrium",
            "requested": s.start,
            "note": "DDA: the implicit first step solves the placed contacts' compression",
        }
        if self.model.bolts is not None:
            out["bolts"] = self.bolt_forces()
        if len(self.bond_state):
            out.update(self.bond_ledger())
        self._runtime_warnings(out)
        return out

    def _runtime_warnings(self, led: dict) -> None:
        notes = []
        if led["penalty_raises"]:
            notes.append(
                f"penetration reached {self.sim[S.S_RAISE_RATIO]:.3g} x the limit "
                f"(max_penetration = {self.model.scene.solver.max_penetration:g} of the block "
                f"size) at t = {self.sim[S.S_RAISE_T]:.4g} s: penalty raised "
                f"{led['penalty_raises']} time(s) to {led['penalty_factor']:.3g} x E"
            )
        for n in notes:
            if n not in self.model.warnings:
                self.model.warnings.append(n)
                warnings.warn(n, stacklevel=3)
