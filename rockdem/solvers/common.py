"""Driver code shared by the solvers that detect contacts between pieces (DEM and DDA).

Both drivers own the same broad-phase arrays and contact buffers (rockdem.contact) and report
the same things about them; what they share is written here once:

* :func:`piece_grid` — the broad-phase grid: which pieces are too large for the uniform grid
  and the grid's cell size;
* :func:`detect_now` — one Python-side contact detection at the current state (for checks);
* :func:`check_initial_contacts` — the refusals at t = 0 (no joint law for a touching pair,
  an overlap beyond ``[contact] max_initial_overlap``), with their messages;
* :func:`contact_arrays` — the ``contacts()`` output, named by the :mod:`rockdem.core.layout`
  columns;
* :func:`contact_rows_state` / :func:`read_contact_rows` / :func:`put_contact_rows` — the
  contact-list and pair-list part of a checkpoint;
* :func:`bolt_force_table` — the per-bolt forces of the ledger.

A "solver" argument is a driver object with the attributes named in each docstring.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from rockdem.contact.broadphase import find_pairs, piece_boxes
from rockdem.contact.narrowphase2d import detect_contacts_2d
from rockdem.core import layout as CL
from rockdem.core.errors import SceneError

#: A piece whose box side exceeds this multiple of the median side skips the uniform grid
#: (it is tested against every piece): one huge ground block would otherwise set the cell size.
LARGE_PIECE_FACTOR = 8.0


def piece_grid(blocks, pad: float) -> tuple[np.ndarray, float]:
    """Broad-phase grid of the pieces' boxes.

    Parameters
    ----------
    blocks : Blocks
        ``core_vertices`` (n_vertices, 2) m, ``vertex_offsets`` (n_pieces + 1,).
    pad : float
        Padding of every box (m): rounding + detection tolerance + half the Verlet margin.

    Returns
    -------
    is_large : (n_pieces,) bool
        Pieces kept out of the grid.
    cell : float
        Grid cell size (m): the largest box side of the other pieces (1.0 if there are none).
    """
    cv, off = blocks.core_vertices, blocks.vertex_offsets
    piece_radius = np.array(
        [
            np.max(np.hypot(*(cv[s:e] - cv[s:e].mean(0)).T))
            for s, e in zip(off[:-1], off[1:], strict=True)
        ]
    )
    side = 2.0 * (piece_radius + pad)
    is_large = side > LARGE_PIECE_FACTOR * np.median(side)
    cell = float(np.max(side[~is_large])) if np.any(~is_large) else 1.0
    return is_large, cell


def detect_now(solver, pad: float, cell: float, grow: Callable[[int], None]) -> int:
    """Contact detection at the current state into ``solver.new``; return the contact count.

    Parameters
    ----------
    solver
        ``model``, ``core_world`` (n_vertices, 2) m, ``boxes``, ``pairs``, ``scratch`` (the
        pair and scratch buffers are replaced when too small), ``piece_free``, ``is_large``,
        ``new`` (ContactBuffer).
    pad, cell : float
        Box padding and grid cell size (m).
    grow : callable
        ``grow(needed)`` makes ``solver.new`` hold ``needed`` rows (the detection is repeated).
    """
    b = solver.model.blocks
    piece_boxes(solver.core_world, b.vertex_offsets, pad, solver.boxes)
    while True:
        n_pairs = find_pairs(
            solver.boxes, b.piece_block, solver.piece_free, solver.is_large, cell,
            solver.pairs, solver.scratch,
        )  # fmt: skip
        if n_pairs < 0:
            solver.scratch = np.zeros((-n_pairs + 16, 4), np.int64)
        elif n_pairs > len(solver.pairs):
            solver.pairs = np.zeros((int(1.5 * n_pairs) + 16, 2), np.int64)
        else:
            break
    while True:
        nc = detect_contacts_2d(
            solver.pairs, n_pairs, solver.core_world, b.vertex_offsets, b.piece_block,
            b.rounding, b.edge_joint, b.material, solver.model.pair_joint,
            solver.model.contact.tolerance, solver.new.cint, solver.new.cgeo,
        )  # fmt: skip
        if nc <= solver.new.capacity:
            return nc
        grow(nc)


def check_initial_contacts(model, size: np.ndarray, cint: np.ndarray, cgeo: np.ndarray) -> None:
    """Refuse the contacts detected at t = 0 that no run may start from.

    Parameters
    ----------
    model : Model
    size : (n_blocks,) float64
        Block sizes √area (m), the scale of ``[contact] max_initial_overlap``.
    cint : (nc, N_CINT) int64 ; cgeo : (nc, N_CGEO) float64
        The detected contacts (rockdem.core.layout).

    Raises
    ------
    SceneError
        Two blocks touching without a joint law for their materials; an overlap beyond
        ``max_initial_overlap`` × the smaller block's size (the worst one is named).
    """
    b = model.blocks
    src = f"{model.scene.source}: " if model.scene.source else ""
    for k in range(len(cint)):
        ia, ib = cint[k, CL.CI_BLOCK_A], cint[k, CL.CI_BLOCK_B]
        if cint[k, CL.CI_JOINT] < 0:
            ma = model.material_names[b.material[ia]]
            mb = model.material_names[b.material[ib]]
            raise SceneError(
                f"blocks '{b.names[ia]}' (material '{ma}') and '{b.names[ib]}' (material "
                f"'{mb}') touch but no joint law applies: add a [[joint]] with between = "
                f"['{ma}', '{mb}'] or a default [[joint]] without 'between'",
                f"{src}[[joint]]",
            )
    overlap = -cgeo[:, CL.CG_GAP]
    limit = model.contact.max_initial_overlap * np.minimum(
        size[cint[:, CL.CI_BLOCK_A]], size[cint[:, CL.CI_BLOCK_B]]
    )
    bad = np.nonzero(overlap > limit)[0]
    if len(bad):
        k = bad[np.argmax(overlap[bad] / limit[bad])]
        ia, ib = cint[k, CL.CI_BLOCK_A], cint[k, CL.CI_BLOCK_B]
        from rockdem.geometry.overlap import initial_overlap_message

        raise SceneError(
            initial_overlap_message(b, ia, ib, overlap[k], model.contact.max_initial_overlap),
            f"{src}[[block]] '{b.names[ia]}'",
        )


def contact_arrays(buf, n: int) -> dict:
    """The ``contacts()`` output: copies of the first ``n`` rows of ContactBuffer ``buf``.

    Keys: ``point`` (n, 2) m, ``normal`` (n, 2) from B to A, ``gap`` (n,) m (negative:
    overlap), ``length`` (n,) m, ``force`` (n, 2) on A (N/m), ``state`` (n,) int64 (open /
    stick / slip), ``block_a``, ``block_b`` (n,) int64, ``normal_stress`` (Pa, compression +),
    ``shear_stress`` (Pa), ``shear_displacement`` (m).
    """
    g = buf.cgeo[:n]
    h = buf.chist[:n]
    return {
        "point": g[:, CL.CG_PX : CL.CG_PY + 1].copy(),
        "normal": g[:, CL.CG_NX : CL.CG_NY + 1].copy(),
        "gap": g[:, CL.CG_GAP].copy(),
        "length": g[:, CL.CG_LEN].copy(),
        "force": g[:, CL.CG_FX : CL.CG_FY + 1].copy(),
        "state": buf.cflag[:n, CL.CF_STATE].astype(np.int64),
        "block_a": buf.cint[:n, CL.CI_BLOCK_A].copy(),
        "block_b": buf.cint[:n, CL.CI_BLOCK_B].copy(),
        "normal_stress": h[:, CL.CH_SN].copy(),
        "shear_stress": h[:, CL.CH_TS].copy(),
        "shear_displacement": h[:, CL.CH_US].copy(),
    }


# --------------------------------------------------------------------------- checkpoints
def contact_rows_state(buf, pairs: np.ndarray, nc: int, npairs: int) -> dict:
    """Checkpoint part of the pair list and the contact list: copies of their valid rows
    (``pairs`` (npairs, 2), ``cint``, ``cgeo``, ``chist``, ``cflag`` (nc, ·))."""
    return {
        "pairs": pairs[:npairs].copy(),
        "cint": buf.cint[:nc].copy(),
        "cgeo": buf.cgeo[:nc].copy(),
        "chist": buf.chist[:nc].copy(),
        "cflag": buf.cflag[:nc].copy(),
    }


def read_contact_rows(array, nc: int, npairs: int) -> tuple[np.ndarray, dict]:
    """(pairs, contact rows by name) read with ``array`` (StateReader.array: checked shape and
    dtype) from a :func:`contact_rows_state` part of a checkpoint."""
    pairs = array("pairs", (npairs, 2), np.int64)
    rows = {
        "cint": array("cint", (nc, CL.N_CINT), np.int64),
        "cgeo": array("cgeo", (nc, CL.N_CGEO), np.float64),
        "chist": array("chist", (nc, CL.N_CHIST), np.float64),
        "cflag": array("cflag", (nc, CL.N_CFLAG), np.int8),
    }
    return pairs, rows


def put_contact_rows(solver, pairs: np.ndarray, rows: dict, grow: Callable[[int], None]) -> None:
    """Copy checkpointed pairs and contact rows into ``solver.pairs`` and ``solver.buf``,
    enlarging the pair list, and the buffers with ``grow(nc)``, when they are too small."""
    npairs = len(pairs)
    nc = len(rows["cint"])
    if npairs > len(solver.pairs):
        solver.pairs = np.zeros((int(1.5 * npairs) + 16, 2), np.int64)
    solver.pairs[:npairs] = pairs
    if nc > solver.buf.capacity:
        grow(nc)
    for name, a in rows.items():
        getattr(solver.buf, name)[:nc] = a


# --------------------------------------------------------------------------- energy
def close_ledger(terms: dict, residual: float) -> dict:
    """Add ``residual`` (J/m) and ``relative_residual`` (the residual over the largest term)
    to the energy ledger ``terms`` and return it."""
    scale = max(abs(v) for v in terms.values()) or 1.0
    terms["residual"] = residual
    terms["relative_residual"] = residual / scale
    return terms


# --------------------------------------------------------------------------- bolts
def bolt_force_table(bolts, axial: np.ndarray, shear: np.ndarray, plastic: np.ndarray) -> dict:
    """Per bolt (by name): ``axial_force``, ``shear_force`` (N per bolt: the per-metre force
    × the out-of-plane spacing) and ``plastic_elongation`` (m).

    Parameters
    ----------
    bolts : BoltTable (rockdem.interactions.bolts) or None
    axial, shear : (n_bolts,) float64
        Axial (tension > 0) and signed shear force per metre of thickness (N/m).
    plastic : (n_bolts,) float64
        Plastic elongation to report (m).
    """
    if bolts is None:
        return {}
    return {
        name: {
            "axial_force": float(axial[i] * bolts.spacing[i]),
            "shear_force": float(shear[i] * bolts.spacing[i]),
            "plastic_elongation": float(plastic[i]),
        }
        for i, name in enumerate(bolts.names)
    }
