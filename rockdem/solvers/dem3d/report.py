"""What the 3D explicit DEM reports from its state: failure messages, the energy ledger (J),
history columns, the contact table, the summary's solver part (mirrors
:mod:`rockdem.solvers.dem.report`). Each function is a method of
:class:`rockdem.solvers.dem3d.driver.Dem3dSolver` (bound there); only :func:`energy` writes
(the contacts' elastic energy into ``acc[A_ELASTIC]``)."""

from __future__ import annotations

import math

import numpy as np

from rockdem.core import codes
from rockdem.core import layout as CL
from rockdem.core import layout3d as C3
from rockdem.solvers.common import close_ledger
from rockdem.solvers.dem3d import state as S
from rockdem.solvers.dem3d.forces import contact_elastic_energy3

#: History columns of a 3D block (SPEC_3D), in order.
COLUMNS = ("x", "y", "z", "qw", "qx", "qy", "qz", "vx", "vy", "vz", "wx", "wy", "wz")


def failure_message(self, status: int) -> str:
    """What happened, naming the block or the contact's two blocks (the solver holds the
    state at the start of the failing step)."""
    b = self.model.blocks
    ia, ib = int(self.isim[S.I_BAD]), int(self.isim[S.I_BAD2])
    name_a = b.names[ia] if 0 <= ia < b.n_blocks else "?"
    name_b = b.names[ib] if 0 <= ib < b.n_blocks else "?"
    when = f"at t = {self.time:.6g} s (step {self.steps})"
    dt = float(self.sim[S.S_DT])
    dt_info = f"dt = {dt:.3g} s" + (
        f", dt/dt_crit = {dt / self.dt_crit:.3g}" if math.isfinite(self.dt_crit) else ""
    )
    value, limit = float(self.diag[S.D_VALUE]), float(self.diag[S.D_LIMIT])
    if status == codes.NO_LAW:
        ma = self.model.material_names[b.material[ia]]
        mb = self.model.material_names[b.material[ib]]
        return (
            f"{when} blocks '{name_a}' (material '{ma}') and '{name_b}' (material '{mb}') came "
            f"into contact but no joint law applies: add a [[joint]] with between = ['{ma}', "
            f"'{mb}'] or a default joint"
        )
    if status == codes.UNSTABLE_NAN:
        if ib >= 0:
            return (
                f"{when} the stress of the contact between blocks '{name_a}' and '{name_b}' "
                f"is not finite: the run is numerically unstable ({dt_info})"
            )
        return (
            f"{when} the force or velocity of block '{name_a}' is not finite: the run is "
            f"numerically unstable ({dt_info})"
        )
    if status == codes.UNSTABLE_OVERLAP:
        return (
            f"{when} the overlap between blocks '{name_a}' and '{name_b}' reached {value:.3g} "
            f"of the smaller block's size (limit {limit:g}): contact stiffness too low for the "
            "loads, or the step too large"
        )
    if status == codes.UNSTABLE_ENERGY:
        return (
            f"{when} the kinetic energy reached {value:.4g} J, more than {S.KE_FACTOR:g} x the "
            f"energy available (limit {limit:.4g} J); block '{name_a}' moves fastest: the run "
            f"is numerically unstable ({dt_info})"
        )
    return f"{when} status {status}"


def energy(self) -> dict:
    """Energy ledger (J) at the last completed step; the residual (sources − sinks − stores)
    measures the numerical error."""
    a = self.acc
    b = self.buf
    m = self.model
    a[S.A_ELASTIC] = contact_elastic_energy3(
        int(self.isim[S.I_NCONT]), b.cint, b.cgeo, b.chist, b.cflag, m.joint_law, m.params
    )
    e0 = float(a[S.A_ELASTIC0])
    terms = {
        "kinetic": float(a[S.A_KINETIC]),
        "potential": float(a[S.A_POTENTIAL]),
        "elastic": float(a[S.A_ELASTIC]),
        "friction_dissipated": float(a[S.A_FRICTION]),
        "damping_dissipated": float(a[S.A_DAMPING]),
        "contact_damping_dissipated": float(a[S.A_VISCOUS]),
        "boundary_work": float(a[S.A_BOUNDARY]),
        "initial_kinetic": float(self.kinetic0),
        "initial_elastic": e0,
    }
    residual = (
        terms["kinetic"]
        + terms["potential"]
        + terms["elastic"]
        + terms["friction_dissipated"]
        + terms["damping_dissipated"]
        + terms["contact_damping_dissipated"]
        - terms["boundary_work"]
        - terms["initial_kinetic"]
        - e0
    )
    return close_ledger(terms, residual)


def state_columns(self) -> dict:
    """History columns (one value per block): x y z, qw qx qy qz, vx vy vz, wx wy wz (ω in the
    world frame; velocities at the step's time)."""
    values = np.column_stack([self.pos, self.vmid])
    return {name: values[:, k].copy() for k, name in enumerate(COLUMNS)}


def contacts(self) -> dict:
    """Current sub-contacts: ``point``, ``normal`` (B → A), ``force`` (on A, N) (n, 3);
    ``gap`` (m), ``area`` (m²), ``state``, ``block_a``, ``block_b``, ``normal_stress`` (Pa),
    ``shear_stress`` |τ| (Pa), ``shear_traction`` (n, 3) τ₁ t₁ + τ₂ t₂ (Pa, world),
    ``shear_displacement`` |us| (m)."""
    n = int(self.isim[S.I_NCONT])
    g = self.buf.cgeo[:n]
    h = self.buf.chist[:n]
    t1 = h[:, C3.CH3_T1 : C3.CH3_T1 + 3]
    normal = g[:, C3.CG3_NX : C3.CG3_NZ + 1]
    t2 = np.cross(normal, t1)
    return {
        "point": g[:, C3.CG3_PX : C3.CG3_PZ + 1].copy(),
        "normal": normal.copy(),
        "force": g[:, C3.CG3_FX : C3.CG3_FZ + 1].copy(),
        "gap": g[:, C3.CG3_GAP].copy(),
        "area": g[:, C3.CG3_AREA].copy(),
        "state": self.buf.cflag[:n, CL.CF_STATE].astype(np.int64),
        "block_a": self.buf.cint[:n, CL.CI_BLOCK_A].copy(),
        "block_b": self.buf.cint[:n, CL.CI_BLOCK_B].copy(),
        "normal_stress": h[:, CL.CH_SN].copy(),
        "shear_stress": np.hypot(h[:, CL.CH_TS], h[:, C3.CH3_TS2]),
        "shear_traction": h[:, CL.CH_TS, None] * t1 + h[:, C3.CH3_TS2, None] * t2,
        "shear_displacement": np.hypot(h[:, CL.CH_US], h[:, C3.CH3_US2]),
    }


def ledger(self) -> dict:
    """Solver-specific part of the summary."""
    return {
        "dt": self.dt,
        "dt_crit": self.dt_crit,
        "dt_ratio": self.dt / self.dt_crit if math.isfinite(self.dt_crit) else 0.0,
        "dt_safety": self.model.scene.solver.dt_safety,
        "max_contacts": int(self.isim[S.I_MAXCONT]),
        "contact_updates": int(self.isim[S.I_UPDATES]),
        "max_overlap_to_size": float(self.acc[S.A_MAX_OVL_SIZE]),
        "unbalanced_ratio": float(self.acc[S.A_RATIO]),
        "pair_rebuilds": int(self.isim[S.I_NREBUILDS]),
        "start": dict(self.start_info),
    }
