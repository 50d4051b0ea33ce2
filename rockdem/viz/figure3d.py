"""The figure of a 3D run: polyhedral blocks at the start and at the end, side by side.

As :mod:`rockdem.viz.figures`: matplotlib imported inside the function, a Figure on an Agg
canvas (no display, pyplot untouched), saved atomically. The blocks are drawn as their faces
(``mpl_toolkits.mplot3d`` ``Poly3DCollection``): at the start light grey with their edges, at
the end coloured by each block's displacement magnitude (m); fixed blocks stay grey and
translucent in both, and faces between pieces of one block are not drawn. Both panels share
the axis limits and an equal aspect ratio (x east, y north, z up).
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from rockdem.viz.figures import _new_figure, _save

__all__ = ["plot_blocks3d"]

#: face_joint of a face between two pieces of one block (rockdem.geometry.polyhedron).
_INTERNAL_FACE = -2


def _face_polygons(vertices, face_vertex_offsets, face_vertices, keep) -> list[np.ndarray]:
    fvo = np.asarray(face_vertex_offsets, np.int64)
    fv = np.asarray(face_vertices, np.int64)
    v = np.asarray(vertices, np.float64)
    return [v[fv[fvo[f] : fvo[f + 1]]] for f in np.flatnonzero(keep)]


def _section_panel(ax, section: dict, disp, fixed, norm, cmap) -> None:
    """The section: start outlines (dashed grey), final polygons coloured by displacement."""
    from matplotlib.collections import PolyCollection

    point = np.asarray(section["point"], np.float64)
    along = np.asarray(section["along"], np.float64)

    def flat(polys):
        return [np.column_stack([(p - point) @ along, p[:, 2]]) for _, p in polys]

    end = section["end"]
    colours = np.array([cmap(norm(disp[b])) for b, _ in end]).reshape(-1, 4)
    if len(end):
        colours[fixed[[b for b, _ in end]]] = [0.75, 0.75, 0.75, 0.6]
    ax.add_collection(PolyCollection(flat(end), facecolors=colours, edgecolors="0.2", lw=0.4))
    ax.add_collection(
        PolyCollection(
            flat(section["start"]), facecolors="none", edgecolors="0.5", lw=0.6, linestyles="--"
        )
    )
    ax.autoscale_view()
    ax.set_aspect("equal")
    ax.set_xlabel(f"m along ({along[0]:.2f}, {along[1]:.2f}, 0)")
    ax.set_ylabel("z (m, up)")
    ax.set_title("vertical section (start dashed)")


def _limits(*point_sets) -> tuple[np.ndarray, np.ndarray]:
    pts = np.concatenate(point_sets)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    span = float(np.max(hi - lo)) or 1.0
    pad = 0.03 * span
    return lo - pad, hi + pad


def plot_blocks3d(
    path: str | os.PathLike,
    start_vertices: Any,
    final_vertices: Any,
    face_vertex_offsets: Any,
    face_vertices: Any,
    face_block: Any,
    displacement: Any,
    title: str = "",
    fixed: Any = None,
    face_joint: Any = None,
    section: dict | None = None,
) -> None:
    """Save the start and final configurations of polyhedral blocks as one image.

    Parameters
    ----------
    path : str or os.PathLike
        Output image (format from the suffix, PNG by default).
    start_vertices, final_vertices : (n_vertices, 3) float64
        World coordinates of every vertex at the start and at the end (m).
    face_vertex_offsets : (n_faces + 1,) int64 ; face_vertices : (n_face_vertices,) int64
        Face loops as vertex ids.
    face_block : (n_faces,) int64
        Block of each face.
    displacement : (n_blocks,) float64
        Displacement magnitude of each block (m), the colour of its final faces.
    title : str
    fixed : (n_blocks,) bool, optional
        Fixed blocks (drawn grey, translucent).
    face_joint : (n_faces,) int64, optional
        Faces tagged as internal (-2) are not drawn.
    section : dict, optional
        A third panel, the vertical section: ``start`` and ``end`` lists of (block, polygon
        (m, 3) world points), ``point`` (3,) a point of the plane and ``along`` (3,) its
        horizontal in-plane unit vector (the panel's abscissa, m from ``point``).
    """
    from matplotlib import colormaps
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    face_block = np.asarray(face_block, np.int64)
    disp = np.asarray(displacement, np.float64)
    n_blocks = len(disp)
    fixed = np.zeros(n_blocks, bool) if fixed is None else np.asarray(fixed, bool)
    keep = np.ones(len(face_block), bool)
    if face_joint is not None:
        keep &= np.asarray(face_joint) != _INTERNAL_FACE
    blocks_of = face_block[keep]
    norm = Normalize(vmin=0.0, vmax=float(disp[~fixed].max()) if np.any(~fixed) else 1.0)
    cmap = colormaps["viridis"]
    grey = np.array([0.75, 0.75, 0.75, 0.35])
    lo, hi = _limits(np.asarray(start_vertices), np.asarray(final_vertices))
    panels = 3 if section else 2
    fig = _new_figure((5.5 * panels, 5.0))
    for k, (label, vertices) in enumerate((("start", start_vertices), ("end", final_vertices))):
        ax = fig.add_subplot(1, panels, k + 1, projection="3d")
        polys = _face_polygons(vertices, face_vertex_offsets, face_vertices, keep)
        if label == "start":
            colours = np.tile([0.85, 0.85, 0.85, 0.6], (len(polys), 1))
        else:
            colours = cmap(norm(disp[blocks_of]))
        colours[fixed[blocks_of]] = grey
        ax.add_collection3d(
            Poly3DCollection(polys, facecolors=colours, edgecolors="0.25", linewidths=0.3)
        )
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_zlim(lo[2], hi[2])
        ax.set_box_aspect(hi - lo)
        ax.set_xlabel("x (m, east)")
        ax.set_ylabel("y (m, north)")
        ax.set_zlabel("z (m, up)")
        ax.set_title(label)
    if section:
        _section_panel(fig.add_subplot(1, 3, 3), section, disp, fixed, norm, cmap)
    fig.colorbar(ScalarMappable(norm=norm, cmap=cmap), ax=fig.axes, label="displacement (m)")
    if title:
        fig.suptitle(title)
    _save(fig, path)
