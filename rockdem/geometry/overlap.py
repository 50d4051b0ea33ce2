"""How much two blocks overlap, measured on their outlines (for the start-up check's message).

The contact detector measures penetration as the depth of a corner below the other block's
edge. For blocks placed (nearly) on top of one another every corner sits on an edge of the
other block, so that depth is only of the order of the rounding although the blocks overlap
completely; the message of a refused initial overlap therefore also gives the outlines' common
area (shapely, once, at set-up).
"""

from __future__ import annotations

import numpy as np


def outline_overlap(blocks, ia: int, ib: int, pos: np.ndarray | None = None) -> tuple[float, float]:
    """Common area of the outlines of blocks ``ia`` and ``ib`` and the smaller block's area.

    Parameters
    ----------
    blocks : Blocks
        Body-frame outlines (``outline_vertices`` relative to the centroid, CSR by block).
    ia, ib : int
        Block indices.
    pos : (n_blocks, 3) float array, optional
        ``[x, y, θ]`` of every block (m, rad); default the reference configuration.

    Returns
    -------
    common : float
        Area of the intersection of the two outlines (m² per m).
    smaller : float
        Area of the smaller of the two blocks (m² per m).
    """
    from shapely.geometry import Polygon

    polys = []
    for b in (ia, ib):
        s, e = blocks.outline_offsets[b], blocks.outline_offsets[b + 1]
        v = blocks.outline_vertices[s:e]
        if pos is None:
            x, y, th = blocks.centroid[b, 0], blocks.centroid[b, 1], 0.0
        else:
            x, y, th = pos[b]
        c, sn = np.cos(th), np.sin(th)
        # Relative to block ia's centroid: at real-world coordinates the digits of the
        # intersection would otherwise cancel.
        ox, oy = x - blocks.centroid[ia, 0], y - blocks.centroid[ia, 1]
        w = np.column_stack([ox + c * v[:, 0] - sn * v[:, 1], oy + sn * v[:, 0] + c * v[:, 1]])
        polys.append(Polygon(w).buffer(0))
    common = float(polys[0].intersection(polys[1]).area)
    return common, float(min(blocks.area[ia], blocks.area[ib]))


def initial_overlap_message(blocks, ia: int, ib: int, depth: float, limit: float) -> str:
    """The start-up refusal of blocks ``ia`` and ``ib`` placed inside one another.

    ``depth`` is the deepest contact penetration (m), ``limit`` the ``[contact]
    max_initial_overlap`` fraction of the smaller block's size.
    """
    common, smaller = outline_overlap(blocks, ia, ib)
    share = common / smaller if smaller > 0 else 0.0
    return (
        f"blocks '{blocks.names[ia]}' and '{blocks.names[ib]}' overlap at the start: their "
        f"outlines share {common:.4g} m² ({100 * share:.3g} % of the smaller block's area; the "
        f"deepest contact penetration is {depth:.4g} m, more than {limit:g} of the smaller "
        "block's size); move them apart (or raise [contact] max_initial_overlap)"
    )
