"""Tests of the output layer: atomic files, history/summary, VTU/PVD, progress bar, figures."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from rockdem.core.errors import RockdemError
from rockdem.io import progress as progress_mod
from rockdem.io.atomic import (
    atomic_open,
    atomic_savez,
    atomic_write_bytes,
    atomic_write_text,
    prepare_output_dir,
)
from rockdem.io.progress import Progress
from rockdem.io.results import read_history_csv, write_history_csv, write_summary_json
from rockdem.io.vtk import write_point_frame, write_polygon_frame, write_pvd
from rockdem.viz.figures import plot_blocks, plot_history

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def _bits(a):
    """Bit pattern of a float64 array, so that -0.0 != 0.0 and NaN == NaN compare as stored."""
    return np.ascontiguousarray(a, dtype=np.float64).view(np.int64)


def _regular_polygon(n, center, radius=1.0):
    """(n, 2) vertices of a counter-clockwise regular n-gon in m."""
    a = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    return np.column_stack([center[0] + radius * np.cos(a), center[1] + radius * np.sin(a)])


def _csr(polygons):
    """CSR (vertices, offsets) from a list of (n_k, 2) arrays."""
    offsets = np.concatenate([[0], np.cumsum([len(p) for p in polygons])]).astype(np.int64)
    return np.concatenate(polygons).astype(np.float64), offsets


# --------------------------------------------------------------------------------- atomic


def test_atomic_open_keeps_old_file_when_body_raises(tmp_path):
    target = tmp_path / "history.csv"
    target.write_text("old content\n")
    with pytest.raises(RuntimeError, match="boom"):
        with atomic_open(target, "w") as f:
            f.write("new, half-written")
            raise RuntimeError("boom")
    assert target.read_text() == "old content\n"
    assert os.listdir(tmp_path) == ["history.csv"]  # no temporary file left behind


def test_atomic_open_replaces_file_with_normal_permissions(tmp_path):
    target = tmp_path / "out.txt"
    target.write_text("old")
    with atomic_open(target, "w") as f:
        f.write("new")
    assert target.read_text() == "new"
    assert os.listdir(tmp_path) == ["out.txt"]
    # mkstemp makes 0600 files; outputs must get the ordinary umask-based mode instead.
    mask = os.umask(0o022)
    os.umask(mask)
    assert target.stat().st_mode & 0o777 == 0o666 & ~mask


def test_atomic_open_refuses_read_and_append_modes(tmp_path):
    for mode in ("r", "a", "w+", "rb"):
        with pytest.raises(ValueError, match="mode"):
            with atomic_open(tmp_path / "x", mode):
                pass


def test_atomic_write_text_bytes_and_savez(tmp_path):
    atomic_write_text(tmp_path / "a.txt", "é\nline\n")
    assert (tmp_path / "a.txt").read_bytes() == "é\nline\n".encode()
    atomic_write_bytes(tmp_path / "b.bin", b"\x00\x01")
    assert (tmp_path / "b.bin").read_bytes() == b"\x00\x01"
    x = np.array([0.1 + 0.2, -0.0, np.nan])
    atomic_savez(tmp_path / "checkpoint_3", x=x, step=np.int64(3))
    # Written exactly under the given name (np.savez would append ".npz").
    with np.load(tmp_path / "checkpoint_3") as z:
        assert np.array_equal(_bits(z["x"]), _bits(x))
        assert z["step"] == 3
    assert sorted(os.listdir(tmp_path)) == ["a.txt", "b.bin", "checkpoint_3"]


def test_prepare_output_dir_removes_previous_outputs_only(tmp_path):
    """A folder rockdem did not write (no manifest) is refused as it is; with overwrite only
    the files carrying rockdem's output names (and its own temporaries) are replaced: the
    user's notes.tmp, crash.tmp, folders and files in frames/ stay (issue 21 item 2)."""
    out = tmp_path / "run"
    (out / "frames" / "sub").mkdir(parents=True)
    (out / "frames" / "blocks_0000.vtu").write_text("x")
    (out / "frames" / "sub" / "deep.vtu").write_text("x")
    (out / "frames" / "photo.jpg").write_text("mine")
    for name in (
        "history.csv",
        "summary.json",
        "figure.png",
        "checkpoint.npz",
        ".history.csv.abc12345.tmp",
    ):
        (out / name).write_text("old")
    for name in ("notes.txt", "notes.tmp", "crash.tmp", "checkpoint_0010.npz", "checkpoint.txt"):
        (out / name).write_text("mine")
    (out / "my_analysis").mkdir()
    (out / "my_analysis" / "history.csv").write_text("mine too")
    before = sorted(os.listdir(out))

    with pytest.raises(RockdemError, match="did not write.*--overwrite"):
        prepare_output_dir(out)
    assert sorted(os.listdir(out)) == before  # refused: nothing touched

    result = prepare_output_dir(out, overwrite=True)

    assert result == out
    assert [n for n in sorted(os.listdir(out)) if not n.startswith(".")] == [
        "checkpoint.txt",
        "checkpoint_0010.npz",
        "crash.tmp",
        "frames",
        "my_analysis",
        "notes.tmp",
        "notes.txt",
    ]
    assert sorted(os.listdir(out / "frames")) == ["photo.jpg", "sub"]
    assert (out / "notes.txt").read_text() == "mine"
    assert (out / "my_analysis" / "history.csv").read_text() == "mine too"


def test_prepare_output_dir_keep_and_creation(tmp_path):
    out = tmp_path / "a" / "b"
    assert prepare_output_dir(out) == out
    assert (out / "frames").is_dir()
    (out / "history.csv").write_text("old")
    (out / "frames" / "f.vtu").write_text("old")
    prepare_output_dir(out, keep=True)
    assert (out / "history.csv").exists() and (out / "frames" / "f.vtu").exists()

    not_a_dir = tmp_path / "file"
    not_a_dir.write_text("x")
    with pytest.raises(RockdemError, match="not a folder"):
        prepare_output_dir(not_a_dir)


def test_prepare_output_dir_does_not_follow_frames_symlink(tmp_path):
    elsewhere = tmp_path / "precious"
    elsewhere.mkdir()
    (elsewhere / "data.vtu").write_text("keep")
    out = tmp_path / "run"
    out.mkdir()
    try:
        (out / "frames").symlink_to(elsewhere, target_is_directory=True)
    except OSError:
        pytest.skip("symlinks not available")
    with pytest.raises(RockdemError, match="'frames'"):
        prepare_output_dir(out)
    prepare_output_dir(out, overwrite=True)
    assert (elsewhere / "data.vtu").read_text() == "keep"
    assert (out / "frames").is_dir() and not (out / "frames").is_symlink()


# --------------------------------------------------------------------------------- results

# Values a lossy float format would change: rounding, tiny, subnormal, signed zero, non-finite.
SPECIAL = [
    0.1 + 0.2,
    1e-300,
    -0.0,
    5e-324,
    1.0 / 3.0,
    np.nan,
    np.inf,
    -np.inf,
    1.7976931348623157e308,
]


def test_history_csv_round_trip_is_bit_exact(tmp_path):
    rng = np.random.default_rng(42)
    names = ["b0", "wall, left", 'quote "q"', "100%", "#3", " padded "]
    times = np.array([0.0, 0.1, 0.1 + 0.2, 1e-300])
    columns = {
        "ux": rng.standard_normal((4, 6)) * 1e-3,
        "uy": rng.standard_normal((4, 6)) * 10.0 ** rng.integers(-300, 300, (4, 6)),
        "n_contacts": rng.integers(0, 5, (4, 6)),
    }
    columns["ux"].flat[: len(SPECIAL)] = SPECIAL
    path = tmp_path / "history.csv"
    write_history_csv(path, times, names, columns)

    lines = path.read_text().splitlines()
    assert lines[0] == "time,block,ux,uy,n_contacts"
    assert len(lines) == 1 + 4 * 6
    assert lines[1].startswith("0,b0,0.30000000000000004,")
    assert lines[2].startswith('0,"wall, left",1e-300,')
    assert lines[3].startswith('0,"quote ""q""",-0,')

    t, n, c = read_history_csv(path)
    assert np.array_equal(_bits(t), _bits(times))
    assert n == names
    assert list(c) == ["ux", "uy", "n_contacts"]
    for key, values in columns.items():
        assert c[key].shape == (4, 6)
        assert np.array_equal(_bits(c[key]), _bits(values.astype(np.float64))), key


def test_history_csv_time_major_order_and_edge_cases(tmp_path):
    path = tmp_path / "h.csv"
    write_history_csv(path, [0.0, 1.0], ["a", "b"], {"x": [[1, 2], [3, 4]]})
    rows = path.read_text().splitlines()[1:]
    assert rows == ["0,a,1", "0,b,2", "1,a,3", "1,b,4"]

    # A time recorded twice must not confuse the reader.
    write_history_csv(path, [0.5, 0.5], ["a", "b"], {"x": [[1, 2], [3, 4]]})
    t, n, c = read_history_csv(path)
    assert t.tolist() == [0.5, 0.5] and n == ["a", "b"] and c["x"].tolist() == [[1, 2], [3, 4]]

    write_history_csv(path, np.empty(0), ["a"], {"x": np.empty((0, 1))})
    assert path.read_text() == "time,block,x\n"
    t, n, c = read_history_csv(path)
    assert t.shape == (0,) and n == [] and c["x"].shape == (0, 0)

    with pytest.raises(ValueError, match="unique"):
        write_history_csv(path, [0.0], ["a", "a"], {"x": [[1, 2]]})
    with pytest.raises(ValueError, match="shape"):
        write_history_csv(path, [0.0], ["a", "b"], {"x": [[1, 2, 3]]})
    with pytest.raises(ValueError, match="line break"):
        write_history_csv(path, [0.0], ["a\nb"], {"x": [[1]]})


def test_history_csv_many_blocks_uses_all_names(tmp_path):
    # More blocks than one formatting chunk, to exercise the chunked writer.
    n_b = 9000
    names = [f"blk{i}" for i in range(n_b)]
    values = np.arange(2 * n_b, dtype=np.float64).reshape(2, n_b) * 0.1
    path = tmp_path / "h.csv"
    write_history_csv(path, [0.0, 1.0], names, {"v": values})
    t, n, c = read_history_csv(path)
    assert n == names
    assert np.array_equal(_bits(c["v"]), _bits(values))


def test_summary_json_converts_numpy_and_nan(tmp_path):
    summary = {
        "case": "slope",
        "n_blocks": np.int64(12),
        "dt": np.float32(0.5),
        "converged": np.bool_(True),
        "max_disp": np.float64(np.nan),
        "ratio": float("inf"),
        "centroid": np.array([1.5, np.nan]),
        "ids": np.arange(3, dtype=np.int32),
        "nested": {"list": [np.float64(1e-300), (np.int8(-1), None)]},
        "out": tmp_path / "run",
    }
    path = tmp_path / "summary.json"
    write_summary_json(path, summary)
    text = path.read_text()
    assert "NaN" not in text and "Infinity" not in text
    data = json.loads(text)
    assert list(data) == list(summary)  # key order kept
    assert data["n_blocks"] == 12 and isinstance(data["n_blocks"], int)
    assert data["dt"] == 0.5 and data["converged"] is True
    assert data["max_disp"] is None and data["ratio"] is None
    assert data["centroid"] == [1.5, None]
    assert data["ids"] == [0, 1, 2]
    assert data["nested"] == {"list": [1e-300, [-1, None]]}
    assert data["out"] == str(tmp_path / "run")
    assert text.startswith('{\n  "case": "slope",')  # indent=2

    with pytest.raises(TypeError, match="nested"):
        write_summary_json(path, {"nested": {"bad": object()}})
    assert json.loads(path.read_text())["case"] == "slope"  # old file untouched


# --------------------------------------------------------------------------------- VTK


def test_vtu_triangle_square_hexagon_round_trip(tmp_path):
    meshio = pytest.importorskip("meshio")
    square = np.array([[3.0, 0.0], [4.0, 0.0], [4.0, 1.0], [3.0, 1.0]])
    polygons = [_regular_polygon(3, (0.0, 0.0)), square, _regular_polygon(6, (6.0, 0.5))]
    vertices, offsets = _csr(polygons)
    cell_data = {
        "displacement": np.array([0.1 + 0.2, -0.0, 1e-300]),
        "velocity": np.array([[1.0, 2.0], [3.0, 4.0], [5.0, 6.0]]),
        "fixed": np.array([True, False, True]),
        "block_id": np.arange(3, dtype=np.int64),
    }
    point_data = {"vertex_id": np.arange(len(vertices))}
    path = tmp_path / "blocks_0000.vtu"
    write_polygon_frame(path, vertices, offsets, cell_data, point_data)
    assert os.listdir(tmp_path) == ["blocks_0000.vtu"]

    mesh = meshio.read(path)
    assert mesh.points.shape == (13, 3)
    assert np.array_equal(mesh.points[:, :2], vertices)
    assert np.all(mesh.points[:, 2] == 0.0)
    assert [(b.type, b.data.shape) for b in mesh.cells] == [
        ("triangle", (1, 3)),
        ("quad", (1, 4)),
        ("polygon", (1, 6)),
    ]
    conn = np.concatenate([b.data.ravel() for b in mesh.cells])
    assert np.array_equal(conn, np.arange(13))  # vertex order (counter-clockwise) kept

    def cells(name):
        return np.concatenate(mesh.cell_data[name])

    assert np.array_equal(_bits(cells("displacement")), _bits(cell_data["displacement"]))
    vel = cells("velocity")
    assert vel.shape == (3, 3)
    assert np.array_equal(vel[:, :2], cell_data["velocity"]) and np.all(vel[:, 2] == 0.0)
    assert cells("fixed").tolist() == [1, 0, 1]
    assert cells("block_id").tolist() == [0, 1, 2]
    assert np.array_equal(mesh.point_data["vertex_id"], np.arange(13))


def test_vtu_keeps_polygon_order_for_mixed_sizes(tmp_path):
    meshio = pytest.importorskip("meshio")
    sizes = [3, 6, 6, 3, 5, 4, 7, 5]
    polygons = [_regular_polygon(k, (3.0 * i, 0.0)) for i, k in enumerate(sizes)]
    vertices, offsets = _csr(polygons)
    path = tmp_path / "mixed.vtu"
    write_polygon_frame(path, vertices, offsets, {"id": np.arange(len(sizes), dtype=float)})
    mesh = meshio.read(path)
    assert [len(row) for b in mesh.cells for row in b.data] == sizes
    assert np.concatenate(mesh.cell_data["id"]).tolist() == list(range(len(sizes)))

    with pytest.raises(ValueError, match="offsets"):
        write_polygon_frame(path, vertices, np.array([0, 2, len(vertices)]), {})
    with pytest.raises(ValueError, match="shape"):
        write_polygon_frame(path, vertices, offsets, {"bad": np.zeros(3)})


def test_point_frame_round_trip_and_empty(tmp_path):
    meshio = pytest.importorskip("meshio")
    pts = np.array([[0.0, 1.0], [2.0, 3.0]])
    force = np.array([[10.0, -5.0], [0.0, 1e6]])
    write_point_frame(tmp_path / "contacts.vtu", pts, {"force": force, "gap": np.zeros(2)})
    mesh = meshio.read(tmp_path / "contacts.vtu")
    assert np.array_equal(mesh.points[:, :2], pts)
    assert mesh.cells[0].type == "vertex" and mesh.cells[0].data.ravel().tolist() == [0, 1]
    assert np.array_equal(mesh.point_data["force"][:, :2], force)

    empty = tmp_path / "contacts_empty.vtu"
    write_point_frame(empty, np.zeros((0, 2)), {"force": np.zeros((0, 2))})
    # meshio 5.3 cannot read zero-cell VTU files back: an empty frame holds one empty
    # VTK_POLY_VERTEX cell (valid VTK, draws nothing), which meshio skips.
    root = ET.parse(empty).getroot()
    assert root.get("type") == "UnstructuredGrid"
    piece = root.find("UnstructuredGrid/Piece")
    assert piece.get("NumberOfPoints") == "0" and piece.get("NumberOfCells") == "1"
    names = {d.get("Name") for d in piece.iter("DataArray")}
    assert {"Points", "connectivity", "offsets", "types", "force"} <= names
    mesh = meshio.read(empty)
    assert mesh.points.shape == (0, 3) and mesh.point_data["force"].shape == (0, 3)
    assert sum(len(c.data) for c in mesh.cells) == 0


def test_pvd_lists_entries(tmp_path):
    entries = [(0.0, "frames/blocks_0000.vtu"), (0.1 + 0.2, "frames/blocks_0001.vtu")]
    write_pvd(tmp_path / "blocks.pvd", entries + [(0.3, "frames/contacts & more.vtu", 1)])
    root = ET.parse(tmp_path / "blocks.pvd").getroot()
    assert root.tag == "VTKFile" and root.get("type") == "Collection"
    datasets = root.findall("Collection/DataSet")
    assert [(float(d.get("timestep")), d.get("file")) for d in datasets] == entries + [
        (0.3, "frames/contacts & more.vtu")
    ]
    assert [d.get("part") for d in datasets] == ["0", "0", "1"]
    with pytest.raises(ValueError, match="finite"):
        write_pvd(tmp_path / "bad.pvd", [(float("nan"), "a.vtu")])


# --------------------------------------------------------------------------------- progress


def test_progress_disabled_in_ci_and_without_tty(monkeypatch, capsys):
    monkeypatch.setenv("CI", "true")
    with Progress(10.0, enabled=True) as p:
        p.update(5.0)
    assert not p.enabled
    monkeypatch.delenv("CI")
    with Progress(10.0) as p:  # stderr is captured by pytest, not a terminal
        p.update(5.0)
    assert not p.enabled
    assert capsys.readouterr().err == ""


def test_progress_delay_and_display(monkeypatch, capsys):
    monkeypatch.delenv("CI", raising=False)
    with Progress(10.0, enabled=True) as p:  # finishes well within the 3 s delay
        for k in range(1, 11):
            p.update(float(k))
    assert capsys.readouterr().err == ""

    monkeypatch.setattr(progress_mod, "_DELAY_S", 0.0)
    with pytest.raises(RuntimeError):
        with Progress(2.0, enabled=True, description="case") as p:
            p.update(0.5)
            p.update(0.25)  # going back is ignored
            p.update(1.0)
            raise RuntimeError("solver failed")
    err = capsys.readouterr().err
    assert "case" in err and "t = 1/2 s" in err
    assert p._bar is None  # closed on the exception


# --------------------------------------------------------------------------------- figures


def test_plot_blocks_writes_png(tmp_path):
    polygons = [
        np.array([[x, y], [x + 0.9, y], [x + 0.9, y + 0.9], [x, y + 0.9]])
        for y in range(3)
        for x in range(4)
    ]
    polygons.append(_regular_polygon(6, (5.5, 1.0), 0.5))
    vertices, offsets = _csr(polygons)
    n = len(polygons)
    disp = np.linspace(0.0, 0.02, n)
    final = vertices + np.repeat(np.column_stack([disp, -0.5 * disp]), np.diff(offsets), axis=0)
    fixed = np.zeros(n, dtype=bool)
    fixed[:4] = True
    path = tmp_path / "figure.png"
    plot_blocks(path, vertices, offsets, final, offsets, disp, title="test", fixed=fixed)
    data = path.read_bytes()
    assert data.startswith(PNG_SIGNATURE) and len(data) > 5000
    assert os.listdir(tmp_path) == ["figure.png"]

    plot_blocks(path, vertices, offsets, vertices, offsets, np.zeros(n))  # nothing moved
    assert path.read_bytes().startswith(PNG_SIGNATURE)


def test_plot_history_writes_png(tmp_path):
    t = np.linspace(0.0, 1.0, 20)
    path = tmp_path / "history.png"
    plot_history(path, t, {"b1": t**2, "b2": np.sin(t)}, ylabel="displacement (m)")
    assert path.read_bytes().startswith(PNG_SIGNATURE)
    with pytest.raises(ValueError, match="shape"):
        plot_history(path, t, {"bad": t[:-1]})


def test_importing_output_modules_is_light():
    code = (
        "import sys, rockdem.io.atomic, rockdem.io.results, rockdem.io.vtk, "
        "rockdem.io.progress, rockdem.viz.figures; "
        "heavy = [m for m in ('matplotlib', 'meshio', 'tqdm') if m in sys.modules]; "
        "assert not heavy, heavy"
    )
    subprocess.run(
        [sys.executable, "-c", code], check=True, cwd=os.path.dirname(__file__) + "/../.."
    )


def test_resume_folder_drops_temporaries_of_a_killed_write_and_keeps_outputs(tmp_path):
    """A SIGKILL during an atomic write leaves ``.name.XXXXXXXX.tmp`` behind; the folder of a
    resumed run (keep=True) loses exactly those, never an output nor a user's file."""
    from rockdem.io.atomic import TMP_SUFFIX, prepare_output_dir

    prepare_output_dir(tmp_path)  # a rockdem folder (with its manifest)
    frames = tmp_path / "frames"
    outputs = [tmp_path / "history.partial.csv", frames / "blocks_0000.vtu", tmp_path / "x.txt"]
    outputs += [tmp_path / "notes.tmp", tmp_path / f".notes.txt.ab12cd34{TMP_SUFFIX}"]
    leftovers = [
        frames / f".blocks_0001.vtu.ab12cd34{TMP_SUFFIX}",
        tmp_path / f".summary.json.q1w2e3r4{TMP_SUFFIX}",
    ]
    for p in outputs + leftovers:
        p.write_text("x")
    prepare_output_dir(tmp_path, keep=True)
    assert all(p.exists() for p in outputs)
    assert not any(p.exists() for p in leftovers)
