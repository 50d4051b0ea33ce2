"""Explicit distinct-element solver (UDEC lineage) for 2D rigid blocks: the Python driver.

:class:`DemSolver` owns the state arrays and the contact buffers and advances them in compiled
chunks (:func:`rockdem.solvers.dem.kernels.run_chunk`) between output times. Python runs once per
chunk, never per step or per contact. When a kernel reports that a buffer is full, the buffer is
grown and the chunk resumes: the interrupted step had not touched the state.

Time step: Δt = dt_safety × Δt_crit (see :func:`rockdem.model.model.critical_time_step`) unless the
scene gives ``dt``, which must not exceed Δt_crit. Output times are hit exactly: each interval
between two output times is divided into equal steps no longer than Δt.

Checkpoints: :meth:`DemSolver.checkpoint_state` returns every array and scalar the next steps
depend on (the leapfrog state x(t), v(t − Δt/2), Δt_prev, the counters and energy
accumulators, the current contact list with its history, the pair list and the Verlet reference,
and the interval being advanced), and :meth:`DemSolver.restore_state` puts them back into a
solver freshly built from the same model; the continued run is then bit-for-bit the
uninterrupted one. :meth:`DemSolver.advance` can pause at a chunk boundary (a step count or a
wall-clock deadline) for the runner to take a checkpoint mid-interval.
"""

from __future__ import annotations

import json
import math
import time as wallclock
from collections.abc import Mapping

import numpy as np

from rockdem.contact.buffers import ContactBuffer
from rockdem.core.errors import SceneError
from rockdem.core.layout import (
    N_CFLAG,
    N_CGEO,
    N_CHIST,
    N_CINT,
)
from rockdem.geometry.blocks import FREE
from rockdem.interactions import loads as L
from rockdem.model.model import Model, critical_time_step
from rockdem.solvers.base import Solver
from rockdem.solvers.common import check_initial_contacts, contact_arrays, detect_now, piece_grid
from rockdem.solvers.dem import kernels as K
from rockdem.solvers.rbsm.cells import DemBonds
from rockdem.solvers.state_reader import StateReader

#: Wall-clock length of one compiled chunk when advance() must be able to pause on a deadline
#: (one Python call per chunk: negligible overhead, and a pause is at most this late).
CHUNK_SECONDS = 0.2
#: Layout version of checkpoint_state(); restore_state() refuses other versions.
STATE_VERSION = (
    4  # 2: water, bolt and bond state; 3: cfg[C_BORN_FAILED0] (stages); 4: chatter, start
)
# State arrays whose shapes are fixed by the model (restored in place).
_FIXED_ARRAYS = (
    "pos", "vel", "vmid", "ref_pos", "core_world", "sim", "isim", "acc", "cfg", "lacc",
    "bolt_state", "chat", "pos0", "bolt_dp0",
)  # fmt: skip


class DemSolver(Solver):
    """State and driver of one explicit DEM run.

    Parameters
    ----------
    model : Model

    Raises
    ------
    SceneError
        Explicit dt above the critical step, blocks overlapping at the start, a contact without
        a joint law at the start.
    """

    method = "dem"

    def __init__(self, model: Model):
        self.model = model
        b = model.blocks
        solver = model.scene.solver
        nb = b.n_blocks
        self.dt_crit = critical_time_step(model)
        # Bonds (dynamic RBSM, docs/rbsm.md): one more interaction; their springs tighten Δt.
        self.bonds = DemBonds(model)
        self.dt_crit = DemBonds.combine_dt(self.dt_crit, self.bonds.critical_time_step())
        if solver.dt is not None:
            if solver.dt > self.dt_crit:
                raise SceneError(
                    f"key 'dt' = {solver.dt:.4g} s is above the critical time step "
                    f"{self.dt_crit:.4g} s (bound for k = {model.max_stiffness:.3g} Pa/m); "
                    "use a smaller dt or omit it",
                    f"{model.scene.source + ': ' if model.scene.source else ''}[solver]",
                )
            self.dt = solver.dt
        elif math.isfinite(self.dt_crit):
            self.dt = solver.dt_safety * self.dt_crit
        else:
            self.dt = solver.duration / 100.0  # nothing can vibrate: free flight only
        # --- block state -------------------------------------------------------------
        self.pos = np.zeros((nb, 3))
        self.pos[:, :2] = b.centroid
        self.pos0 = b.centroid.copy()
        self.vel = model.velocity0.copy()
        self.vmid = model.velocity0.copy()
        self.frc = np.zeros((nb, 3))
        self.ref_pos = self.pos.copy()
        self.mass3 = np.column_stack([b.mass, b.mass, b.inertia])
        free = b.kind == FREE
        self.inv_m = np.zeros((nb, 3))
        self.inv_m[free] = 1.0 / self.mass3[free]
        self.size = np.sqrt(b.area)
        # --- pieces and contact detection ----------------------------------------------
        c = model.contact
        self.core_world = np.zeros_like(b.core_vertices)
        K.world_vertices(
            self.pos, b.piece_block, b.vertex_offsets, b.core_vertices, self.core_world
        )
        self.pad = b.rounding + c.tolerance + 0.5 * c.margin
        self.is_large, self.cell = piece_grid(b, self.pad)
        self.piece_free = (b.kind == FREE)[b.piece_block]
        self.boxes = np.zeros((b.n_pieces, 4))
        self.scratch = np.zeros((4 * b.n_pieces + 1, 4), np.int64)
        self.pairs = np.zeros((8 * b.n_pieces + 16, 2), np.int64)
        self.buf = ContactBuffer.empty(6 * b.n_pieces + 16)
        self.new = ContactBuffer.empty(6 * b.n_pieces + 16)
        # --- scalars -------------------------------------------------------------------
        self.sim = np.zeros(K.N_SIM)
        self.sim[K.S_DT] = self.dt
        self.sim[K.S_DT_PREV] = self.dt
        self.isim = np.zeros(K.N_ISIM, np.int64)
        self.isim[K.I_REBUILD] = 1
        self.acc = np.zeros(K.N_ACC)
        self.cfg = np.zeros(K.N_CFG)
        if model.gravity is not None:
            self.cfg[K.C_GX], self.cfg[K.C_GY] = model.gravity
            self.cfg[K.C_HAS_GRAVITY] = 1.0
        self.cfg[K.C_DAMPING] = solver.local_damping
        self.cfg[K.C_MARGIN] = c.margin
        self.cfg[K.C_TOL] = c.tolerance
        self.cfg[K.C_RATIO] = solver.unbalanced_ratio
        self.cfg[K.C_QUASI_STATIC] = 1.0 if solver.mode == "quasi-static" else 0.0
        self.cfg[K.C_OVL_LIMIT] = 0.5
        self.cfg[K.C_CELL] = self.cell
        self.cfg[K.C_NORMAL_DAMPING] = model.scene.contact.normal_damping
        # Face contacts share a spring bed (contact/face.py), except in scenes with bonds
        # (dynamic RBSM): their hand-over energy is booked per end contact.
        self.cfg[K.C_FACES] = 0.0 if model.bonds is not None else 1.0
        self.kinetic0 = 0.5 * float(np.sum(self.mass3[free] * self.vel[free] ** 2))
        self.cfg[K.C_KINETIC0] = self.kinetic0
        self.cfg[K.C_KE_FACTOR] = K.KE_FACTOR
        # Σ m size² of the free blocks, for the kinetic-energy floor ½ Σ m (1e-9 size / Δt)².
        self._m_size2 = float(np.sum(b.mass[free] * self.size[free] ** 2))
        # Scratch of run_chunk: the state at the start of the current step (undo on failure).
        self.bak = np.zeros((3, nb, 3))
        self.acc_bak = np.zeros(K.N_ACC)
        self.diag = np.zeros(K.N_DIAG)
        # Water and bolt loads (rockdem.interactions): dummies with their flags off when absent.
        self.loads = L.build_load_arrays(model, K.KE_FACTOR)
        self.lacc = self.loads.lacc
        self.bolt_state = self.loads.bolt_state
        # Plastic elongation of each bolt at the start of the run (a settled start may have
        # yielded it): bolt_forces() reports the elongation since, as the ledger's plastic work.
        self.bolt_dp0 = np.zeros(len(self.bolt_state))
        # The interval being advanced: its end time and the steps still to take (a paused
        # advance() continues with the same Δt, so pausing never changes the results).
        self._target = math.nan
        self._remaining = 0
        self._chunk_steps = 64
        self.compute_seconds = 0.0
        # Chatter statistics per block (dem_kernels.N_CHAT) and the report of the start.
        self.chat = np.zeros((nb, K.N_CHAT), np.int64)
        self.start_info: dict = {"start": "as-placed", "requested": "as-placed"}
        self._check_initial_contacts()

    # ------------------------------------------------------------------ initial checks
    def _detect_now(self) -> int:
        """Detection at the current state (Python-side, for checks), into ``self.new``."""
        return detect_now(self, self.pad, self.cell, self._grow_both)

    def _grow_both(self, nc: int) -> None:
        self.new = self.new.grown(nc, 0)
        self.buf = self.buf.grown(nc, 0)

    def _check_initial_contacts(self) -> None:
        nc = self._detect_now()
        check_initial_contacts(self.model, self.size, self.new.cint[:nc], self.new.cgeo[:nc])

    # ------------------------------------------------------------------ initial state
    def prepare_start(self) -> dict:
        """Make the start ``[solver] start`` asks for before the first step (see
        :mod:`rockdem.solvers.dem.start`): by default the blocks at rest in contact are settled
        to the equilibrium of the placed configuration (friction locked, local damping) and the
        run starts from there. Returns (and keeps in ``start_info``) the summary's report."""
        from rockdem.solvers.dem.start import prepare_start

        if getattr(self, "start_pos", None) is not None:
            # A later stage of a staged analysis (rockdem.runner.stages) continues the previous
            # stage's state: nothing to settle.
            self.start_info = {
                "start": "previous stage",
                "requested": self.model.scene.solver.start,
            }
            return self.start_info
        t0 = wallclock.perf_counter()
        self.start_info = prepare_start(self)
        self.compute_seconds += wallclock.perf_counter() - t0
        return self.start_info

    def equilibrate(self, **kw) -> dict:
        """Damped solve of the current configuration to equilibrium, without resetting the
        clock (:func:`rockdem.solvers.dem.start.equilibrate`: keywords ``ratio``,
        ``max_steps``, ``damping``, ``lock_friction``, ``hold``, ``move_limit``)."""
        from rockdem.solvers.dem.start import equilibrate

        return equilibrate(self, **kw)

    # ------------------------------------------------------------------ stepping
    @property
    def time(self) -> float:
        return float(self.sim[K.S_TIME])

    @property
    def steps(self) -> int:
        return int(self.isim[K.I_STEP])

    def advance(
        self,
        t_target: float,
        max_dt: float | None = None,
        *,
        pause_step: int | None = None,
        pause_wall: float | None = None,
    ) -> int:
        """Advance to ``t_target`` (s) in equal steps no longer than Δt; return the status.

        Parameters
        ----------
        t_target : float
            End of the interval (s).
        max_dt : float, optional
            Step bound for this interval instead of Δt.
        pause_step : int, optional
            Return :data:`~rockdem.solvers.dem.kernels.PAUSED` once ``steps`` reaches this
            count before ``t_target`` (chunks end exactly there).
        pause_wall : float, optional
            Return ``PAUSED`` at the first chunk boundary after this ``time.perf_counter()``
            value. A paused interval continues, with the same Δt, when ``advance`` is called
            again with the same ``t_target``; where it paused does not change any result.
        """
        if self._remaining == 0 or self._target != t_target:
            span = t_target - self.time
            if span <= 1e-12 * max(1.0, t_target):
                return K.OK
            n = max(1, math.ceil(span / (max_dt or self.dt) * (1.0 - 1e-12)))
            self.sim[K.S_DT] = span / n
            self._target = t_target
            self._remaining = n
        dt = float(self.sim[K.S_DT])
        self.cfg[K.C_KE_FLOOR] = 0.5 * self._m_size2 * (K.KE_FLOOR_SPEED / dt) ** 2
        t_start = wallclock.perf_counter()
        status = K.OK
        while self._remaining > 0:
            if pause_step is not None and self.steps >= pause_step:
                status = K.PAUSED
                break
            chunk = self._remaining
            if pause_step is not None:
                chunk = min(chunk, pause_step - self.steps)
            if pause_wall is not None:
                chunk = min(chunk, self._chunk_steps)
            step0 = self.steps
            t_chunk = wallclock.perf_counter()
            status = self._run_chunk(chunk)
            done = self.steps - step0
            self._remaining -= done
            if self._grow(status):
                pass
            elif status != K.OK:
                break
            status = K.OK
            if pause_wall is not None and done > 0:
                per_step = (wallclock.perf_counter() - t_chunk) / done
                self._chunk_steps = int(min(max(CHUNK_SECONDS / max(per_step, 1e-9), 16), 1 << 30))
                if self._remaining > 0 and wallclock.perf_counter() >= pause_wall:
                    status = K.PAUSED
                    break
        self.compute_seconds += wallclock.perf_counter() - t_start
        return status

    def _run_chunk(self, n_steps: int, kind=None, motion=None) -> int:
        """One compiled chunk of up to ``n_steps`` steps (run_chunk); swaps the contact
        buffers when the kernel ended in the second set. ``kind`` and ``motion`` replace the
        block kinds and the motion tables (the settle holds blocks and driven boundaries)."""
        b = self.model.blocks
        kind = b.kind if kind is None else kind
        piece_free = self.piece_free if kind is b.kind else (kind == FREE)[b.piece_block]
        m = self.model.motion if motion is None else motion
        status, swapped = K.run_chunk(
            n_steps, self.sim, self.isim, self.acc, self.cfg,
            self.pos, self.vel, self.vmid, self.frc, self.ref_pos, self.pos0, self.mass3,
            self.inv_m, kind, b.radius, self.size, b.piece_block, b.vertex_offsets,
            b.core_vertices, self.core_world, b.rounding, b.edge_joint, b.material,
            self.model.pair_joint, self.model.joint_law, self.model.params, self.pad,
            self.is_large, piece_free, self.boxes, self.pairs, self.scratch,
            *self.buf.arrays(), *self.new.arrays(),
            m.block, m.kind, m.offsets, m.table, m.cumulative, self.bak, self.acc_bak,
            self.diag, *self.loads.arrays(), self.bonds.arrays, self.chat,
        )  # fmt: skip
        if swapped:
            self.buf, self.new = self.new, self.buf
        return status

    def _grow(self, status: int) -> bool:
        """Grow the buffer a chunk reported full; False when ``status`` is no overflow."""
        if status == K.CONTACT_OVERFLOW:
            needed = int(self.isim[K.I_NEEDED])
            self.buf = self.buf.grown(needed, int(self.isim[K.I_NCONT]))
            self.new = self.new.grown(needed, 0)
        elif status == K.PAIR_OVERFLOW:
            self.pairs = np.zeros((int(1.5 * self.isim[K.I_NEEDED]) + 16, 2), np.int64)
        elif status == K.SCRATCH_OVERFLOW:
            self.scratch = np.zeros((int(self.isim[K.I_NEEDED]) + 16, 4), np.int64)
        else:
            return False
        return True

    # ------------------------------------------------------------------ checkpoints
    def checkpoint_state(self) -> dict:
        """Everything the following steps depend on, as arrays and scalars (copies).

        Restoring it with :meth:`restore_state` into a solver built from the same model gives
        bit-for-bit the run that was not interrupted. Only the valid rows of the contact list
        and the pair list are included; the second contact buffer, the broad-phase scratch and
        the force array are rewritten before they are read in every step and are not state.
        """
        b = self.model.blocks
        nc = int(self.isim[K.I_NCONT])
        npairs = int(self.isim[K.I_NPAIRS])
        return {
            "state_version": STATE_VERSION,
            "method": self.method,
            "n_blocks": b.n_blocks,
            "n_pieces": b.n_pieces,
            "n_vertices": int(b.vertex_offsets[-1]),
            "dt": float(self.dt),
            "kinetic0": float(self.kinetic0),
            "compute_seconds": float(self.compute_seconds),
            "interval_target": float(self._target),
            "interval_remaining": int(self._remaining),
            **{name: getattr(self, name).copy() for name in _FIXED_ARRAYS},
            "pairs": self.pairs[:npairs].copy(),
            "cint": self.buf.cint[:nc].copy(),
            "cgeo": self.buf.cgeo[:nc].copy(),
            "chist": self.buf.chist[:nc].copy(),
            "cflag": self.buf.cflag[:nc].copy(),
            "start_info": json.dumps(self.start_info),
            **self.bonds.checkpoint_state(self.steps),
        }

    def restore_state(self, state: Mapping) -> None:
        """Put back a :meth:`checkpoint_state` taken from a solver of the same model.

        Raises
        ------
        SolverError
            If the state is of another solver, layout version or model size, or an array has
            the wrong shape.
        """
        b = self.model.blocks
        sizes = {
            "n_blocks": b.n_blocks,
            "n_pieces": b.n_pieces,
            "n_vertices": int(b.vertex_offsets[-1]),
        }
        reader = StateReader(state, self.method, STATE_VERSION, sizes)
        scalar, array = reader.scalar, reader.array
        fixed = reader.like(self, _FIXED_ARRAYS)
        nc = int(fixed["isim"][K.I_NCONT])
        npairs = int(fixed["isim"][K.I_NPAIRS])
        pairs = array("pairs", (npairs, 2), np.int64)
        rows = {
            "cint": array("cint", (nc, N_CINT), np.int64),
            "cgeo": array("cgeo", (nc, N_CGEO), np.float64),
            "chist": array("chist", (nc, N_CHIST), np.float64),
            "cflag": array("cflag", (nc, N_CFLAG), np.int8),
        }
        for name, a in fixed.items():
            getattr(self, name)[...] = a
        if npairs > len(self.pairs):
            self.pairs = np.zeros((int(1.5 * npairs) + 16, 2), np.int64)
        self.pairs[:npairs] = pairs
        if nc > self.buf.capacity:
            self.buf = self.buf.grown(nc, 0)
            self.new = self.new.grown(nc, 0)
        for name, a in rows.items():
            getattr(self.buf, name)[:nc] = a
        self.dt = scalar("dt")
        self.kinetic0 = scalar("kinetic0")
        self.compute_seconds = scalar("compute_seconds")
        self._target = scalar("interval_target")
        self._remaining = int(scalar("interval_remaining"))
        self.start_info = json.loads(str(scalar("start_info")))
        self.bonds.restore_state(state)

    # ------------------------------------------------------------------ reporting
    def failure_message(self, status: int) -> str:
        """What happened, naming the block or the contact's two blocks; the solver holds the
        last good state (the start of the failing step)."""
        b = self.model.blocks
        ia, ib = int(self.isim[K.I_BAD]), int(self.isim[K.I_BAD2])
        name_a = b.names[ia] if 0 <= ia < b.n_blocks else "?"
        name_b = b.names[ib] if 0 <= ib < b.n_blocks else "?"
        t = self.time
        when = f"at t = {t:.6g} s (step {self.steps})"
        dt_info = (
            f"dt = {float(self.sim[K.S_DT]):.3g} s, dt/dt_crit = "
            f"{float(self.sim[K.S_DT]) / self.dt_crit:.3g}"
            if math.isfinite(self.dt_crit)
            else f"dt = {float(self.sim[K.S_DT]):.3g} s"
        )
        value = float(self.diag[K.D_VALUE])
        limit = float(self.diag[K.D_LIMIT])
        if status == K.NO_LAW:
            ma = self.model.material_names[b.material[ia]]
            mb = self.model.material_names[b.material[ib]]
            return (
                f"{when} blocks '{name_a}' (material '{ma}') and '{name_b}' (material "
                f"'{mb}') came into contact but no joint law applies: add a [[joint]] with "
                f"between = ['{ma}', '{mb}'] or a default joint"
            )
        if status == K.UNSTABLE_NAN:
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
        if status == K.UNSTABLE_OVERLAP:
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
        if status == K.UNSTABLE_ENERGY:
            what = (
                f"reached {value:.4g} J/m, more than {K.KE_FACTOR:g} x the energy available "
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
        a[K.A_ELASTIC] = K.contact_elastic_energy(
            int(self.isim[K.I_NCONT]),
            b.cint,
            b.cgeo,
            b.chist,
            b.cflag,
            self.model.joint_law,
            self.model.params,
            self.size,
            self.model.contact.tolerance,
            bool(self.cfg[K.C_FACES]),
        )
        e0 = float(a[K.A_ELASTIC0])
        terms = {
            "kinetic": float(a[K.A_KINETIC]),
            "potential": float(a[K.A_POTENTIAL]),
            "elastic": float(a[K.A_ELASTIC]),
            "friction_dissipated": float(a[K.A_FRICTION]),
            "damping_dissipated": float(a[K.A_DAMPING]),
            "contact_damping_dissipated": float(a[K.A_VISCOUS]),
            "boundary_work": float(a[K.A_BOUNDARY]),
            "initial_kinetic": self.kinetic0,
            "initial_elastic": e0,
            **self.bonds.energy_terms(self.steps),
        }
        # Bond terms: spring energy and dissipation are stored/lost energy (like the contacts'),
        # the hand-over energy is a source (contacts that take over a broken face start with it).
        bonds = (
            terms["bond_elastic"]
            + terms["bond_fracture_dissipated"]
            - terms["bond_handover_energy"]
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

    def _load_energy(self, terms: dict) -> float:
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

        bolts = self.model.bolts
        if bolts is None:
            return {}
        st = self.bolt_state
        # The last completed step's trial state is the current one (committed at the next step).
        current = np.where(st[:, BS_STEP] == self.steps - 1, st[:, BS_DP_TRIAL], st[:, BS_DP])
        return {
            name: {
                "axial_force": float(st[i, BS_N] * bolts.spacing[i]),
                "shear_force": float(st[i, BS_S] * bolts.spacing[i]),
                "plastic_elongation": float(current[i] - self.bolt_dp0[i]),
            }
            for i, name in enumerate(bolts.names)
        }

    def contacts(self) -> dict:
        """Current contacts as arrays (point, normal, force, gap, length, state)."""
        return contact_arrays(self.buf, int(self.isim[K.I_NCONT]))

    def ledger(self) -> dict:
        """Solver-specific part of the summary."""
        return {
            "dt": self.dt,
            "dt_crit": self.dt_crit,
            "dt_ratio": self.dt / self.dt_crit if math.isfinite(self.dt_crit) else 0.0,
            "dt_safety": self.model.scene.solver.dt_safety,
            "max_contacts": int(self.isim[K.I_MAXCONT]),
            "contact_updates": int(self.isim[K.I_UPDATES]),
            "pair_rebuilds": int(self.isim[K.I_NREBUILDS]),
            "max_overlap_to_size": float(self.acc[K.A_MAX_OVL_SIZE]),
            "max_overlap_to_length": float(self.acc[K.A_MAX_OVL_LEN]),
            "unbalanced_ratio": float(self.acc[K.A_RATIO]),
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
        tracked = ch[:, K.CH_TRACKED] != 0
        flights = ch[:, K.CH_FLIGHTS]
        air = ch[:, K.CH_FLIGHT_STEPS]
        mean = np.where(flights > 0, air / np.maximum(flights, 1), 0.0)
        short = tracked & (flights >= CHATTER_MIN_FLIGHTS) & (mean <= CHATTER_FLIGHT_STEPS)
        share = np.where(short, air / steps, 0.0)
        k = int(np.argmax(share)) if len(share) else 0
        closed0 = float(self.acc[K.A_CLOSED0])
        cap = float(self.acc[K.A_SLIDE_CAPACITY])
        fr = float(self.acc[K.A_SLIDE_FRICTION])
        sliding_ok = cap > 0.0 and float(self.acc[K.A_SLIDE_STEPS]) >= CHATTER_MIN_SLIDING
        return {
            "tracked_blocks": int(np.sum(tracked)),
            "flight_share": float(share[k]) if len(share) else 0.0,
            "flight_block": self.model.blocks.names[k] if len(share) and share[k] > 0 else None,
            "flights": int(flights[k]) if len(share) else 0,
            "mean_flight_steps": float(mean[k]) if len(share) else 0.0,
            "openings": int(self.acc[K.A_OPENINGS]),
            "opening_rate": float(self.acc[K.A_OPENINGS]) / (closed0 * steps)
            if closed0 > 0
            else 0.0,
            "sliding_friction_ratio": fr / cap if sliding_ok else None,
        }

    def bond_frame(self):
        """Bond lines for a VTK frame (None without bonds), see rbsm_dem.DemBonds.frame."""
        return self.bonds.frame(self.pos, self.steps) if self.bonds.n_points else None

    def bond_table(self):
        """Text of bonds.csv (None without bonds)."""
        return self.bonds.csv_text(self.steps) if self.bonds.n_points else None
