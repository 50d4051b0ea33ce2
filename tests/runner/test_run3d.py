"""3D runs through the runner: history columns, VTK polyhedron and contact frames (read back
with meshio), the .pvd series, the figure, the summary and the CLI printout.

The runner is driven by :class:`RigidMotionSolver`, a solver of the protocol whose blocks move
by a known rigid motion (constant velocity v and spin ω, world frame: c(t) = c0 + v t,
R(t) = exp(t [ω]×) R0), so every output can be compared with a closed form: the history to
1e-12, the frame vertices with the corners of the scene file moved by the same motion. Runs
with the 3D DEM are in :mod:`test_cases3d` once the solver is registered.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import rockdem
from rockdem.cli import main
from rockdem.core import methods
from rockdem.core.codes import FREE, OK
from rockdem.runner.results import HISTORY_COLUMNS_3D
from rockdem.solvers.base import Solver

SCENE = """\
[scene]
name = "spin3d"
dim = 3
gravity = [0.0, 0.0, -9.81]

[[material]]
name = "rock"
density = 2000.0

[[joint]]
name = "j"
law = "coulomb"
kn = 1e8
ks = 1e8
friction = 30.0

[[block]]
name = "base"
material = "rock"
fixed = true
vertices = [[-3, -3, -1], [3, -3, -1], [3, 3, -1], [-3, 3, -1],
            [-3, -3, 0], [3, -3, 0], [3, 3, 0], [-3, 3, 0]]

[[block]]
name = "cube"
material = "rock"
vertices = [[0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1], [0, 0, 2], [1, 0, 2], [1, 1, 2], [0, 1, 2]]
velocity = [0.2, -0.1, 0.3]
omega = [0.0, 0.0, 1.5]

[[block]]
name = "wedge"
material = "rock"
vertices = [[2, 0, 1], [3, 0, 1], [2, 1, 1], [2, 0, 2]]
velocity = [0.0, 0.0, 0.0]
omega = [0.4, -0.3, 0.2]

[solver]
method = "dem"
duration = 0.5

[output]
interval = 0.1
frame_interval = 0.25
contacts = true
"""

V = {"cube": np.array([0.2, -0.1, 0.3]), "wedge": np.zeros(3)}
W = {"cube": np.array([0.0, 0.0, 1.5]), "wedge": np.array([0.4, -0.3, 0.2])}


class RigidMotionSolver(Solver):
    """Free blocks in a prescribed rigid motion (their model velocity0), fixed ones at rest;
    two contact points with known vectors. Exact at every time."""

    method = "dem"

    def __init__(self, model):
        self.model = model
        b = model.blocks
        self.time, self.steps, self.dt = 0.0, 0, 1e-3
        self.compute_seconds = 0.0
        self.c0 = b.centroid.copy()
        self.r0 = Rotation.from_quat(b.orientation[:, [1, 2, 3, 0]])
        self.v = model.velocity0[:, :3] * (b.kind == FREE)[:, None]
        self.w = model.velocity0[:, 3:] * (b.kind == FREE)[:, None]
        self.pos = np.zeros((b.n_blocks, 7))
        self.vmid = np.concatenate([self.v, self.w], axis=1)
        self.pos0 = self.c0.copy()
        self._place()

    def _place(self) -> None:
        t = self.time
        self.pos[:, :3] = self.c0 + self.v * t
        r = Rotation.from_rotvec(self.w * t) * self.r0
        self.pos[:, 3:] = r.as_quat()[:, [3, 0, 1, 2]]

    def advance(self, t_target, max_dt=None, *, pause_step=None, pause_wall=None):
        self.steps += max(int(round((t_target - self.time) / self.dt)), 0)
        self.time = t_target
        self._place()
        return OK

    def state_columns(self):
        return {"speed": np.linalg.norm(self.vmid[:, :3], axis=1)}

    def contacts(self):
        return {
            "point": np.array([[0.5, 0.5, 1.0], [2.2, 0.2, 1.0]]),
            "normal": np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]]),
            "force": np.array([[1.0, 2.0, 3.0], [0.0, 0.0, 5.0]]),
            "gap": np.array([-1e-4, 0.0]),
        }

    def energy(self):
        return {"residual": 1e-3, "relative_residual": 2e-6}

    def ledger(self):
        return {"dt": self.dt}

    def failure_message(self, status):
        return ""


@pytest.fixture
def fake_3d(monkeypatch):
    dem = methods.METHODS["dem"]
    if 3 not in dem.dims:
        monkeypatch.setitem(
            methods.METHODS, "dem", dataclasses.replace(dem, solver_class_3d="unregistered:X")
        )
    monkeypatch.setattr("rockdem.runner.runner.make_solver", RigidMotionSolver)


def _scene(tmp_path):
    path = tmp_path / "spin3d.toml"
    path.write_text(SCENE)
    return rockdem.load_scene(path)


def _moved_corners(scene, name: str, t: float) -> np.ndarray:
    """The corners of block ``name`` in the scene file, moved by its rigid motion to ``t``
    (rotation about the centroid)."""
    block = next(b for b in scene.blocks if b.name == name)
    x0 = np.array(block.vertices, float)
    c0 = x0.mean(axis=0)  # the centroid, for a cube and for a tetrahedron
    r = Rotation.from_rotvec(W[name] * t)
    return c0 + V[name] * t + r.apply(x0 - c0)


def _sorted_rows(a: np.ndarray) -> np.ndarray:
    return a[np.lexsort(np.round(a, 9).T[::-1])]


def test_history_of_a_3d_run(tmp_path, fake_3d):
    scene = _scene(tmp_path)
    result = rockdem.run(scene, out=tmp_path / "out")
    h = result.history
    assert list(h.columns) == [*HISTORY_COLUMNS_3D, "speed"]
    np.testing.assert_allclose(h.time, [0.0, 0.1, 0.2, 0.3, 0.4, 0.5], atol=1e-15)
    cube = h["cube"]
    c0 = np.array([0.5, 0.5, 1.5])
    for k, c in enumerate("xyz"):
        np.testing.assert_allclose(cube[c], c0[k] + V["cube"][k] * h.time, rtol=0, atol=1e-12)
    np.testing.assert_allclose(
        np.linalg.norm(V["cube"]) * h.time, h.displacement("cube"), atol=1e-12
    )
    for k, c in enumerate(("wx", "wy", "wz")):
        np.testing.assert_allclose(h["wedge"][c], W["wedge"][k], atol=0)
    q = np.stack([h["wedge"][c] for c in ("qw", "qx", "qy", "qz")], axis=1)
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-14)
    # The base is fixed: at rest in every row.
    assert np.all(h["base"]["vz"] == 0.0) and np.all(h["base"]["z"] == h["base"]["z"][0])
    # history.csv: the same columns, in order, after time and block.
    header = (tmp_path / "out" / "history.csv").read_text().splitlines()[0]
    assert header == "time,block," + ",".join([*HISTORY_COLUMNS_3D, "speed"])
    # Result: the final poses (n, 7), world coordinates.
    assert result.final_positions.shape == (3, 7)
    np.testing.assert_allclose(result.final_positions[1, :3], c0 + 0.5 * V["cube"], atol=1e-12)
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["dim"] == 3 and summary["n_blocks"] == 3 and summary["status"] == "completed"


def test_vtk_frames_of_a_3d_run(tmp_path, fake_3d):
    import meshio

    scene = _scene(tmp_path)
    rockdem.run(scene, out=tmp_path / "out")
    frames = tmp_path / "out" / "frames"
    pvd = (frames / "series.pvd").read_text()
    assert pvd.count("<DataSet") == 3 and 'timestep="0.5"' in pvd  # t = 0, 0.25, 0.5
    assert (frames / "contacts.pvd").read_text().count("<DataSet") == 3
    model = rockdem.model.model.build_model(scene)
    for k, t in enumerate((0.0, 0.25, 0.5)):
        mesh = meshio.read(frames / f"blocks_{k:04d}.vtu")
        types = [c.type for c in mesh.cells]
        assert types == ["polyhedron4", "polyhedron8"]  # grouped by vertex count, ascending
        piece = np.concatenate(mesh.cell_data["piece_id"])
        block = np.concatenate(mesh.cell_data["block_id"])
        np.testing.assert_array_equal(piece, [2, 0, 1])
        np.testing.assert_array_equal(block, model.blocks.piece_block[piece])
        cells = [cell for c in mesh.cells for cell in c.data]
        for name, cell in zip((model.blocks.names[b] for b in block), cells, strict=True):
            ids = np.unique(np.concatenate(cell))
            if name == "base":
                continue
            got = _sorted_rows(mesh.points[ids])
            np.testing.assert_allclose(
                got, _sorted_rows(_moved_corners(scene, name, t)), atol=1e-12
            )
        disp = np.concatenate(mesh.cell_data["displacement"])
        np.testing.assert_allclose(disp[block == 1], [V["cube"] * t], atol=1e-12)
        assert np.concatenate(mesh.cell_data["quaternion"]).shape == (3, 4)
        contacts = meshio.read(frames / f"contacts_{k:04d}.vtu")
        np.testing.assert_array_equal(contacts.points, [[0.5, 0.5, 1.0], [2.2, 0.2, 1.0]])
        np.testing.assert_array_equal(contacts.point_data["force"][0], [1.0, 2.0, 3.0])
        np.testing.assert_array_equal(contacts.point_data["gap"], [-1e-4, 0.0])


def test_figure_of_a_3d_run(tmp_path, fake_3d):
    rockdem.run(_scene(tmp_path), out=tmp_path / "out")
    png = (tmp_path / "out" / "figure.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 20_000


def test_cli_prints_a_3d_summary(tmp_path, fake_3d, capsys):
    path = tmp_path / "spin3d.toml"
    path.write_text(SCENE.replace("contacts = true", "contacts = false\nfigure = false"))
    assert main(["run", str(path), "--out", str(tmp_path / "out"), "--no-progress"]) == 0
    out = capsys.readouterr().out
    assert "spin3d: completed at t = 0.5 s" in out
    assert "energy residual = 0.001 J (2e-06 of the largest term)" in out
    assert not (tmp_path / "out" / "frames" / "contacts.pvd").exists()


def test_far_away_3d_run_writes_world_coordinates(tmp_path, fake_3d):
    """A scene at UTM-like coordinates: the solver works about the local origin, the history
    and the frames are in world coordinates (origin added back)."""
    import meshio

    text = SCENE
    offset = np.array([4.0e5, 6.1e6, 300.0])
    scene = rockdem.scene_from_dict(__import__("tomllib").loads(text))
    for b in scene.blocks:
        b.vertices = tuple(tuple(np.add(p, offset)) for p in b.vertices)
    result = rockdem.run(scene, out=tmp_path / "out")
    h = result.history
    c0 = np.array([0.5, 0.5, 1.5]) + offset
    for k, c in enumerate("xyz"):
        np.testing.assert_allclose(h["cube"][c], c0[k] + V["cube"][k] * h.time, rtol=0, atol=1e-8)
    mesh = meshio.read(tmp_path / "out" / "frames" / "blocks_0002.vtu")
    block = np.concatenate(mesh.cell_data["block_id"])
    cube = [cell for c in mesh.cells for cell in c.data][int(np.flatnonzero(block == 1)[0])]
    got = _sorted_rows(mesh.points[np.unique(np.concatenate(cube))])
    want = _sorted_rows(_moved_corners(scene, "cube", 0.5))
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-8)


# ------------------------------------------------------------------ the 3D cases with the DEM

CASES = __import__("pathlib").Path(__file__).resolve().parents[2] / "cases"


def _case(name: str, duration: float, interval: float):
    scene = rockdem.load_scene(CASES / f"{name}.toml")
    scene.solver.duration = duration
    scene.output.interval = interval
    return scene


def _along(h, block: str, direction) -> tuple[np.ndarray, np.ndarray]:
    """Displacement of ``block`` along the unit ``direction`` and its part across it (m)."""
    b = h[block]
    p = np.stack([b[c] - b[c][0] for c in "xyz"], axis=1)
    along = p @ direction
    return along, np.linalg.norm(p - along[:, None] * direction, axis=1)


def test_cube_on_incline_slides_down_dip():
    """V1 3D: the cube on the plane dipping 30° toward 090° (φ 20°) slides along the dip vector
    d = (cos 30°, 0, −sin 30°) with a = g (sin 30° − cos 30° tan 20°). From the equilibrium
    start the rigid solution holds: d(1 s) = ½ a to 1e-6 (V1 asks 1 %; measured 2.2e-12), and
    less than 1e-6 of it across the dip (measured 2e-13)."""
    result = rockdem.run(_case("cube_incline_3d", 1.0, 0.25))
    assert result.status == "completed"
    d = np.array([np.cos(np.radians(30.0)), 0.0, -0.5])
    a = 9.81 * (np.sin(np.radians(30.0)) - np.cos(np.radians(30.0)) * np.tan(np.radians(20.0)))
    along, across = _along(result.history, "cube", d)
    assert along[-1] == pytest.approx(0.5 * a * 1.0**2, rel=1e-6)
    assert across[-1] < 1e-6 * along[-1]
    assert abs(result.summary["energy"]["relative_residual"]) < 1e-3


def test_wedge_slides_along_the_line_of_intersection():
    """Hoek & Bray wedge (joints 60°/135° and 60°/225°, φ 35°): limit equilibrium gives
    N_A = N_B = 0.4 W, FS = 0.8 tan φ / sin ψ = 0.7232 with the plunge ψ = 50.77° of the line of
    intersection, and the wedge accelerates along it at a = g sin ψ (1 − FS): ½ a t² at 0.5 s to
    1e-6 (measured 1.9e-8); the motion stays on the line (< 1e-6 of it across, measured
    1.4e-11)."""
    na = rockdem.JointSet3D(joint="j", dip=60.0, dip_direction=135.0).normal
    nb = rockdem.JointSet3D(joint="j", dip=60.0, dip_direction=225.0).normal
    u = np.cross(na, nb)
    u = -u / np.linalg.norm(u) if u[2] > 0 else u / np.linalg.norm(u)  # downward
    g_perp = np.array([0.0, 0.0, -1.0]) - (-u[2]) * u
    n, *_ = np.linalg.lstsq(np.stack([na, nb], axis=1), -g_perp, rcond=None)
    np.testing.assert_allclose(n, [0.4, 0.4], atol=1e-12)  # reactions per unit weight
    psi = np.arcsin(-u[2])
    fs = n.sum() * np.tan(np.radians(35.0)) / np.sin(psi)
    assert fs == pytest.approx(0.72317, abs=1e-5)
    result = rockdem.run(_case("wedge_3d", 0.5, 0.25))
    along, across = _along(result.history, "wedge", u)
    a = 9.81 * np.sin(psi) * (1.0 - fs)
    assert along[-1] == pytest.approx(0.5 * a * 0.5**2, rel=1e-6)
    assert across[-1] < 1e-6 * along[-1]


def test_jointed_slope_runs(tmp_path):
    """The slope cut by three sets: 60 blocks, a short run (as placed) completes with an
    energy residual inside the accuracy ledger's "check" band (< 1e-2; measured 6.4e-3); every
    frame is a polyhedron per block and its points are finite."""
    import meshio

    result = rockdem.run(_case("jointed_slope_3d", 0.02, 0.01), out=tmp_path / "out")
    s = result.summary
    assert s["status"] == "completed" and s["n_blocks"] == 64 and s["n_free_blocks"] == 60
    assert abs(s["energy"]["relative_residual"]) < 1e-2
    mesh = meshio.read(tmp_path / "out" / "frames" / "blocks_0001.vtu")
    assert sum(len(c.data) for c in mesh.cells) == 64 and np.isfinite(mesh.points).all()
    contacts = meshio.read(tmp_path / "out" / "frames" / "contacts_0001.vtu")
    assert len(contacts.points) > 100 and contacts.point_data["normal"].shape[1] == 3


def test_interrupted_3d_run_resumes_to_the_same_outputs(tmp_path, monkeypatch):
    """A 3D run stopped (Ctrl-C) after its third checkpoint and resumed writes the same history,
    frames and state as the uninterrupted run, byte for byte."""
    import rockdem.io.checkpoint as ck

    scene = _case("cube_incline_3d", 0.1, 0.02)
    scene.output.checkpoint = rockdem.scene.Checkpoints(every_steps=50)
    scene.output.figure = False
    rockdem.run(scene, out=tmp_path / "ref")
    original = ck.write_checkpoint
    count = {"n": 0}

    def write_then_stop(*args, **kw):
        original(*args, **kw)
        count["n"] += 1
        if count["n"] == 3:
            raise KeyboardInterrupt

    monkeypatch.setattr(ck, "write_checkpoint", write_then_stop)
    with pytest.raises(KeyboardInterrupt):
        rockdem.run(scene, out=tmp_path / "cut")
    monkeypatch.setattr(ck, "write_checkpoint", original)
    assert not (tmp_path / "cut" / "history.csv").exists()
    result = rockdem.run(scene, out=tmp_path / "cut", resume=True)
    assert result.summary["resumed_from_step"] > 0
    for rel in ["history.csv", *(f"frames/{p.name}" for p in (tmp_path / "ref/frames").iterdir())]:
        assert (tmp_path / "ref" / rel).read_bytes() == (tmp_path / "cut" / rel).read_bytes(), rel
    a = ck.read_checkpoint(tmp_path / "ref" / ck.CHECKPOINT_FILE).solver
    b = ck.read_checkpoint(tmp_path / "cut" / ck.CHECKPOINT_FILE).solver
    for key in a:
        if key != "compute_seconds":
            assert np.array_equal(np.asarray(a[key]), np.asarray(b[key])), key


def test_fos_refuses_a_3d_scene(capsys):
    """Strength reduction is 2D so far: one error line, exit code 2, no traceback."""
    path = CASES / "cube_incline_3d.toml"
    assert main(["fos", str(path)]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and "2D scenes only" in err[0] and "dim = 3" in err[0], err


def test_section_of_a_cube_is_its_square():
    """The vertical section through a unit cube's centre is the unit square (the section of
    the figure's third panel): area 1 m², corners on the cube's edges."""
    scene = rockdem.load_scene(CASES / "cube_incline_3d.toml")
    model = rockdem.model.model.build_model(scene)
    b = model.blocks
    from rockdem.runner.writers3d import section_polygons, world_vertices3d

    pos = np.concatenate([b.centroid, b.orientation], axis=1)
    v = world_vertices3d(b, pos)
    polys = dict(section_polygons(b, v, b.centroid[1], np.array([0.0, 1.0, 0.0])))
    p = polys[1]
    # Shoelace area in the plane's own (x, z) coordinates: the plane is y = const.
    x, z = p[:, 0], p[:, 2]
    area = 0.5 * abs(np.dot(x, np.roll(z, -1)) - np.dot(z, np.roll(x, -1)))
    assert area == pytest.approx(1.0, rel=1e-9) and len(p) == 4
    np.testing.assert_allclose(p[:, 1], b.centroid[1, 1], atol=1e-12)
