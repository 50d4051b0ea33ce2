"""Shi's discontinuous deformation analysis (DDA, 2D) on the shared core: the Python driver.

:class:`DdaSolver` implements the solver interface of docs/architecture.md for
``[solver] method = "dda"``: the same scene, blocks, contact detection, contact keys and
history as DEM, with six unknowns per block (translation, rotation, constant strain) solved
implicitly each step with penalty contacts and open–close iteration. Python runs once per chunk
of steps (:func:`rockdem.solvers.dda.step.run_chunk`), never per step or contact — except with
``linear_solver = "splu"``, where each iteration's system goes to scipy's SuperLU.

Formulation: docs/design/DDA.md; modules: dda_blocks (block submatrices, exact-rotation
update), dda_contacts (contact springs, friction, open–close states), dda_linalg (skyline
Cholesky, block-Jacobi CG, COO), dda_step (the time loop), dda_setup (settings and arrays).
"""

from __future__ import annotations

import math
import time as wallclock
import warnings
from collections.abc import Mapping

import numpy as np

from rockdem.contact.broadphase import find_pairs, piece_boxes
from rockdem.contact.buffers import ContactBuffer
from rockdem.contact.narrowphase2d import detect_contacts_2d
from rockdem.core.errors import SceneError, SolverError
from rockdem.core.layout import (
    CG_GAP,
    CI_BLOCK_A,
    CI_BLOCK_B,
    CI_JOINT,
    N_CFLAG,
    N_CGEO,
    N_CHIST,
    N_CINT,
)
from rockdem.geometry.blocks import DRIVEN, FIXED, FREE
from rockdem.model.model import Model
from rockdem.solvers.dda import blocks as B
from rockdem.solvers.dda import contacts as C
from rockdem.solvers.dda import interactions as W
from rockdem.solvers.dda import setup as U
from rockdem.solvers.dda import state as S
from rockdem.solvers.dda import step as K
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


class DdaSolver:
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
        piece_radius = np.array(
            [
                np.max(np.hypot(*(b.core_vertices[s:e] - b.core_vertices[s:e].mean(0)).T))
                for s, e in zip(b.vertex_offsets[:-1], b.vertex_offsets[1:], strict=True)
            ]
        )
        side = 2.0 * (piece_radius + self.pad)
        self.is_large = side > 8.0 * np.median(side)
        cell = float(np.max(side[~self.is_large])) if np.any(~self.is_large) else 1.0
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
        self._init_interactions()
        self.kinetic0 = self._kinetic()
        self.cfg[S.C_KINETIC0] = self.kinetic0
        self.compute_seconds = 0.0
        self._step_s: float | None = None  # measured wall s per step (advance(), pauses)
        self._check_initial_contacts()

    # ------------------------------------------------------------------ allocation
    def _init_interactions(self) -> None:
        """Water and bolt arrays (rockdem.solvers.dda.interactions); empty when undeclared."""
        b = self.model.blocks
        n1 = max(self.nu, 1)
        water = self.model.water
        self.w_on = (b.kind[self.ublk] == FREE).astype(np.int8)
        self.wload = np.zeros((n1, 6))
        if water is not None:
            sf = np.asarray(water.surface, float)
            self.w_xs = np.ascontiguousarray(sf[:, 0])
            self.w_zs = np.ascontiguousarray(sf[:, 1])
            self.cfg[S.C_WATER] = 1.0
            self.cfg[S.C_GAMMA_W] = float(water.unit_weight)
        else:
            self.w_xs = np.zeros(1)
            self.w_zs = np.zeros(1)
        bolts = self.model.bolts
        nbolt = 0 if bolts is None else len(bolts.names)
        if nbolt:
            self.bolt_blocks = np.ascontiguousarray(bolts.blocks, dtype=np.int64)
            self.bolt_par = np.ascontiguousarray(bolts.par, dtype=np.float64)
        else:
            self.bolt_blocks = np.zeros((0, 2), np.int64)
            self.bolt_par = np.zeros((0, 15))
        self.bolt_state = np.zeros((nbolt, W.N_BOLT))
        if nbolt:
            self.bolt_state[:, W.BT_N] = self.bolt_par[:, 7]  # the pretension T0
        self.bolt_elastic0 = bolts.initial_elastic() if nbolt else 0.0
        # --- bonds: one spring row per Gauss point after the bolts' rows ----------------------
        bonds = self.model.bonds
        npt = 0 if bonds is None else bonds.n_points
        if npt:
            pa = bonds.point_arrays(b.centroid)
            self.bd = {k: np.ascontiguousarray(v) for k, v in pa.items()}
            keys = pa["a"] * b.n_blocks + pa["b"]
            self.pair_key, self.pt_pair = np.unique(keys, return_inverse=True)
            self.pt_pair = self.pt_pair.astype(np.int64)
        else:
            z2 = np.zeros((0, 2))
            zi = np.zeros(0, np.int64)
            self.bd = {
                "a": zi, "b": zi.copy(), "ra": z2, "rb": z2.copy(), "normal": z2.copy(),
                "w": np.zeros(0), "kn": np.zeros(0), "ks": np.zeros(0),
                "strength": np.zeros((0, 5)),
            }  # fmt: skip
            self.pair_key = np.zeros(0, np.int64)
            self.pt_pair = np.zeros(0, np.int64)
        self.pair_count = np.zeros(len(self.pair_key), np.int64)
        self.bond_state = np.zeros((npt, W.N_BOND))
        self.bond_state[:, W.BD_TBREAK] = np.nan
        self.bg = np.zeros((nbolt + npt, W.N_BG))
        self.bu = np.full((nbolt + npt, 2), -1, np.int64)
        self.sdrv = np.full((nbolt + npt, 2), -1, np.int64)
        if npt:
            for end, key in ((0, "a"), (1, "b")):
                blk = self.bd[key]
                self.sdrv[nbolt:, end] = np.where(b.kind[blk] == DRIVEN, blk, -1)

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
        b = self.model.blocks
        tol = self.model.contact.tolerance
        pad = b.rounding + tol + 0.5 * self.model.contact.margin
        piece_boxes(self.core_world, b.vertex_offsets, pad, self.boxes)
        while True:
            n_pairs = find_pairs(
                self.boxes, b.piece_block, self.piece_free, self.is_large, self.cfg[S.C_CELL],
                self.pairs, self.scratch,
            )  # fmt: skip
            if n_pairs < 0:
                self.scratch = np.zeros((-n_pairs + 16, 4), np.int64)
            elif n_pairs > len(self.pairs):
                self.pairs = np.zeros((int(1.5 * n_pairs) + 16, 2), np.int64)
            else:
                break
        while True:
            nc = detect_contacts_2d(
                self.pairs, n_pairs, self.core_world, b.vertex_offsets, b.piece_block,
                b.rounding, b.edge_joint, b.material, self.model.pair_joint, tol,
                self.new.cint, self.new.cgeo,
            )  # fmt: skip
            if nc <= self.new.capacity:
                break
            self._grow_contacts(nc)
        cint, cgeo = self.new.cint[:nc], self.new.cgeo[:nc]
        src = U.where_of(self.model)
        for k in range(nc):
            ia, ib = cint[k, CI_BLOCK_A], cint[k, CI_BLOCK_B]
            if cint[k, CI_JOINT] < 0:
                ma = self.model.material_names[b.material[ia]]
                mb = self.model.material_names[b.material[ib]]
                raise SceneError(
                    f"blocks '{b.names[ia]}' (material '{ma}') and '{b.names[ib]}' (material "
                    f"'{mb}') touch but no joint law applies: add a [[joint]] with between = "
                    f"['{ma}', '{mb}'] or a default [[joint]] without 'between'",
                    f"{src}[[joint]]",
                )
        overlap = -cgeo[:, CG_GAP]
        limit = self.model.contact.max_initial_overlap * np.minimum(
            self.size[cint[:, CI_BLOCK_A]], self.size[cint[:, CI_BLOCK_B]]
        )
        bad = np.nonzero(overlap > limit)[0]
        if len(bad):
            k = bad[np.argmax(overlap[bad] / limit[bad])]
            ia, ib = cint[k, CI_BLOCK_A], cint[k, CI_BLOCK_B]
            from rockdem.geometry.overlap import initial_overlap_message

            raise SceneError(
                initial_overlap_message(
                    b, ia, ib, overlap[k], self.model.contact.max_initial_overlap
                ),
                f"{src}[[block]] '{b.names[ia]}'",
            )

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
            "pairs": self.pairs[:npairs].copy(),
            "cint": self.buf.cint[:nc].copy(),
            "cgeo": self.buf.cgeo[:nc].copy(),
            "chist": self.buf.chist[:nc].copy(),
            "cflag": self.buf.cflag[:nc].copy(),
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
        pairs = array("pairs", (npairs, 2), np.int64)
        rows = {
            "cint": array("cint", (nc, N_CINT), np.int64),
            "cgeo": array("cgeo", (nc, N_CGEO), np.float64),
            "chist": array("chist", (nc, N_CHIST), np.float64),
            "cflag": array("cflag", (nc, N_CFLAG), np.int8),
        }
        n_pl = len(np.atleast_1d(state.get("pl_block", np.zeros(0, np.int64))))
        loads = {
            "pl_block": array("pl_block", (n_pl,), np.int64),
            "pl_body": array("pl_body", (n_pl, 2), np.float64),
            "pl_force": array("pl_force", (n_pl, 2), np.float64),
        }
        for name, a in fixed.items():
            getattr(self, name)[...] = a
        if npairs > len(self.pairs):
            self.pairs = np.zeros((int(1.5 * npairs) + 16, 2), np.int64)
        self.pairs[:npairs] = pairs
        if nc > self.buf.capacity:
            # Nothing of the fresh buffer is kept: the checkpoint's rows replace it (isim, now
            # the checkpoint's, counts more rows than the fresh buffer holds).
            self._grow_contacts(nc, keep=0)
        for name, a in rows.items():
            getattr(self.buf, name)[:nc] = a
        for name, a in loads.items():
            setattr(self, name, a.copy())
        self.dt = scalar("dt")
        self.kinetic0 = scalar("kinetic0")
        self.compute_seconds = scalar("compute_seconds")

    # ------------------------------------------------------------------ reporting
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
        scale = max(abs(v) for v in terms.values()) or 1.0
        terms["residual"] = residual
        terms["relative_residual"] = residual / scale
        return terms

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
        bolts = self.model.bolts
        if bolts is None:
            return {}
        st = self.bolt_state
        return {
            name: {
                "axial_force": float(st[i, W.BT_N] * bolts.spacing[i]),
                "shear_force": float(st[i, W.BT_S] * bolts.spacing[i]),
                "plastic_elongation": float(st[i, W.BT_DP]),
            }
            for i, name in enumerate(bolts.names)
        }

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
        n = int(self.isim[S.I_NCONT])
        g = self.buf.cgeo[:n]
        return {
            "point": g[:, 0:2].copy(),
            "normal": g[:, 2:4].copy(),
            "gap": g[:, 4].copy(),
            "length": g[:, 5].copy(),
            "force": g[:, 6:8].copy(),
            "state": self.buf.cflag[:n, 0].astype(np.int64),
            "block_a": self.buf.cint[:n, CI_BLOCK_A].copy(),
            "block_b": self.buf.cint[:n, CI_BLOCK_B].copy(),
            "normal_stress": self.buf.chist[:n, 0].copy(),
            "shear_stress": self.buf.chist[:n, 1].copy(),
            "shear_displacement": self.buf.chist[:n, 2].copy(),
        }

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
