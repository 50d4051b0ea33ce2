"""Output folders and hostile file paths (issue 21 items 2, 3, 5, 7, 8, 10 (outputs, Ctrl-C),
11): rockdem never deletes what it did not write, one run per folder, record paths confined to
the scene's folder, bounded outputs, resume checks the frames it relies on, a full disk or
Ctrl-C gives one line and a resumable folder."""

from __future__ import annotations

import errno
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from helpers import block, rect, scene
from test_reliability import _compare_runs, _stack

import rockdem
from rockdem.cli import EXIT_INTERRUPTED, main
from rockdem.core.errors import OutputError, OutputWarning, RunInterrupted, SceneError
from rockdem.io import outdir as outdir_mod
from rockdem.io.checkpoint import CHECKPOINT_FILE, HISTORY_PARTIAL, HistoryAppender, read_checkpoint
from rockdem.io.outdir import LOCK_FILE, MANIFEST_FILE, estimate_output_bytes
from rockdem.io.vtk import PvdSeries, write_pvd
from rockdem.runner import runner

SCENE = """
[scene]
name = "two"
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
name = "base"
material = "rock"
fixed = true
vertices = [[-2.0, -1.0], [2.0, -1.0], [2.0, 0.0], [-2.0, 0.0]]
[[block]]
name = "top"
material = "rock"
vertices = [[-0.5, 0.0], [0.5, 0.0], [0.5, 1.0], [-0.5, 1.0]]
{extra_block}
[solver]
method = "dem"
duration = {duration}
[output]
interval = 0.01
figure = false
{extra_output}
"""


def _scene_file(folder: Path, duration=0.04, extra_block="", extra_output="") -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "s.toml"
    path.write_text(
        SCENE.format(duration=duration, extra_block=extra_block, extra_output=extra_output),
        encoding="utf-8",
    )
    return path


def _visible(folder: Path) -> list[str]:
    return sorted(n for n in os.listdir(folder) if not n.startswith("."))


def _checkpointed(duration=0.1, every=40):
    sc = _stack(duration=duration, interval=0.01)
    sc.output.checkpoint = rockdem.scene.scene.Checkpoints(every_steps=every)
    return sc


# ------------------------------------------------------------------ 21.2 never delete foreign files
def test_run_into_a_folder_of_user_files_is_refused_and_deletes_nothing(tmp_path, capsys):
    """`--out .` in a folder holding the user's history.csv, notes.tmp and frames/photo.jpg
    used to delete all three. Now: one error line, every file intact; with --overwrite the
    files with rockdem's output names are replaced and the others kept."""
    path = _scene_file(tmp_path / "scenes")
    user = tmp_path / "work"
    (user / "frames").mkdir(parents=True)
    files = {
        user / "history.csv": "my own history",
        user / "notes.tmp": "my notes",
        user / "frames" / "photo.jpg": "a photo",
    }
    for p, text in files.items():
        p.write_text(text)
    code = main(["run", str(path), "--out", str(user), "--no-progress", "--quiet"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and err.startswith(f"error: {path}: ")
    assert "did not write" in err and "--overwrite" in err
    assert all(p.read_text() == text for p, text in files.items())
    assert _visible(user) == ["frames", "history.csv", "notes.tmp"]

    assert main(["run", str(path), "--out", str(user), "--quiet", "--overwrite"]) == 0
    assert (user / "notes.tmp").read_text() == "my notes"
    assert (user / "frames" / "photo.jpg").read_text() == "a photo"
    assert (user / "history.csv").read_text().startswith("time,block,")


def test_a_new_run_removes_only_what_the_manifest_lists(tmp_path):
    """A second run into a rockdem folder removes the first run's files (its manifest) — also
    frames the new run does not write again — and keeps the user's files added since."""
    out = tmp_path / "out"
    runner.run(_stack(duration=0.1, interval=0.005), out=out)
    n_first = len(list((out / "frames").glob("blocks_*.vtu")))
    (out / "notes.tmp").write_text("mine")
    (out / "frames" / "photo.jpg").write_text("mine")
    manifest = [json.loads(x) for x in (out / MANIFEST_FILE).read_text().splitlines()]
    assert {"path": "frames/blocks_0000.vtu"} in manifest  # claimed before it was written
    short = _stack(duration=0.02, interval=0.01)
    runner.run(short, out=out)
    assert n_first > 10
    assert sorted(p.name for p in (out / "frames").glob("blocks_*.vtu")) == [
        "blocks_0000.vtu",
        "blocks_0001.vtu",
        "blocks_0002.vtu",
    ]
    assert (out / "notes.tmp").read_text() == "mine"
    assert (out / "frames" / "photo.jpg").read_text() == "mine"
    # A foreign file under an output name in a rockdem folder is refused too.
    (out / "figure.png").write_text("my figure")
    with pytest.raises(OutputError, match="output names that rockdem did not write.*figure.png"):
        runner.run(short, out=out)
    assert (out / "figure.png").read_text() == "my figure"


# ------------------------------------------------------------------ 21.3 lock
def test_second_run_into_a_locked_folder_gets_one_error_and_a_stale_lock_is_taken_over(
    tmp_path, capsys
):
    out = tmp_path / "out"
    out.mkdir()
    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import fcntl, json, os, sys, time\n"
            f"fd = os.open({str(out / LOCK_FILE)!r}, os.O_RDWR | os.O_CREAT)\n"
            "fcntl.flock(fd, fcntl.LOCK_EX)\n"
            "os.write(fd, json.dumps({'pid': os.getpid()}).encode())\n"
            "print('locked', flush=True)\n"
            "time.sleep(60)\n",
        ],
        stdout=subprocess.PIPE,
    )
    try:
        assert holder.stdout.readline() == b"locked\n"
        path = _scene_file(tmp_path / "scenes")
        code = main(["run", str(path), "--out", str(out), "--no-progress"])
        err = capsys.readouterr().err
        assert code == 2 and err.count("\n") == 1
        assert f"in use by another rockdem run (pid {holder.pid}" in err
        assert os.listdir(out) == [LOCK_FILE]  # the holder's lock file is left alone
    finally:
        holder.kill()
        holder.wait()
        holder.stdout.close()
    # The holder died without removing its lock file: stale, taken over.
    assert (out / LOCK_FILE).exists()
    assert main(["run", str(path), "--out", str(out), "--no-progress", "--quiet"]) == 0
    assert not (out / LOCK_FILE).exists()  # released at the end


def test_a_file_system_without_locks_runs_with_a_warning(tmp_path, monkeypatch):
    import fcntl

    def no_locks(fd, op):
        raise OSError(errno.ENOLCK, "No locks available")

    monkeypatch.setattr(fcntl, "flock", no_locks)
    with pytest.warns(OutputWarning, match="cannot lock files"):
        r = runner.run(_stack(duration=0.02), out=tmp_path / "nfs")
    assert r.status == "completed" and not (tmp_path / "nfs" / LOCK_FILE).exists()


def test_concurrent_runs_into_one_folder_never_lose_outputs(tmp_path):
    """In process: while a run holds the folder (a hook in the middle of its run), the same
    run into that folder is refused before touching anything; the first one completes."""
    out = tmp_path / "out"
    sc = _stack(duration=0.05)
    seen = {}
    original = HistoryAppender.append

    def append_and_try_a_second_run(self, t, values):
        original(self, t, values)
        if "err" not in seen:
            with pytest.raises(OutputError) as info:
                runner.run(sc, out=out)
            seen["err"] = str(info.value)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(HistoryAppender, "append", append_and_try_a_second_run)
        r = runner.run(sc, out=out)
    assert "in use by another rockdem run" in seen["err"]
    assert r.status == "completed" and (out / "summary.json").exists()
    assert len(r.history.time) == len(read_history(out)) == 11


def read_history(out: Path):
    from rockdem.io.results import read_history_csv

    return read_history_csv(out / "history.csv")[0]


# ------------------------------------------------------------------ 21.5 record paths
RECORD_BLOCK = """
[[block]]
name = "shaker"
material = "rock"
vertices = [[3.0, 0.0], [4.0, 0.0], [4.0, 1.0], [3.0, 1.0]]
motion = {{ record = "{record}", unit = "g" }}
"""


def _record_scene(folder: Path, record: str) -> Path:
    return _scene_file(folder, extra_block=RECORD_BLOCK.format(record=record))


def test_record_paths_outside_the_scene_folder_are_refused_and_never_echoed(tmp_path):
    secret = tmp_path / "secret.csv"
    secret.write_text("SECRET-TOKEN-LINE,hunter2\nPASSWORD-LINE,12\n")
    scenes = tmp_path / "scenes"
    for record in (str(secret), "../secret.csv", "/etc/passwd", "/proc/self/environ"):
        path = _record_scene(scenes, record)
        with pytest.raises(SceneError, match="leads outside the scene file's folder") as info:
            rockdem.load_scene(path)
        assert str(info.value).startswith(str(path))
        assert "SECRET" not in str(info.value) and "root:" not in str(info.value)
    # A link inside the folder to a file outside is outside too.
    (scenes / "link.csv").symlink_to(secret)
    with pytest.raises(SceneError, match="leads outside"):
        rockdem.load_scene(_record_scene(scenes, "link.csv"))
    # Allowed explicitly: read, but a line that is not a record is not quoted back.
    path = _record_scene(scenes, "../secret.csv")
    with pytest.raises(SceneError, match=r"line 2: the time \(column 1\) is not a") as info:
        rockdem.load_scene(path, allow_outside_files=True)
    assert "SECRET" not in str(info.value) and "PASSWORD" not in str(info.value)
    env = _record_scene(scenes, "/proc/self/environ")
    with pytest.raises(SceneError) as info:
        rockdem.load_scene(env, allow_outside_files=True)
    assert "PATH=" not in str(info.value) and "HOME" not in str(info.value)


def test_fifo_and_device_records_and_scenes_are_refused_at_once(tmp_path, monkeypatch):
    scenes = tmp_path / "scenes"
    scenes.mkdir()
    os.mkfifo(scenes / "pipe.csv")
    t0 = time.perf_counter()
    with pytest.raises(SceneError, match="FIFO"):
        rockdem.load_scene(_record_scene(scenes, "pipe.csv"))
    os.mkfifo(tmp_path / "scene.toml")
    with pytest.raises(SceneError, match="FIFO"):
        rockdem.load_scene(tmp_path / "scene.toml")
    with pytest.raises(SceneError, match="character device"):
        rockdem.load_scene("/dev/zero")
    with pytest.raises(SceneError, match="character device"):
        rockdem.load_scene(_record_scene(scenes, "/dev/zero"), allow_outside_files=True)
    assert time.perf_counter() - t0 < 5.0  # no hang
    # Size caps (scene files and records).
    import rockdem.interactions.records as rec
    import rockdem.scene.toml as st

    (scenes / "big.csv").write_text("0,0\n" * 400)
    monkeypatch.setattr(rec, "MAX_RECORD_BYTES", 1000)
    with pytest.raises(SceneError, match=r"has 0\.00153 MiB; expected at most 0\.000954 MiB"):
        rockdem.load_scene(_record_scene(scenes, "big.csv"))
    monkeypatch.setattr(st, "MAX_SCENE_BYTES", 100)
    with pytest.raises(SceneError, match="expected at most"):
        rockdem.load_scene(scenes / "s.toml")


# ------------------------------------------------------------------ 21.7 bounded outputs
def test_output_size_is_estimated_and_refused_above_the_limit(tmp_path):
    """The issue's case: 1e4 blocks recorded 1e6 times is ~580 GB of history: refused before
    the run. A small run's estimate matches its real history size within 10 % and bounds its
    frames from above (within 2x)."""
    est = estimate_output_bytes(
        n_blocks=10_000,
        n_outline=40_000,
        n_columns=6,
        n_records=1_000_000,
        n_frames=50,
        contacts=True,
        name_chars=60_000,
    )
    assert est["history"] > 500e9 and est["total"] > 25 * rockdem.Output().max_output_gb * 1e9
    out = tmp_path / "r"
    r = runner.run(_stack(duration=0.1, interval=0.001), out=out)
    b = rockdem.model.model.build_model(_stack()).blocks
    est = estimate_output_bytes(
        n_blocks=b.n_blocks,
        n_outline=len(b.outline_vertices),
        n_fixed=1,
        n_columns=6,
        n_records=len(r.history.time),
        n_frames=len(list((out / "frames").glob("blocks_*.vtu"))),
        contacts=False,
        name_chars=sum(len(n) for n in b.names),
    )
    real_history = (out / "history.csv").stat().st_size
    real_frames = sum(p.stat().st_size for p in (out / "frames").glob("blocks_*.vtu"))
    assert abs(est["history"] / real_history - 1.0) < 0.10
    assert real_frames <= est["frames"] <= 2.0 * real_frames

    sc = _stack(duration=0.1, interval=1e-6)  # 1e5 records of 4 blocks: ~66 MB
    sc.output.max_output_gb = 0.01
    with pytest.raises(OutputError, match=r"about 0\.0\d+ GB .* max_output_gb = 0\.01"):
        runner.run(sc, out=tmp_path / "big")
    assert not (tmp_path / "big").exists()  # refused before anything was written
    with pytest.raises(SceneError, match="max_output_gb"):
        rockdem.Output(max_output_gb=-1.0)


def test_large_outputs_warn_before_the_run(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(outdir_mod, "WARN_OUTPUT_BYTES", 1e4)
    with pytest.warns(OutputWarning, match="outputs will take about"):
        runner.run(_stack(duration=0.02), out=tmp_path / "a")
    path = _scene_file(tmp_path / "s")
    assert main(["run", str(path), "--out", str(tmp_path / "b"), "--quiet"]) == 0
    err = capsys.readouterr().err
    assert err.startswith("warning: the outputs will take about")


def test_pvd_series_appends_in_constant_time_with_the_bytes_of_write_pvd(tmp_path, monkeypatch):
    import rockdem.io.vtk as vtk

    calls = {"n": 0}
    original = vtk.write_pvd

    def counting(*a, **kw):
        calls["n"] += 1
        original(*a, **kw)

    monkeypatch.setattr(vtk, "write_pvd", counting)
    series = PvdSeries(tmp_path / "series.pvd")
    entries = []
    for k in range(300):
        t = k * 0.1 + (1e-17 if k % 7 == 0 else 0.0)
        entries.append((t, f"blocks_{k:04d}.vtu"))
        series.append(*entries[-1])
    assert calls["n"] == 1  # the first frame; every later one is appended in place
    write_pvd(tmp_path / "ref.pvd", entries)
    assert (tmp_path / "series.pvd").read_bytes() == (tmp_path / "ref.pvd").read_bytes()

    # A full disk while appending leaves the previous, complete file.
    before = (tmp_path / "series.pvd").read_bytes()

    def full(fd, data):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(vtk.os, "write", full)
    with pytest.raises(OSError):
        series.append(99.0, "blocks_0300.vtu")
    monkeypatch.undo()
    assert (tmp_path / "series.pvd").read_bytes() == before


# ------------------------------------------------------------------ 21.8 resume checks the frames
def test_resume_refuses_missing_or_corrupted_frames(tmp_path):
    out = tmp_path / "out"
    sc = _checkpointed()
    runner.run(sc, out=out)
    frames = sorted((out / "frames").glob("blocks_*.vtu"))
    # A bit flipped in one frame (same size) is noticed.
    data = bytearray(frames[3].read_bytes())
    data[len(data) // 2] ^= 0x01
    frames[3].write_bytes(bytes(data))
    with pytest.raises(OutputError, match=r"1 file\(s\) changed since .*blocks_0003\.vtu"):
        runner.run(sc, out=out, resume=True)
    # rm -r out/frames: resume used to exit 0 with a series of frames that do not exist.
    import shutil

    shutil.rmtree(out / "frames")
    missing = r"lists 11 frame\(s\).*11 file\(s\) missing: 'frames/blocks_0000"
    with pytest.raises(OutputError, match=missing):
        runner.run(sc, out=out, resume=True)
    assert not (out / "frames").exists() or not any((out / "frames").iterdir())


def test_resume_mid_run_checks_and_continues_bit_for_bit(tmp_path, monkeypatch):
    """A run stopped after a mid-run checkpoint, its later frames removed by the resume (the
    manifest says they are rockdem's), continues to the uninterrupted run's files."""
    sc = _checkpointed(duration=0.1, every=30)
    sc.output.contacts = True
    ref, cut = tmp_path / "ref", tmp_path / "cut"
    runner.run(sc, out=ref)
    import rockdem.io.checkpoint as ck

    count = {"n": 0}
    original = ck.write_checkpoint

    def write_then_stop(*args, **kw):
        original(*args, **kw)
        count["n"] += 1
        if count["n"] == 4:
            raise KeyboardInterrupt

    monkeypatch.setattr(ck, "write_checkpoint", write_then_stop)
    with pytest.raises(KeyboardInterrupt):
        runner.run(sc, out=cut)
    monkeypatch.setattr(ck, "write_checkpoint", original)
    c = read_checkpoint(cut / CHECKPOINT_FILE)
    assert not c.run["finished"]
    assert not (cut / LOCK_FILE).exists()  # released on the way out
    runner.run(sc, out=cut, resume=True)
    _compare_runs(ref, cut)


# ------------------------------------------------------------------ 21.10 full disk, Ctrl-C
def _enospc(name="history.partial.csv"):
    return OSError(errno.ENOSPC, "No space left on device", name)


def test_full_disk_mid_history_row_leaves_the_checkpoint_prefix_and_resumes(tmp_path, capsys):
    """A full disk while appending history rows: one error line, the partial history cut back
    to the last checkpoint's prefix (not mid-row), no summary, no temporaries; after making
    room, --resume gives the uninterrupted run's files."""
    path = _scene_file(
        tmp_path / "s", duration=0.1, extra_output="checkpoint = { every_steps = 25 }"
    )
    ref, out = tmp_path / "ref", tmp_path / "out"
    assert main(["run", str(path), "--out", str(ref), "--quiet", "--no-progress"]) == 0
    original = HistoryAppender._write
    calls = {"n": 0}

    def write_half_then_fail(self, data):
        calls["n"] += 1
        if calls["n"] == 7:
            self._file.write(data[: len(data) // 2])
            self._file.flush()
            raise _enospc()
        original(self, data)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(HistoryAppender, "_write", write_half_then_fail)
        code = main(["run", str(path), "--out", str(out), "--no-progress"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1
    assert err.startswith(f"error: {path}: output folder {str(out)!r}: cannot write the outputs")
    assert "disk full" in err and "--resume" in err
    c = read_checkpoint(out / CHECKPOINT_FILE)
    assert (out / HISTORY_PARTIAL).stat().st_size == c.run["history_bytes"]
    assert (out / HISTORY_PARTIAL).read_bytes().endswith(b"\n")
    assert not (out / "summary.json").exists() and not (out / "history.csv").exists()
    assert not list(out.rglob("*.tmp")) and not (out / LOCK_FILE).exists()
    assert main(["run", str(path), "--out", str(out), "--resume", "--quiet"]) == 0
    _compare_runs(ref, out)


def test_full_disk_at_a_frame_or_the_summary_writes_nothing_half(tmp_path, monkeypatch):
    import rockdem.io.results as results
    import rockdem.io.vtk as vtk

    sc = _checkpointed(duration=0.05, every=30)
    original = vtk.write_polygon_frame
    calls = {"n": 0}

    def frame_then_full(path, *a, **kw):
        calls["n"] += 1
        if calls["n"] == 4:
            raise _enospc(str(path))
        original(path, *a, **kw)

    monkeypatch.setattr(vtk, "write_polygon_frame", frame_then_full)
    with pytest.raises(OutputError, match=r"disk full\) \(blocks_0003\.vtu.*t = 0\.0"):
        runner.run(sc, out=tmp_path / "a")
    monkeypatch.setattr(vtk, "write_polygon_frame", original)
    assert not list((tmp_path / "a").rglob("*.tmp"))

    def no_summary(path, summary):
        raise _enospc(str(path))

    monkeypatch.setattr(results, "write_summary_json", no_summary)
    with pytest.raises(OutputError, match="summary.json"):
        runner.run(sc, out=tmp_path / "b")
    # The history of an unfinished set of outputs is not published as history.csv.
    assert not (tmp_path / "b" / "history.csv").exists()
    assert (tmp_path / "b" / HISTORY_PARTIAL).exists()
    monkeypatch.undo()
    r = runner.run(sc, out=tmp_path / "b", resume=True)
    assert r.status == "completed" and (tmp_path / "b" / "summary.json").exists()


def test_read_only_output_folder_is_one_error_before_the_run(tmp_path, monkeypatch, capsys):
    """A read-only folder (simulated: the tests may run as root, for whom permissions do not
    apply) is refused before the model is built, naming the scene and the folder."""
    path = _scene_file(tmp_path / "s")
    out = tmp_path / "ro"
    out.mkdir()
    real_open = os.open

    def read_only(p, flags, *a, **kw):
        if flags & (os.O_WRONLY | os.O_RDWR | os.O_CREAT) and str(p).startswith(str(out)):
            raise PermissionError(errno.EROFS, "Read-only file system", str(p))
        return real_open(p, flags, *a, **kw)

    monkeypatch.setattr(os, "open", read_only)
    code = main(["run", str(path), "--out", str(out), "--no-progress"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1
    assert err.startswith(f"error: {path}: output folder {str(out)!r}: cannot write in it")
    assert "Read-only file system" in err


def test_fos_out_at_a_file_is_refused_before_the_search(tmp_path, monkeypatch, capsys):
    import rockdem.fos as fos

    def no_trials(*a, **kw):
        raise AssertionError("a trial ran before the output folder was checked")

    monkeypatch.setattr(fos, "_run_trial", no_trials)
    path = _scene_file(tmp_path / "s")
    target = tmp_path / "a_file"
    target.write_text("x")
    code = main(["fos", str(path), "--out", str(target)])
    err = capsys.readouterr().err
    assert code == 2
    assert err == f"error: {path}: output folder {str(target)!r}: exists and is not a folder\n"


def _sigint_at_record(n: int):
    original = HistoryAppender.append
    count = {"n": 0}

    def append(self, t, values):
        original(self, t, values)
        count["n"] += 1
        if count["n"] == n:
            os.kill(os.getpid(), signal.SIGINT)

    return append


def test_ctrl_c_writes_a_checkpoint_and_says_how_to_resume(tmp_path, monkeypatch, capsys):
    """Ctrl-C (a real SIGINT) in the middle of a run: exit 130 with one line naming the
    --resume command, a checkpoint of the state at the interruption; resuming gives the
    uninterrupted run's files bit for bit. Without checkpoints: a plain KeyboardInterrupt.
    Run as from a terminal: a background job (``pytest &`` without job control) starts with
    SIGINT ignored, and a process that ignores SIGINT is right not to act on it."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        _ctrl_c_run(tmp_path, monkeypatch, capsys)
    finally:
        signal.signal(signal.SIGINT, previous)


def _ctrl_c_run(tmp_path, monkeypatch, capsys):
    path = _scene_file(
        tmp_path / "s", duration=0.1, extra_output="checkpoint = { every_seconds = 600 }"
    )
    ref, out = tmp_path / "ref", tmp_path / "out"
    assert main(["run", str(path), "--out", str(ref), "--quiet", "--no-progress"]) == 0
    monkeypatch.setattr(HistoryAppender, "append", _sigint_at_record(4))
    code = main(["run", str(path), "--out", str(out), "--no-progress"])
    err = capsys.readouterr().err
    assert code == EXIT_INTERRUPTED == 130 and err.count("\n") == 1
    assert "interrupted (Ctrl-C) at t = 0.03 s" in err
    assert f"rockdem run {path} --out {out} --resume" in err
    c = read_checkpoint(out / CHECKPOINT_FILE)
    assert not c.run["finished"] and c.run["n_records"] == 4
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # restored
    monkeypatch.undo()
    assert main(["run", str(path), "--out", str(out), "--resume", "--quiet"]) == 0
    _compare_runs(ref, out)

    sc = _stack(duration=0.05)
    monkeypatch.setattr(HistoryAppender, "append", _sigint_at_record(2))
    with pytest.raises(RunInterrupted) as info:
        runner.run(sc, out=tmp_path / "api")
    assert info.value.resumable and "--resume" in info.value.message
    sc.output.checkpoint = None
    monkeypatch.setattr(HistoryAppender, "append", _sigint_at_record(2))
    with pytest.raises(KeyboardInterrupt) as info:
        runner.run(sc, out=tmp_path / "none")
    assert not isinstance(info.value, RunInterrupted)
    assert not (tmp_path / "none" / HISTORY_PARTIAL).exists()


# ------------------------------------------------------------------ 21.11 smaller ones
def test_record_scene_resumes_from_another_working_directory(tmp_path, monkeypatch):
    scenes = tmp_path / "project" / "scenes"
    scenes.mkdir(parents=True)
    (scenes / "rec.csv").write_text("time,acc\n0.0,0.0\n0.02,0.1\n0.04,0.0\n")
    _record_scene(scenes, "rec.csv")
    out = tmp_path / "out"
    monkeypatch.chdir(tmp_path / "project")
    assert main(["run", "scenes/s.toml", "--out", str(out), "--quiet", "--no-progress"]) == 0
    monkeypatch.chdir(scenes)
    assert main(["run", "s.toml", "--out", str(out), "--resume", "--quiet"]) == 0


def test_record_numbers_are_plain_decimals(tmp_path):
    scenes = tmp_path / "s"
    scenes.mkdir()
    for bad in ("1_0", "nan", "١", "0x10", "1e"):
        (scenes / "r.csv").write_text(f"0.0,0.0\n0.5,{bad}\n")
        with pytest.raises(SceneError, match=r"r\.csv, line 2: the acceleration \(column 2\)"):
            rockdem.load_scene(_record_scene(scenes, "r.csv"))
    (scenes / "r.csv").write_text("0,0\n.5,-2.5e-3\n1.,+1E2\n")
    m = rockdem.load_scene(_record_scene(scenes, "r.csv")).blocks[-1].motion
    assert [row[0] for row in m.acceleration] == [0.0, 0.5, 1.0]
    assert m.acceleration[2][1] == pytest.approx(100 * 9.81)


def test_cli_errors_name_the_scene_file(tmp_path, capsys):
    path = _scene_file(tmp_path / "s")
    cases = [
        (["run", str(path), "--out", ""], '--out "": expected a folder name'),
        (["run", str(path), "--out", "  "], "expected a folder name"),
        (["run", str(path), "--out", str(tmp_path / "none"), "--resume"], "no checkpoint"),
        (["fos", str(path), "--tolerance", "-1"], "fos setting 'tolerance'"),
        (["fos", str(path), "--out", ""], "expected a folder name"),
    ]
    for argv, fragment in cases:
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert err.startswith(f"error: {path}: ") and fragment in err and err.count("\n") == 1
    assert not (tmp_path / "none").exists()


def test_coincident_blocks_message_gives_the_real_overlap(tmp_path):
    """Two identical blocks on top of one another overlap completely; the contact detector's
    corner depth is only about the rounding (0.02 m here), so the message gives the outlines'
    common area too: 100 % of the smaller block (DEM and DDA), 75 % for a 0.25 m offset."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "validation"))
    import dda_common as dc

    base = block("base", rect(-2, -1, 4, 1), fixed=True)
    pair = [block("a", rect(0, 0, 1, 1)), block("b", rect(0, 0, 1, 1))]
    with pytest.raises(SceneError, match=r"share 1 m² \(100 % of the smaller block's area"):
        runner.run(scene([base, *pair]))
    dda = dc.scene(
        [dc.block("base", dc.rect(-2, -1, 4, 1), fixed=True)]
        + [dc.block(n, dc.rect(0, 0, 1, 1)) for n in ("a", "b")],
        duration=0.01,
    )
    assert dda.solver.method == "dda"
    with pytest.raises(SceneError, match=r"share 1 m² \(100 % of the smaller block's area"):
        runner.run(dda)
    # Refused before it started: the output folder it created is removed again.
    with pytest.raises(SceneError, match="share 1 m²"):
        runner.run(scene([base, *pair]), out=tmp_path / "never")
    assert not (tmp_path / "never").exists()
    shifted = [block("c", rect(0, 0, 1, 1)), block("d", rect(0.25, 0, 1, 1))]
    with pytest.raises(SceneError, match=r"share 0\.75 m² \(75 % of the smaller"):
        runner.run(scene([base, *shifted]))
