"""Rock bolts: an axial and a shear spring between a point of one block and a point of another.

A bolt joins anchor A (a material point of block a) to anchor B (of block b); both follow their
blocks rigidly: A(t) = c_a(t) + R(θ_a) r_A. With d = B − A, ℓ = |d|, e = d/ℓ and ℓ0 the initial
length (all per metre of thickness: stiffness k = k_bolt / spacing in N/m per m, forces in N/m):

    axial:  N = T0 + k_a (ℓ − ℓ0 − δp),  |N| ≤ N_y      (tension > 0; elastic–perfectly plastic)
    shear:  s = u − (u·e0) e0,  u = (B − B0) − (A − A0),  S = −k_s s   (linear, no yield)

Force on B: −N e + S; on A: the opposite; each with its moment about its block's centroid.
When a trial N leaves [−N_y, N_y] the plastic elongation δp takes up the excess (return
mapping) and N_y |Δδp| is dissipated. A pretension T0 is the force at ℓ = ℓ0; with T0 = N_y
the bolt holds the constant force N_y while the block slides away from its anchor, which is the
constant bolt force T of the limit-equilibrium methods (Hoek & Bray).

The shear spring is measured across the *initial* axis e0: a linear spring in the anchor
positions, hence conservative, and accurate while the bolt rotates little (what a bolt that
has not failed does). Energy: N² / (2 k_a) + ½ k_s |s|² (the pretension's energy T0² / (2 k_a)
is the initial elastic energy of the bolt).

Undo of a failed step: the kernel writes the new plastic state as a *trial* stamped with the
step number and commits it at the next step; a step that fails ends the run before that, so the
committed state stays the one of the last good step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

# Columns of the bolt parameter table ``par`` (n_bolts, N_BP), per metre of thickness.
(
    BP_AX,
    BP_AY,
    BP_BX,
    BP_BY,
    BP_KA,
    BP_KS,
    BP_YIELD,
    BP_T0,
    BP_L0,
    BP_E0X,
    BP_E0Y,
    BP_A0X,
    BP_A0Y,
    BP_B0X,
    BP_B0Y,
) = range(15)
N_BP = 15
# Columns of the bolt state ``state`` (n_bolts, N_BS).
BS_DP, BS_DP_TRIAL, BS_STEP, BS_N, BS_S, BS_W, BS_W_TRIAL = range(7)
N_BS = 7


@njit(cache=True, inline="always")
def axial_return_mapping(t0, ka, ny, stretch, dp):
    """Axial force of an elastic–perfectly plastic bolt (shared by the DEM and DDA kernels).

    N = T0 + k_a (δ − δp), capped at ±N_y; at the cap the plastic elongation δp is moved so
    that N = ±N_y exactly. Arguments: pretension T0 (N/m), axial stiffness k_a (N/m/m), yield
    force N_y (N/m), stretch δ = ℓ − ℓ0 (m), plastic elongation δp (m). Returns (N, δp_new).
    """
    n = t0 + ka * (stretch - dp)
    if n > ny:
        return ny, stretch - (ny - t0) / ka
    if n < -ny:
        return -ny, stretch - (-ny - t0) / ka
    return n, dp


@njit(cache=True)
def bolt_kinematics(par, i, ax, ay, bx, by):
    """Axis and shear displacement of bolt i with its anchors at A = (ax, ay), B = (bx, by)
    (world, m); shared by the DEM and DDA bolts (each moves the anchors with its blocks).

    Returns
    -------
    (ell, ex, ey, sx, sy)
        Length ℓ = |B − A| (m), unit axis e (0 when both anchors are at one point: the blocks
        have crushed the bolt) and the shear displacement s = u − (u·e0) e0 across the initial
        axis e0, u = (B − B0) − (A − A0) (m).
    """
    dx = bx - ax
    dy = by - ay
    ell = math.sqrt(dx * dx + dy * dy)
    if ell > 0.0:
        ex = dx / ell
        ey = dy / ell
    else:
        ex = 0.0
        ey = 0.0
    ux = (bx - par[i, BP_B0X]) - (ax - par[i, BP_A0X])
    uy = (by - par[i, BP_B0Y]) - (ay - par[i, BP_A0Y])
    e0x = par[i, BP_E0X]
    e0y = par[i, BP_E0Y]
    along = ux * e0x + uy * e0y
    return ell, ex, ey, ux - along * e0x, uy - along * e0y


@njit(cache=True)
def bolt_response(par, i, ell, ex, ey, sx, sy, dp):
    """Forces and energies of bolt i at length ℓ with shear displacement s (from
    :func:`bolt_kinematics`) and committed plastic elongation δp (m); shared by DEM and DDA.

    Returns
    -------
    (n, dp_new, dw, shear, elastic)
        Axial force N (N/m, tension > 0) after the return mapping and the new δp (m), the
        plastic work of this update N_y |Δδp| (J/m), the signed shear force k_s (s × e)
        (N/m, e turned by −90°) and the elastic energy N²/(2 k_a) + ½ k_s |s|² (J/m).
    """
    ka = par[i, BP_KA]
    ks = par[i, BP_KS]
    ny = par[i, BP_YIELD]
    n, dp_new = axial_return_mapping(par[i, BP_T0], ka, ny, ell - par[i, BP_L0], dp)
    dw = ny * abs(dp_new - dp) if dp_new != dp else 0.0
    shear = ks * (sx * ey - sy * ex)
    elastic = 0.5 * n * n / ka + 0.5 * ks * (sx * sx + sy * sy)
    return n, dp_new, dw, shear, elastic


@njit(cache=True)
def bolt_loads(step, pos, bolt_blocks, par, state, frc):
    """Add the bolt forces and moments to ``frc``; return (elastic energy, plastic work) (J/m).

    Parameters
    ----------
    step : int
        Current step number (stamps the trial plastic state).
    pos : (n_blocks, 3) float64
        [x, y, θ] (m, rad).
    bolt_blocks : (n_bolts, 2) int64
        Blocks a, b of each bolt.
    par : (n_bolts, N_BP) float64 ; state : (n_bolts, N_BS) float64, in/out
    frc : (n_blocks, 3) float64, in/out
        [Fx, Fy, M]; bolt loads are added (also on fixed and driven blocks: the work a driven
        block does through a bolt is then booked as boundary work).
    """
    elastic = 0.0
    plastic = 0.0
    for i in range(bolt_blocks.shape[0]):
        if state[i, BS_STEP] == step - 1:
            state[i, BS_DP] = state[i, BS_DP_TRIAL]
            state[i, BS_W] = state[i, BS_W_TRIAL]
        a = bolt_blocks[i, 0]
        b = bolt_blocks[i, 1]
        ca = math.cos(pos[a, 2])
        sa = math.sin(pos[a, 2])
        cb = math.cos(pos[b, 2])
        sb = math.sin(pos[b, 2])
        rax = ca * par[i, BP_AX] - sa * par[i, BP_AY]
        ray = sa * par[i, BP_AX] + ca * par[i, BP_AY]
        rbx = cb * par[i, BP_BX] - sb * par[i, BP_BY]
        rby = sb * par[i, BP_BX] + cb * par[i, BP_BY]
        ax = pos[a, 0] + rax
        ay = pos[a, 1] + ray
        bx = pos[b, 0] + rbx
        by = pos[b, 1] + rby
        ell, ex, ey, sx, sy = bolt_kinematics(par, i, ax, ay, bx, by)
        n, dp_new, dw, shear, e = bolt_response(par, i, ell, ex, ey, sx, sy, state[i, BS_DP])
        # The new plastic state is a trial until the next step (module doc: undo).
        w = state[i, BS_W] + dw
        state[i, BS_DP_TRIAL] = dp_new
        state[i, BS_W_TRIAL] = w
        state[i, BS_STEP] = step
        ks = par[i, BP_KS]
        fbx = -n * ex - ks * sx
        fby = -n * ey - ks * sy
        frc[b, 0] += fbx
        frc[b, 1] += fby
        frc[b, 2] += rbx * fby - rby * fbx
        frc[a, 0] -= fbx
        frc[a, 1] -= fby
        frc[a, 2] -= rax * fby - ray * fbx
        state[i, BS_N] = n
        state[i, BS_S] = shear
        elastic += e
        plastic += w
    return elastic, plastic


@dataclass
class BoltTable:
    """Bolts of a model as arrays (per metre of thickness; see the module docstring).

    names : list of str ; blocks : (n_bolts, 2) int64 ; par : (n_bolts, N_BP) float64
    spacing : (n_bolts,) float64 — out-of-plane spacing (m): per-bolt force = N × spacing.
    """

    names: list
    blocks: np.ndarray
    par: np.ndarray
    spacing: np.ndarray

    def initial_state(self) -> np.ndarray:
        """Bolt state at t = 0: no plastic elongation, no trial, force = pretension."""
        s = np.zeros((len(self.names), N_BS))
        s[:, BS_STEP] = -2.0
        s[:, BS_N] = self.par[:, BP_T0]
        return s

    def initial_elastic(self) -> float:
        """Elastic energy of the pretension, Σ T0² / (2 k_a) (J/m)."""
        return float(np.sum(0.5 * self.par[:, BP_T0] ** 2 / self.par[:, BP_KA]))


def _world_outline(blocks, k: int, pos) -> np.ndarray:
    """World outline of block ``k``: at t = 0 (``pos`` None) or at ``pos`` (n_blocks, 3)."""
    s, e = blocks.outline_offsets[k], blocks.outline_offsets[k + 1]
    v = blocks.outline_vertices[s:e]
    if pos is None:
        return v + blocks.centroid[k]
    c, sn = math.cos(pos[k, 2]), math.sin(pos[k, 2])
    return np.column_stack(
        [pos[k, 0] + c * v[:, 0] - sn * v[:, 1], pos[k, 1] + sn * v[:, 0] + c * v[:, 1]]
    )


def _containing_block(point, blocks, where: str, key: str, pos=None) -> int:
    """Index of the block whose outline contains ``point`` (world, at t = 0 or at ``pos``)."""
    from shapely.geometry import Point, Polygon

    from rockdem.core.errors import SceneError

    p = Point(point)
    hits = []
    for k in range(blocks.n_blocks):
        poly = Polygon(_world_outline(blocks, k, pos))
        if poly.covers(p):
            hits.append(k)
    if len(hits) != 1:
        what = (
            "no block contains it"
            if not hits
            else (
                "it lies on the boundary of blocks "
                + ", ".join(repr(blocks.names[k]) for k in hits)
            )
        )
        raise SceneError(
            f"key '{key}' = {list(point)}: {what}; give 'blocks' = [block_a, block_b] or move "
            "the point inside one block",
            where,
        )
    return hits[0]


def build_bolts(scene, blocks, pos=None, bolts=None) -> BoltTable:
    """Bolt arrays from the scene's ``[[bolt]]`` tables.

    Parameters
    ----------
    scene : Scene
    blocks : Blocks
    pos : (n_blocks, 3) float64, optional
        Block positions [x, y, θ] at which the bolts are installed (default: the initial
        configuration). A staged analysis installs a stage's bolts where the blocks are at the
        stage's start: the anchors are given in world coordinates at that moment and become
        material points of their blocks (body frame), unloaded apart from the pretension.
    bolts : list of Bolt, optional
        The bolt tables to build (default ``scene.bolts``).

    Raises
    ------
    SceneError
        Unknown block name, an anchor outside its block (by more than 1e-9 × block size), both
        ends in one block.
    """
    from shapely.geometry import Point, Polygon

    from rockdem.core.errors import SceneError

    index = {name: k for k, name in enumerate(blocks.names)}
    rows, pairs, spacing = [], [], []
    bolts = scene.bolts if bolts is None else bolts
    for bolt in bolts:
        where = f"[[bolt]] '{bolt.name}'"
        if bolt.blocks is None:
            ia = _containing_block(bolt.a, blocks, where, "a", pos)
            ib = _containing_block(bolt.b, blocks, where, "b", pos)
        else:
            ends = []
            for key, name, point in (("a", bolt.blocks[0], bolt.a), ("b", bolt.blocks[1], bolt.b)):
                if name not in index:
                    more = " …" if blocks.n_blocks > 8 else ""
                    raise SceneError(
                        f"key 'blocks' names {name!r}, which is not a block of the model "
                        f"(blocks: {', '.join(blocks.names[:8])}{more})",
                        where,
                    )
                k = index[name]
                poly = Polygon(_world_outline(blocks, k, pos))
                tol = 1e-9 * math.sqrt(blocks.area[k])
                if poly.distance(Point(point)) > tol:
                    raise SceneError(
                        f"key '{key}' = {list(point)} lies outside block {name!r} (distance "
                        f"{poly.distance(Point(point)):.4g} m)",
                        where,
                    )
                ends.append(k)
            ia, ib = ends
        if ia == ib:
            raise SceneError(
                f"both ends lie in block {blocks.names[ia]!r}; a bolt joins two blocks", where
            )
        a = np.asarray(bolt.a, float)
        b = np.asarray(bolt.b, float)
        d = b - a
        length = float(np.hypot(*d))
        per_m = 1.0 / bolt.spacing
        rows.append(
            [
                *_body_point(a, blocks, ia, pos),
                *_body_point(b, blocks, ib, pos),
                bolt.stiffness * per_m,
                bolt.shear_stiffness * per_m,
                bolt.yield_force * per_m,
                bolt.pretension * per_m,
                length,
                *(d / length),
                *a,
                *b,
            ]
        )
        pairs.append([ia, ib])
        spacing.append(bolt.spacing)
    return BoltTable(
        names=[b.name for b in bolts],
        blocks=np.asarray(pairs, np.int64).reshape(-1, 2),
        par=np.asarray(rows, np.float64).reshape(-1, N_BP),
        spacing=np.asarray(spacing, np.float64),
    )


def _body_point(point: np.ndarray, blocks, k: int, pos) -> np.ndarray:
    """Body-frame coordinates (relative to the centroid, initial orientation) of a world point
    of block ``k``: x_body = R(−θ) (x − c), at t = 0 when ``pos`` is None (θ = 0)."""
    if pos is None:
        return point - blocks.centroid[k]
    dx, dy = point[0] - pos[k, 0], point[1] - pos[k, 1]
    c, sn = math.cos(pos[k, 2]), math.sin(pos[k, 2])
    return np.array([c * dx + sn * dy, -sn * dx + c * dy])


def bolt_eigen_bound(table: BoltTable, blocks) -> np.ndarray:
    """Per block, a bound on the bolts' share of the largest eigenvalue of M^(-1/2) K M^(-1/2).

    A point spring of stiffness k (the larger of k_a, k_s; per metre) at r from the centroid of a
    free block adds k g to its diagonal block, g = 1/m + |r|²/I, and k √(g_a g_b) to the coupling
    with the other block (Gerschgorin); fixed and driven ends have g = 0. Added to the contact
    bound of :func:`rockdem.model.model.critical_time_step` (Weyl: the eigenvalue of a sum is at
    most the sum of the eigenvalues). The geometric stiffness N/ℓ of a tensioned bolt is added to
    k_s (N at most the yield force, or twice the pretension without yield).

    Returns
    -------
    (n_blocks,) float64, 1/s².
    """
    from rockdem.geometry.blocks import FREE

    lam = np.zeros(blocks.n_blocks)
    free = blocks.kind == FREE
    for i in range(len(table.names)):
        p = table.par[i]
        n_max = p[BP_YIELD] if math.isfinite(p[BP_YIELD]) else 2.0 * p[BP_T0]
        k = max(p[BP_KA], p[BP_KS] + n_max / p[BP_L0])
        g = []
        for blk, (rx, ry) in zip(
            table.blocks[i], ((p[BP_AX], p[BP_AY]), (p[BP_BX], p[BP_BY])), strict=True
        ):
            g.append(
                1.0 / blocks.mass[blk] + (rx * rx + ry * ry) / blocks.inertia[blk]
                if free[blk]
                else 0.0
            )
        cross = math.sqrt(g[0] * g[1])
        for blk, gi in zip(table.blocks[i], g, strict=True):
            if free[blk]:
                lam[blk] += k * (gi + cross)
    return lam
