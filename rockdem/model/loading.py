"""What loads a model: the energy sources a run can draw on (issue 19.9).

A model that nothing loads — no gravity, no initial velocity or spin, no prescribed motion, no
water, no bolt pretension, no ``[[load]]`` and no point load — stays where it is; its energy
ledger is round-off (~1e-20 J/m for touching DDA blocks) and a residual relative to it means
nothing. The runner writes :func:`load_sources` into the summary (``loads``), and
:func:`rockdem.solvers.accuracy.assess` then says "nothing loads the model" instead of grading that
residual. Blocks placed overlapping are loaded by their springs' initial energy, which the
ledger reports as ``initial_elastic``; the verdict counts that too.
"""

from __future__ import annotations

import numpy as np

from rockdem.geometry.blocks import FREE


def load_sources(model, solver=None) -> list[str]:
    """Names of what loads ``model`` (empty: nothing does).

    Parameters
    ----------
    model : rockdem.model.model.Model
    solver : optional
        The solver built from it; point loads added through its Python API (DDA
        ``add_point_load``) count.

    Returns
    -------
    list of str
        Among ``"gravity"`` (effective gravity, seismic coefficients included, non-zero),
        ``"initial velocity"`` (of a free block), ``"prescribed motion"``, ``"water"``,
        ``"bolt pretension"``, ``"[[load]]"``, ``"point load"``.
    """
    out = []
    g = model.gravity
    if g is not None and np.any(np.asarray(g) != 0.0):
        out.append("gravity")
    free = model.blocks.kind == FREE
    if np.any(np.asarray(model.velocity0)[free] != 0.0):
        out.append("initial velocity")
    if len(model.motion.block):
        out.append("prescribed motion")
    if model.water is not None:
        out.append("water")
    bolts = model.bolts
    if bolts is not None and bolts.initial_elastic() > 0.0:
        out.append("bolt pretension")
    if model.loads is not None:
        out.append("[[load]]")
    if solver is not None and len(getattr(solver, "pl_block", ())):
        out.append("point load")
    return out
