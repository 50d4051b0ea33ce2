"""What the explicit DEM reports from its state: failure messages, the energy ledger, history
columns, bolt forces, the summary's solver part and the chatter statistics.

Each function is a method of :class:`rockdem.solvers.dem.driver.DemSolver` (bound there by name;
``self`` is the solver); none of them changes the state except :func:`energy`, which writes the
contacts' elastic energy into ``acc[A_ELASTIC]`` when the ledger is read.
"""

from __future__ import annotations

import math

import numpy as np

from rockdem.core import codes
from rockdem.interactions import loads as L
from rockdem.solvers.common import bolt_force_table
from rockdem.solvers.dem import state as S
from rockdem.solvers.dem.forces import contact_elastic_energy


def failure_message(self, status: int) -> str:
    """What happened, naming the block or the contact's two blocks; the solver holds the
    last good state (the start of the failing step)."""
    b = self.model.blocks
    ia, ib = int(self.isim[S.I_BAD]), int(self.isim[S.I_BAD2])
    name_a = b.names[ia] if 0 <= ia < b.n_blocks else "?"
    name_b = b.names[ib] if 0 <= ib < b.n_blocks else "?"
    t = self.time
    when = f"at t = {t:.6g} s (step {self.steps})"
    dt_info = (
        f"dt = {float(self.sim[S.S_DT]):.3g} s, dt/dt_crit = "
        f"{float(self.sim[S.S_DT]) / self.dt_crit:.3g}"
        if math.isfinite(self.dt_crit)
        else f"dt = {float(self.sim[S.S_DT]):.3g} s"
    )
    value = float(self.diag[S.D_VALUE])
    limit = float(self.diag[S.D_LIMIT])
    if status == codes.NO_LAW:
        ma = self.model.material_names[b.material[ia]]
        mb = self.model.material_names[b.material[ib]]
        return (
            f"{when} blocks '{name_a}' (material '{ma}') and '{name_b}' (material "
            f"'{mb}') came into contact but no joint law applies: add a [[joint]] with "
            f"between = ['{ma}', '{mb}'] or a default joint"
        )
    if status == codes.UNSTABLE_NAN:
        if ib >= 0 and limit == -1.0:
            return (
                f"{when} the stress of the bond between blocks '{name_a}' and '{name_b}' is "
                f"not finite: the run is numerically unstable ({dt_info})"
            )
        if ib >= 0:
            return (
                f"{when} the stress the joint law gives the contact between blocks "
                f"'{name_a}' and '{name_b}' is not finite: the run is numerically unstable "
                f"({dt_info})"
            )
        return (
            f"{when} the force or velocity of block '{name_a}' is not finite: the run is "
            f"numerically unstable ({dt_info})"
        )
    if status == codes.UNSTABLE_OVERLAP:
        start = (
            " at the start: the blocks were placed inside one another (the [contact] "
            "max_initial_overlap let it through); move them apart"
            if self.steps == 0
            else ": contact stiffness too low for the loads, or the step too large"
        )
        return (
            f"{when} the overlap between blocks '{name_a}' and '{name_b}' reached "
            f"{value:.3g} of the smaller block's size (limit {limit:g}){start}"
        )
    if status == codes.UNSTABLE_ENERGY:
        what = (
            f"reached {value:.4g} J/m, more than {S.KE_FACTOR:g} x the energy available "
            "(initial kinetic + initial elastic + potential energy released + boundary "
            f"work, limit {limit:.4g} J/m)"
            if math.isfinite(value)
            else "is not finite"
        )
        return (
            f"{when} the kinetic energy {what}; block '{name_a}' moves fastest: the run "
            f"is numerically unstable ({dt_info})"
        )
    return f"{when} status {status}"


def energy(self) -> dict:
    """Energy ledger (J per m thickness) at the last completed step."""
    a = self.acc
    # The contacts' elastic energy is a function of their current state, evaluated here
    # (not in every step: benchmarks/law_cost.py).
    b = self.buf
    a[S.A_ELASTIC] = contact_elastic_energy(
        int(self.isim[S.I_NCONT]),
        b.cint,
        b.cgeo,
        b.chist,
        b.cflag,
        self.model.joint_law,
        self.model.params,
        self.size,
        self.model.contact.tolerance,
        bool(self.cfg[S.C_FACES]),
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
        "initial_kinetic": self.kinetic0,
        "initial_elastic": e0,
        **self.bonds.energy_terms(self.steps),
    }
    # Bond terms: spring energy and dissipation are stored/lost energy (like the contacts'),
    # the hand-over energy is a source (contacts that take over a broken face start with it).
    bonds = (
        terms["bond_elastic"] + terms["bond_fracture_dissipated"] - terms["bond_handover_energy"]
        if "bond_elastic" in terms
        else 0.0
    )
    residual = bonds + (
        terms["kinetic"]
        + terms["potential"]
        + terms["elastic"]
        + terms["friction_dissipated"]
        + terms["damping_dissipated"]
        + terms["contact_damping_dissipated"]
        - terms["boundary_work"]
        - self.kinetic0
        - e0
    )
    residual += self._load_energy(terms)
    scale = max(abs(v) for v in terms.values()) or 1.0
    terms["residual"] = residual
    terms["relative_residual"] = residual / scale
    return terms


def load_energy(self, terms: dict) -> float:
    """Water and bolt terms of the ledger (added to ``terms``); their share of the residual."""
    la = self.lacc
    extra = 0.0
    if self.model.water is not None:
        terms["water_potential"] = float(la[L.P_WATER] - la[L.P_WATER0])
        extra += terms["water_potential"]
    if self.model.bolts is not None:
        terms["bolt_elastic"] = float(la[L.P_BOLT_ELASTIC])
        terms["bolt_plastic_dissipated"] = float(la[L.P_BOLT_PLASTIC])
        terms["initial_bolt_elastic"] = float(la[L.P_BOLT_ELASTIC0])
        extra += terms["bolt_elastic"] + terms["bolt_plastic_dissipated"]
        extra -= terms["initial_bolt_elastic"]
    return extra


def state_columns(self) -> dict:
    """Current history columns (one value per block).

    With bolts, one column ``bolt_force:<name>`` per bolt: its axial force (N per bolt,
    tension > 0; the same value in every block's row) as evaluated in the last step.
    """
    cols = {
        "x": self.pos[:, 0].copy(),
        "y": self.pos[:, 1].copy(),
        "rotation": self.pos[:, 2].copy(),
        "vx": self.vmid[:, 0].copy(),
        "vy": self.vmid[:, 1].copy(),
        "omega": self.vmid[:, 2].copy(),
        **self.bonds.history_columns(self.steps),
    }
    bolts = self.model.bolts
    if bolts is not None:
        from rockdem.interactions.bolts import BS_N

        nb = self.model.blocks.n_blocks
        for i, name in enumerate(bolts.names):
            force = float(self.bolt_state[i, BS_N]) * float(bolts.spacing[i])
            cols[f"bolt_force:{name}"] = np.full(nb, force)
    return cols


def bolt_forces(self) -> dict:
    """Per bolt (by name): axial and shear force (N per bolt) and plastic elongation (m)."""
    from rockdem.interactions.bolts import BS_DP, BS_DP_TRIAL, BS_N, BS_S, BS_STEP

    st = self.bolt_state
    # The last completed step's trial state is the current one (committed at the next step).
    current = np.where(st[:, BS_STEP] == self.steps - 1, st[:, BS_DP_TRIAL], st[:, BS_DP])
    return bolt_force_table(self.model.bolts, st[:, BS_N], st[:, BS_S], current - self.bolt_dp0)


def ledger(self) -> dict:
    """Solver-specific part of the summary."""
    return {
        "dt": self.dt,
        "dt_crit": self.dt_crit,
        "dt_ratio": self.dt / self.dt_crit if math.isfinite(self.dt_crit) else 0.0,
        "dt_safety": self.model.scene.solver.dt_safety,
        "max_contacts": int(self.isim[S.I_MAXCONT]),
        "contact_updates": int(self.isim[S.I_UPDATES]),
        "pair_rebuilds": int(self.isim[S.I_NREBUILDS]),
        "max_overlap_to_size": float(self.acc[S.A_MAX_OVL_SIZE]),
        "max_overlap_to_length": float(self.acc[S.A_MAX_OVL_LEN]),
        "unbalanced_ratio": float(self.acc[S.A_RATIO]),
        **({"bolts": self.bolt_forces()} if self.model.bolts is not None else {}),
        **self.bonds.ledger(self.steps),
        "start": dict(self.start_info),
        "chatter": self.chatter(),
    }


def chatter(self) -> dict:
    """Chatter statistics of the run (the accuracy verdict's rule: rockdem.solvers.accuracy).

    ``tracked_blocks``: free blocks with a closed contact at the first step;
    ``flight_share``: the largest share of the steps a tracked block spent without any
    closed contact (``flight_block`` names it) among blocks whose flights are short —
    at least ``CHATTER_MIN_FLIGHTS`` flights of at most ``CHATTER_FLIGHT_STEPS`` steps on
    average (a block that leaves its support once, a rockfall, is not chatter);
    ``flights`` and ``mean_flight_steps`` of that block; ``openings``: closed contacts that
    opened in a step; ``opening_rate``: openings per contact closed at the first step per
    step; ``sliding_friction_ratio``: Σ|τ| L / Σ τ_max L over the Coulomb contact-steps
    that were sliding (their blocks' relative tangential velocity carried them past their
    elastic shear range in one step, and not mostly by rotation), or None when fewer than
    ``CHATTER_MIN_SLIDING`` such contact-steps occurred.
    """
    from rockdem.solvers.accuracy import (
        CHATTER_FLIGHT_STEPS,
        CHATTER_MIN_FLIGHTS,
        CHATTER_MIN_SLIDING,
    )

    ch = self.chat
    steps = max(self.steps, 1)
    tracked = ch[:, S.CH_TRACKED] != 0
    flights = ch[:, S.CH_FLIGHTS]
    air = ch[:, S.CH_FLIGHT_STEPS]
    mean = np.where(flights > 0, air / np.maximum(flights, 1), 0.0)
    short = tracked & (flights >= CHATTER_MIN_FLIGHTS) & (mean <= CHATTER_FLIGHT_STEPS)
    share = np.where(short, air / steps, 0.0)
    k = int(np.argmax(share)) if len(share) else 0
    closed0 = float(self.acc[S.A_CLOSED0])
    cap = float(self.acc[S.A_SLIDE_CAPACITY])
    fr = float(self.acc[S.A_SLIDE_FRICTION])
    sliding_ok = cap > 0.0 and float(self.acc[S.A_SLIDE_STEPS]) >= CHATTER_MIN_SLIDING
    return {
        "tracked_blocks": int(np.sum(tracked)),
        "flight_share": float(share[k]) if len(share) else 0.0,
        "flight_block": self.model.blocks.names[k] if len(share) and share[k] > 0 else None,
        "flights": int(flights[k]) if len(share) else 0,
        "mean_flight_steps": float(mean[k]) if len(share) else 0.0,
        "openings": int(self.acc[S.A_OPENINGS]),
        "opening_rate": float(self.acc[S.A_OPENINGS]) / (closed0 * steps) if closed0 > 0 else 0.0,
        "sliding_friction_ratio": fr / cap if sliding_ok else None,
    }


def bond_frame(self):
    """Bond lines for a VTK frame (None without bonds), see rbsm.cells.DemBonds.frame."""
    return self.bonds.frame(self.pos, self.steps) if self.bonds.n_points else None


def bond_table(self):
    """Text of bonds.csv (None without bonds)."""
    return self.bonds.csv_text(self.steps) if self.bonds.n_points else None
