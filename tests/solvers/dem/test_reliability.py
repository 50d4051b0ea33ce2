"""Reliability (issue 7): checkpoints and exact restart, blow-up handling, determinism, output
safety.

Exactness is checked bit for bit: history.csv bytes, frame bytes, and the solver state arrays of
the final checkpoints, compared through their bit patterns.
"""

from __future__ import annotations

import json
import os
import random
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from helpers import block, coulomb, rect, scene

import rockdem
from rockdem.cli import main
from rockdem.core import codes
from rockdem.core.errors import RockdemError, SceneError
from rockdem.core.layout import CG_GAP
from rockdem.io.checkpoint import (
    CHECKPOINT_FILE,
    HISTORY_PARTIAL,
    HistoryAppender,
    read_checkpoint,
    scene_fingerprint,
)
from rockdem.io.results import read_history_csv, write_history_csv
from rockdem.model.model import build_model
from rockdem.runner import runner
from rockdem.runner.runner import EXECUTION_FIELDS
from rockdem.solvers import make_solver
from rockdem.solvers.dem import state as S
from rockdem.solvers.dem.step import UNSTABLE

CASES = Path(__file__).resolve().parents[3] / "cases"


# ------------------------------------------------------------------------------ helpers
def _same_bits(a, b) -> bool:
    """Arrays equal bit for bit (-0.0 != 0.0, NaN == NaN when stored alike)."""
    a, b = np.atleast_1d(np.asarray(a)), np.atleast_1d(np.asarray(b))
    if a.shape != b.shape or a.dtype != b.dtype:
        return False
    if a.dtype.kind in "fc":
        return np.array_equal(a.view(np.uint8), b.view(np.uint8))
    return np.array_equal(a, b)


def _assert_same_state(sa: dict, sb: dict, skip=("compute_seconds",)) -> None:
    assert set(sa) == set(sb)
    for key in sa:
        if key in skip:
            continue
        assert _same_bits(sa[key], sb[key]), f"state '{key}' differs"


def _summary_without_execution(path: Path) -> tuple[dict, list[str]]:
    """summary.json without the execution fields, as a dict and as its text lines."""
    text = path.read_text(encoding="utf-8")
    data = json.loads(text)
    lines = [ln for ln in text.splitlines() if not any(f'"{f}"' in ln for f in EXECUTION_FIELDS)]
    return {k: v for k, v in data.items() if k not in EXECUTION_FIELDS}, lines


def _frames(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted((folder / "frames").iterdir())}


def _stack(**kw):
    """Three blocks stacked on a fixed base (1 m blocks, kn = 1e9), gravity, no damping."""
    blocks = [block("base", rect(-2, -1, 4, 1), fixed=True)]
    blocks += [block(f"s{k}", rect(-0.5 + 0.1 * k, float(k), 1.0, 1.0)) for k in range(3)]
    return scene(blocks, **kw)


def _with_output_folder_checkpoints(sc, every_steps):
    sc.output.checkpoint = rockdem.scene.scene.Checkpoints(every_steps=every_steps)
    return sc


# ------------------------------------------------------------------------------ the solver protocol
def test_pausing_never_changes_the_results():
    """advance() paused every 7 steps, or at every chunk on a wall-clock deadline, gives the
    same state bit for bit as one uninterrupted advance (chunk boundaries are exact)."""
    sc = _stack(duration=0.05, joints=[coulomb(friction=20.0)])
    ref = make_solver(build_model(sc))
    assert ref.advance(0.05) == codes.OK
    by_steps = make_solver(build_model(sc))
    n_pauses = 0
    while (st := by_steps.advance(0.05, pause_step=by_steps.steps + 7)) == codes.PAUSED:
        n_pauses += 1
    assert st == codes.OK and n_pauses > 10
    by_wall = make_solver(build_model(sc))
    while (st := by_wall.advance(0.05, pause_wall=0.0)) == codes.PAUSED:
        pass
    assert st == codes.OK
    for s in (by_steps, by_wall):
        _assert_same_state(ref.checkpoint_state(), s.checkpoint_state())


def test_restore_state_continues_bit_for_bit_mid_interval():
    """A state taken mid-interval (paused at step 123) and restored into a fresh solver of the
    same model continues exactly like the original, through pair rebuilds and contact changes
    (a block sliding fast across a base)."""
    blocks = [
        block("base", rect(-5, -1, 10, 1), fixed=True),
        block("a", rect(-4, 0, 1, 0.5), velocity=[6.0, 0.0]),
        block("b", rect(-2, 0, 0.5, 0.5)),
    ]
    sc = scene(blocks, duration=0.3, joints=[coulomb(friction=20.0)])
    a = make_solver(build_model(sc))
    assert a.advance(0.3, pause_step=123) == codes.PAUSED
    state = a.checkpoint_state()
    b = make_solver(build_model(sc))
    b.restore_state(state)
    assert a.advance(0.3) == codes.OK and b.advance(0.3) == codes.OK
    assert a.isim[S.I_NREBUILDS] > 3
    _assert_same_state(a.checkpoint_state(), b.checkpoint_state())


def test_restore_state_refuses_another_model():
    a = make_solver(build_model(_stack()))
    other = make_solver(build_model(scene([block("x", rect(0, 0, 1, 1))])))
    with pytest.raises(rockdem.SolverError, match="n_blocks"):
        other.restore_state(a.checkpoint_state())


# ------------------------------------------------------------------------------ restart, in process
def test_resume_after_pause_checkpoints_gives_the_same_files(tmp_path, monkeypatch):
    """A run with a checkpoint every 40 steps, cut short by copying its folder at a
    mid-interval checkpoint, resumes to the same history, frames, summary and final state."""
    sc = _stack(duration=0.2, interval=0.02, joints=[coulomb(friction=20.0)])
    sc.output.contacts = True
    ref = tmp_path / "ref"
    runner.run(sc, out=ref)
    # Stop a copy of the run after its 5th checkpoint by raising from the checkpoint writer.
    cut = tmp_path / "cut"
    sc.output.checkpoint = rockdem.scene.scene.Checkpoints(every_steps=40)
    import rockdem.io.checkpoint as ck

    count = {"n": 0}
    original = ck.write_checkpoint

    def write_then_stop(*args, **kw):
        original(*args, **kw)
        count["n"] += 1
        if count["n"] == 5:
            raise KeyboardInterrupt

    monkeypatch.setattr(ck, "write_checkpoint", write_then_stop)
    with pytest.raises(KeyboardInterrupt):
        runner.run(sc, out=cut)
    monkeypatch.setattr(ck, "write_checkpoint", original)
    c = read_checkpoint(cut / CHECKPOINT_FILE)
    assert not c.run["finished"] and c.solver["interval_remaining"] > 0  # mid-interval
    assert (cut / HISTORY_PARTIAL).exists() and not (cut / "history.csv").exists()
    result = runner.run(sc, out=cut, resume=True)
    assert result.summary["resumed_from_step"] == 200
    _compare_runs(ref, cut)
    # The returned history (read back from the file, then continued) is the reference's.
    t, names, cols = read_history_csv(ref / "history.csv")
    assert _same_bits(result.history.time, t)
    for name in cols:
        assert _same_bits(result.history.columns[name], cols[name])


def _compare_runs(ref: Path, other: Path) -> None:
    assert (ref / "history.csv").read_bytes() == (other / "history.csv").read_bytes()
    assert _frames(ref) == _frames(other)
    da, la = _summary_without_execution(ref / "summary.json")
    db, lb = _summary_without_execution(other / "summary.json")
    assert da == db and la == lb
    ca, cb = read_checkpoint(ref / CHECKPOINT_FILE), read_checkpoint(other / CHECKPOINT_FILE)
    _assert_same_state(ca.solver, cb.solver)
    for key in ("next_event", "n_records", "history_bytes", "history_sha256", "finished"):
        assert ca.run[key] == cb.run[key], key
    assert not (other / HISTORY_PARTIAL).exists()


def test_resume_of_a_finished_run_rewrites_the_same_outputs(tmp_path):
    sc = _stack(duration=0.05)
    runner.run(sc, out=tmp_path / "a")
    runner.run(sc, out=tmp_path / "b")
    r = runner.run(sc, out=tmp_path / "b", resume=True)
    assert r.status == "completed"
    _compare_runs(tmp_path / "a", tmp_path / "b")


# ------------------------------------------------------------------------------ restart, SIGKILL
def _dem_restart_case(folder: Path) -> Path:
    """The jointed slope (43 blocks, damped), 0.8 s, a checkpoint every 500 steps."""
    text = (CASES / "jointed_slope.toml").read_text(encoding="utf-8")
    text = text.replace("duration = 2.0", "duration = 0.8")
    text = text.replace(
        "interval = 0.05",
        "interval = 0.05\nframe_interval = 0.2\nfigure = false\ncheckpoint = { every_steps = 500 }",
    )
    path = folder / "restart_dem.toml"
    path.write_text(text, encoding="utf-8")
    return path


def _dda_restart_case(folder: Path) -> Path:
    """The jointed slope (43 blocks) under DDA (E = 10 GPa, undamped: open–close iteration,
    Δt cuts and sliding on the joints), 3 s, a checkpoint every 100 steps."""
    text = (CASES / "jointed_slope.toml").read_text(encoding="utf-8")
    text = text.replace("density = 2600.0", "density = 2600.0\nyoung = 1e10\npoisson = 0.25")
    text = text.replace('method = "dem"', 'method = "dda"')
    text = text.replace("duration = 2.0", "duration = 3.0")
    text = text.replace('damping = { kind = "local", factor = 0.8 }\n', "")
    text = text.replace(
        "interval = 0.05",
        "interval = 0.05\nframe_interval = 0.5\nfigure = false\ncheckpoint = { every_steps = 100 }",
    )
    path = folder / "restart_dda.toml"
    path.write_text(text, encoding="utf-8")
    return path


#: One entry per solver: a function writing a scene file that runs a few seconds.
RESTART_CASES = [
    pytest.param(_dem_restart_case, id="dem"),
    pytest.param(_dda_restart_case, id="dda"),
]


#: When the subprocess is killed: "early" right after its first checkpoint (taken by wall time,
#: 0.3 s in, so that the next one is 0.3 s away and the kill lands before it), "late" at an
#: arbitrary moment after its third (step-count schedule of the case).
KILL_MOMENTS = ["early", "late"]


@pytest.fixture(scope="module")
def restart_reference(tmp_path_factory):
    """The uninterrupted run of a restart case, made once per case for both kill moments (the
    checkpoint schedule changes no output)."""
    done = {}

    def get(make_case) -> tuple[Path, Path]:
        """(scene file, reference output folder)"""
        if make_case not in done:
            folder = tmp_path_factory.mktemp("restart_ref")
            path = make_case(folder)
            ref = folder / "ref"
            # In process first: also fills the compiled-kernel cache the subprocess loads.
            assert main(["run", str(path), "--out", str(ref), "--no-progress", "--quiet"]) == 0
            done[make_case] = (path, ref)
        return done[make_case]

    return get


@pytest.mark.parametrize("moment", KILL_MOMENTS)
@pytest.mark.parametrize("make_case", RESTART_CASES)
def test_sigkill_then_resume_is_bit_for_bit(tmp_path, make_case, moment, restart_reference):
    """Restart equivalence: `rockdem run` killed with SIGKILL after its first checkpoint or
    later, then `--resume`d, gives the same history.csv, frames, summary (apart from execution
    fields) and final state as the uninterrupted run, bit for bit.

    Deterministic: the subprocess imports the very rockdem this test imported (PYTHONPATH, and
    a working directory without a ``rockdem/`` folder: ``python -m`` puts the working directory
    first on sys.path, so from the repository's root ``./rockdem`` would shadow an installed
    copy, whose kernels numba caches per source path), and the in-process run before it has
    compiled the kernels, so nothing is compiled against the clock (the subprocess says so on
    stderr when it compiles, which the test refuses)."""
    # The reference's scene file (summary.json names it); the early kill checkpoints by wall
    # time instead, which the scene check of --resume and every output ignore.
    path, ref = restart_reference(make_case)
    killed = tmp_path / "killed"
    original = path.read_text(encoding="utf-8")
    if moment == "early":
        text = re.sub(
            r"checkpoint = \{ every_steps = \d+ \}",
            "checkpoint = { every_seconds = 0.3 }",
            original,
        )
        assert text != original
        path.write_text(text, encoding="utf-8")
    try:
        _kill_resume_and_compare(path, ref, killed, moment)
    finally:
        path.write_text(original, encoding="utf-8")


def _kill_resume_and_compare(path: Path, ref: Path, killed: Path, moment: str) -> None:
    env = dict(os.environ, PYTHONPATH=str(Path(rockdem.__file__).parents[1]))
    work = killed.parent / "cwd"
    work.mkdir()
    proc = subprocess.Popen(
        [sys.executable, "-m", "rockdem.cli", "run", str(path), "--out", str(killed)],
        env=env,
        cwd=work,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    delay = 0.0
    try:
        deadline = time.monotonic() + 120.0
        need = 1 if moment == "early" else 3
        while True:
            if (killed / CHECKPOINT_FILE).exists():
                if (
                    need == 1
                    or read_checkpoint(killed / CHECKPOINT_FILE).run["checkpoints"] >= need
                ):
                    break
            assert proc.poll() is None, proc.stderr.read().decode()
            assert time.monotonic() < deadline, f"no checkpoint {need} after 120 s"
            time.sleep(0.0005)
        if moment == "late":
            delay = random.uniform(0.0, 0.2)  # an arbitrary moment after the third checkpoint
            time.sleep(delay)
        assert proc.poll() is None, "the run finished before the kill: make the case longer"
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
        err = proc.stderr.read().decode()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        proc.stderr.close()
    assert proc.returncode == -signal.SIGKILL
    assert "compiling kernels" not in err, f"the subprocess compiled the kernels: {err}"
    at_kill = read_checkpoint(killed / CHECKPOINT_FILE)
    where = (
        f"killed {moment} ({delay:.3f} s after checkpoint {at_kill.run['checkpoints']}), at "
        f"step {at_kill.solver['isim'][0]}"
    )
    assert not at_kill.run["finished"], where
    if moment == "early":
        assert at_kill.run["checkpoints"] == 1, where
    assert (killed / HISTORY_PARTIAL).exists() and not (killed / "history.csv").exists()
    assert main(["run", str(path), "--out", str(killed), "--no-progress", "--resume"]) == 0
    try:
        _compare_runs(ref, killed)
    except AssertionError as err:
        raise AssertionError(f"{where}: {err}") from None
    summary = json.loads((killed / "summary.json").read_text())
    # (isim[0] is the step counter in DEM's and DDA's layouts alike)
    assert summary["resumed_from_step"] == at_kill.solver["isim"][S.I_STEP] > 0


# ------------------------------------------------------------------------------ refusals
def test_resume_refuses_a_changed_scene_naming_the_key(tmp_path, capsys):
    path = tmp_path / "s.toml"
    text = (CASES / "sliding_block.toml").read_text(encoding="utf-8")
    path.write_text(text.replace("duration = 2.0", "duration = 0.05"), encoding="utf-8")
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out), "--quiet", "--no-progress"]) == 0
    # Comments, formatting and the checkpoint setting do not count...
    edited = path.read_text().replace("# V1", "#  V1") + "\n# note\n"
    edited = edited.replace("[output]\n", '[output]\ncheckpoint = "none"\n')
    path.write_text(edited)
    assert main(["run", str(path), "--out", str(out), "--resume", "--no-progress"]) == 0
    # ... a value does.
    path.write_text(edited.replace("friction = 20.0", "friction = 25.0"))
    before = sorted(os.listdir(out))
    assert main(["run", str(path), "--out", str(out), "--resume", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "different scene" in err and "[[joint]] 'incline' friction: 20.0 -> 25.0" in err
    assert str(path) in err
    assert sorted(os.listdir(out)) == before  # nothing removed by a refused resume


def test_resume_refuses_missing_checkpoint_and_other_version(tmp_path, monkeypatch):
    sc = _stack(duration=0.02)
    with pytest.raises(RockdemError, match="no checkpoint"):
        runner.run(sc, out=tmp_path / "empty", resume=True)
    runner.run(sc, out=tmp_path / "r")
    import rockdem.io.checkpoint as ck

    monkeypatch.setattr(ck, "__version__", "9.9.9")
    with pytest.raises(SceneError, match="written by rockdem 0.1.0, this is rockdem 9.9.9"):
        runner.run(sc, out=tmp_path / "r", resume=True)


def test_resume_refuses_a_tampered_history(tmp_path):
    sc = _stack(duration=0.02)
    runner.run(sc, out=tmp_path)
    h = tmp_path / "history.csv"
    h.write_text(h.read_text().replace("s0", "s9", 1))
    with pytest.raises(RockdemError, match="does not hold the history"):
        runner.run(sc, out=tmp_path, resume=True)
    assert h.exists() and not (tmp_path / HISTORY_PARTIAL).exists()  # left as it was


def test_scene_fingerprint_is_content_not_source():
    a = _stack()
    b = _stack()
    b.source = "elsewhere.toml"
    b.output.checkpoint = None
    assert scene_fingerprint(a)[0] == scene_fingerprint(b)[0]
    b.solver.duration = 0.2
    assert scene_fingerprint(a)[0] != scene_fingerprint(b)[0]


# ------------------------------------------------------------------------------ checkpoint keys
@pytest.mark.parametrize(
    "value,fragment",
    [
        ({}, "give 'every_seconds'"),
        ({"every_steps": 0}, "every_steps"),
        ({"every_steps": 2.5}, "every_steps"),
        ({"every_steps": True}, "every_steps"),
        ({"every_seconds": -1}, "every_seconds"),
        ({"every_second": 10}, "did you mean 'every_seconds'"),
        ("never", "'never'"),
        (5, 'must be "none" or a table'),
    ],
)
def test_checkpoint_key_errors(value, fragment):
    with pytest.raises(SceneError, match="output") as err:
        rockdem.Output(checkpoint=value)
    assert fragment in str(err.value)


def test_checkpoint_key_from_toml(tmp_path):
    text = (CASES / "sliding_block.toml").read_text(encoding="utf-8")
    path = tmp_path / "s.toml"
    path.write_text(text.replace("[output]\n", "[output]\ncheckpoint = { every_steps = 100 }\n"))
    assert rockdem.load_scene(path).output.checkpoint.every_steps == 100
    assert rockdem.Output().checkpoint.every_seconds == 60.0
    assert rockdem.Output(checkpoint="none").checkpoint is None


def test_no_checkpoint_file_with_checkpoint_none(tmp_path):
    sc = _stack(duration=0.02)
    sc.output.checkpoint = None
    runner.run(sc, out=tmp_path)
    assert not (tmp_path / CHECKPOINT_FILE).exists() and (tmp_path / "history.csv").exists()


# ------------------------------------------------------------------------------ blow-ups
def _run_tweaked(monkeypatch, sc, out, tweak):
    """runner.run with ``tweak(solver)`` applied right after the solver is built. The tweak
    is a state the run must start from, so the scene starts as placed (a settle would replace
    velocities and the step history)."""
    sc.solver.start = "as-placed"

    def make(model):
        s = make_solver(model)
        tweak(s)
        return s

    monkeypatch.setattr(runner, "make_solver", make)
    return runner.run(sc, out=out)


def _assert_last_good_state(out: Path, summary: dict) -> dict:
    """The checkpoint and the last VTK frame hold a finite state at the reported time."""
    import meshio

    c = read_checkpoint(out / CHECKPOINT_FILE)
    assert c.run["finished"] and c.run["status"] in UNSTABLE
    assert c.run["message"] == summary["message"]
    s = c.solver
    assert s["sim"][S.S_TIME] == summary["time"]
    for key in ("pos", "vel", "vmid", "cgeo", "chist"):
        assert np.all(np.isfinite(s[key])), key
    last = sorted((out / "frames").glob("blocks_*.vtu"))[-1]
    mesh = meshio.read(last)
    disp = np.concatenate(mesh.cell_data["displacement"])
    assert np.all(np.isfinite(disp))
    series = (out / "frames" / "series.pvd").read_text()
    assert f'file="{last.name}"' in series
    times, _, cols = read_history_csv(out / "history.csv")
    assert times[-1] == summary["time"] and np.all(np.isfinite(cols["x"]))
    return s


def test_dt_far_above_critical_stops_unstable_with_last_good_state(tmp_path, monkeypatch):
    """Δt = 10 × Δt_crit on a stack: the runaway kinetic energy check stops the run within a
    few steps; the checkpoint holds the state at the start of the failing step, which a replay
    to that step reproduces bit for bit."""
    sc = _stack(duration=0.05, interval=0.05)

    def big_dt(s):
        s.dt = 10.0 * s.dt_crit

    r = _run_tweaked(monkeypatch, sc, tmp_path, big_dt)
    assert r.status == "unstable"
    msg = r.summary["message"]
    assert "kinetic energy reached" in msg and "energy available" in msg
    assert "block 's" in msg
    assert float(re.search(r"dt/dt_crit = ([0-9.]+)", msg).group(1)) > 5.0
    s = _assert_last_good_state(tmp_path, r.summary)
    replay = make_solver(build_model(sc))
    big_dt(replay)
    n_fail = int(s["isim"][S.I_STEP])
    assert 0 < n_fail < 100
    # Advance through the same output events as the runner, pausing at the failing step.
    for t in runner.output_times(0.05, 0.05)[1:]:
        st = replay.advance(float(t), pause_step=n_fail)
        if st == codes.PAUSED or replay.steps == n_fail:
            break
    assert replay.steps == n_fail
    # Equal up to the pair-list rebuild the failing step may have begun with (a function of
    # the positions: the Verlet reference and pair list, and their counters).
    r_state = replay.checkpoint_state()
    rebuild = ("ref_pos", "pairs", "isim", "compute_seconds")
    _assert_same_state(r_state, s, skip=rebuild)
    # (and the failure's diagnostics: which block(s), buffer size needed)
    skip_i = (S.I_REBUILD, S.I_NPAIRS, S.I_NREBUILDS, S.I_BAD, S.I_BAD2, S.I_NEEDED)
    keep = [i for i in range(S.N_ISIM) if i not in skip_i]
    assert _same_bits(r_state["isim"][keep], s["isim"][keep])


def test_penalty_far_too_low_stops_on_runaway_overlap(tmp_path):
    """kn = 1e4 Pa/m under a 1 m block's weight (2.5e4 N/m, static overlap 2.5 m): the block
    sinks into the base until the overlap passes half its size; the message names both blocks.
    The state kept is the start of the step that found it: the first state past the limit
    (finite, readable)."""
    blocks = [block("base", rect(-2, -1, 4, 1), fixed=True), block("a", rect(-0.5, 0, 1, 1))]
    sc = scene(blocks, duration=2.0, interval=0.01, joints=[coulomb(kn=1e4, ks=1e4)])
    r = runner.run(sc, out=tmp_path)
    assert r.status == "unstable"
    msg = r.summary["message"]
    assert "overlap between blocks 'a' and 'base'" in msg or "'base' and 'a'" in msg
    assert "of the smaller block's size (limit 0.5)" in msg and "stiffness too low" in msg
    ratio = float(re.search(r"reached ([0-9.]+) of the smaller", msg).group(1))
    s = _assert_last_good_state(tmp_path, r.summary)
    # Kept: the first state past the limit (block 'a' is 1 m: overlap = 0.5 m − y).
    assert 0.5 - s["pos"][1, 1] == pytest.approx(ratio, rel=1e-2)
    # Its contact list is the last completed step's (detected one step earlier).
    assert -s["cgeo"][:, CG_GAP].min() <= 0.5 < ratio


def test_block_spawned_inside_another_stops_at_the_start(tmp_path, capsys):
    """A small block placed inside a big one (initial-overlap check bypassed): unstable at
    t = 0, message naming both blocks; the last good state is the initial one. Through the
    CLI: exit code 3 and the message on stderr."""
    blocks = [
        block("base", rect(-2, -1, 4, 1), fixed=True),
        block("big", rect(-1, 0, 2, 2)),
        block("inner", rect(-0.2, 0.6, 0.4, 0.4)),
    ]
    sc = scene(blocks, contact=rockdem.Contact(max_initial_overlap=100.0))
    r = runner.run(sc, out=tmp_path / "api")
    assert r.status == "unstable" and r.summary["time"] == 0.0 and r.summary["steps"] == 0
    msg = r.summary["message"]
    assert "'big'" in msg and "'inner'" in msg and "at the start" in msg
    s = _assert_last_good_state(tmp_path / "api", r.summary)
    assert _same_bits(s["pos"][:, :2], build_model(sc).blocks.centroid)
    assert len(r.history.time) == 1  # t = 0 once, not twice
    toml = tmp_path / "inside.toml"
    toml.write_text(
        """
[scene]
gravity = [0.0, -9.81]
[[material]]
name = "rock"
density = 2500.0
[[joint]]
name = "j"
law = "coulomb"
kn = 1e9
ks = 1e9
friction = 30.0
[[block]]
name = "big"
material = "rock"
vertices = [[-1.0, 0.0], [1.0, 0.0], [1.0, 2.0], [-1.0, 2.0]]
[[block]]
name = "inner"
material = "rock"
vertices = [[-0.2, 0.6], [0.2, 0.6], [0.2, 1.0], [-0.2, 1.0]]
[contact]
max_initial_overlap = 100.0
[solver]
method = "dem"
duration = 0.1
[output]
figure = false
"""
    )
    code = main(["run", str(toml), "--out", str(tmp_path / "cli"), "--no-progress"])
    err = capsys.readouterr().err
    assert code == 3 and "run unstable" in err and "'inner'" in err and "'big'" in err


def test_non_finite_velocity_and_law_are_named(tmp_path, monkeypatch):
    """A NaN velocity is caught before it reaches a position (message names the block); a
    joint law returning NaN (an unknown law id) names the contact's two blocks."""
    sc = _stack(duration=0.01)

    def nan_velocity(s):
        s.vel[2, 0] = np.nan

    r = _run_tweaked(monkeypatch, sc, tmp_path / "v", nan_velocity)
    assert r.status == "unstable" and "is not finite" in r.summary["message"]
    assert "'s1'" in r.summary["message"]
    c = read_checkpoint(tmp_path / "v" / CHECKPOINT_FILE)
    assert np.all(np.isfinite(c.solver["pos"]))

    def bad_law(s):
        s.model.joint_law[:] = 99

    r = _run_tweaked(monkeypatch, sc, tmp_path / "law", bad_law)
    assert r.status == "unstable"
    msg = r.summary["message"]
    assert "the joint law gives the contact between blocks" in msg and "is not finite" in msg
    assert "'base'" in msg and "'s0'" in msg


def test_stable_runs_never_trip_the_energy_check():
    """The runaway-energy bound leaves ample room in ordinary runs: an undamped bouncing block
    (contact onset errors) and a collision with initial velocities, no gravity."""
    blocks = [block("base", rect(-2, -1, 4, 1), fixed=True), block("a", rect(-0.5, 0.1, 1, 0.5))]
    r = runner.run(scene(blocks, duration=1.0, joints=[coulomb(friction=0.0, kn=1e8, ks=1e8)]))
    assert r.status == "completed"
    blocks = [
        block("a", rect(0.0, 0.0, 1.0, 1.0), velocity=[2.0, 0.3], omega=0.5),
        block("b", rect(1.05, 0.3, 0.8, 1.2), velocity=[-1.0, 0.0]),
    ]
    r = runner.run(scene(blocks, gravity=None, duration=0.1))
    assert r.status == "completed"


# ------------------------------------------------------------------------------ determinism
def _slope_200(duration=0.004):
    """~200 blocks: a slope cut by two joint sets (the jointed_slope case at 1/3 spacing)."""
    joint = lambda name, phi: rockdem.Joint(  # noqa: E731
        name=name, law="coulomb", params=dict(kn=1e10, ks=1e9, friction=phi)
    )
    return rockdem.Scene(
        scene=rockdem.SceneInfo(name="slope200", gravity=(0.0, -9.81)),
        materials=[rockdem.Material(name="rock", density=2600.0)],
        joints=[joint("bedding", 30.0), joint("cross", 40.0), joint("rock", 45.0)],
        blocks=[
            rockdem.Block(name="base", material="rock", fixed=True, vertices=rect(0, -10, 70, 10)),
            rockdem.Block(name="wall", material="rock", fixed=True, vertices=rect(60, 0, 10, 35)),
        ],
        domain=rockdem.Domain(
            name="b", material="rock", vertices=[[10, 0], [60, 0], [60, 30], [27.3205, 30]]
        ),
        jointsets=[
            rockdem.JointSet(name="J1", joint="bedding", angle=35.0, spacing=2.3, origin=(10, 0)),
            rockdem.JointSet(name="J2", joint="cross", angle=110.0, spacing=3.2, origin=(10, 0)),
        ],
        solver=rockdem.Solver(
            method="dem", duration=duration, damping={"kind": "local", "factor": 0.8}
        ),
        output=rockdem.Output(interval=duration / 8, figure=False),
    )


def test_repeat_runs_are_byte_identical(tmp_path):
    """Two runs of a ~200-block jointed slope: identical history.csv and frames, and
    summary.json identical apart from the execution fields (wall times, checkpoint count)."""
    sc = _slope_200()
    assert 190 <= build_model(sc).blocks.n_blocks <= 210
    a = runner.run(sc, out=tmp_path / "a")
    runner.run(_slope_200(), out=tmp_path / "b")
    assert a.summary["max_contacts"] > 500
    assert (tmp_path / "a" / "history.csv").read_bytes() == (
        tmp_path / "b" / "history.csv"
    ).read_bytes()
    assert _frames(tmp_path / "a") == _frames(tmp_path / "b")
    da, la = _summary_without_execution(tmp_path / "a" / "summary.json")
    db, lb = _summary_without_execution(tmp_path / "b" / "summary.json")
    assert da == db and la == lb
    # The execution fields are the summary's last keys.
    keys = list(json.loads((tmp_path / "a" / "summary.json").read_text()))
    assert keys[-len(EXECUTION_FIELDS) :] == list(EXECUTION_FIELDS)


# ------------------------------------------------------------------------------ output safety
def test_new_run_replaces_previous_outputs_completely(tmp_path):
    """A new run into a folder of a longer run (more frames, a checkpoint, a partial history
    of a killed run) leaves only its own outputs; with resume nothing is removed first."""
    long_run = _stack(duration=0.1, interval=0.005)
    runner.run(long_run, out=tmp_path)
    (tmp_path / HISTORY_PARTIAL).write_text("stale")
    (tmp_path / "notes.txt").write_text("mine")
    short = _stack(duration=0.02, interval=0.01)
    short.output.checkpoint = None
    runner.run(short, out=tmp_path)
    visible = sorted(n for n in os.listdir(tmp_path) if not n.startswith("."))
    assert visible == ["frames", "history.csv", "notes.txt", "summary.json"]
    assert sorted(os.listdir(tmp_path / "frames")) == [
        "blocks_0000.vtu",
        "blocks_0001.vtu",
        "blocks_0002.vtu",
        "series.pvd",
    ]


def test_history_appender_writes_the_bytes_of_write_history_csv(tmp_path):
    rng = np.random.default_rng(7)
    names = ["a", "b,c", 'q"uote', "d%e"]
    cols = ["x", "y", "omega"]
    times = np.array([0.0, 0.1, 0.30000000000000004, 1e-300])
    data = {c: rng.normal(size=(len(times), len(names))) for c in cols}
    data["x"][1, 2] = -0.0
    write_history_csv(tmp_path / "ref.csv", times, names, data)
    app = HistoryAppender(tmp_path, names, cols)
    app.start()
    for i, t in enumerate(times):
        app.append(float(t), {c: data[c][i] for c in cols})
        if i == 1:
            n_bytes, sha = app.sync()
    app.publish()
    assert (tmp_path / "history.csv").read_bytes() == (tmp_path / "ref.csv").read_bytes()
    # Resuming at the second sync point gives back the first two rows bit for bit.
    os.replace(tmp_path / "history.csv", tmp_path / HISTORY_PARTIAL)
    again = HistoryAppender(tmp_path, names, cols)
    t2, c2 = again.resume(n_bytes, sha, 2)
    again.close()
    assert _same_bits(t2, times[:2]) and _same_bits(c2["x"], data["x"][:2])
