"""rockdem.io.vtk3d: convex pieces as VTK polyhedron cells, read back with meshio.

Pieces of different vertex counts in one file (meshio's reader groups them by count), their
face loops, per-piece data in the documented order, and the errors of inconsistent input.
"""

from __future__ import annotations

import meshio
import numpy as np
import pytest

from rockdem.geometry.polyhedron import box_polyhedron, faces_to_csr
from rockdem.io.vtk3d import polyhedron_cell_order, write_polyhedron_frame

TET = (
    np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]),
    [[0, 2, 1], [0, 1, 3], [1, 2, 3], [2, 0, 3]],
)


def _csr(pieces):
    """Pieces (vertices, faces with local ids) as the CSR arrays of Blocks3D."""
    vo, fo, loops, verts = [0], [0], [], []
    for v, faces in pieces:
        loops += [[vo[-1] + i for i in f] for f in faces]
        verts.append(v)
        vo.append(vo[-1] + len(v))
        fo.append(fo[-1] + len(faces))
    fvo, fv = faces_to_csr(loops)
    return np.concatenate(verts), np.array(vo), np.array(fo), fvo, fv


def test_mixed_pieces_round_trip(tmp_path):
    box_a = box_polyhedron([0, 0, 0], [1, 2, 3])
    box_b = box_polyhedron([5, 0, 0], [6, 1, 1])
    tet = (TET[0] + [10.0, 0.0, 0.0], TET[1])
    pieces = [box_a, tet, box_b]  # cube, tetrahedron, cube: written as tet, cube, cube
    vertices, vo, fo, fvo, fv = _csr(pieces)
    velocity = np.array([[1.0, 2.0, 3.0], [4.0, 5.0, 6.0], [7.0, 8.0, 9.0]])
    path = tmp_path / "blocks.vtu"
    write_polyhedron_frame(
        path, vertices, vo, fo, fvo, fv, {"block_id": np.array([0, 1, 1]), "velocity": velocity}
    )
    np.testing.assert_array_equal(polyhedron_cell_order(vo), [1, 0, 2])
    mesh = meshio.read(path)
    assert [(c.type, len(c.data)) for c in mesh.cells] == [("polyhedron4", 1), ("polyhedron8", 2)]
    np.testing.assert_array_equal(mesh.points, vertices)
    piece = np.concatenate(mesh.cell_data["piece_id"])
    np.testing.assert_array_equal(piece, [1, 0, 2])
    np.testing.assert_array_equal(np.concatenate(mesh.cell_data["block_id"]), [1, 0, 1])
    np.testing.assert_array_equal(np.concatenate(mesh.cell_data["velocity"]), velocity[piece])
    cells = [cell for c in mesh.cells for cell in c.data]
    for p, cell in zip(piece, cells, strict=True):
        want = [list(fv[fvo[f] : fvo[f + 1]]) for f in range(fo[p], fo[p + 1])]
        assert [list(face) for face in cell] == want
        # Each cell is a closed polyhedron of its piece: volume by the divergence theorem.
        from rockdem.geometry.polyhedron import polyhedron_mass_properties

        local = {g: k for k, g in enumerate(range(vo[p], vo[p + 1]))}
        vol = polyhedron_mass_properties(
            vertices[vo[p] : vo[p + 1]], [[local[i] for i in face] for face in cell]
        )[0]
        assert vol == pytest.approx([6.0, 1.0 / 6.0, 1.0][p], rel=1e-12)


def test_inconsistent_input_is_refused(tmp_path):
    vertices, vo, fo, fvo, fv = _csr([box_polyhedron([0, 0, 0], [1, 1, 1])])
    with pytest.raises(ValueError, match="vertex_offsets"):
        write_polyhedron_frame(tmp_path / "a.vtu", vertices[:7], vo, fo, fvo, fv, {})
    with pytest.raises(ValueError, match="inconsistent"):
        write_polyhedron_frame(tmp_path / "b.vtu", vertices, vo, fo, fvo[:-1], fv, {})
    with pytest.raises(ValueError, match="cell_data"):
        write_polyhedron_frame(tmp_path / "c.vtu", vertices, vo, fo, fvo, fv, {"x": [1, 2]})
    assert not list(tmp_path.iterdir())  # nothing written, no temporary left
