"""Explicit distinct-element solver (UDEC lineage) for 2D rigid blocks: the Python driver.

:class:`DemSolver` owns the state arrays and the contact buffers and advances them in compiled
chunks (:func:`rockdem.solvers.dem.step.run_chunk`) between output times. Python runs once per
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
from rockdem.core import codes
from rockdem.core.errors import SceneError
from rockdem.geometry.blocks import FREE
from rockdem.interactions import loads as L
from rockdem.model.model import Model, critical_time_step
from rockdem.solvers.base import Solver
from rockdem.solvers.common import (
    check_initial_contacts,
    contact_arrays,
    contact_rows_state,
    detect_now,
    piece_grid,
    put_contact_rows,
    read_contact_rows,
)
from rockdem.solvers.dem import report
from rockdem.solvers.dem import state as S
from rockdem.solvers.dem.integrate import world_vertices
from rockdem.solvers.dem.step import run_chunk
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
    ratio_slot = S.A_RATIO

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
        world_vertices(self.pos, b.piece_block, b.vertex_offsets, b.core_vertices, self.core_world)
        self.pad = b.rounding + c.tolerance + 0.5 * c.margin
        self.is_large, self.cell = piece_grid(b, self.pad)
        self.piece_free = (b.kind == FREE)[b.piece_block]
        self.boxes = np.zeros((b.n_pieces, 4))
        self.scratch = np.zeros((4 * b.n_pieces + 1, 4), np.int64)
        self.pairs = np.zeros((8 * b.n_pieces + 16, 2), np.int64)
        self.buf = ContactBuffer.empty(6 * b.n_pieces + 16)
        self.new = ContactBuffer.empty(6 * b.n_pieces + 16)
        # --- scalars -------------------------------------------------------------------
        self.sim = np.zeros(S.N_SIM)
        self.sim[S.S_DT] = self.dt
        self.sim[S.S_DT_PREV] = self.dt
        self.isim = np.zeros(S.N_ISIM, np.int64)
        self.isim[S.I_REBUILD] = 1
        self.acc = np.zeros(S.N_ACC)
        self.cfg = np.zeros(S.N_CFG)
        if model.gravity is not None:
            self.cfg[S.C_GX], self.cfg[S.C_GY] = model.gravity
            self.cfg[S.C_HAS_GRAVITY] = 1.0
        self.cfg[S.C_DAMPING] = solver.local_damping
        self.cfg[S.C_MARGIN] = c.margin
        self.cfg[S.C_TOL] = c.tolerance
        self.cfg[S.C_RATIO] = solver.unbalanced_ratio
        self.cfg[S.C_QUASI_STATIC] = 1.0 if solver.mode == "quasi-static" else 0.0
        self.cfg[S.C_OVL_LIMIT] = 0.5
        self.cfg[S.C_CELL] = self.cell
        self.cfg[S.C_NORMAL_DAMPING] = model.scene.contact.normal_damping
        # Face contacts share a spring bed (contact/face.py), except in scenes with bonds
        # (dynamic RBSM): their hand-over energy is booked per end contact.
        self.cfg[S.C_FACES] = 0.0 if model.bonds is not None else 1.0
        self.kinetic0 = 0.5 * float(np.sum(self.mass3[free] * self.vel[free] ** 2))
        self.cfg[S.C_KINETIC0] = self.kinetic0
        self.cfg[S.C_KE_FACTOR] = S.KE_FACTOR
        # Σ m size² of the free blocks, for the kinetic-energy floor ½ Σ m (1e-9 size / Δt)².
        self._m_size2 = float(np.sum(b.mass[free] * self.size[free] ** 2))
        # Scratch of run_chunk: the state at the start of the current step (undo on failure).
        self.bak = np.zeros((3, nb, 3))
        self.acc_bak = np.zeros(S.N_ACC)
        self.diag = np.zeros(S.N_DIAG)
        # Water and bolt loads (rockdem.interactions): dummies with their flags off when absent.
        self.loads = L.build_load_arrays(model, S.KE_FACTOR)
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
        # Chatter statistics per block (dem.state.N_CHAT) and the report of the start.
        self.chat = np.zeros((nb, S.N_CHAT), np.int64)
        self.start_info: dict = {"start": "as-placed", "requested": "as-placed"}
        self._pack()
        self._check_initial_contacts()

    def _pack(self) -> None:
        """The kernels' argument tuples of the fixed-shape arrays (rockdem.solvers.dem.state),
        built once: they hold references, and these arrays are only ever written in place."""
        m = self.model
        self._state = S.pack_state(
            self.sim, self.isim, self.acc, self.pos, self.vel, self.vmid, self.frc,
            self.ref_pos, self.pos0, self.core_world, self.chat,
        )  # fmt: skip
        self._blocks = self.pack_blocks(m.blocks.kind)
        self._laws = S.pack_laws(m.pair_joint, m.joint_law, m.params)
        mo = m.motion
        self._motion = S.pack_motion(mo.block, mo.kind, mo.offsets, mo.table, mo.cumulative)
        self._undo = S.pack_undo(self.bak, self.acc_bak, self.diag)
        self._loads = self.loads.arrays()

    def pack_blocks(self, kind: np.ndarray) -> tuple:
        """The blocks tuple of the kernels (:func:`rockdem.solvers.dem.state.pack_blocks`) with
        block kinds ``kind`` (n_blocks,) — the model's, or the settle's with held blocks."""
        b = self.model.blocks
        piece_free = self.piece_free if kind is b.kind else (kind == FREE)[b.piece_block]
        return S.pack_blocks(
            self.mass3, self.inv_m, kind, b.radius, self.size, b.piece_block, b.vertex_offsets,
            b.core_vertices, b.rounding, b.edge_joint, b.material, piece_free, self.is_large,
            self.pad,
        )  # fmt: skip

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
        return float(self.sim[S.S_TIME])

    @property
    def steps(self) -> int:
        return int(self.isim[S.I_STEP])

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
            Return :data:`~rockdem.core.codes.PAUSED` once ``steps`` reaches this
            count before ``t_target`` (chunks end exactly there).
        pause_wall : float, optional
            Return ``PAUSED`` at the first chunk boundary after this ``time.perf_counter()``
            value. A paused interval continues, with the same Δt, when ``advance`` is called
            again with the same ``t_target``; where it paused does not change any result.
        """
        if self._remaining == 0 or self._target != t_target:
            span = t_target - self.time
            if span <= 1e-12 * max(1.0, t_target):
                return codes.OK
            n = max(1, math.ceil(span / (max_dt or self.dt) * (1.0 - 1e-12)))
            self.sim[S.S_DT] = span / n
            self._target = t_target
            self._remaining = n
        dt = float(self.sim[S.S_DT])
        self.cfg[S.C_KE_FLOOR] = 0.5 * self._m_size2 * (S.KE_FLOOR_SPEED / dt) ** 2
        t_start = wallclock.perf_counter()
        status = codes.OK
        while self._remaining > 0:
            if pause_step is not None and self.steps >= pause_step:
                status = codes.PAUSED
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
            elif status != codes.OK:
                break
            status = codes.OK
            if pause_wall is not None and done > 0:
                per_step = (wallclock.perf_counter() - t_chunk) / done
                self._chunk_steps = int(min(max(CHUNK_SECONDS / max(per_step, 1e-9), 16), 1 << 30))
                if self._remaining > 0 and wallclock.perf_counter() >= pause_wall:
                    status = codes.PAUSED
                    break
        self.compute_seconds += wallclock.perf_counter() - t_start
        return status

    def _run_chunk(self, n_steps: int, blocks: tuple | None = None, motion=None) -> int:
        """One compiled chunk of up to ``n_steps`` steps (run_chunk); swaps the contact
        buffers when the kernel ended in the second set. ``blocks`` (:meth:`pack_blocks`) and
        ``motion`` (:func:`rockdem.solvers.dem.state.pack_motion`) replace the model's block
        kinds and motion tables (the settle holds blocks and driven boundaries). The growable
        buffers (contacts, pairs, grid scratch) are packed here: a grown one replaces the old."""
        status, swapped = run_chunk(
            n_steps, self.cfg, self._state, self._blocks if blocks is None else blocks,
            self._laws, self.buf.arrays(), self.new.arrays(),
            S.pack_grid(self.boxes, self.pairs, self.scratch), self._undo,
            self._motion if motion is None else motion, self._loads, self.bonds.arrays,
        )  # fmt: skip
        if swapped:
            self.buf, self.new = self.new, self.buf
        return status

    def _grow(self, status: int) -> bool:
        """Grow the buffer a chunk reported full; False when ``status`` is no overflow."""
        if status == codes.CONTACT_OVERFLOW:
            needed = int(self.isim[S.I_NEEDED])
            self.buf = self.buf.grown(needed, int(self.isim[S.I_NCONT]))
            self.new = self.new.grown(needed, 0)
        elif status == codes.PAIR_OVERFLOW:
            self.pairs = np.zeros((int(1.5 * self.isim[S.I_NEEDED]) + 16, 2), np.int64)
        elif status == codes.SCRATCH_OVERFLOW:
            self.scratch = np.zeros((int(self.isim[S.I_NEEDED]) + 16, 4), np.int64)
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
        nc = int(self.isim[S.I_NCONT])
        npairs = int(self.isim[S.I_NPAIRS])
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
            **contact_rows_state(self.buf, self.pairs, nc, npairs),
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
        nc = int(fixed["isim"][S.I_NCONT])
        npairs = int(fixed["isim"][S.I_NPAIRS])
        pairs, rows = read_contact_rows(array, nc, npairs)
        for name, a in fixed.items():
            getattr(self, name)[...] = a
        put_contact_rows(self, pairs, rows, self._grow_both)
        self.dt = scalar("dt")
        self.kinetic0 = scalar("kinetic0")
        self.compute_seconds = scalar("compute_seconds")
        self._target = scalar("interval_target")
        self._remaining = int(scalar("interval_remaining"))
        self.start_info = json.loads(str(scalar("start_info")))
        self.bonds.restore_state(state)

    # ------------------------------------------------------------------ reporting
    # Reporting (rockdem.solvers.dem.report): what the runner and the summary read from the
    # state, defined there and bound here as methods.
    failure_message = report.failure_message
    energy = report.energy
    _load_energy = report.load_energy
    state_columns = report.state_columns
    bolt_forces = report.bolt_forces

    def contacts(self) -> dict:
        """Current contacts as arrays (point, normal, force, gap, length, state)."""
        return contact_arrays(self.buf, int(self.isim[S.I_NCONT]))

    ledger = report.ledger
    chatter = report.chatter
    bond_frame = report.bond_frame
    bond_table = report.bond_table
