"""ParaView output: polygon blocks and point sets as VTU files, time series as a PVD collection.

meshio is imported inside the writers, not at module import, because importing it costs about
a quarter of a second and most uses of rockdem (tests, scripts without frames) never need it.

meshio (5.3) represents cells as rectangular blocks, so polygons with different vertex counts
cannot share one ``"polygon"`` block. The polygons are therefore split into runs of consecutive
polygons with the same vertex count (``"triangle"``, ``"quad"``, or ``"polygon"`` for five and
more vertices). Runs, not a grouping by vertex count, keep the VTU cell order equal to the
polygon order, so cell id *k* in ParaView is polygon *k* of the caller. meshio's own reader
splits the cells the same way, so files round-trip through ``meshio.read``.
"""

from __future__ import annotations

import contextlib
import math
import os
import pathlib
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from rockdem.io.atomic import atomic_write_bytes, commit_temporary, temporary_path

__all__ = [
    "PvdSeries",
    "write_line_frame",
    "write_point_frame",
    "write_polygon_frame",
    "write_pvd",
]

# meshio cell type for a polygon with this many vertices; others are "polygon".
_FIXED_TYPES = {3: "triangle", 4: "quad"}

# dtypes VTU can store directly (meshio.vtu numpy_to_vtu_type); others are converted.
_VTU_DTYPES = {np.dtype(t) for t in ("f4", "f8", "i1", "i2", "i4", "i8", "u1", "u2", "u4", "u8")}


def _points3d(points: Any, name: str) -> np.ndarray:
    """Return `points` (n, 2) or (n, 3) as float64 (n, 3), z = 0 for 2D input."""
    p = np.asarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] not in (2, 3):
        raise ValueError(f"{name} must have shape (n, 2) or (n, 3), got {p.shape}")
    if p.shape[1] == 2:
        # VTU points are always 3D; padding here avoids meshio's warning about doing it.
        p = np.column_stack([p, np.zeros(len(p))])
    return np.ascontiguousarray(p)


def _field(values: Any, n: int, what: str) -> np.ndarray:
    """Validate one data array of length `n`; pad 2-vectors to 3 so ParaView shows vectors."""
    a = np.asarray(values)
    if a.ndim not in (1, 2) or a.shape[0] != n:
        raise ValueError(f"{what} must have shape ({n},) or ({n}, k), got {a.shape}")
    if a.dtype == np.bool_:
        a = a.astype(np.uint8)
    elif a.dtype not in _VTU_DTYPES:
        if np.issubdtype(a.dtype, np.floating):
            a = a.astype(np.float64)
        elif np.issubdtype(a.dtype, np.integer):
            a = a.astype(np.int64)
        else:
            raise ValueError(f"{what} must be numeric or bool, got dtype {a.dtype}")
    if a.ndim == 2 and a.shape[1] == 2:
        a = np.column_stack([a, np.zeros(n, dtype=a.dtype)])
    return np.ascontiguousarray(a)


def _point_fields(point_data: Mapping[str, Any] | None, n: int) -> dict[str, np.ndarray]:
    return {str(k): _field(v, n, f"point_data[{k!r}]") for k, v in (point_data or {}).items()}


def _write_mesh(path: str | os.PathLike, mesh: Any, empty: bool) -> None:
    """Write a meshio mesh as VTU to `path` atomically.

    Parameters
    ----------
    path : str or os.PathLike
        Final ``.vtu`` file name.
    mesh : meshio.Mesh
        Mesh to write.
    empty : bool
        True if the mesh has no points. meshio's zlib writer produces a compression header for
        zero-length arrays that claims one full block; uncompressed base64 (a zero byte count)
        is unambiguous for VTK, so empty meshes are written uncompressed.
    """
    import meshio

    target, tmp = temporary_path(path)
    try:
        # The temporary name ends in ".tmp", so the format must be given explicitly.
        meshio.write(tmp, mesh, file_format="vtu", compression=None if empty else "zlib")
        if sum(len(c.data) for c in mesh.cells) == 0:
            _one_empty_cell(tmp)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    commit_temporary(tmp, target)


#: VTK_POLY_VERTEX: a set of points; with no points, the cell of a frame that has none.
_VTK_POLY_VERTEX = 2


def _b64(a: np.ndarray) -> str:
    """VTU inline binary (header_type UInt32, uncompressed): byte count, then the bytes."""
    import base64

    raw = np.ascontiguousarray(a).tobytes()
    return base64.b64encode(np.uint32(len(raw)).tobytes() + raw).decode("ascii")


def _one_empty_cell(vtu: pathlib.Path) -> None:
    """Make a VTU file with zero cells (as meshio writes it) readable by ``meshio.read``.

    meshio 5.3's reader fails on a piece with no cells (``IndexError`` on the empty ``types``
    array) and needs a ``<Cells>`` element in every piece, so a frame without contacts (or
    bonds) could not be read back. The piece gets one ``VTK_POLY_VERTEX`` cell with no points —
    an empty point set, valid VTK that draws nothing; meshio skips that cell type, so it reads
    the file as zero points and zero cells with the (empty) point data arrays. Cell data
    arrays, which would need one value for that cell, are left out of such a frame.
    """
    tree = ET.parse(vtu)
    piece = tree.getroot().find("UnstructuredGrid/Piece")
    piece.set("NumberOfCells", "1")
    for child in list(piece):
        if child.tag == "CellData":
            piece.remove(child)
        elif child.tag == "Cells":
            arrays = {
                "connectivity": ("Int64", np.zeros(0, np.int64)),
                "offsets": ("Int64", np.zeros(1, np.int64)),
                "types": ("UInt8", np.full(1, _VTK_POLY_VERTEX, np.uint8)),
            }
            for da in child:
                vtype, values = arrays[da.get("Name")]
                da.set("type", vtype)
                da.text = "\n" + _b64(values) + "\n"
    tree.write(vtu, encoding="utf-8", xml_declaration=True)


def write_polygon_frame(
    path: str | os.PathLike,
    vertices: np.ndarray,
    offsets: np.ndarray,
    cell_data: Mapping[str, np.ndarray],
    point_data: Mapping[str, np.ndarray] | None = None,
) -> None:
    """Write polygon blocks as one VTU file (one polygon cell per block), atomically.

    Parameters
    ----------
    path : str or os.PathLike
        Output ``.vtu`` file; its folder must exist.
    vertices : array_like, shape (n_vertices, 2)
        Vertex world coordinates in m (z = 0 is added). Shape (n_vertices, 3) is accepted.
    offsets : array_like of int, shape (n_polygons + 1,)
        CSR offsets: polygon *k* is ``vertices[offsets[k]:offsets[k + 1]]``, counter-clockwise,
        at least 3 vertices. ``offsets[0] == 0`` and ``offsets[-1] == n_vertices``.
    cell_data : mapping of str to array_like, each of shape (n_polygons,) or (n_polygons, k)
        Per-polygon data in SI units (e.g. ``"velocity"`` in m/s). 2-vectors (k = 2) are padded
        with z = 0 so that ParaView treats them as vectors. Bool arrays are stored as uint8.
    point_data : mapping of str to array_like, each of shape (n_vertices,) or (n_vertices, k),
        optional
        Per-vertex data, same conventions.

    Raises
    ------
    ValueError
        If the offsets are not valid CSR offsets for `vertices` or a data array has the wrong
        shape or dtype.

    Notes
    -----
    Cells are stored in polygon order, as runs of ``triangle``, ``quad`` and ``polygon``
    (5+ vertices) cells; ``meshio.read`` returns one cell block per run.
    """
    import meshio

    points = _points3d(vertices, "vertices")
    off = np.asarray(offsets)
    if off.ndim != 1 or off.size < 1 or not np.issubdtype(off.dtype, np.integer):
        raise ValueError(f"offsets must be a 1D int array (n_polygons + 1,), got {off.shape}")
    off = off.astype(np.int64)
    sizes = np.diff(off)
    if off[0] != 0 or off[-1] != len(points) or (sizes.size and sizes.min() < 3):
        raise ValueError(
            f"offsets must start at 0, end at n_vertices = {len(points)} and give polygons of "
            f">= 3 vertices; got offsets[0] = {off[0]}, offsets[-1] = {off[-1]}, "
            f"min size = {sizes.min() if sizes.size else None}"
        )
    n_poly = sizes.size

    # Runs of equal vertex count: [starts[r], stops[r]) in polygon indices.
    change = np.flatnonzero(np.diff(sizes)) + 1
    starts = np.concatenate([[0], change]).astype(np.int64)
    stops = np.concatenate([change, [n_poly]]).astype(np.int64)
    runs = [(int(a), int(b)) for a, b in zip(starts, stops, strict=True)]
    cells = []
    for start, stop in runs:
        # With no polygons there is one empty run; meshio needs at least one cell block to
        # write cell data, so it becomes an empty triangle block.
        k = int(sizes[start]) if stop > start else 3
        # Vertices of one polygon are contiguous in the CSR layout.
        conn = off[start:stop, None] + np.arange(k, dtype=np.int64)
        cells.append(meshio.CellBlock(_FIXED_TYPES.get(k, "polygon"), conn))

    cdata = {}
    for name, values in cell_data.items():
        a = _field(values, n_poly, f"cell_data[{name!r}]")
        cdata[str(name)] = [a[s:e] for s, e in runs]

    mesh = meshio.Mesh(
        points, cells, point_data=_point_fields(point_data, len(points)), cell_data=cdata
    )
    _write_mesh(path, mesh, empty=len(points) == 0)


def write_point_frame(
    path: str | os.PathLike,
    points: np.ndarray,
    point_data: Mapping[str, np.ndarray],
) -> None:
    """Write a point set (e.g. contact points) as one VTU file of vertex cells, atomically.

    Parameters
    ----------
    path : str or os.PathLike
        Output ``.vtu`` file; its folder must exist.
    points : array_like, shape (n_points, 2)
        Point world coordinates in m (z = 0 is added); (n_points, 3) is accepted. May be empty
        (shape (0, 2)): a valid VTU file with no points is still written, so a time series has a
        frame at every time even when there are no contacts.
    point_data : mapping of str to array_like, each of shape (n_points,) or (n_points, k)
        Per-point data in SI units (e.g. ``"force"`` in N/m, a 2-vector padded to 3).

    Raises
    ------
    ValueError
        If an array has the wrong shape or dtype.

    Notes
    -----
    ``meshio.read`` (5.3) cannot read VTU files with zero cells back, although VTK and ParaView
    can: a frame without points is written uncompressed with one empty ``VTK_POLY_VERTEX``
    cell, which meshio reads as no points and no cells (see ``_one_empty_cell``).
    """
    import meshio

    p = np.asarray(points, dtype=np.float64)
    if p.size == 0 and p.ndim != 2:
        p = p.reshape(0, 2)  # accept [] or np.empty(0) for "no contacts"
    p = _points3d(p, "points")
    n = len(p)
    cells = [meshio.CellBlock("vertex", np.arange(n, dtype=np.int64)[:, None])]
    mesh = meshio.Mesh(p, cells, point_data=_point_fields(point_data, n))
    _write_mesh(path, mesh, empty=n == 0)


def write_line_frame(
    path: str | os.PathLike,
    points: np.ndarray,
    cell_data: Mapping[str, np.ndarray],
) -> None:
    """Write line segments (e.g. RBSM bonds) as one VTU file of line cells, atomically.

    Parameters
    ----------
    path : str or os.PathLike
        Output ``.vtu`` file; its folder must exist.
    points : array_like, shape (2 n_lines, 2)
        Segment ends in m: line *k* joins points 2k and 2k + 1.
    cell_data : mapping of str to array_like, each of shape (n_lines,) or (n_lines, k)
        Per-line data in SI units (e.g. ``"normal_force"`` in N/m).
    """
    import meshio

    p = _points3d(np.asarray(points, dtype=np.float64).reshape(-1, 2), "points")
    n = len(p) // 2
    conn = np.arange(2 * n, dtype=np.int64).reshape(n, 2)
    cdata = {str(k): [_field(v, n, f"cell_data[{k!r}]")] for k, v in cell_data.items()}
    mesh = meshio.Mesh(p, [meshio.CellBlock("line", conn)], cell_data=cdata)
    _write_mesh(path, mesh, empty=n == 0)


def write_pvd(
    path: str | os.PathLike,
    entries: Sequence[tuple[float, str | os.PathLike] | tuple[float, str | os.PathLike, int]],
) -> None:
    """Write a ParaView collection (``.pvd``) that makes a time series of VTU frames, atomically.

    Parameters
    ----------
    path : str or os.PathLike
        Output ``.pvd`` file.
    entries : sequence of (time, file) or (time, file, part)
        Simulated time in s and the frame's path relative to the folder of `path` (written with
        forward slashes). An optional integer ``part`` (default 0) lets several files share one
        time step, e.g. blocks as part 0 and contacts as part 1.

    Raises
    ------
    ValueError
        If a time is not finite or an entry is malformed.
    """
    root = ET.Element("VTKFile", type="Collection", version="0.1", byte_order="LittleEndian")
    collection = ET.SubElement(root, "Collection")
    for i, entry in enumerate(entries):
        if len(entry) not in (2, 3):
            raise ValueError(f"pvd entry {i} must be (time, file) or (time, file, part): {entry!r}")
        t = float(entry[0])
        if not math.isfinite(t):
            raise ValueError(f"pvd entry {i}: time must be finite, got {t}")
        part = int(entry[2]) if len(entry) == 3 else 0
        file = entry[1]
        # PurePath.as_posix turns a Windows path into the forward-slash form ParaView expects
        # everywhere; plain strings are written as given.
        rel = pathlib.PurePath(file).as_posix() if isinstance(file, os.PathLike) else str(file)
        # repr(float) is the shortest text that reads back as the same time.
        ET.SubElement(collection, "DataSet", timestep=repr(t), group="", part=str(part), file=rel)
    ET.indent(root)
    data = ET.tostring(root, encoding="utf-8", xml_declaration=True)
    atomic_write_bytes(path, data + b"\n")


# The bytes write_pvd ends every non-empty collection with; PvdSeries appends before them.
_PVD_TAIL = b"  </Collection>\n</VTKFile>\n"
_ATTR_ESCAPES = {"&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;", "\n": "&#10;"}
_ATTR_ESCAPES |= {"\r": "&#13;", "\t": "&#09;"}


def _pvd_line(t: float, file: str, part: int = 0) -> bytes:
    """One ``DataSet`` line exactly as :func:`write_pvd` writes it (ElementTree's escaping)."""
    t = float(t)
    if not math.isfinite(t):
        raise ValueError(f"pvd entry: time must be finite, got {t}")
    rel = "".join(_ATTR_ESCAPES.get(c, c) for c in str(file))
    return (f'    <DataSet timestep="{t!r}" group="" part="{int(part)}" file="{rel}" />\n').encode()


class PvdSeries:
    """A ParaView collection that grows by one frame at a time in O(1).

    Rewriting the whole ``.pvd`` at every frame costs O(n) per frame, O(n²) per run (5 000
    frames: minutes). Here :meth:`append` writes the new ``DataSet`` line and the closing tags
    over the old closing tags, in place: the bytes that extend the file are written first and
    cut off again if that fails (a full disk leaves the old, complete file), then the old tail
    is overwritten, which needs no new space. The file always equals what :func:`write_pvd`
    writes for the same entries. A process killed in the middle of an append can leave a
    broken file; ``--resume`` rewrites it from the checkpoint (:meth:`rewrite`, atomic).

    Parameters
    ----------
    path : path
        The ``.pvd`` file.
    """

    def __init__(self, path):
        self.path = pathlib.Path(path)
        self.entries: list[tuple[float, str]] = []

    def rewrite(self, entries) -> None:
        """Replace the file by one listing ``entries`` ((time, file) pairs), atomically."""
        self.entries = [(float(t), str(f)) for t, f in entries]
        write_pvd(self.path, self.entries)

    def append(self, t: float, file: str) -> None:
        """Add one frame (time in s, file relative to the ``.pvd``'s folder)."""
        line = _pvd_line(t, file)
        if not self.entries or not self._append_in_place(line):
            self.rewrite([*self.entries, (t, file)])
            return
        self.entries.append((float(t), str(file)))

    def _append_in_place(self, line: bytes) -> bool:
        try:
            fd = os.open(self.path, os.O_RDWR | getattr(os, "O_BINARY", 0))
        except FileNotFoundError:
            return False
        try:
            size = os.lseek(fd, 0, os.SEEK_END)
            n = len(_PVD_TAIL)
            if size < n:
                return False
            os.lseek(fd, size - n, os.SEEK_SET)
            if os.read(fd, n) != _PVD_TAIL:
                return False  # not the file we wrote: rewrite it whole
            data = line + _PVD_TAIL
            try:
                _write_all(fd, size, data[n:])  # at the end: the file grows by len(line)
            except BaseException:
                with contextlib.suppress(OSError):
                    os.ftruncate(fd, size)
                raise
            _write_all(fd, size - n, data[:n])  # over the old closing tags: no new space
        finally:
            os.close(fd)
        return True


def _write_all(fd: int, offset: int, data: bytes) -> None:
    """Write all of ``data`` at ``offset`` (unbuffered: an error leaves nothing pending)."""
    os.lseek(fd, offset, os.SEEK_SET)
    view = memoryview(data)
    while view:
        view = view[os.write(fd, view) :]
