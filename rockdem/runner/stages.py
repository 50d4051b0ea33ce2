"""Staged analysis: a scene's ``[[stage]]`` tables run in order, each from the state the
previous one ended in (UDEC / 3DEC's build – solve – excavate – solve workflow).

Each stage is one ordinary run (:func:`rockdem.runner.runner.run`) of a *stage scene* — the scene
with the changes of this and every earlier stage applied (joint parameters, water, seismic loads)
and this stage's solve settings (:func:`stage_scene`) — on a *stage model* built from it
(:func:`build_stage_model`): the removed blocks are taken out of the block arrays, the stage's
base motions make their fixed blocks driven, and the bolts are the previous stage's (minus
``remove_bolts``) plus the stage's new ones, installed where the blocks are at the stage's
start. The solver (:class:`StagedDemSolver`) is built from that model and then takes the
previous stage's final state: positions, velocities, the contact list with its whole history
(stresses, shear displacements, failed flags; renumbered for the blocks that remain), the
bolts' plastic state, and the last step's Δt for the leapfrog's half step.

What a stage starts afresh: its clock (t = 0 at the stage's start; motion tables are in stage
time), its step count, its Δt (the critical step of the stage's model), and its energy ledger
(the kinetic, elastic, water and bolt energies at the stage's start are its initial energies,
the potential energy counts from the stage's start positions), so every stage's summary has its
own balance and accuracy verdict. A contact that forms in the first step of a later stage is
born failed (residual strength), as any contact that forms during a run.

Outputs (``out`` given): ``out/stage-<k>-<name>/`` holds each stage's history.csv, summary.json
(with a ``stage`` entry), frames/, figure.png and checkpoint.npz, exactly as a single run's
folder; nothing of an earlier stage is overwritten. ``out/summary.json`` lists the stages. The
history of a staged run has two more columns, ``ux`` and ``uy``: the displacement from the
analysis start or from the start of the last stage with ``reset_displacements = true`` (the
frames' ``displacement`` and the figure use the same origin).

Restart: a stage starts from the previous stage's final state as a dictionary
(:meth:`StagedDemSolver.checkpoint_state`) — in memory, or read back from that stage's final
checkpoint on ``resume`` (the same arrays and scalars bit for bit) — so ``resume=True``
continues inside whichever stage was interrupted: the finished stages are resumed from their
final checkpoints (their outputs rewritten identically), the interrupted one from its last
checkpoint, and the later ones run from there. A stage's checkpoint is tied to the scene
without the stages plus the stages up to that one (editing a later stage does not invalidate
the earlier stages' checkpoints).

Solvers: the DEM carries every kind of stage change. DDA and the static RBSM are refused with
a message naming ``[[stage]]`` (their state — deformable blocks and open–close history, or a
static solve without a time history — is not transferred yet). ``[[bond]]`` is refused too.
"""

from __future__ import annotations

import copy
import dataclasses
import fnmatch
import hashlib
import json
import math
import re
import time as wallclock
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from rockdem.core.errors import RockdemError, SceneError
from rockdem.core.layout import (
    CI_BLOCK_A,
    CI_BLOCK_B,
    CI_FEATURE,
    CI_PAIR,
    CI_VERTEX,
)
from rockdem.geometry.blocks import DRIVEN, FIXED, FREE, Blocks
from rockdem.interactions.bolts import N_BP
from rockdem.runner.results import Result
from rockdem.scene.scene import Damping, Scene, with_source
from rockdem.scene.stages import EQUILIBRIUM_DAMPING, Stage, folder_name
from rockdem.solvers.dem import kernels as K
from rockdem.solvers.dem.driver import DemSolver

#: Fields of the top-level summary that measure the execution (they come last).
STAGED_EXECUTION_FIELDS = ("wall_time_s", "resumed_from_stage")
_STAGE_DIR = re.compile(r"stage-\d+-.+")


# --------------------------------------------------------------------------- stage scene
def _where(stage: Stage) -> str:
    return f"[[stage]] '{stage.name}'"


def stage_scene(scene: Scene, k: int) -> Scene:
    """The scene stage ``k`` (0-based) runs: the changes of stages 0 … k applied.

    Joint parameters, ``water`` and ``seismic`` persist from the stage that sets them;
    ``solve``, ``duration``, ``unbalanced_ratio``, ``damping`` and ``output`` are this stage's.
    An equilibrium stage runs quasi-static (``mode = "quasi-static"``) with local damping 0.8
    unless it declares damping; a dynamic stage keeps the ``[solver]`` damping unless it
    declares its own. Bolts and motions are not in the stage scene (they need the state; see
    :func:`build_stage_model`). The stage scene has no stages.
    """
    stages = scene.stages
    st = stages[k]
    s = copy.deepcopy(dataclasses.replace(scene, stages=[]))
    s.bolts = []
    joints = {j.name: j for j in s.joints}
    for prev in stages[: k + 1]:
        for name, change in prev.joint.items():
            j = joints[name]
            j.params = {**j.params, **change}
        if prev.water is not None:
            s.water = None if prev.water == "none" else copy.deepcopy(prev.water)
        if prev.seismic is not None:
            s.seismic = None if prev.seismic == "none" else copy.deepcopy(prev.seismic)
    try:
        for j in s.joints:
            if j.name in {n for p in stages[: k + 1] for n in p.joint}:
                j.__post_init__()  # re-validate the merged parameters
        sv = s.solver
        sv.duration = st.duration if st.duration is not None else scene.solver.duration
        if st.solve == "equilibrium":
            sv.mode = "quasi-static"
            if st.unbalanced_ratio is not None:
                sv.unbalanced_ratio = st.unbalanced_ratio
            sv.damping = (
                copy.deepcopy(st.damping)
                if st.damping is not None
                else Damping(factor=EQUILIBRIUM_DAMPING)
            )
        else:
            sv.mode = "dynamic"
            if st.damping is not None:
                sv.damping = copy.deepcopy(st.damping)
        for key, value in st.output.items():
            setattr(s.output, key, value)
        s.validate()
    except SceneError as err:
        where = f"{_where(st)} ({err.where})" if err.where else _where(st)
        raise with_source(SceneError(err.detail, where), scene.source) from None
    return s


def stage_fingerprint(scene: Scene, k: int) -> tuple[str, str]:
    """Checkpoint fingerprint of stage ``k``: the scene without stages plus stages 0 … k."""
    from rockdem.core.version import __version__
    from rockdem.io.checkpoint import _canonical, scene_fingerprint

    _, text = scene_fingerprint(scene)
    data = json.loads(text)
    data["stages"] = _canonical(list(scene.stages[: k + 1]))
    data["stage_index"] = k
    text = json.dumps(data, sort_keys=True, separators=(",", ":"), allow_nan=False)
    digest = hashlib.sha256(f"rockdem {__version__}\n{text}".encode()).hexdigest()
    return digest, text


# --------------------------------------------------------------------------- stage model
def subset_blocks(full: Blocks, block_idx: np.ndarray) -> tuple[Blocks, np.ndarray, np.ndarray]:
    """The blocks ``block_idx`` (ascending indices into ``full``) as a :class:`Blocks` of their
    own, with the full model's piece and vertex indices of its pieces and vertices."""
    block_idx = np.asarray(block_idx, np.int64)
    keep_b = np.zeros(full.n_blocks, bool)
    keep_b[block_idx] = True
    keep_p = keep_b[full.piece_block]
    piece_idx = np.flatnonzero(keep_p)
    vcount = np.diff(full.vertex_offsets)
    keep_v = np.repeat(keep_p, vcount)
    vertex_idx = np.flatnonzero(keep_v)
    ocount = np.diff(full.outline_offsets)
    keep_o = np.repeat(keep_b, ocount)
    new_of_old = np.full(full.n_blocks, -1, np.int64)
    new_of_old[block_idx] = np.arange(len(block_idx))
    pcount = np.diff(full.piece_offsets)[block_idx]
    sub = Blocks(
        names=[full.names[k] for k in block_idx],
        piece_offsets=np.concatenate([[0], np.cumsum(pcount)]).astype(np.int64),
        piece_block=new_of_old[full.piece_block[piece_idx]],
        vertex_offsets=np.concatenate([[0], np.cumsum(vcount[piece_idx])]).astype(np.int64),
        vertices=np.ascontiguousarray(full.vertices[keep_v]),
        core_vertices=np.ascontiguousarray(full.core_vertices[keep_v]),
        edge_joint=full.edge_joint[keep_v].copy(),
        rounding=full.rounding[piece_idx].copy(),
        outline_offsets=np.concatenate([[0], np.cumsum(ocount[block_idx])]).astype(np.int64),
        outline_vertices=np.ascontiguousarray(full.outline_vertices[keep_o]),
        centroid=full.centroid[block_idx].copy(),
        area=full.area[block_idx].copy(),
        mass=full.mass[block_idx].copy(),
        inertia=full.inertia[block_idx].copy(),
        material=full.material[block_idx].copy(),
        kind=full.kind[block_idx].copy(),
        radius=full.radius[block_idx].copy(),
        perimeter=full.perimeter[block_idx].copy(),
        perimeter_moment=full.perimeter_moment[block_idx].copy(),
        perimeter_radius=full.perimeter_radius[block_idx].copy(),
    )
    return sub, piece_idx, vertex_idx


@dataclass
class StageLayout:
    """How a stage model's blocks relate to the full model (all blocks of the scene)."""

    full: Blocks
    block_idx: np.ndarray
    piece_idx: np.ndarray
    vertex_idx: np.ndarray
    removed: list = field(default_factory=list)


def _motion_tables(motions: dict, blocks: Blocks, velocity0: np.ndarray):
    """MotionTables of ``{block index: Motion}`` (the arithmetic of rockdem.model.model's)."""
    from rockdem.model.model import MotionTables

    rows, offsets, idx, kinds, cum = [], [0], [], [], []
    for k in sorted(motions):
        m = motions[k]
        tab = np.asarray(m.table, dtype=np.float64)
        c = np.zeros((len(tab), 2))
        if m.kind == "acceleration":
            v = velocity0[k, :2].copy()
            c[0] = v + tab[0, 1:] * tab[0, 0]
            for r in range(1, len(tab)):
                c[r] = c[r - 1] + 0.5 * (tab[r, 1:] + tab[r - 1, 1:]) * (tab[r, 0] - tab[r - 1, 0])
        rows.append(tab)
        cum.append(c)
        offsets.append(offsets[-1] + len(tab))
        idx.append(k)
        kinds.append(0 if m.kind == "acceleration" else 1)
    return MotionTables(
        block=np.asarray(idx, np.int64),
        kind=np.asarray(kinds, np.int64),
        offsets=np.asarray(offsets, np.int64),
        table=np.concatenate(rows) if rows else np.zeros((1, 3)),
        cumulative=np.concatenate(cum) if cum else np.zeros((1, 2)),
    )


def _names(state, key: str) -> list[str]:
    return [str(v) for v in np.atleast_1d(state[key])] if key in state else []


def build_stage_model(
    sc: Scene,
    prev: dict | None,
    *,
    stage: Stage | None = None,
    base_bolts: list | None = None,
    zero_velocity: bool = False,
):
    """The model of a stage: :func:`rockdem.model.model.build_model` of the stage scene, without the
    removed blocks, with the stage's motions and bolts.

    Parameters
    ----------
    sc : Scene
        From :func:`stage_scene` (no bolts, no stages).
    prev : dict or None
        The previous stage's final state (:meth:`StagedDemSolver.checkpoint_state`); None for
        the first stage (blocks in their initial configuration).
    stage : Stage, optional
        The stage's changes (``remove``, ``motion``, ``bolt``, ``remove_bolts``); None: none
        (e.g. strength-reduction trials from the final state).
    base_bolts : list of Bolt, optional
        The scene's ``[[bolt]]`` tables (installed by the first stage).
    zero_velocity : bool
        Start at rest (the velocities of the state are dropped).

    Returns
    -------
    model : Model
    layout : StageLayout

    Raises
    ------
    SceneError
        A ``remove`` pattern matching no block, a motion of a block that is not fixed or no
        longer exists, a removed block that still carries a bolt, a bolt end outside its block.
    """
    from rockdem.interactions.bolts import BoltTable, build_bolts
    from rockdem.model.model import build_model

    where = _where(stage) if stage is not None else "[[stage]]"
    src = sc.source
    model = build_model(sc)
    full = model.blocks
    index = {n: k for k, n in enumerate(full.names)}
    alive = _names(prev, "stage_block_names") if prev is not None else list(full.names)
    removed = []
    if stage is not None:
        for k, pattern in enumerate(stage.remove):
            hits = [n for n in alive if fnmatch.fnmatchcase(n, pattern) and n not in removed]
            if not hits and not any(fnmatch.fnmatchcase(n, pattern) for n in removed):
                raise with_source(
                    SceneError(
                        f"key 'remove[{k}]' = {pattern!r} matches no block of the model at "
                        f"this stage (blocks: {', '.join(alive[:8])}"
                        f"{' …' if len(alive) > 8 else ''})",
                        where,
                    ),
                    src,
                )
            removed += hits
    keep = [n for n in alive if n not in set(removed)]
    block_idx = np.array(sorted(index[n] for n in keep), np.int64)
    blocks, piece_idx, vertex_idx = subset_blocks(full, block_idx)
    bindex = {n: k for k, n in enumerate(blocks.names)}
    # Motions: fixed blocks driven for this stage.
    motions = {}
    kind = blocks.kind.copy()
    for name, m in (stage.motion if stage is not None else {}).items():
        if name not in bindex:
            what = "was removed" if name in index else "is not a block of the model"
            raise with_source(
                SceneError(f"[stage.motion.{name}]: block {name!r} {what}", where), src
            )
        k = bindex[name]
        if full.kind[index[name]] != FIXED:
            raise with_source(
                SceneError(
                    f"[stage.motion.{name}]: block {name!r} is free; a stage drives fixed "
                    "blocks only (a base motion): make it fixed = true",
                    where,
                ),
                src,
            )
        kind[k] = DRIVEN
        motions[k] = m
    blocks = dataclasses.replace(blocks, kind=kind)
    # Velocities at the stage start (the motion tables integrate from them).
    velocity0 = np.zeros((blocks.n_blocks, 3))
    if prev is not None and not zero_velocity:
        pidx = {n: k for k, n in enumerate(_names(prev, "stage_block_names"))}
        rows = np.array([pidx[n] for n in blocks.names], np.int64)
        velocity0[:] = np.asarray(prev["vel"])[rows]
        velocity0[kind != FREE] = 0.0
    elif prev is None and not zero_velocity:
        velocity0[:] = model.velocity0[block_idx]
    # Bolts: the previous stage's (minus remove_bolts), then the new ones.
    table = None
    names, pairs, par, spacing = [], [], [], []
    if prev is not None and len(_names(prev, "stage_bolt_names")):
        pnames = _names(prev, "stage_block_names")
        gone = set(stage.remove_bolts) if stage is not None else set()
        for i, bname in enumerate(_names(prev, "stage_bolt_names")):
            if bname in gone:
                continue
            ends = [pnames[j] for j in np.asarray(prev["stage_bolt_blocks"])[i]]
            for e in ends:
                if e not in bindex:
                    raise with_source(
                        SceneError(
                            f"block {e!r} is removed but carries bolt {bname!r}; remove the "
                            "bolt too (remove_bolts)",
                            where,
                        ),
                        src,
                    )
            names.append(bname)
            pairs.append([bindex[e] for e in ends])
            par.append(np.asarray(prev["stage_bolt_par"])[i])
            spacing.append(float(np.asarray(prev["stage_bolt_spacing"])[i]))
    new = list(base_bolts or []) if prev is None else []
    new += list(stage.bolt) if stage is not None else []
    if new:
        pos = None
        if prev is not None:
            pidx = {n: k for k, n in enumerate(_names(prev, "stage_block_names"))}
            pos = np.asarray(prev["pos"])[[pidx[n] for n in blocks.names]]
        try:
            t = build_bolts(sc, blocks, pos=pos, bolts=new)
        except SceneError as err:
            raise with_source(SceneError(err.detail, f"{where} ({err.where})"), src) from None
        names += t.names
        pairs += t.blocks.tolist()
        par += list(t.par)
        spacing += t.spacing.tolist()
    if names:
        table = BoltTable(
            names=names,
            blocks=np.asarray(pairs, np.int64).reshape(-1, 2),
            par=np.asarray(par, np.float64).reshape(-1, N_BP),
            spacing=np.asarray(spacing, np.float64),
        )
    staged = dataclasses.replace(
        model,
        blocks=blocks,
        velocity0=velocity0,
        motion=_motion_tables(motions, blocks, velocity0),
        bolts=table,
        sites=blocks.centroid.copy(),
    )
    return staged, StageLayout(full, block_idx, piece_idx, vertex_idx, removed)


# --------------------------------------------------------------------------- solver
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
        K.world_vertices(
            self.pos, b.piece_block, b.vertex_offsets, b.core_vertices, self.core_world
        )
        self.isim[K.I_REBUILD] = 1
        self.pos0[:] = self.pos[:, :2]  # potential energy of this stage from its start
        self.start_pos = self.pos.copy()  # the figure's "start" outlines
        self.displacement_origin = (
            self.pos[:, :2].copy() if reset else np.asarray(prev["stage_disp_origin"])[rows].copy()
        )
        self.analysis_t0 = float(prev["stage_t0"]) + float(np.asarray(prev["sim"])[K.S_TIME])
        self.sim[K.S_DT_PREV] = float(np.asarray(prev["sim"])[K.S_DT_PREV])
        self.cfg[K.C_BORN_FAILED0] = 1.0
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
        self.isim[K.I_NCONT] = nc
        # Bolts carried over: commit the last step's trial plastic state (the next step of the
        # previous stage would have), restart the per-stage plastic work, no pending trial.
        self._take_bolts(prev, int(np.asarray(prev["isim"])[K.I_STEP]))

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
            if status not in (K.OK, K.PAUSED):
                return status
            self.kinetic0 = float(self.acc[K.A_KINETIC])
            self.cfg[K.C_KINETIC0] = self.kinetic0
            for a in (K.A_FRICTION, K.A_DAMPING, K.A_VISCOUS, K.A_BOUNDARY, K.A_MAX_WORK):
                self.acc[a] = 0.0
            if self.model.bolts is not None:
                from rockdem.interactions import loads as L
                from rockdem.interactions.bolts import BS_W_TRIAL

                self.bolt_state[:, BS_W_TRIAL] = 0.0
                self.lacc[L.P_BOLT_PLASTIC] = 0.0
            self._kinetic0_pending = False
            if status == K.OK:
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


# --------------------------------------------------------------------------- one stage
class _StageStart:
    """The runner's hook for stage ``k`` (see :func:`rockdem.runner.runner.run`'s ``start``)."""

    def __init__(self, scene: Scene, k: int, sc: Scene, prev, prev_layout):
        self.scene = scene
        self.k = k
        self.stage = scene.stages[k]
        self.sc = sc
        self.prev = prev
        self.prev_layout = prev_layout
        self.fingerprint = stage_fingerprint(scene, k)
        self.final_state = None
        self.layout = None
        self.analysis_t0 = 0.0

    def build(self):
        model, layout = build_stage_model(
            self.sc,
            self.prev,
            stage=self.stage,
            base_bolts=self.scene.bolts if self.k == 0 else None,
        )
        self.layout = layout
        solver = StagedDemSolver(
            model, layout, self.prev, self.prev_layout, self.stage.reset_displacements
        )
        self.analysis_t0 = solver.analysis_t0
        return model, solver

    def summary(self) -> dict:
        st = self.stage
        return {
            "index": self.k + 1,
            "of": len(self.scene.stages),
            "name": st.name,
            "solve": st.solve,
            "analysis_start_time": self.analysis_t0,
            "removed": list(self.layout.removed) if self.layout else [],
            "reset_displacements": st.reset_displacements,
            "bolts_installed": [b.name for b in st.bolt]
            + ([b.name for b in self.scene.bolts] if self.k == 0 else []),
            "bolts_removed": list(st.remove_bolts),
            "motions": sorted(st.motion),
            "unbalanced_ratio_target": (
                self.sc.solver.unbalanced_ratio if st.solve == "equilibrium" else None
            ),
        }

    def finish(self, solver) -> None:
        self.final_state = solver.checkpoint_state()


@dataclass
class StagedResult(Result):
    """What a staged run returns: the last stage's history and state, the top-level summary,
    and every stage's :class:`~rockdem.runner.results.Result` in ``stages``."""

    stages: list = field(default_factory=list)
    #: The last stage's final state (StagedDemSolver.checkpoint_state) and its layout.
    final_state: dict | None = None
    final_layout: StageLayout | None = None
    final_scene: Scene | None = None


def _clean(folder: Path, planned: set[str]) -> None:
    """A new staged run: remove the outputs of an earlier run in ``folder`` (its own files and
    those of every ``stage-<k>-<name>`` folder; stage folders of no planned stage go if
    empty then)."""
    from rockdem.io.atomic import prepare_output_dir
    from rockdem.io.checkpoint import HISTORY_PARTIAL

    def rmdir(path: Path) -> None:
        try:
            path.rmdir()  # only if empty: anything else in it is the user's
        except OSError:
            pass

    prepare_output_dir(folder)
    (folder / HISTORY_PARTIAL).unlink(missing_ok=True)
    rmdir(folder / "frames")
    for d in sorted(folder.iterdir()):
        if d.is_dir() and not d.is_symlink() and _STAGE_DIR.fullmatch(d.name):
            prepare_output_dir(d)
            (d / HISTORY_PARTIAL).unlink(missing_ok=True)
            if d.name not in planned:
                from rockdem.io.outdir import MANIFEST_FILE

                (d / MANIFEST_FILE).unlink(missing_ok=True)  # its outputs are gone with it
                rmdir(d / "frames")
                rmdir(d)


def run_stages(
    scene: Scene, out=None, progress=None, resume: bool = False, allow_large: bool = False
) -> StagedResult:
    """Run a staged scene (see the module docstring); what :func:`rockdem.run` does for a scene
    with ``[[stage]]`` tables.

    Returns
    -------
    StagedResult
        ``summary`` is the top-level summary (``out/summary.json``): the stages with their
        status, times and verdicts; ``status`` is ``unstable`` if a stage became unstable
        (the later stages are not run), else ``completed``.

    Raises
    ------
    RockdemError
        Invalid scene or stage; with ``resume``, no checkpoint of the first stage, or a
        checkpoint of another scene (naming the stage and key that changed).
    """
    from rockdem.core.version import __version__
    from rockdem.io.checkpoint import CHECKPOINT_FILE
    from rockdem.runner.runner import run as run_one

    wall0 = wallclock.perf_counter()
    scene.validate()
    if resume and out is None:
        raise RockdemError("resume needs the output folder holding the checkpoints (--out)")
    folder = Path(out) if out is not None else None
    subs = [folder_name(k + 1, st) for k, st in enumerate(scene.stages)]
    scenes = [stage_scene(scene, k) for k in range(len(scene.stages))]  # all checked up front
    if folder is not None:
        if folder.exists() and not folder.is_dir():
            raise RockdemError(f"output folder {str(folder)!r} exists and is not a folder")
        if not resume:
            _clean(folder, set(subs))
        folder.mkdir(parents=True, exist_ok=True)
    prev, prev_layout = None, None
    results: list[Result] = []
    starts: list[_StageStart] = []
    resuming = resume
    resumed_from = None
    for k in range(len(scene.stages)):
        sub = folder / subs[k] if folder is not None else None
        again = False
        if resuming:
            if k == 0 or (sub / CHECKPOINT_FILE).exists():
                again = True
            else:
                resuming = False
        start = _StageStart(scene, k, scenes[k], prev, prev_layout)
        if again and resumed_from is None:
            from rockdem.io.checkpoint import read_checkpoint

            path = sub / CHECKPOINT_FILE
            if path.exists() and not bool(read_checkpoint(path).run.get("finished")):
                resumed_from = k + 1
        result = run_one(
            scenes[k], out=sub, progress=progress, resume=again, allow_large=allow_large,
            start=start,
        )  # fmt: skip
        results.append(result)
        starts.append(start)
        prev, prev_layout = start.final_state, start.layout
        if result.status == "unstable":
            break
    summary = _summary(scene, subs, starts, results, __version__)
    summary["wall_time_s"] = wallclock.perf_counter() - wall0
    summary["resumed_from_stage"] = resumed_from
    if folder is not None:
        from rockdem.io.outdir import OutputFolder
        from rockdem.io.results import write_summary_json

        # Recorded in the folder's manifest: a later run may then replace it (and nothing else).
        with OutputFolder.acquire(folder, where=scene.source) as od:
            od.open_manifest()
            with od.writing("summary.json") as path:
                write_summary_json(path, summary)
    last = results[-1]
    return StagedResult(
        history=last.history,
        summary=summary,
        final_positions=last.final_positions,
        out=str(folder) if folder is not None else None,
        stages=results,
        final_state=prev,
        final_layout=prev_layout,
        final_scene=scenes[len(results) - 1],
    )


def _summary(scene, subs, starts, results, version) -> dict:
    rows = []
    warnings = []
    status, message = "completed", ""
    total_t, total_steps = 0.0, 0
    for k, (start, r) in enumerate(zip(starts, results, strict=True)):
        s = r.summary
        st = start.stage
        row = {
            "index": k + 1,
            "name": st.name,
            "folder": subs[k],
            "solve": st.solve,
            "status": s["status"],
            "analysis_start_time": s["stage"]["analysis_start_time"],
            "time": s["time"],
            "steps": s["steps"],
            "n_blocks": s["n_blocks"],
            "removed": s["stage"]["removed"],
            "unbalanced_ratio": s.get("unbalanced_ratio"),
            "accuracy": (s.get("accuracy") or {}).get("verdict"),
            "energy_relative_residual": s["energy"].get("relative_residual"),
        }
        if st.solve == "equilibrium":
            reached = s["status"] == "equilibrium"
            row["equilibrium_reached"] = reached
            if not reached and s["status"] != "unstable":
                warnings.append(
                    f"stage {k + 1} '{st.name}': not at equilibrium: the unbalanced-force ratio "
                    f"{s.get('unbalanced_ratio', math.nan):.3g} is still above "
                    f"{s['stage']['unbalanced_ratio_target']:g} after {s['time']:g} s (the "
                    "stage's duration); the next stage starts from a moving state"
                )
        # The model's warnings (e.g. corner rounding) are the same in every stage: once.
        warnings += [w for w in s.get("warnings", []) if w not in warnings]
        rows.append(row)
        total_t += s["time"]
        total_steps += s["steps"]
        if s["status"] == "unstable":
            status = "unstable"
            message = f"stage {k + 1} '{st.name}': {s['message']}"
    return {
        "rockdem_version": version,
        "scene": scene.scene.name,
        "source": scene.source,
        "solver": scene.solver.method,
        "staged": True,
        "status": status,
        "message": message,
        "n_stages": len(scene.stages),
        "stages_run": len(results),
        "time": total_t,
        "steps": total_steps,
        "stages": rows,
        "warnings": warnings,
    }


# --------------------------------------------------------------------------- fos
def final_state(scene: Scene, progress=None) -> StagedResult:
    """Run the stages without outputs; the result holds the final state (for ``rockdem fos``)."""
    return run_stages(scene, out=None, progress=progress)


def solver_factory(staged: StagedResult):
    """``make_model(trial_scene)`` and ``make_solver(model)`` that start from the final state
    of ``staged`` at rest (strength-reduction trials of the last stage's configuration)."""
    state, layout = staged.final_state, staged.final_layout

    def make_model(trial: Scene):
        model, lay = build_stage_model(trial, state, zero_velocity=True)
        make_model.layout = lay
        return model

    def make_solver(model):
        solver = StagedDemSolver(model, make_model.layout, state, layout)
        solver.vmid[:] = 0.0
        return solver

    return make_model, make_solver


__all__ = [
    "StagedDemSolver",
    "StagedResult",
    "build_stage_model",
    "final_state",
    "run_stages",
    "solver_factory",
    "stage_fingerprint",
    "stage_scene",
    "subset_blocks",
]
