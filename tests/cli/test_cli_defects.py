"""The command line and its outputs as a user meets them (issue 19 items 1, 2, 4-7, 10, 11;
issue 21 item 9): every solver through `rockdem run`, `rockdem fos` argument order, frames that
read back, the progress bar between output events, the compile notice, size limits, the
shipped validation scripts."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import rockdem
from rockdem import cli, validate
from rockdem.cli import main
from rockdem.core.errors import SceneError
from rockdem.runner import runner

ROOT = Path(__file__).resolve().parents[2]
CASES = ROOT / "cases"

# A bonded cantilever (static RBSM): 16 quad cells clamped at the left, a tip load.
RBSM_SCENE = """
[scene]
name = "cantilever"
dim = 2
[[material]]
name = "rock"
density = 2500.0
young = 1e9
poisson = 0.0
[[material]]
name = "steel"
density = 7800.0
[[block]]
name = "clamp"
material = "steel"
vertices = [[-1.0, -0.5], [0.0, -0.5], [0.0, 1.5], [-1.0, 1.5]]
fixed = true
[[mesh]]
name = "c"
material = "rock"
region = [[0.0, 0.0], [4.0, 0.0], [4.0, 1.0], [0.0, 1.0]]
cells = "quad"
size = 0.5
[[bond]]
name = "rock"
between = ["rock", "rock"]
law = "kawai"
plane = "stress"
[[bond]]
name = "clamp"
between = ["rock", "steel"]
plane = "stress"
[[load]]
name = "tip"
force = [[0.0, 0.0, 0.0], [1.0, 0.0, -1000.0]]
on = "edges"
region = [[3.99, -0.1], [4.1, -0.1], [4.1, 1.1], [3.99, 1.1]]
[solver]
method = "rbsm"
duration = 1.0
[output]
interval = 0.5
figure = false
"""


def _short(case: str, folder: Path, duration: float, extra: str = "") -> Path:
    text = (CASES / f"{case}.toml").read_text(encoding="utf-8")
    text = text.replace("duration = 2.0", f"duration = {duration}")
    text = text.replace("[output]\n", f"[output]\n{extra}")
    path = folder / f"{case}.toml"
    path.write_text(text, encoding="utf-8")
    return path


# ------------------------------------------------------------------ 19.1: every method, CLI
@pytest.mark.parametrize("method", ["dem", "dda", "rbsm"])
def test_rockdem_run_prints_the_summary_of_every_method(tmp_path, capsys, method):
    """`rockdem run` on a scene of each solver exits 0 and prints its summary (RBSM crashed
    with KeyError 'dt_ratio' after writing its outputs); the reported time is the scene's
    duration exactly (19.10: it was 1.999999999999919 for a 2 s run)."""
    if method == "dem":
        path, duration = _short("sliding_block", tmp_path, 0.2), 0.2
    elif method == "dda":
        path, duration = _short("v1_incline_dda", tmp_path, 0.05), 0.05
    else:
        path, duration = tmp_path / "cantilever.toml", 1.0
        path.write_text(RBSM_SCENE, encoding="utf-8")
    out = tmp_path / "out"
    code = main(["run", str(path), "--out", str(out), "--no-progress"])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    assert "Traceback" not in captured.err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["solver"] == method and summary["status"] == "completed"
    assert summary["time"] == duration  # exact: outputs hit their times
    text = captured.out
    assert f"completed at t = {duration:.6g} s after {summary['steps']} steps" in text
    assert f"blocks = {summary['n_blocks']}" in text and f"outputs in {out}/" in text
    assert "accuracy: " in text
    if method == "rbsm":
        assert f"bonds = {summary['n_bonds']} ({summary['bonds_intact']} intact" in text
        assert "external work = " in text
    else:
        assert "dt/dt_crit = " in text and "energy residual = " in text
        assert "max overlap / block size = " in text
    # the last history row is at the duration too
    last = (out / "history.csv").read_text().splitlines()[-1]
    assert float(last.split(",")[0]) == duration


# ------------------------------------------------------------------ 19.7: fos argument order
@pytest.mark.parametrize(
    "argv, joints",
    [
        (["fos", "--joints", "plane", "SCENE"], ["plane"]),
        (["fos", "SCENE", "--joints", "plane"], ["plane"]),
        (["fos", "--joints", "a", "b", "SCENE", "--tolerance", "0.02"], ["a", "b"]),
        (["fos", "--joints", "a", "--joints", "b", "SCENE"], ["a", "b"]),
        (["fos", "SCENE"], None),
    ],
)
def test_fos_options_before_or_after_the_scene(monkeypatch, argv, joints):
    scene = str(CASES / "v2_planar_slide.toml")
    seen = {}

    def fake_fos(args):
        seen.update(scene=args.scene, joints=args.joints)
        return 0

    monkeypatch.setattr(cli, "_fos", fake_fos)
    assert main([scene if a == "SCENE" else a for a in argv]) == 0
    assert seen == {"scene": scene, "joints": joints}


def test_fos_without_a_scene_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["fos", "--joints", "plane"])
    assert exc.value.code == 2
    assert "required: scene" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["fos", "--joints", str(CASES / "v2_planar_slide.toml")])
    assert "at least one joint NAME" in capsys.readouterr().err


# ------------------------------------------------------------------ 19.6: frames read back
def test_every_frame_of_a_run_reads_back_with_meshio(tmp_path):
    """The sliding block's first frame has no contact (the block starts at zero overlap):
    meshio raised IndexError on it. Every blocks/contacts frame must read back."""
    import meshio

    path = _short("sliding_block", tmp_path, 0.1, "frame_interval = 0.02\nfigure = false\n")
    # as placed, so that the first frame has no contact (the default settled start presses the
    # block onto the incline before t = 0)
    text = path.read_text(encoding="utf-8").replace("[solver]\n", '[solver]\nstart = "as-placed"\n')
    path.write_text(text, encoding="utf-8")
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out), "--quiet", "--no-progress"]) == 0
    frames = sorted((out / "frames").glob("*.vtu"))
    contact_points = []
    for f in frames:
        mesh = meshio.read(f)
        assert np.all(np.isfinite(mesh.points)), f.name
        if f.name.startswith("contacts_"):
            contact_points.append(len(mesh.points))
            assert set(mesh.point_data) >= {"force", "normal", "gap", "state"}
            for values in mesh.point_data.values():
                assert len(values) == len(mesh.points)
        else:
            assert len(np.concatenate(mesh.cell_data["displacement"])) == 2
    assert len(contact_points) == 6
    assert contact_points[0] == 0 and max(contact_points) > 0  # an empty frame was read


def test_empty_point_and_line_frames_read_back(tmp_path):
    import meshio

    from rockdem.io.vtk import write_line_frame, write_point_frame

    write_point_frame(tmp_path / "p.vtu", np.zeros((0, 2)), {"force": np.zeros((0, 2))})
    mesh = meshio.read(tmp_path / "p.vtu")
    assert mesh.points.shape == (0, 3) and mesh.point_data["force"].shape == (0, 3)
    assert sum(len(c.data) for c in mesh.cells) == 0
    write_line_frame(tmp_path / "l.vtu", np.zeros((0, 2)), {"normal_force": np.zeros(0)})
    mesh = meshio.read(tmp_path / "l.vtu")
    assert mesh.points.shape == (0, 3) and sum(len(c.data) for c in mesh.cells) == 0


# ------------------------------------------------------------------ 19.5: progress bar
@pytest.mark.parametrize("method", ["dem", "dda"])
def test_progress_moves_between_output_events(tmp_path, monkeypatch, method):
    """With one output interval for the whole run, the bar used to move once, at the end; it
    now follows simulated time from inside the chunk loop."""
    import rockdem.io.progress as P

    monkeypatch.delenv("CI", raising=False)
    import rockdem.solvers.dda.driver as dda
    import rockdem.solvers.dem.driver as dem

    monkeypatch.setattr(P, "UPDATE_EVERY_S", 0.0)  # pause after every chunk...
    monkeypatch.setattr(dem, "CHUNK_SECONDS", 0.0)  # ... of 16 DEM steps
    monkeypatch.setattr(dda, "_WALL_CHUNK_S", 0.0)  # ... of one DDA step
    seen = []
    monkeypatch.setattr(P.Progress, "update", lambda self, t: seen.append(float(t)))
    case = "sliding_block" if method == "dem" else "v1_incline_dda"
    duration = 0.2 if method == "dem" else 0.05
    path = _short(case, tmp_path, duration)
    sc = rockdem.load_scene(path)
    sc.output.interval = duration
    plain = runner.run(sc)
    res = runner.run(sc, progress=True)
    inside = sorted({t for t in seen if 0.0 < t < duration})
    assert len(inside) >= 3, seen
    # pausing for the bar changes no result
    assert np.array_equal(res.final_positions, plain.final_positions)


def test_progress_prints_on_a_zero_width_terminal(monkeypatch):
    """tqdm trims every line to nothing when the terminal reports 0 columns."""
    import fcntl
    import pty
    import struct
    import termios

    import rockdem.io.progress as P

    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 0, 0, 0, 0))
    stream = os.fdopen(slave, "w", buffering=1)
    monkeypatch.delenv("CI", raising=False)
    monkeypatch.setattr(P, "_DELAY_S", 0.0)
    monkeypatch.setattr(sys, "stderr", stream)
    try:
        with P.Progress(2.0, enabled=True) as bar:
            for t in (0.5, 1.0, 2.0):
                bar.update(t)
        stream.flush()
        os.set_blocking(master, False)
        text = os.read(master, 65536).decode()
    finally:
        stream.close()
        os.close(master)
    assert "100%" in text and "2.0/2.0" in text


# ------------------------------------------------------------------ 19.4: compile notice
def test_compile_notice_reports_compilation_once_and_is_silent_when_cached():
    import io

    from numba import njit

    from rockdem._compile_notice import CompileNotice

    @njit(cache=False)
    def inner(x):
        return x + 1.0

    @njit(cache=False)
    def outer(x):
        return inner(x) * 2.0

    buf = io.StringIO()
    with CompileNotice(stream=buf, every_s=0.0) as notice:
        assert outer(1.0) == 4.0
        assert outer(2.0) == 6.0  # compiled already: no event
    text = buf.getvalue()
    assert text.count("compiling kernels (first run only") == 1
    assert notice.compiled == 2  # outer and inner
    assert "2 functions compiled" in text and "kernels compiled: 2 functions" in text
    buf = io.StringIO()
    with CompileNotice(stream=buf, every_s=0.0) as notice:
        outer(3.0)
    assert buf.getvalue() == "" and notice.compiled == 0


# ------------------------------------------------------------------ 21.9: size limits, DDA chunks
def _jointed(spacing: float, size: float = 100.0) -> rockdem.Scene:
    from helpers import coulomb

    return rockdem.Scene(
        scene=rockdem.SceneInfo(name="grid", gravity=(0.0, -9.81)),
        materials=[rockdem.Material(name="rock", density=2500.0)],
        joints=[coulomb()],
        domain=rockdem.Domain(
            material="rock",
            vertices=[[0.0, 0.0], [size, 0.0], [size, size], [0.0, size]],
            fixed_blocks=("block1",),
        ),
        jointsets=[
            rockdem.JointSet(joint="j", angle=10.0, spacing=spacing, origin=(0.1, 0.1)),
            rockdem.JointSet(joint="j", angle=80.0, spacing=spacing, origin=(0.1, 0.1)),
        ],
        solver=rockdem.Solver(method="dem", duration=0.01),
    )


def test_predicted_block_count_bounds_the_cut():
    """The prediction made before cutting is an upper estimate of the real count, within 2x
    for two persistent sets."""
    from rockdem.model.limits import predicted_blocks
    from rockdem.model.model import build_model

    sc = _jointed(1.0, size=8.0)
    n = build_model(sc).blocks.n_blocks
    assert n <= predicted_blocks(sc) <= 2.0 * n


def test_a_domain_cut_into_millions_of_blocks_is_refused_at_once(tmp_path):
    sc = _jointed(0.05)  # 2000 x 2000 lines: ~4e6 blocks (GEOS bad_alloc before)
    t0 = time.perf_counter()
    with pytest.raises(SceneError) as err:
        runner.run(sc, out=tmp_path / "out")
    assert time.perf_counter() - t0 < 5.0
    msg = str(err.value)
    assert "e+06 blocks" in msg and "spacing = 0.05 m" in msg
    assert "--allow-large" in msg and "allow_large=True" in msg
    assert not (tmp_path / "out").exists()  # refused before anything was written


def test_a_run_of_1e12_steps_is_refused_with_its_cause(tmp_path, capsys):
    path = _short("sliding_block", tmp_path, 2.0)
    # Each value within its physical bounds (docs/scene-format.md, "Bounds"; density = 1e-12
    # is refused by them on its own), together ~3e8 steps.
    text = path.read_text().replace("density = 2500.0", "density = 0.1")
    path.write_text(text.replace("kn = 1e10", "kn = 1e14").replace("ks = 1e10", "ks = 1e14"))
    assert main(["run", str(path), "--out", str(tmp_path / "out"), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1
    assert str(path) in err and "time steps" in err and "density" in err
    assert "--allow-large" in err


def test_limits_can_be_overridden():
    from rockdem.model.limits import MAX_STEPS, check_steps

    with pytest.raises(SceneError):
        check_steps(2.0, 2.0 / MAX_STEPS / 10, "dem")
    check_steps(2.0, 2.0 / MAX_STEPS / 10, "dem", allow_large=True)
    check_steps(2.0, 2.0 / MAX_STEPS, "dem")  # at the limit: runs


def test_dda_first_wall_chunk_is_one_step(tmp_path, monkeypatch):
    """DDA assumed 1 ms per step before measuring: the first deadline-watching chunk was 200
    steps (minutes on a 2 500-block model). It is now one step, then measured."""
    from rockdem.model.model import build_model
    from rockdem.solvers import make_solver
    from rockdem.solvers.dda.state import PAUSED

    model = build_model(rockdem.load_scene(_short("v1_incline_dda", tmp_path, 0.05)))
    make_solver(model).advance(0.01)  # compiled (or loaded from the cache) before timing
    s = make_solver(model)
    import rockdem.solvers.dda.driver as dda

    assert s.advance(0.05, pause_wall=time.perf_counter()) == PAUSED
    assert s.steps == 1 and s._step_s > 0.0
    # the next chunk is sized from the measured step: 20 steps' worth of wall time
    monkeypatch.setattr(dda, "_WALL_CHUNK_S", 20.0 * s._step_s)
    assert s.advance(0.05, pause_wall=time.perf_counter()) == PAUSED
    assert s.steps == 21


# ------------------------------------------------------------------ 19.2: DDA early resume
def _settling_grid() -> rockdem.Scene:
    """A 4 m x 4 m domain cut by two sets (10° and 100°, 1 m) on a fixed base, under DDA: the
    26 pieces settle into 205 contacts by step 100, more than a fresh solver's buffer (172)."""
    joint = {"law": "coulomb", "kn": 1e10, "ks": 1e10, "friction": 30.0}
    return rockdem.scene_from_dict(
        {
            "scene": {"name": "grid", "gravity": [0.0, -9.81]},
            "material": [{"name": "rock", "density": 2600.0, "young": 1e10, "poisson": 0.25}],
            "joint": [{"name": "j", **joint}, {"name": "d", "between": ["rock", "rock"], **joint}],
            "block": [
                {
                    "name": "base",
                    "material": "rock",
                    "fixed": True,
                    "vertices": [[-1.0, -1.0], [5.0, -1.0], [5.0, 0.0], [-1.0, 0.0]],
                }
            ],
            "domain": {"material": "rock", "vertices": [[0, 0], [4, 0], [4, 4], [0, 4]]},
            "jointset": [
                {"joint": "j", "angle": 10.0, "spacing": 1.0, "origin": [0.0, 0.0]},
                {"joint": "j", "angle": 100.0, "spacing": 1.0, "origin": [0.0, 0.0]},
            ],
            "solver": {"method": "dda", "duration": 3.0},
        }
    )


def test_dda_restores_a_checkpoint_with_more_contacts_than_a_fresh_buffer():
    """restore_state copied the checkpoint's contact count into isim before growing the
    buffers, then copied that many rows out of the smaller fresh buffer (ValueError: could not
    broadcast (172,7) into (205,7)). A checkpoint taken early (step 100) must resume bit for
    bit."""
    from rockdem.model.model import build_model
    from rockdem.solvers import make_solver
    from rockdem.solvers.dda.state import PAUSED

    model = build_model(_settling_grid())
    a = make_solver(model)
    fresh_capacity = a.buf.capacity
    assert a.advance(3.0, pause_step=100) == PAUSED and a.steps == 100
    state = a.checkpoint_state()
    assert len(state["cint"]) > fresh_capacity  # the path that failed
    b = make_solver(model)
    b.restore_state(state)
    assert a.advance(3.0, pause_step=300) == PAUSED
    assert b.advance(3.0, pause_step=300) == PAUSED
    assert np.array_equal(a.bs, b.bs) and a.time == b.time


# ------------------------------------------------------------------ 19.11: shipped validation
def test_the_build_ships_the_validation_scripts_and_cases(tmp_path):
    """`rockdem validate` after a plain install: the wheel carries validation/ and cases/
    under rockdem/_data, and find_validation_dir finds them without a checkout."""
    if not (ROOT / "setup.py").is_file():
        pytest.skip("not a source checkout")
    src = tmp_path / "src"
    src.mkdir()
    for name in ("setup.py", "pyproject.toml", "README.md", "MANIFEST.in"):
        shutil.copy2(ROOT / name, src / name)
    for folder in ("rockdem", "validation", "cases"):
        shutil.copytree(ROOT / folder, src / folder, ignore=shutil.ignore_patterns("__pycache__"))
    lib = tmp_path / "lib"
    subprocess.run(
        [sys.executable, "setup.py", "-q", "build_py", "--build-lib", str(lib)],
        cwd=src, check=True, capture_output=True,
    )  # fmt: skip
    data = lib / "rockdem" / "_data"
    for name, (script, _, _) in validate.SUITES.items():
        assert (data / "validation" / f"{script}.py").is_file(), name
    assert (data / "validation" / "common.py").is_file()
    for case in CASES.glob("*.toml"):
        assert (data / "cases" / case.name).is_file(), case.name
    env = dict(os.environ, PYTHONPATH=str(lib))
    env.pop("ROCKDEM_VALIDATION_DIR", None)
    found = subprocess.run(
        [sys.executable, "-c", "import rockdem.validate as v; print(v.VALIDATION_DIR)"],
        cwd=tmp_path, env=env, check=True, capture_output=True, text=True,
    ).stdout.strip()  # fmt: skip
    assert Path(found) == (data / "validation").resolve()


# ------------------------------------------------------------------ 19.12: verdict counts
def test_a_row_with_a_numpy_value_outside_tolerance_is_counted(monkeypatch, capsys):
    """The verdict counted `passed is False`; with a numpy obtained value `passed` was a
    numpy.bool_, so such a row printed (FAIL) but was not counted (7 diagnostics reported for
    8 printed) — and a gating row would not have failed the run."""

    def rows(m, full):
        return [
            m.Check("gating", 1.0, np.float64(1.5), 0.01),
            m.Check("diagnostic", 0.0, np.float64(3.0), 0.2, "max", gate=False),
        ]

    monkeypatch.setattr(validate, "SUITES", {"fake": ("common", "stand-in", rows)})
    assert main(["validate"]) == 1
    out = capsys.readouterr().out
    assert "0/1 gating rows within tolerance; 1 diagnostic row(s) outside" in out


def test_a_closed_pipe_is_not_a_traceback(tmp_path):
    """`rockdem validate --list | head -1`: the reader goes away before the output is written
    (here: the pipe is closed before the command has even imported rockdem)."""
    env = dict(os.environ, PYTHONPATH=str(Path(rockdem.__file__).parents[1]))
    proc = subprocess.Popen(
        [sys.executable, "-m", "rockdem.cli", "validate", "--list"],
        cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
    )  # fmt: skip
    proc.stdout.close()
    err = proc.stderr.read().decode()
    proc.wait(timeout=120)
    proc.stderr.close()
    assert "Traceback" not in err and "BrokenPipeError" not in err, err
    assert proc.returncode == 1
