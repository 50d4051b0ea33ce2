"""The model of one stage of a staged analysis (:mod:`rockdem.runner.stages`): the stage scene's
model without the removed blocks, with the stage's base motions (fixed blocks driven) and the
bolts carried over from the previous stage plus the stage's new ones, installed where the blocks
are at the stage's start. Units: SI (m, s, rad).
"""

from __future__ import annotations

import dataclasses
import fnmatch
from dataclasses import dataclass, field

import numpy as np

from rockdem.core.errors import SceneError
from rockdem.geometry.blocks import DRIVEN, FIXED, FREE, Blocks
from rockdem.interactions.bolts import N_BP
from rockdem.scene import Scene, with_source
from rockdem.scene.stages import Stage


def _where(stage: Stage) -> str:
    return f"[[stage]] '{stage.name}'"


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
    from rockdem.model.model import build_model

    where = _where(stage) if stage is not None else "[[stage]]"
    src = sc.source
    model = build_model(sc)
    full = model.blocks
    index = {n: k for k, n in enumerate(full.names)}
    alive = _names(prev, "stage_block_names") if prev is not None else list(full.names)
    removed = _removed(stage, alive, where, src)
    keep = [n for n in alive if n not in set(removed)]
    block_idx = np.array(sorted(index[n] for n in keep), np.int64)
    blocks, piece_idx, vertex_idx = subset_blocks(full, block_idx)
    bindex = {n: k for k, n in enumerate(blocks.names)}
    kind, motions = _driven(stage, full, index, blocks, bindex, where, src)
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
    staged = dataclasses.replace(
        model,
        blocks=blocks,
        velocity0=velocity0,
        motion=_motion_tables(motions, blocks, velocity0),
        bolts=_stage_bolts(sc, prev, stage, base_bolts, blocks, bindex, where),
        sites=blocks.centroid.copy(),
    )
    return staged, StageLayout(full, block_idx, piece_idx, vertex_idx, removed)


def _removed(stage: Stage | None, alive: list, where: str, src) -> list[str]:
    """Names of the blocks the stage's ``remove`` patterns take out of ``alive``."""
    removed = []
    if stage is None:
        return removed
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
    return removed


def _driven(stage, full: Blocks, index: dict, blocks: Blocks, bindex: dict, where, src):
    """Block kinds with the stage's motions (fixed blocks driven for this stage) and the
    motions by block index of the stage model."""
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
    return kind, motions


def _stage_bolts(sc: Scene, prev, stage, base_bolts, blocks: Blocks, bindex: dict, where):
    """The stage's BoltTable: the previous stage's bolts (minus ``remove_bolts``), then the new
    ones (the scene's for the first stage, the stage's own); None without bolts."""
    from rockdem.interactions.bolts import BoltTable, build_bolts

    src = sc.source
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
    if not names:
        return None
    return BoltTable(
        names=names,
        blocks=np.asarray(pairs, np.int64).reshape(-1, 2),
        par=np.asarray(par, np.float64).reshape(-1, N_BP),
        spacing=np.asarray(spacing, np.float64),
    )


__all__ = ["StageLayout", "build_stage_model", "subset_blocks"]
