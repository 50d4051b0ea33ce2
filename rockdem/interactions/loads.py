"""The slope loads of one DEM step: one compiled call after the contact forces, and its arrays.

:func:`apply_loads` adds the water pressure (:mod:`rockdem.interactions.water`) and the bolt forces
(:mod:`rockdem.interactions.bolts`) to the block forces ``frc`` and writes their energies into the
accumulator array ``lacc``. Each part runs only when its flag in ``lcfg`` is set (read once per
step), so a scene without water or bolts pays one branch per step.

``lacc`` (N_LACC,): water potential Φ(t) and Φ(0), bolt elastic energy at t and at t = 0, bolt
plastic work (cumulative, J/m), the largest water energy released so far, max (Φ(0) − Φ), and
``P_SOURCE`` = KE_FACTOR × (that + the bolts' initial elastic energy), which the step adds to
its runaway-kinetic-energy bound (these loads are energy sources like gravity). The DEM energy
ledger adds Φ(t) − Φ(0), the bolt elastic energy and the plastic work to its balance and the
initial bolt energy to the energy available.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from rockdem.interactions.bolts import N_BP, N_BS, bolt_loads
from rockdem.interactions.water import water_loads

# Settings (float64 ``lcfg``).
L_HAS_WATER, L_GAMMA, L_ZMAX, L_HAS_BOLTS, L_KE_FACTOR = range(5)
N_LCFG = 5
# Accumulators (float64 ``lacc``).
(
    P_WATER,
    P_WATER0,
    P_BOLT_ELASTIC,
    P_BOLT_ELASTIC0,
    P_BOLT_PLASTIC,
    P_MAX_RELEASED,
    P_SOURCE,
) = range(7)
N_LACC = 7


@njit(cache=True)
def apply_loads(
    step,
    pos,
    kind,
    radius,
    frc,
    lcfg,
    lacc,
    outline_offsets,
    outline_body,
    surface,
    bolt_blocks,
    bolt_par,
    bolt_state,
):
    """Add water and bolt loads at positions x(t) to ``frc`` (N/m, N·m/m); update ``lacc``.

    Parameters
    ----------
    step : int
        Step number (0: the initial energies are recorded).
    pos : (n_blocks, 3) ; kind : (n_blocks,) int8 ; radius : (n_blocks,) ; frc : (n_blocks, 3)
    lcfg : (N_LCFG,) ; lacc : (N_LACC,)
    outline_offsets : (n_blocks + 1,) int64 ; outline_body : (n_outline, 2) — CCW, body frame
    surface : (n_points, 2) — phreatic polyline [x, z] (m)
    bolt_blocks : (n_bolts, 2) int64 ; bolt_par : (n_bolts, N_BP) ; bolt_state : (n_bolts, N_BS)
    """
    if lcfg[L_HAS_WATER] != 0.0:
        phi = water_loads(
            pos,
            kind,
            radius,
            outline_offsets,
            outline_body,
            surface[:, 0],
            surface[:, 1],
            lcfg[L_GAMMA],
            lcfg[L_ZMAX],
            frc,
        )
        lacc[P_WATER] = phi
        if step == 0:
            lacc[P_WATER0] = phi
        if lacc[P_WATER0] - phi > lacc[P_MAX_RELEASED]:
            lacc[P_MAX_RELEASED] = lacc[P_WATER0] - phi
    if lcfg[L_HAS_BOLTS] != 0.0:
        elastic, plastic = bolt_loads(step, pos, bolt_blocks, bolt_par, bolt_state, frc)
        lacc[P_BOLT_ELASTIC] = elastic
        lacc[P_BOLT_PLASTIC] = plastic
        if step == 0:
            lacc[P_BOLT_ELASTIC0] = elastic
    lacc[P_SOURCE] = lcfg[L_KE_FACTOR] * (lacc[P_MAX_RELEASED] + lacc[P_BOLT_ELASTIC0])


@dataclass
class LoadArrays:
    """Everything :func:`apply_loads` reads, built once from a model (dummies when unused)."""

    lcfg: np.ndarray
    lacc: np.ndarray
    outline_offsets: np.ndarray
    outline_body: np.ndarray
    surface: np.ndarray
    bolt_blocks: np.ndarray
    bolt_par: np.ndarray
    bolt_state: np.ndarray

    def arrays(self) -> tuple:
        """In the order of :func:`apply_loads` (after ``frc``)."""
        return (
            self.lcfg,
            self.lacc,
            self.outline_offsets,
            self.outline_body,
            self.surface,
            self.bolt_blocks,
            self.bolt_par,
            self.bolt_state,
        )


def ccw_outlines(blocks) -> tuple[np.ndarray, np.ndarray]:
    """Block outlines in the body frame, each made counter-clockwise (offsets, vertices)."""
    off = np.asarray(blocks.outline_offsets, np.int64)
    v = np.array(blocks.outline_vertices, np.float64)
    for b in range(len(off) - 1):
        s, e = off[b], off[b + 1]
        x, y = v[s:e, 0], v[s:e, 1]
        if np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y) < 0.0:
            v[s:e] = v[s:e][::-1].copy()
    return off, v


def build_load_arrays(model, ke_factor: float) -> LoadArrays:
    """Arrays of the model's water table and bolts (see :class:`LoadArrays`); ``ke_factor`` is
    the DEM's runaway-kinetic-energy factor."""
    lcfg = np.zeros(N_LCFG)
    lcfg[L_KE_FACTOR] = ke_factor
    surface = np.zeros((2, 2))
    off = np.zeros(2, np.int64)
    body = np.zeros((1, 2))
    water = model.water
    if water is not None:
        lcfg[L_HAS_WATER] = 1.0
        lcfg[L_GAMMA] = water.unit_weight
        surface = np.ascontiguousarray(np.asarray(water.surface, np.float64))
        lcfg[L_ZMAX] = float(np.max(surface[:, 1]))
        off, body = ccw_outlines(model.blocks)
    bolts = model.bolts
    if bolts is not None and len(bolts.names):
        lcfg[L_HAS_BOLTS] = 1.0
        blocks, par, state = bolts.blocks, bolts.par, bolts.initial_state()
    else:
        blocks = np.zeros((0, 2), np.int64)
        par = np.zeros((0, N_BP))
        state = np.zeros((0, N_BS))
    return LoadArrays(lcfg, np.zeros(N_LACC), off, body, surface, blocks, par, state)
