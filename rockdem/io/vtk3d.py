"""ParaView output of 3D blocks: convex pieces as VTK polyhedron cells in a VTU file.

A 3D block is one or more convex pieces (rockdem.geometry.blocks3d), each a closed polyhedron
given by its vertices and face loops. Each piece is written as one ``VTK_POLYHEDRON`` cell
(meshio type ``polyhedronN``, N = the piece's vertex count) with the face loops as its faces,
so ParaView draws solids that can be clipped, sliced and coloured by any cell field; cell data
are per piece (a block's values repeated on its pieces, with ``block_id`` to group them).

meshio (5.3) keeps one cell block per vertex count and its VTU reader assigns cell data to the
blocks in ascending vertex count; the cells are therefore written grouped by vertex count,
ascending, pieces in their own order within a group. The order of the cells in the file is
:func:`polyhedron_cell_order` of the pieces (also the order ``meshio.read`` returns them in);
``piece_id`` is written as cell data so a reader needs no reordering.

Contact points of a 3D frame are written by :func:`rockdem.io.vtk.write_point_frame`, which
takes (n, 3) points.
"""

from __future__ import annotations

import os
from collections.abc import Mapping

import numpy as np

from rockdem.io.vtk import _field, _write_mesh

__all__ = ["polyhedron_cell_order", "write_polyhedron_frame"]


def polyhedron_cell_order(vertex_offsets: np.ndarray) -> np.ndarray:
    """Piece indices in the order their cells are written: by vertex count (ascending), then
    by piece index (a stable sort).

    Parameters
    ----------
    vertex_offsets : (n_pieces + 1,) int64
        CSR offsets of the pieces' vertices.
    """
    return np.argsort(np.diff(np.asarray(vertex_offsets, np.int64)), kind="stable")


def write_polyhedron_frame(
    path: str | os.PathLike,
    vertices: np.ndarray,
    vertex_offsets: np.ndarray,
    face_offsets: np.ndarray,
    face_vertex_offsets: np.ndarray,
    face_vertices: np.ndarray,
    cell_data: Mapping[str, np.ndarray],
) -> None:
    """Write convex polyhedra (one cell per piece) as one VTU file, atomically.

    Parameters
    ----------
    path : str or os.PathLike
        Output ``.vtu`` file; its folder must exist.
    vertices : (n_vertices, 3) float64
        World coordinates of every piece vertex (m).
    vertex_offsets : (n_pieces + 1,) int64
        Piece p owns ``vertices[vertex_offsets[p]:vertex_offsets[p + 1]]``.
    face_offsets : (n_pieces + 1,) int64
        Faces of piece p: ``face_offsets[p]:face_offsets[p + 1]``.
    face_vertex_offsets : (n_faces + 1,) int64 ; face_vertices : (n_face_vertices,) int64
        Loop of each face as global vertex ids, counter-clockwise seen from outside.
    cell_data : mapping of str to (n_pieces,) or (n_pieces, k) arrays
        Per-piece data in SI units (2-vectors are padded to 3, bools stored as uint8).
        ``piece_id`` (the piece index) is added.

    Raises
    ------
    ValueError
        Inconsistent CSR arrays or a data array of the wrong shape.
    """
    import meshio

    v = np.ascontiguousarray(np.asarray(vertices, np.float64))
    vo = np.asarray(vertex_offsets, np.int64)
    fo = np.asarray(face_offsets, np.int64)
    fvo = np.asarray(face_vertex_offsets, np.int64)
    fv = np.asarray(face_vertices, np.int64)
    n_pieces = len(vo) - 1
    if v.ndim != 2 or v.shape[1] != 3 or vo[0] != 0 or vo[-1] != len(v):
        raise ValueError(
            f"vertices must be (n, 3) with vertex_offsets from 0 to n; got {v.shape}, "
            f"offsets {vo[0]} … {vo[-1]}"
        )
    if len(fo) != n_pieces + 1 or fo[-1] != len(fvo) - 1 or fvo[-1] != len(fv):
        raise ValueError("face_offsets / face_vertex_offsets / face_vertices are inconsistent")
    order = polyhedron_cell_order(vo)
    sizes = np.diff(vo)
    cells = []
    for count in np.unique(sizes):
        group = order[sizes[order] == count]
        cells.append(
            meshio.CellBlock(
                f"polyhedron{int(count)}",
                [[fv[fvo[f] : fvo[f + 1]] for f in range(fo[p], fo[p + 1])] for p in group],
            )
        )
    starts = np.concatenate([[0], np.cumsum([len(c.data) for c in cells])])
    data = {"piece_id": np.arange(n_pieces, dtype=np.int64), **dict(cell_data)}
    cdata = {}
    for name, values in data.items():
        a = _field(values, n_pieces, f"cell_data[{name!r}]")[order]
        cdata[str(name)] = [a[starts[k] : starts[k + 1]] for k in range(len(cells))]
    mesh = meshio.Mesh(v, cells, cell_data=cdata)
    _write_mesh(path, mesh, empty=len(v) == 0)
