"""The outputs of a 3D run (``[scene] dim = 3``): history columns, VTK frames of polyhedra and
contacts, the figure. :mod:`rockdem.runner.writers` hands over to these when the model's blocks
are 3D (``blocks.dim == 3``); the 2D outputs are untouched.

A 3D solver's state (rockdem.solvers.base protocol, 3D shapes): ``pos (n_blocks, 7)``
[x, y, z, qw, qx, qy, qz] — centroid (m, relative to the model's local origin) and the unit
quaternion of the body (principal) frame → world, so a body vertex X is at
x = c + R(q) X; ``vmid (n_blocks, 6)`` [vx, vy, vz, ωx, ωy, ωz] (m/s, rad/s, ω in the world
frame); ``displacement_start()`` (n_blocks, 3) centroids the displacements count from.
"""

from __future__ import annotations

import numpy as np

from rockdem.core.codes import FIXED
from rockdem.runner.results import HISTORY_COLUMNS_3D


def rotation_matrices(q: np.ndarray) -> np.ndarray:
    """R(q) (n, 3, 3) of unit quaternions q (n, 4) = (w, x, y, z) (scipy's Rotation, which
    takes them scalar last)."""
    from scipy.spatial.transform import Rotation

    q = np.asarray(q, np.float64).reshape(-1, 4)
    return Rotation.from_quat(q[:, [1, 2, 3, 0]]).as_matrix().reshape(-1, 3, 3)


def world_vertices3d(blocks, pos: np.ndarray, origin=(0.0, 0.0, 0.0)) -> np.ndarray:
    """World coordinates (n_vertices, 3) of every piece vertex, x = c + R(q) X + origin.

    Parameters
    ----------
    blocks : rockdem.geometry.blocks3d.Blocks3D
    pos : (n_blocks, 7) float64
        [x, y, z, qw, qx, qy, qz], centroid relative to ``origin`` (m).
    origin : (3,) float64
        The model's local origin (m).
    """
    block_of_vertex = blocks.piece_block[
        np.repeat(np.arange(blocks.n_pieces), np.diff(blocks.vertex_offsets))
    ]
    rot = rotation_matrices(pos[:, 3:7])[block_of_vertex]
    moved = np.einsum("vij,vj->vi", rot, blocks.vertices)
    return moved + pos[block_of_vertex, :3] + np.asarray(origin, np.float64)


def history_columns3d(solver) -> dict:
    """The 3D history columns (:data:`HISTORY_COLUMNS_3D`: x y z in world coordinates, the
    quaternion, the velocity and the angular velocity), then whatever the solver adds."""
    pos, vel = solver.pos, solver.vmid
    origin = solver.model.origin
    values = {c: pos[:, k] + origin[k] for k, c in enumerate(("x", "y", "z"))}
    values.update({c: pos[:, 3 + k].copy() for k, c in enumerate(("qw", "qx", "qy", "qz"))})
    values.update({c: vel[:, k].copy() for k, c in enumerate(HISTORY_COLUMNS_3D[7:])})
    for key, col in solver.state_columns().items():
        if key not in values:
            values[key] = col
    return values


def block_cells3d(solver) -> dict:
    """Per-block cell data of a 3D frame: ids, kind, material, displacement (m), velocity
    (m/s), quaternion, angular velocity (rad/s), and the solver's extra history columns."""
    b = solver.model.blocks
    pos, vel = solver.pos, solver.vmid
    cells = {
        "block_id": np.arange(b.n_blocks),
        "kind": b.kind.astype(np.int64),
        "material": b.material,
        "displacement": pos[:, :3] - solver.displacement_start(),
        "velocity": vel[:, :3].copy(),
        "quaternion": pos[:, 3:7].copy(),
        "omega": vel[:, 3:6].copy(),
    }
    for key, values in solver.state_columns().items():
        if key not in HISTORY_COLUMNS_3D and key not in cells:
            cells[key] = values
    return cells


def write_frame3d(frames, solver, t: float) -> None:
    """The 3D frame at time ``t`` (s): ``blocks_NNNN.vtu`` (one polyhedron cell per piece,
    block data repeated on its pieces) and, with ``[output] contacts``, ``contacts_NNNN.vtu``
    (points with every per-contact array the solver reports, vectors with 3 components)."""
    from rockdem.io.vtk3d import write_polyhedron_frame

    b = solver.model.blocks
    k = len(frames.entries)
    name = f"blocks_{k:04d}.vtu"
    cells = {key: np.asarray(v)[b.piece_block] for key, v in block_cells3d(solver).items()}
    with frames._writing(name) as path:
        write_polyhedron_frame(
            path,
            world_vertices3d(b, solver.pos, solver.model.origin),
            b.vertex_offsets,
            b.face_offsets,
            b.face_vertex_offsets,
            b.face_vertices,
            cells,
        )
    frames.entries.append((t, name))
    frames._append("series.pvd", t, name)
    if frames.contacts:
        _write_contacts3d(frames, solver, t, k)


def _write_contacts3d(frames, solver, t: float, k: int) -> None:
    from rockdem.io.vtk import write_point_frame

    c = solver.contacts()
    points = np.asarray(c["point"], np.float64).reshape(-1, 3) + solver.model.origin
    data = {
        key: np.asarray(v)
        for key, v in c.items()
        if key != "point" and np.ndim(v) >= 1 and len(v) == len(points)
    }
    cname = f"contacts_{k:04d}.vtu"
    with frames._writing(cname) as path:
        write_point_frame(path, points, data)
    frames.contact_entries.append((t, cname))
    frames._append("contacts.pvd", t, cname)


def write_figure3d(outdir, solver, final_pos: np.ndarray, title: str) -> None:
    """``figure.png`` of a 3D run: the blocks at the start (grey) and at the end (faces
    coloured by the displacement magnitude), and a vertical section through the free blocks
    along their mean horizontal displacement (:func:`section_plane`), when every coordinate
    is finite."""
    model = solver.model
    b = model.blocks
    x0 = np.concatenate([b.centroid, b.orientation], axis=1)
    start = world_vertices3d(b, x0, model.origin)
    final = world_vertices3d(b, final_pos, model.origin)
    disp = np.linalg.norm(final_pos[:, :3] - solver.displacement_start(), axis=1)
    if not (np.isfinite(final).all() and np.isfinite(disp).all()):
        return
    from rockdem.viz.figure3d import plot_blocks3d

    point, normal, along = section_plane(b, final_pos, x0)
    point = point + model.origin
    section = {
        "start": section_polygons(b, start, point, normal),
        "end": section_polygons(b, final, point, normal),
        "point": point,
        "along": along,
    }
    face_block = np.repeat(b.piece_block, np.diff(b.face_offsets))
    with outdir.writing("figure.png") as path:
        plot_blocks3d(
            path,
            start,
            final,
            b.face_vertex_offsets,
            b.face_vertices,
            face_block,
            disp,
            title=title,
            fixed=b.kind == FIXED,
            face_joint=b.face_joint,
            section=section,
        )


def section_polygons(blocks, vertices: np.ndarray, point, normal) -> list:
    """The cut of every convex piece by the plane through ``point`` (3,) with unit ``normal``
    (3,): ``(block, polygon (m, 3))`` for each piece the plane crosses (points where the plane
    crosses the piece's edges, ordered by angle about their mean).

    Parameters
    ----------
    blocks : Blocks3D
    vertices : (n_vertices, 3) float64
        World coordinates of the piece vertices (m).
    """
    s = (vertices - point) @ normal
    out = []
    for p in range(blocks.n_pieces):
        e = blocks.edges[blocks.edge_offsets[p] : blocks.edge_offsets[p + 1]]
        s0, s1 = s[e[:, 0]], s[e[:, 1]]
        cross = (s0 < 0.0) != (s1 < 0.0)
        if np.count_nonzero(cross) < 3:
            continue
        v0, v1 = vertices[e[cross, 0]], vertices[e[cross, 1]]
        t = (s0[cross] / (s0[cross] - s1[cross]))[:, None]
        pts = v0 + t * (v1 - v0)
        centre = pts.mean(axis=0)
        u = np.cross(normal, [0.0, 0.0, 1.0] if abs(normal[2]) < 0.9 else [1.0, 0.0, 0.0])
        w = np.cross(normal, u)
        r = pts - centre
        order = np.argsort(np.arctan2(r @ w, r @ u))
        out.append((int(blocks.piece_block[p]), pts[order]))
    return out


def section_plane(blocks, final_pos: np.ndarray, start_pos: np.ndarray):
    """A vertical plane for the section view: through the mean centroid of the free blocks,
    containing their mean horizontal displacement (the x–z plane when they did not move
    sideways). Returns (point (3,), unit normal (3,), in-plane horizontal unit vector (3,))."""
    from rockdem.core.codes import FREE

    free = blocks.kind == FREE
    sel = free if np.any(free) else np.ones(blocks.n_blocks, bool)
    point = final_pos[sel, :3].mean(axis=0)
    move = (final_pos[sel, :2] - start_pos[sel, :2]).mean(axis=0)
    norm = float(np.hypot(*move))
    h = np.array([move[0] / norm, move[1] / norm, 0.0]) if norm > 0.0 else np.array([1.0, 0, 0])
    return point, np.array([-h[1], h[0], 0.0]), h
