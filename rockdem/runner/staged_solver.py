"""The DEM solver of one stage of a staged analysis (:mod:`rockdem.runner.stages`): built from the
stage model, then given the previous stage's final state (positions, velocities, the contact list
with its history renumbered for the remaining blocks, the bolts' plastic state, the last Δt).
Units: SI (m, s, rad, J).
"""

from __future__ import annotations

import numpy as np

from rockdem.core import codes
from rockdem.core.layout import (
    CI_BLOCK_A,
    CI_BLOCK_B,
    CI_FEATURE,
    CI_PAIR,
    CI_VERTEX,
)
from rockdem.geometry.blocks import FREE
from rockdem.interactions.bolts import N_BP
from rockdem.runner.stage_model import StageLayout, _names
from rockdem.solvers.dem import state as S
from rockdem.solvers.dem.driver import DemSolver
from rockdem.solvers.dem.integrate import world_vertices


class StagedDemSolver(DemSolver):
    """The DEM solver of one stage: built from the stage model, then given the previous
    stage's final state (module docstring). ``prev`` None: the first stage, from the initial
    configuration, exactly as a single run.

    Adds the history columns ``ux``, ``uy`` (displacement from :attr:`displacement_origin`)
    and, to its checkpoint state, what the next stage needs (block and bolt names, bolt table,
    the origins, the analysis time at the stage's start).
    """

    def __init__(
        self,
        model,
        layout: StageLayout,
        prev: dict | None = None,
        prev_layout: StageLayout | None = None,
        reset_displacements: bool = False,
    ):
        super().__init__(model)
        self.displacement_origin = self.pos0.copy()
        self.analysis_t0 = 0.0
        self.layout = layout
        self._kinetic0_pending = False
        self.start_pos = None  # the first stage starts in the initial configuration
        if prev is not None:
            self._take(prev, prev_layout, reset_displacements)

    def _take(self, prev: dict, prev_layout: StageLayout, reset: bool) -> None:
        b = self.model.blocks
        lay = self.layout
        pnames = _names(prev, "stage_block_names")
        pidx = {n: k for k, n in enumerate(pnames)}
        rows = np.array([pidx[n] for n in b.names], np.int64)
        free = b.kind == FREE
        self.pos[:] = np.asarray(prev["pos"])[rows]
        self.vmid[:] = np.where(free[:, None], np.asarray(prev["vmid"])[rows], 0.0)
        self.ref_pos[:] = self.pos
        world_vertices(self.pos, b.piece_block, b.vertex_offsets, b.core_vertices, self.core_world)
        self.isim[S.I_REBUILD] = 1
        self.pos0[:] = self.pos[:, :2]  # potential energy of this stage from its start
        self.start_pos = self.pos.copy()  # the figure's "start" outlines
        self.displacement_origin = (
            self.pos[:, :2].copy() if reset else np.asarray(prev["stage_disp_origin"])[rows].copy()
        )
        self.analysis_t0 = float(prev["stage_t0"]) + float(np.asarray(prev["sim"])[S.S_TIME])
        self.sim[S.S_DT_PREV] = float(np.asarray(prev["sim"])[S.S_DT_PREV])
        self.cfg[S.C_BORN_FAILED0] = 1.0
        # The stage's ledger starts at its first step (see advance()).
        self._kinetic0_pending = True
        # Contacts: the previous list, renumbered for the remaining pieces and vertices.
        full = lay.full
        new_piece = np.full(full.n_pieces, -1, np.int64)
        new_piece[lay.piece_idx] = np.arange(len(lay.piece_idx))
        new_vertex = np.full(len(full.vertices), -1, np.int64)
        new_vertex[lay.vertex_idx] = np.arange(len(lay.vertex_idx))
        new_block = np.full(full.n_blocks, -1, np.int64)
        new_block[lay.block_idx] = np.arange(len(lay.block_idx))
        p_piece = new_piece[prev_layout.piece_idx]
        p_vertex = new_vertex[prev_layout.vertex_idx]
        p_block = new_block[prev_layout.block_idx]
        cint = np.asarray(prev["cint"]).copy()
        n_prev = len(prev_layout.piece_idx)
        lo = p_piece[cint[:, CI_PAIR] // n_prev]
        hi = p_piece[cint[:, CI_PAIR] % n_prev]
        ok = (lo >= 0) & (hi >= 0)
        cint = cint[ok]
        cint[:, CI_PAIR] = lo[ok] * b.n_pieces + hi[ok]
        cint[:, CI_VERTEX] = p_vertex[cint[:, CI_VERTEX]]
        cint[:, CI_FEATURE] = p_vertex[cint[:, CI_FEATURE]]
        cint[:, CI_BLOCK_A] = p_block[cint[:, CI_BLOCK_A]]
        cint[:, CI_BLOCK_B] = p_block[cint[:, CI_BLOCK_B]]
        nc = len(cint)
        if nc > self.buf.capacity:
            self.buf = self.buf.grown(nc, 0)
            self.new = self.new.grown(nc, 0)
        self.buf.cint[:nc] = cint
        self.buf.cgeo[:nc] = np.asarray(prev["cgeo"])[ok]
        self.buf.chist[:nc] = np.asarray(prev["chist"])[ok]
        self.buf.cflag[:nc] = np.asarray(prev["cflag"])[ok]
        self.isim[S.I_NCONT] = nc
        # Bolts carried over: commit the last step's trial plastic state (the next step of the
        # previous stage would have), restart the per-stage plastic work, no pending trial.
        self._take_bolts(prev, int(np.asarray(prev["isim"])[S.I_STEP]))

    def advance(self, t_target, max_dt=None, *, pause_step=None, pause_wall=None) -> int:
        """:meth:`DemSolver.advance`; a later stage's first step is taken alone (a pause, which
        changes no result) to start the stage's energy ledger.

        After step n0 (the stage's first) every ledger term is evaluated at t_n0: kinetic
        ½ m v(n0−½)·v(n0+½), elastic, water and bolt energies (their initial values are taken
        there), while the cumulative terms (friction, contact and local damping, boundary and
        bolt plastic work) hold the step's share, which belongs to the interval before t_n0
        (the previous stage's). So the stage's initial kinetic energy is the step's kinetic
        energy (a fresh run's ½ m v0² assumes v(−½) = v0, which a moving state does not
        satisfy), and the cumulative terms restart from zero: the stage's balance is exact at
        its start.
        """
        if self._kinetic0_pending and self.steps == 0:
            status = super().advance(t_target, max_dt, pause_step=1)
            if status not in (codes.OK, codes.PAUSED):
                return status
            self.kinetic0 = float(self.acc[S.A_KINETIC])
            self.cfg[S.C_KINETIC0] = self.kinetic0
            for a in (S.A_FRICTION, S.A_DAMPING, S.A_VISCOUS, S.A_BOUNDARY, S.A_MAX_WORK):
                self.acc[a] = 0.0
            if self.model.bolts is not None:
                from rockdem.interactions import loads as L
                from rockdem.interactions.bolts import BS_W_TRIAL

                self.bolt_state[:, BS_W_TRIAL] = 0.0
                self.lacc[L.P_BOLT_PLASTIC] = 0.0
            self._kinetic0_pending = False
            if status == codes.OK:
                return status
        return super().advance(t_target, max_dt, pause_step=pause_step, pause_wall=pause_wall)

    def _take_bolts(self, prev: dict, prev_steps: int) -> None:
        from rockdem.interactions.bolts import BS_DP, BS_DP_TRIAL, BS_STEP, BS_W, BS_W_TRIAL

        if self.model.bolts is None:
            return
        pst = np.asarray(prev["bolt_state"])
        pnames = _names(prev, "stage_bolt_names")
        for i, name in enumerate(self.model.bolts.names):
            if name not in pnames:
                continue
            row = pst[pnames.index(name)].copy()
            if row[BS_STEP] == prev_steps - 1:
                row[BS_DP] = row[BS_DP_TRIAL]
            row[BS_W] = row[BS_W_TRIAL] = 0.0
            row[BS_STEP] = -2.0
            self.bolt_state[i] = row

    def displacement_start(self) -> np.ndarray:
        """The analysis start, or the start of the last stage that reset displacements."""
        return self.displacement_origin

    def start_positions(self) -> np.ndarray:
        """Where this stage started (the first stage: the initial configuration)."""
        if self.start_pos is None:
            return super().start_positions()
        return self.start_pos

    def state_columns(self) -> dict:
        cols = super().state_columns()
        cols["ux"] = self.pos[:, 0] - self.displacement_origin[:, 0]
        cols["uy"] = self.pos[:, 1] - self.displacement_origin[:, 1]
        return cols

    def checkpoint_state(self) -> dict:
        state = super().checkpoint_state()
        bolts = self.model.bolts
        state.update(
            {
                "stage_block_names": np.array(self.model.blocks.names, dtype=str),
                "stage_pos0": self.pos0.copy(),
                "stage_start_pos": (
                    self.start_pos if self.start_pos is not None else np.zeros((0, 3))
                ).copy(),
                "stage_disp_origin": self.displacement_origin.copy(),
                "stage_t0": float(self.analysis_t0),
                "stage_bolt_names": np.array(bolts.names if bolts else [], dtype=str),
                "stage_bolt_blocks": bolts.blocks.copy() if bolts else np.zeros((0, 2), np.int64),
                "stage_bolt_par": bolts.par.copy() if bolts else np.zeros((0, N_BP)),
                "stage_bolt_spacing": bolts.spacing.copy() if bolts else np.zeros(0),
            }
        )
        return state

    def restore_state(self, state) -> None:
        super().restore_state(state)
        names = _names(state, "stage_block_names")
        if names != list(self.model.blocks.names):
            from rockdem.core.errors import SolverError

            raise SolverError("checkpoint state is of another stage (its blocks differ)")
        self._kinetic0_pending = False  # a checkpoint is taken after a step
        self.pos0[:] = np.asarray(state["stage_pos0"])
        start = np.asarray(state["stage_start_pos"])
        self.start_pos = start.copy() if len(start) else None
        self.displacement_origin = np.asarray(state["stage_disp_origin"]).copy()
        self.analysis_t0 = float(state["stage_t0"])


__all__ = ["StagedDemSolver"]
