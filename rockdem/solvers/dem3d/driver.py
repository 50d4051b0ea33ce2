"""Explicit distinct-element solver for 3D rigid polyhedral blocks: the Python driver.

:class:`Dem3dSolver` owns the state arrays and the contact buffers and advances them in compiled
chunks (:func:`rockdem.solvers.dem3d.step.run_chunk3`) between output times, as the 2D
:class:`rockdem.solvers.dem.driver.DemSolver` does; Python runs once per chunk. A full contact
buffer is grown and the chunk resumed (the interrupted step had not touched the state).

Model (SPEC_3D): ``model.blocks`` a :class:`rockdem.geometry.blocks3d.Blocks3D`,
``velocity0`` (nb, 6) [v, ω] (ω world, rad/s), ``gravity`` (3,) or None, ``origin`` (3,),
motion tables with three components (translation of driven blocks); ``model.scene.solver`` as
2D (duration, dt, dt_safety, damping, mode, unbalanced_ratio).

Time step: Δt = dt_safety × Δt_crit (:func:`rockdem.solvers.dem3d.timestep.critical_time_step3`)
unless the scene gives ``dt`` ≤ Δt_crit; each output interval is divided into equal steps.

Checkpoints: :meth:`checkpoint_state` returns every array the next steps depend on;
:meth:`restore_state` puts it into a solver built from the same model and the continued run is
bit-for-bit the uninterrupted one.

Start: :meth:`prepare_start` settles blocks at rest to equilibrium (``[solver] start``,
:mod:`rockdem.solvers.dem3d.start`), as 2D.

Not in this first version (2D has them): water, bolts, bonds, staged analyses, the chatter
statistics, face contacts sharing a spring bed, the overlap / contact-length indicator.
"""

from __future__ import annotations

import json
import math
import time as wallclock
from collections.abc import Mapping

import numpy as np

from rockdem.contact.broadphase3d import find_pairs3d, piece_boxes3d, piece_grid3d
from rockdem.contact.buffers3d import (
    ContactBuffer3D,
    PairBuffer3D,
    grid_scratch3d,
    pack_pieces3d,
    patch_scratch,
    world_arrays,
)
from rockdem.contact.narrowphase3d import AXIS_TOL_FRACTION, carry_pair_state, detect_contacts_3d
from rockdem.contact.sat3d import world_geometry3d
from rockdem.core import codes
from rockdem.core.errors import SceneError
from rockdem.core.layout import CI_BLOCK_A, CI_BLOCK_B, CI_JOINT, N_CFLAG, N_CINT
from rockdem.core.layout3d import CG3_GAP, N_CGEO3, N_CHIST3
from rockdem.model.model import Model
from rockdem.solvers.base import Solver
from rockdem.solvers.dem3d import report
from rockdem.solvers.dem3d import state as S
from rockdem.solvers.dem3d.rigid import world_inverse_inertia
from rockdem.solvers.dem3d.step import run_chunk3
from rockdem.solvers.dem3d.timestep import critical_time_step3
from rockdem.solvers.state_reader import StateReader

CHUNK_SECONDS = 0.2
STATE_VERSION = 1
_FIXED_ARRAYS = (
    "pos", "vel", "mom", "vmid", "ref_pos", "pos0", "sim", "isim", "acc", "cfg", "stats",
)  # fmt: skip
#: Rows of the pair buffer in a checkpoint (pairs, codes, per-pair state).
_PAIRS = ("pairs", "codes", "pf", "pi")
#: Detection tolerance (× the median block radius) when the model gives none (rounding 0).
DEFAULT_TOLERANCE = 1e-3


def contact_buffer3(capacity: int) -> ContactBuffer3D:
    """An empty set of 3D contact arrays (:mod:`rockdem.core.layout3d` widths)."""
    return ContactBuffer3D.empty(capacity)


def _rows(buf: ContactBuffer3D) -> tuple:
    """(cint, cgeo, chist, cflag) of a contact buffer, the kernels' contact tuple."""
    return buf.cint, buf.cgeo, buf.chist, buf.cflag


def _where(model: Model, table: str) -> str:
    return f"{model.scene.source + ': ' if model.scene.source else ''}{table}"


def time_step(model: Model) -> tuple[float, float]:
    """(Δt_crit, Δt) of a run (s): the Gerschgorin bound at the largest kn, ks of the joints
    (:func:`critical_time_step3`), and ``[solver] dt`` or ``dt_safety`` × Δt_crit.

    Raises
    ------
    SceneError
        ``dt`` above Δt_crit.
    """
    solver = model.scene.solver
    kn = float(np.max(model.params[:, 0])) if len(model.params) else 0.0
    ks = float(np.max(model.params[:, 1])) if len(model.params) else 0.0
    dt_crit = critical_time_step3(model.blocks, kn, ks)
    if solver.dt is not None:
        if solver.dt > dt_crit:
            raise SceneError(
                f"key 'dt' = {solver.dt:.4g} s is above the critical time step "
                f"{dt_crit:.4g} s (kn = {kn:.3g}, ks = {ks:.3g} Pa/m); use a smaller "
                "dt or omit it",
                _where(model, "[solver]"),
            )
        return dt_crit, solver.dt
    if math.isfinite(dt_crit):
        return dt_crit, solver.dt_safety * dt_crit
    return dt_crit, solver.duration / 100.0  # nothing can vibrate: free flight only


class Dem3dSolver(Solver):
    """State and driver of one explicit 3D DEM run.

    Raises
    ------
    SceneError
        An explicit dt above the critical step,
        blocks overlapping at the start, blocks touching without a joint law.
    """

    method = "dem"

    def __init__(self, model: Model):
        self.model = model
        b = model.blocks
        solver = model.scene.solver
        nb = b.n_blocks
        self.dt_crit, self.dt = time_step(model)
        free = b.kind == codes.FREE
        # --- block state -----------------------------------------------------------------
        self.pos = np.zeros((nb, 7))
        self.pos[:, :3] = b.centroid
        self.pos[:, 3:] = b.orientation
        self.pos0 = b.centroid.copy()
        self.vel = np.asarray(model.velocity0, float).copy()
        # Fixed blocks never move; driven blocks translate by their tables and do not rotate.
        self.vel[b.kind == codes.FIXED] = 0.0
        self.vel[~free, 3:] = 0.0
        self.velocity0 = self.vel.copy()
        self.vmid = self.vel.copy()
        self.mom = np.zeros((nb, 3))
        for k in np.nonzero(free)[0]:
            q = self.pos[k, 3:]
            w = self.vel[k, 3:]
            # L = I_w ω: solve I_w⁻¹ L = ω through the body frame (I_w = R I Rᵀ).
            inv = np.column_stack([world_inverse_inertia(*q, *b.inertia[k], *e) for e in np.eye(3)])
            self.mom[k] = np.linalg.solve(inv, w)
        self.mom0 = self.mom.copy()
        self.frc = np.zeros((nb, 6))
        self.ref_pos = self.pos.copy()
        self.inv_m = np.where(free, 1.0 / b.mass, 0.0)
        self.size = np.cbrt(b.volume)
        self.kinetic0 = 0.5 * float(
            np.sum(b.mass[free] * np.sum(self.vel[free, :3] ** 2, axis=1))
            + np.sum(self.mom[free] * self.vel[free, 3:])
        )
        # --- contacts --------------------------------------------------------------------
        self.tolerance = model.contact.tolerance or DEFAULT_TOLERANCE * float(np.median(b.radius))
        c = model.contact
        self.margin = c.margin
        self.geo = pack_pieces3d(b)
        self.world = world_arrays(self.geo)
        world_geometry3d(self.pos, self.geo, self.world)
        self.tables = (
            np.ascontiguousarray(b.material, np.int64),
            np.ascontiguousarray(model.pair_joint, np.int64),
        )
        self.ccfg = np.array([self.tolerance, AXIS_TOL_FRACTION * self.tolerance])
        self.pad = np.full(b.n_pieces, self.tolerance + 0.5 * self.margin) + b.rounding
        self.is_large, self.cell = piece_grid3d(self.world[0], self.geo[1], self.pad)
        self.piece_free = (b.kind == codes.FREE)[b.piece_block]
        self.boxes = np.zeros((b.n_pieces, 6))
        self.grid = grid_scratch3d(8 * b.n_pieces + 16)
        self.pairs = PairBuffer3D.empty(8 * b.n_pieces + 16)
        self.pairs_alt = PairBuffer3D.empty(8 * b.n_pieces + 16)
        self.scratch = patch_scratch(self.geo)
        self.stats = np.zeros(4, np.int64)
        cap = 8 * int(b.vertex_offsets[-1]) + 16
        self.buf = contact_buffer3(cap)
        self.new = contact_buffer3(cap)
        # --- scalars ---------------------------------------------------------------------
        self.sim = np.zeros(S.N_SIM)
        self.sim[S.S_DT] = self.dt
        self.sim[S.S_DT_PREV] = 0.0  # the first kick is a half kick (velocity Verlet start)
        self.isim = np.zeros(S.N_ISIM, np.int64)
        self.isim[S.I_REBUILD] = 1
        self.acc = np.zeros(S.N_ACC)
        self.cfg = np.zeros(S.N_CFG)
        if model.gravity is not None:
            self.cfg[S.C_GX : S.C_GZ + 1] = model.gravity
            self.cfg[S.C_HAS_GRAVITY] = 1.0
        self.cfg[S.C_DAMPING] = solver.local_damping
        self.cfg[S.C_TOL] = self.tolerance
        self.cfg[S.C_MARGIN] = self.margin
        self.cfg[S.C_RATIO] = solver.unbalanced_ratio
        self.cfg[S.C_QUASI_STATIC] = 1.0 if solver.mode == "quasi-static" else 0.0
        self.cfg[S.C_OVL_LIMIT] = 0.5
        self.cfg[S.C_NORMAL_DAMPING] = model.scene.contact.normal_damping
        self.cfg[S.C_KINETIC0] = self.kinetic0
        self.cfg[S.C_KE_FACTOR] = S.KE_FACTOR
        self._m_size2 = float(np.sum(b.mass[free] * self.size[free] ** 2))
        self.bak = np.zeros((3, nb, 7))
        self.mom_bak = np.zeros((nb, 3))
        self.acc_bak = np.zeros(S.N_ACC)
        self.diag = np.zeros(S.N_DIAG)
        self._target = math.nan
        self._remaining = 0
        self._chunk_steps = 64
        self.compute_seconds = 0.0
        self.start_info: dict = {"start": "as-placed", "requested": "as-placed"}
        self._pack()
        self._check_initial_contacts()

    def _pack(self) -> None:
        """The kernels' tuples of the fixed-shape arrays (written in place only)."""
        m = self.model
        b = m.blocks
        self._state = S.pack_state(
            self.sim, self.isim, self.acc, self.pos, self.vel, self.mom, self.vmid, self.frc,
            self.ref_pos, self.pos0,
        )  # fmt: skip
        self._blocks = S.pack_blocks(
            b.mass, b.inertia, self.inv_m, b.kind.astype(np.int64), b.radius, self.size,
            b.material,
        )  # fmt: skip
        self._laws = S.pack_laws(m.pair_joint, m.joint_law, m.params)
        mo = m.motion
        self._motion = S.pack_motion(mo.block, mo.kind, mo.offsets, mo.table, mo.cumulative)
        self._undo = S.pack_undo(self.bak, self.mom_bak, self.acc_bak, self.diag)

    def _detect(self) -> tuple:
        """The ``detect`` tuple of :func:`run_chunk3` (the current pair buffer)."""
        return (
            self.pairs.pairs, self.geo, self.world, self.tables, self.ccfg, self.pairs.state,
            self.scratch, self.stats,
        )  # fmt: skip

    def _rebuild_pairs(self) -> None:
        """New candidate pairs at the current positions (world geometry up to date), with the
        per-pair state of the pairs that persist (:func:`carry_pair_state`); the Verlet
        reference is reset. Runs in Python when a step asks for it (rarely)."""
        b = self.model.blocks
        piece_boxes3d(self.world[0], self.geo[1], self.pad, self.boxes)
        new = self.pairs_alt
        while True:
            n = find_pairs3d(
                self.boxes, b.piece_block, self.piece_free, self.is_large, self.cell, new.pairs,
                new.codes, self.grid,
            )  # fmt: skip
            if n < 0:
                self.grid = grid_scratch3d(int(1.5 * -n) + 16)
            elif n > new.capacity:
                new = PairBuffer3D.empty(int(1.5 * n) + 16)
            else:
                break
        n_old = int(self.isim[S.I_NPAIRS])
        carry_pair_state(n_old, self.pairs.codes, self.pairs.state, n, new.codes, new.state)
        # Two pair buffers alternate (the old state is read while the new one is written).
        self.pairs_alt, self.pairs = self.pairs, new
        self.isim[S.I_NPAIRS] = n
        self.ref_pos[:] = self.pos
        self.isim[S.I_REBUILD] = 0
        self.isim[S.I_NREBUILDS] += 1

    def _detect_now(self) -> int:
        """Detection at the current state into ``self.new`` (checks at the start)."""
        if self.isim[S.I_REBUILD]:
            self._rebuild_pairs()
        while True:
            nc = detect_contacts_3d(
                self.pairs.pairs, int(self.isim[S.I_NPAIRS]), self.pos, self.geo, self.world,
                self.tables, self.ccfg, self.pairs.state, (self.new.cint, self.new.cgeo),
                self.scratch, self.stats,
            )  # fmt: skip
            if nc <= self.new.capacity:
                return nc
            self.new = self.new.grown(nc, 0)
            self.buf = self.buf.grown(nc, 0)

    def _check_initial_contacts(self) -> None:
        """Refuse touching blocks without a joint law and overlaps beyond
        ``[contact] max_initial_overlap`` × the smaller block size (as 2D)."""
        m = self.model
        b = m.blocks
        nc = self._detect_now()
        cint, cgeo = self.new.cint[:nc], self.new.cgeo[:nc]
        for k in range(nc):
            ia, ib = cint[k, CI_BLOCK_A], cint[k, CI_BLOCK_B]
            if cint[k, CI_JOINT] < 0:
                ma = m.material_names[b.material[ia]]
                mb = m.material_names[b.material[ib]]
                raise SceneError(
                    f"blocks '{b.names[ia]}' (material '{ma}') and '{b.names[ib]}' (material "
                    f"'{mb}') touch but no joint law applies: add a [[joint]] with between = "
                    f"['{ma}', '{mb}'] or a default [[joint]] without 'between'",
                    _where(m, "[[joint]]"),
                )
        overlap = -cgeo[:, CG3_GAP]
        size = np.minimum(self.size[cint[:, CI_BLOCK_A]], self.size[cint[:, CI_BLOCK_B]])
        limit = m.contact.max_initial_overlap * size
        bad = np.nonzero(overlap > limit)[0]
        if len(bad):
            k = bad[np.argmax(overlap[bad] / limit[bad])]
            ia, ib = cint[k, CI_BLOCK_A], cint[k, CI_BLOCK_B]
            raise SceneError(
                f"blocks '{b.names[ia]}' and '{b.names[ib]}' overlap by {overlap[k]:.3g} m at "
                f"the start, more than max_initial_overlap = {m.contact.max_initial_overlap:g}"
                " of the smaller block's size; move them apart",
                _where(m, f"[[block]] '{b.names[ia]}'"),
            )

    def prepare_start(self) -> dict:
        """``[solver] start``: settle the blocks at rest in contact to the equilibrium of the
        placed configuration (:mod:`rockdem.solvers.dem3d.start`); returns the report."""
        from rockdem.solvers.dem3d.start import prepare_start

        t0 = wallclock.perf_counter()
        self.start_info = prepare_start(self)
        self.compute_seconds += wallclock.perf_counter() - t0
        return self.start_info

    # ------------------------------------------------------------------ stepping
    @property
    def time(self) -> float:
        return float(self.sim[S.S_TIME])

    @property
    def steps(self) -> int:
        return int(self.isim[S.I_STEP])

    def advance(self, t_target, max_dt=None, *, pause_step=None, pause_wall=None) -> int:
        """Advance to ``t_target`` (s) in equal steps no longer than Δt; return the status
        (the 2D protocol: ``pause_step``, ``pause_wall`` return PAUSED at a chunk boundary; a
        later call with the same target continues with the same Δt)."""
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

    def _grow(self, status: int) -> bool:
        """Rebuild the pair list or grow the contact buffers when a chunk asked for it; False
        when ``status`` is neither."""
        if status == S.REBUILD_PAIRS:
            self._rebuild_pairs()
        elif status == codes.CONTACT_OVERFLOW:
            needed = int(self.isim[S.I_NEEDED])
            self.buf = self.buf.grown(needed, int(self.isim[S.I_NCONT]))
            self.new = self.new.grown(needed, 0)
        else:
            return False
        return True

    def _run_chunk(self, n_steps: int, blocks: tuple | None = None, motion=None) -> int:
        """One compiled chunk; ``blocks`` and ``motion`` replace the model's block tuple and
        motion tables (the settle holds blocks by giving them the FIXED kind and drives
        none)."""
        status, swapped = run_chunk3(
            n_steps, self.cfg, self._state, self._blocks if blocks is None else blocks,
            self._laws, _rows(self.buf),
            _rows(self.new), self._detect(), self._undo,
            self._motion if motion is None else motion,
        )  # fmt: skip
        if swapped:
            self.buf, self.new = self.new, self.buf
        return status

    # ------------------------------------------------------------------ checkpoints
    def _sizes(self) -> dict:
        b = self.model.blocks
        return {
            "n_blocks": b.n_blocks,
            "n_pieces": b.n_pieces,
            "n_vertices": int(b.vertex_offsets[-1]),
        }

    def checkpoint_state(self) -> dict:
        """Everything the following steps depend on (copies; the valid contact rows only)."""
        nc = int(self.isim[S.I_NCONT])
        npairs = int(self.isim[S.I_NPAIRS])
        return {
            "state_version": STATE_VERSION,
            "method": self.method,
            "dim": 3,
            **self._sizes(),
            "dt": float(self.dt),
            "kinetic0": float(self.kinetic0),
            "compute_seconds": float(self.compute_seconds),
            "interval_target": float(self._target),
            "interval_remaining": int(self._remaining),
            "start_info": json.dumps(self.start_info),
            **{name: getattr(self, name).copy() for name in _FIXED_ARRAYS},
            **{name: getattr(self.buf, name)[:nc].copy() for name in self._ROWS},
            **{f"pair_{name}": getattr(self.pairs, name)[:npairs].copy() for name in _PAIRS},
        }

    _ROWS = ("cint", "cgeo", "chist", "cflag")

    def restore_state(self, state: Mapping) -> None:
        """Put back a :meth:`checkpoint_state` of a solver of the same model.

        Raises
        ------
        SolverError
            Another solver's state, layout version or model size, or a wrong array shape.
        """
        reader = StateReader(state, self.method, STATE_VERSION, {"dim": 3, **self._sizes()})
        fixed = reader.like(self, _FIXED_ARRAYS)
        nc = int(fixed["isim"][S.I_NCONT])
        widths = {"cint": N_CINT, "cgeo": N_CGEO3, "chist": N_CHIST3, "cflag": N_CFLAG}
        rows = {
            name: reader.array(name, (nc, widths[name]), getattr(self.buf, name).dtype)
            for name in self._ROWS
        }
        npairs = int(fixed["isim"][S.I_NPAIRS])
        pair_rows = {
            name: reader.array(
                f"pair_{name}", (npairs, *getattr(self.pairs, name).shape[1:]),
                getattr(self.pairs, name).dtype,
            )
            for name in _PAIRS
        }  # fmt: skip
        for name, a in fixed.items():
            getattr(self, name)[...] = a
        if npairs > self.pairs.capacity:
            self.pairs = PairBuffer3D.empty(int(1.5 * npairs) + 16)
            self.pairs_alt = PairBuffer3D.empty(int(1.5 * npairs) + 16)
        for name, a in pair_rows.items():
            getattr(self.pairs, name)[:npairs] = a
        if nc > self.buf.capacity:
            self.buf = self.buf.grown(nc, 0)
            self.new = self.new.grown(nc, 0)
        for name, a in rows.items():
            getattr(self.buf, name)[:nc] = a
        world_geometry3d(self.pos, self.geo, self.world)
        self.dt = reader.scalar("dt")
        self.kinetic0 = reader.scalar("kinetic0")
        self.compute_seconds = reader.scalar("compute_seconds")
        self._target = reader.scalar("interval_target")
        self._remaining = int(reader.scalar("interval_remaining"))
        self.start_info = json.loads(str(reader.scalar("start_info")))

    # ------------------------------------------------------------------ reporting
    failure_message = report.failure_message
    energy = report.energy
    ledger = report.ledger
    state_columns = report.state_columns
    contacts = report.contacts

    def unbalanced_ratio(self) -> float:
        """Largest unbalanced force / mean contact force of the last step."""
        return float(self.acc[S.A_RATIO])

    def start_positions(self) -> np.ndarray:
        """[x, y, z, qw, qx, qy, qz] (nb, 7) at the start of the run."""
        b = self.model.blocks
        return np.column_stack([self.pos0, b.orientation])


__all__ = ["Dem3dSolver", "contact_buffer3"]
