"""Shi's discontinuous deformation analysis (DDA, 2D) on the shared core: the Python driver.

:class:`DdaSolver` implements the solver interface of docs/architecture.md for
``[solver] method = "dda"``: the same scene, blocks, contact detection, contact keys and
history as DEM, with six unknowns per block (translation, rotation, constant strain) solved
implicitly each step with penalty contacts and open–close iteration. Python runs once per chunk
of steps (:func:`rockdem.solvers.dda.step.run_chunk`), never per step or contact — except with
``linear_solver = "splu"``, where each iteration's system goes to scipy's SuperLU.

Formulation: docs/design/DDA.md; modules of rockdem.solvers.dda: blocks (block submatrices,
exact-rotation update), contacts (contact springs, friction, open–close states), linalg
(skyline Cholesky, block-Jacobi CG, COO), step (the time loop), setup (settings and arrays),
interactions (water, bolt and bond terms), report (messages, ledger, outputs; inherited).
Driver code shared with DEM: rockdem.solvers.common.
"""

from __future__ import annotations

import math
import time as wallclock
from collections.abc import Mapping

import numpy as np

from rockdem.contact.buffers import ContactBuffer
from rockdem.core.errors import SolverError
from rockdem.geometry.blocks import DRIVEN, FIXED
from rockdem.model.model import Model
from rockdem.solvers.base import Solver
from rockdem.solvers.common import (
    check_initial_contacts,
    contact_rows_state,
    detect_now,
    piece_grid,
    put_contact_rows,
    read_contact_rows,
)
from rockdem.solvers.dda import blocks as B
from rockdem.solvers.dda import contacts as C
from rockdem.solvers.dda import setup as U
from rockdem.solvers.dda import state as S
from rockdem.solvers.dda import step as K
from rockdem.solvers.dda.report import DdaReport
from rockdem.solvers.state_reader import StateReader

_PAUSED = S.PAUSED
#: Layout version of :meth:`DdaSolver.checkpoint_state` (bump when its arrays change meaning).
#: 3: ``isim`` gained the reversed-slip cut counter, ``acc`` the initial spring energy.
STATE_VERSION = 3
#: Solver arrays of fixed shape that are state (everything the next steps read before writing):
#: block state (positions, F, velocities, stresses, strains, displacements), the scalars (time,
#: Δt and its cut/regrowth state, penalty after raises, counters), accumulators (energy
#: ledger), settings changed during the run (the open–close tolerance scale follows penalty
#: raises), the Verlet reference and world vertices, the last step's solution (first guess of
#: the next) and the RCM order of the unknowns (it sets the rounding of the direct solve).
_FIXED_ARRAYS = (
    "bs",
    "sim",
    "isim",
    "acc",
    "cfg",
    "ref",
    "core_world",
    "dprev",
    "order_pos",
    "bolt_state",
    "bond_state",
)
#: Wall-clock length of one compiled chunk when advance() must watch a deadline (s).
_WALL_CHUNK_S = 0.2


class DdaSolver(DdaReport, Solver):
    """State and driver of one DDA run (see the module doc).

    Raises
    ------
    SceneError
        A deformable block's material without ``young``/``poisson``, blocks overlapping or
        touching without a joint law at the start.
    SolverError
        A joint law other than Coulomb.
    """

    method = "dda"
    ratio_slot = S.A_RATIO

    def __init__(self, model: Model):
        self.model = model
        b = model.blocks
        self.settings = U.resolve(model)
        for n in self.settings["notes"]:
            if n not in model.warnings:
                model.warnings.append(n)
        self.bs, self.bc, self.uidx, self.ublk = U.block_arrays(model, self.settings)
        nb, nu = b.n_blocks, len(self.ublk)
        self.nu = nu
        self.pos0 = b.centroid.copy()
        self.size = np.sqrt(b.area)
        self.dt = self.settings["dt_max"]
        # --- prescribed motions ------------------------------------------------------------
        mo = model.motion
        self.drv_x = B.motion_positions(mo.kind, mo.offsets, mo.table, mo.cumulative)
        for k, blk in enumerate(mo.block):
            _, _, vx, vy = B.motion_state(
                mo.kind[k], mo.table, mo.cumulative, self.drv_x, mo.offsets[k],
                mo.offsets[k + 1], 0.0,
            )  # fmt: skip
            self.bs[blk, B.BS_V : B.BS_V + 2] = vx, vy
        self.bs[b.kind == FIXED, B.BS_V : B.BS_V + 3] = 0.0
        self.bs[b.kind == DRIVEN, B.BS_V + 2] = 0.0
        self.fp_block, self.fp_body, self.fp_target = U.fixed_points(model, self.settings)
        self.pl_block = np.zeros(0, np.int64)
        self.pl_body = np.zeros((0, 2))
        self.pl_force = np.zeros((0, 2))
        # --- contact detection (same broad and narrow phase as DEM) --------------------------
        c = model.contact
        g2_reach = 2.0 * float(np.max(self.bc[self.ublk, B.BC_ULIM])) if nu else 0.0
        self.det_tol = max(c.tolerance, g2_reach)
        self.core_world = np.zeros_like(b.core_vertices)
        B.world_vertices_affine(
            self.bs, b.piece_block, b.vertex_offsets, b.core_vertices, self.core_world
        )
        self.pad = b.rounding + self.det_tol + 0.5 * c.margin
        self.is_large, cell = piece_grid(b, self.pad)
        self.piece_free = self.settings["unknown"][b.piece_block]
        self.boxes = np.zeros((b.n_pieces, 4))
        self.scratch = np.zeros((4 * b.n_pieces + 1, 4), np.int64)
        self.pairs = np.zeros((8 * b.n_pieces + 16, 2), np.int64)
        cap = 6 * b.n_pieces + 16
        self.n_coupled = U.coupled_rows(model, self.settings)
        self.buf = ContactBuffer.empty(cap)
        self.new = ContactBuffer.empty(cap)
        self._alloc_contact_work(cap)
        # --- block-level work arrays ---------------------------------------------------------
        n1 = max(nu, 1)
        self.kb = np.zeros((n1, 36))
        self.fb = np.zeros((n1, 6))
        self.mw = np.zeros((n1, 36))
        self.kd = np.zeros((n1, 36))
        self.rhs = np.zeros((n1, 6))
        self.dsol = np.zeros((n1, 6))
        self.dprev = np.zeros((n1, 6))
        self.dknown = np.zeros((nb, 6))
        self.order_pos = np.arange(n1, dtype=np.int64)
        self.first = np.zeros(6 * n1, np.int64)
        self.off = np.zeros(6 * n1 + 1, np.int64)
        self.prof = np.zeros(6 * n1 * 24)
        self.work = np.zeros(6 * n1)
        self.cg = [np.zeros((n1, 6)) for _ in range(4)]
        self.cg_low = np.zeros((n1, 36))
        self.bcsr_ptr = np.zeros(n1 + 1, np.int64)
        n_b = 8 * n1 if self.model.scene.solver.linear_solver == "cg" else 1
        self.bcsr_col = np.zeros(n_b, np.int64)
        self.bcsr_val = np.zeros((n_b, 36))
        self.ref = np.zeros((nb, 6))
        # --- scalars ---------------------------------------------------------------------------
        self.sim = np.zeros(S.N_SIM)
        self.sim[S.S_DT] = self.dt
        self.sim[S.S_DT_MAX] = self.dt
        self.sim[S.S_PENALTY] = model.scene.solver.penalty  # factor × E, per contact
        self.sim[S.S_DT_MIN_USED] = math.inf
        self.sim[S.S_RAISE_T] = -1.0
        self.isim = np.zeros(S.N_ISIM, np.int64)
        self.isim[S.I_REBUILD] = 1
        self.acc = np.zeros(S.N_ACC)
        self.cfg = U.config(model, self.settings, self.det_tol, cell)
        # Water, bolt and bond arrays (rockdem.solvers.dda.interactions); empty when undeclared.
        for name, a in U.interaction_arrays(model, self.ublk, nu, self.cfg).items():
            setattr(self, name, a)
        self.kinetic0 = self._kinetic()
        self.cfg[S.C_KINETIC0] = self.kinetic0
        self.compute_seconds = 0.0
        self._step_s: float | None = None  # measured wall s per step (advance(), pauses)
        self._check_initial_contacts()

    # ------------------------------------------------------------------ allocation
    def _alloc_contact_work(self, cap: int) -> None:
        self.cw = np.zeros((cap, C.N_CW))
        # Element rows: the contacts', then one per bolt joining two unknown blocks.
        rows = cap + self.n_coupled
        self.cs = np.zeros((rows, C.N_CS), np.int64)
        self.kx = np.zeros((rows, 36))
        self.xact = np.zeros(rows, np.int64)
        splu = self.model.scene.solver.linear_solver == "splu"
        n_coo = 36 * max(self.nu, 1) + 72 * rows if splu else 1
        self.coo_r = np.zeros(n_coo, np.int64)
        self.coo_c = np.zeros(n_coo, np.int64)
        self.coo_v = np.zeros(n_coo)

    def _kinetic(self) -> float:
        e = 0.0
        m36 = np.zeros(36)
        for b in self.ublk:
            s, sxx, syy, sxy = B.current_moments(self.bs, self.bc, b)
            B.mass_matrix(self.bc[b, B.BC_MASS], s, sxx, syy, sxy, m36)
            v = self.bs[b, B.BS_V : B.BS_V + 6]
            e += 0.5 * float(v @ m36.reshape(6, 6) @ v)
        return e

    # ------------------------------------------------------------------ loads (Python API)
    def add_point_load(self, block: str, point, force) -> None:
        """Apply a constant force ``force`` (N per m, world frame) at the material point that is
        at ``point`` (m, world) now. For tests and scripts; scenes have no point loads yet."""
        k = self.model.blocks.index(block)
        f = self.bs[k, B.BS_F11 : B.BS_F22 + 1].reshape(2, 2)
        body = np.linalg.solve(f, np.asarray(point, float) - self.bs[k, B.BS_X : B.BS_Y + 1])
        self.pl_block = np.append(self.pl_block, k).astype(np.int64)
        self.pl_body = np.vstack([self.pl_body, body])
        self.pl_force = np.vstack([self.pl_force, np.asarray(force, float)])

    # ------------------------------------------------------------------ initial checks
    def _check_initial_contacts(self) -> None:
        """Overlaps and missing laws at t = 0, with the DEM tolerance and messages."""
        c = self.model.contact
        # DEM's tolerance, not the steps' wider det_tol: both methods refuse the same starts.
        pad = self.model.blocks.rounding + c.tolerance + 0.5 * c.margin
        nc = detect_now(self, pad, self.cfg[S.C_CELL], self._grow_contacts)
        check_initial_contacts(self.model, self.size, self.new.cint[:nc], self.new.cgeo[:nc])

    def _grow_contacts(self, needed: int, keep: int | None = None) -> None:
        """Grow both contact buffers to hold ``needed`` rows, keeping the first ``keep`` rows
        of the current one (default: its valid rows, ``isim[I_NCONT]``)."""
        keep = int(self.isim[S.I_NCONT]) if keep is None else keep
        self.buf = self.buf.grown(needed, keep)
        self.new = self.new.grown(needed, 0)
        self._alloc_contact_work(self.buf.capacity)

    # ------------------------------------------------------------------ stepping
    @property
    def time(self) -> float:
        return float(self.sim[S.S_TIME])

    @property
    def steps(self) -> int:
        return int(self.isim[S.I_STEP])

    @property
    def pos(self) -> np.ndarray:
        """(n_blocks, 3) [x, y, θ] (θ: accumulated rotation r0 of the steps)."""
        return self.bs[:, B.BS_X : B.BS_TH + 1]

    @property
    def vmid(self) -> np.ndarray:
        """(n_blocks, 3) [vx, vy, ω] at the end of the last step (DDA has no half steps)."""
        return self.bs[:, B.BS_V : B.BS_V + 3]

    def advance(
        self,
        t_target: float,
        max_dt: float | None = None,
        *,
        pause_step: int | None = None,
        pause_wall: float | None = None,
    ) -> int:
        """Advance to ``t_target`` (s), hitting it exactly; return the status.

        ``max_dt`` lowers the largest step for this call; ``pause_step`` / ``pause_wall``
        return PAUSED at that step count / after that ``time.perf_counter()`` value (call again
        with the same target to continue).
        """
        if max_dt is not None:
            self.sim[S.S_DT_MAX] = min(self.dt, max_dt)
        t_start = wallclock.perf_counter()
        try:
            return self._advance(t_target, pause_step, pause_wall)
        finally:
            self.sim[S.S_DT_MAX] = self.dt
            self.compute_seconds += wallclock.perf_counter() - t_start

    def _advance(self, t_target, pause_step, pause_wall) -> int:
        b = self.model.blocks
        mo = self.model.motion
        bd = self.bd
        # Wall cost of one step, measured on the steps of this call (the first chunk is one
        # step): a guess would put the first checkpoint or progress update minutes late on a
        # large model, or include the kernels' compilation in the estimate for ever after.
        t_mark, step_mark = wallclock.perf_counter(), self.steps
        while True:
            limit = -1 if pause_step is None else pause_step
            if pause_wall is not None:
                n = 1 if self._step_s is None else int(_WALL_CHUNK_S / max(self._step_s, 1e-7))
                chunk = self.steps + max(1, n)
                limit = chunk if limit < 0 else min(limit, chunk)
            status, swapped = K.run_chunk(
                t_target, limit,
                K.pack_control(self.sim, self.isim, self.acc, self.cfg),
                K.pack_blocks(
                    self.bs, self.bc, self.pos0, self.uidx, self.ublk, self.size,
                    self.settings["young"], b.radius, self.ref,
                ),
                K.pack_geometry(
                    b.piece_block, b.vertex_offsets, b.core_vertices, self.core_world, b.rounding,
                    b.edge_joint, b.material, self.model.pair_joint, self.model.params,
                    self.model.joint_law,
                ),
                K.pack_broadphase(
                    self.pad, self.is_large, self.piece_free, self.boxes, self.pairs, self.scratch
                ),
                K.pack_contacts(*self.buf.arrays()),
                K.pack_contacts(*self.new.arrays()),
                K.pack_work(self.cw, self.cs),
                K.pack_system(
                    self.kb, self.fb, self.mw, self.kd, self.rhs, self.kx, self.xact, self.dsol,
                    self.dprev, self.dknown,
                ),
                K.pack_linear(
                    self.order_pos, self.first, self.off, self.prof, self.work,
                    *self.cg, self.cg_low, self.bcsr_ptr, self.bcsr_col, self.bcsr_val,
                    self.coo_r, self.coo_c, self.coo_v,
                ),
                K.pack_boundary(
                    mo.block, mo.kind, mo.offsets, mo.table, mo.cumulative, self.drv_x,
                    self.fp_block, self.fp_body, self.fp_target,
                    self.pl_block, self.pl_body, self.pl_force,
                ),
                K.pack_water(
                    self.w_on, b.outline_offsets, b.outline_vertices, self.w_xs, self.w_zs,
                    self.wload,
                ),
                K.pack_springs(
                    self.bolt_blocks, self.bolt_par, self.bolt_state, self.bg, self.bu, self.sdrv
                ),
                K.pack_bonds(
                    bd["a"], bd["b"], bd["ra"], bd["rb"], bd["normal"], bd["w"], bd["kn"],
                    bd["ks"], bd["strength"], self.bond_state, self.pair_key, self.pt_pair,
                    self.pair_count,
                ),
            )  # fmt: skip
            if swapped:
                self.buf, self.new = self.new, self.buf
            if self.steps > step_mark:
                now = wallclock.perf_counter()
                self._step_s = (now - t_mark) / (self.steps - step_mark)
                t_mark, step_mark = now, self.steps
            needed = int(self.isim[S.I_NEEDED])
            if status == S.NEED_SOLVE:
                self._splu_solve()
            elif status == S.CONTACT_OVERFLOW:
                self._grow_contacts(needed)
            elif status == S.PAIR_OVERFLOW:
                self.pairs = np.zeros((int(1.5 * needed) + 16, 2), np.int64)
            elif status == S.SCRATCH_OVERFLOW:
                self.scratch = np.zeros((needed + 16, 4), np.int64)
            elif status == S.PROFILE_OVERFLOW:
                size = int(1.3 * needed) + 64
                if 8.0 * size > U.MAX_PROFILE_BYTES:
                    raise SolverError(
                        f"the direct solver's skyline needs {8.0 * needed / 1e9:.2g} GB for "
                        f'{self.nu} blocks: use [solver] linear_solver = "cg" (or "splu")'
                    )
                self.prof = np.zeros(size)
            elif status == S.BCSR_OVERFLOW:
                self.bcsr_col = np.zeros(int(1.3 * needed) + 64, np.int64)
                self.bcsr_val = np.zeros((len(self.bcsr_col), 36))
            elif status == S.COO_OVERFLOW:
                self.coo_r = np.zeros(int(1.3 * needed) + 64, np.int64)
                self.coo_c = np.zeros_like(self.coo_r)
                self.coo_v = np.zeros(len(self.coo_r))
            elif status == _PAUSED:
                if pause_step is not None and self.steps >= pause_step:
                    return status
                if pause_wall is not None and wallclock.perf_counter() >= pause_wall:
                    return status
            else:
                return status

    def _splu_solve(self) -> None:
        """Solve the COO system of the current iteration with scipy's SuperLU into dsol."""
        import scipy.sparse as sp
        from scipy.sparse.linalg import splu

        n = int(self.isim[S.I_NCOO])
        size = 6 * self.nu
        if size == 0:
            return
        mat = sp.csc_matrix((self.coo_v[:n], (self.coo_r[:n], self.coo_c[:n])), shape=(size, size))
        try:
            x = splu(mat, permc_spec="MMD_AT_PLUS_A").solve(self.rhs[: self.nu].ravel())
        except RuntimeError:  # exactly singular
            x = np.full(size, np.nan)
        self.dsol[: self.nu] = x.reshape(self.nu, 6)

    # ------------------------------------------------------------------ checkpoints
    def checkpoint_state(self) -> dict:
        """Everything the following steps depend on, as arrays and scalars (copies).

        Taken at a step boundary (after :meth:`advance` returned), restoring it with
        :meth:`restore_state` into a solver built from the same model continues bit for bit
        like the run that was not interrupted. Contents: :data:`_FIXED_ARRAYS`, the valid rows
        of the pair list and of the contact list (geometry, history with the open–close state
        and bonded flag, see rockdem.core.layout), and the Python-API point loads. The
        per-step contact work arrays (``cw``, ``cs``), the system and solver workspaces and the
        second contact buffer are rewritten before they are read in every step: not state.
        """
        b = self.model.blocks
        nc = int(self.isim[S.I_NCONT])
        npairs = int(self.isim[S.I_NPAIRS])
        arrays = {name: getattr(self, name).copy() for name in _FIXED_ARRAYS}
        # The size a buffer overflow asked for is read only right after that overflow, and
        # depends on the buffer sizes this process happened to grow to: not state.
        arrays["isim"][S.I_NEEDED] = 0
        return {
            "state_version": STATE_VERSION,
            "method": self.method,
            "n_blocks": b.n_blocks,
            "n_pieces": b.n_pieces,
            "n_vertices": int(b.vertex_offsets[-1]),
            "n_unknowns": int(self.nu),
            "dt": float(self.dt),
            "kinetic0": float(self.kinetic0),
            "compute_seconds": float(self.compute_seconds),
            **arrays,
            **contact_rows_state(self.buf, self.pairs, nc, npairs),
            "pl_block": self.pl_block.copy(),
            "pl_body": self.pl_body.copy(),
            "pl_force": self.pl_force.copy(),
        }

    def restore_state(self, state: Mapping) -> None:
        """Put back a :meth:`checkpoint_state` taken from a solver of the same model.

        Raises
        ------
        SolverError
            If the state is of another solver, layout version or model size, or an array has
            the wrong shape or dtype.
        """
        b = self.model.blocks
        sizes = {
            "n_blocks": b.n_blocks,
            "n_pieces": b.n_pieces,
            "n_vertices": int(b.vertex_offsets[-1]),
            "n_unknowns": int(self.nu),
        }
        reader = StateReader(state, self.method, STATE_VERSION, sizes)
        scalar, array = reader.scalar, reader.array
        fixed = reader.like(self, _FIXED_ARRAYS)
        nc = int(fixed["isim"][S.I_NCONT])
        npairs = int(fixed["isim"][S.I_NPAIRS])
        if int(fixed["isim"][S.I_PHASE]) != S.PH_STEP:
            raise SolverError("checkpoint state was taken inside a step (not at a step boundary)")
        pairs, rows = read_contact_rows(array, nc, npairs)
        n_pl = len(np.atleast_1d(state.get("pl_block", np.zeros(0, np.int64))))
        loads = {
            "pl_block": array("pl_block", (n_pl,), np.int64),
            "pl_body": array("pl_body", (n_pl, 2), np.float64),
            "pl_force": array("pl_force", (n_pl, 2), np.float64),
        }
        for name, a in fixed.items():
            getattr(self, name)[...] = a
        # Nothing of the fresh buffer is kept when it grows: the checkpoint's rows replace it
        # (isim, now the checkpoint's, counts more rows than the fresh buffer holds).
        put_contact_rows(self, pairs, rows, lambda n: self._grow_contacts(n, keep=0))
        for name, a in loads.items():
            setattr(self, name, a.copy())
        self.dt = scalar("dt")
        self.kinetic0 = scalar("kinetic0")
        self.compute_seconds = scalar("compute_seconds")
