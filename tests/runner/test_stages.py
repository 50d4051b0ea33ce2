"""Staged analysis ([[stage]], rockdem.runner.stages): the state carried from stage to stage, each
stage's changes against analytic values, outputs and restart (SIGKILL inside stage 2), strict
input, and the strength reduction of the final stage's state."""

from __future__ import annotations

import json
import math
import os
import random
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import numpy as np
import pytest

import rockdem
from rockdem.cli import main
from rockdem.core.errors import RockdemError, SceneError
from rockdem.core.layout import CG_LEN, CI_BLOCK_A, CI_BLOCK_B
from rockdem.io.checkpoint import CHECKPOINT_FILE, read_checkpoint, scene_fingerprint
from rockdem.io.results import read_history_csv
from rockdem.runner.runner import EXECUTION_FIELDS
from rockdem.runner.stages import STAGED_EXECUTION_FIELDS
from rockdem.scene.toml import scene_from_dict

CASES = Path(__file__).resolve().parents[2] / "cases"
G = 9.81


def _scene(text: str, folder: Path, name: str = "s.toml"):
    path = folder / name
    path.write_text(text, encoding="utf-8")
    return path, rockdem.load_scene(path)


def _incline(extra: str = "", stages: str = "", friction: float = 40.0) -> str:
    """A 2 × 1 m block resting on a 30° incline (fixed base), Coulomb φ, kn = ks = 1e9; an
    'anchor' block fixed on the incline 3 m up-slope (for a bolt)."""
    c, s = math.cos(math.radians(30.0)), math.sin(math.radians(30.0))

    def rot(pts):
        return [[c * x - s * y, s * x + c * y] for x, y in pts]

    base = rot([[-6.0, -2.0], [8.0, -2.0], [8.0, 0.0], [-6.0, 0.0]])
    blk = rot([[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]])
    anchor = rot([[5.0, 0.0], [7.0, 0.0], [7.0, 1.0], [5.0, 1.0]])
    return f"""
[scene]
name = "incline"
gravity = [0.0, -9.81]
[[material]]
name = "rock"
density = 2600.0
[[joint]]
name = "j"
law = "coulomb"
kn = 1e9
ks = 1e9
friction = {friction}
[[block]]
name = "base"
material = "rock"
fixed = true
vertices = {base}
[[block]]
name = "block"
material = "rock"
vertices = {blk}
[[block]]
name = "anchor"
material = "rock"
fixed = true
vertices = {anchor}
{extra}
[solver]
method = "dem"
duration = 2.0
[output]
interval = 0.05
figure = false
checkpoint = "none"
{stages}
"""


def _along(h, name):
    """Displacement down the 30° slope from the history's first row (m)."""
    c, s = math.cos(math.radians(30.0)), math.sin(math.radians(30.0))
    b = h[name]
    return -((b["x"] - b["x"][0]) * c + (b["y"] - b["y"][0]) * s)


# ------------------------------------------------------------------------------ carried state
def test_two_dynamic_stages_continue_the_single_run(tmp_path):
    """Invariant: a stage that changes nothing continues the previous one — positions,
    velocities and the contacts' shear springs carried over — so two dynamic stages of 0.2 s
    give the single 0.4 s run (to 1e-12 m; only the stage clock restarts at 0). A lost shear
    history would let the block (held by friction, φ = 40° on 30°) slip by τ/ks ≈ 1.3e-5 m."""
    one = rockdem.run(_scene(_incline().replace("duration = 2.0", "duration = 0.4"), tmp_path)[1])
    stages = """
[[stage]]
name = "a"
solve = "dynamic"
duration = 0.2
[[stage]]
name = "b"
solve = "dynamic"
duration = 0.2
"""
    _, sc = _scene(_incline(stages=stages), tmp_path, "st.toml")
    two = rockdem.run(sc)
    assert [r.summary["stage"]["name"] for r in two.stages] == ["a", "b"]
    ha, hb = two.stages[0].history, two.stages[1].history
    np.testing.assert_allclose(hb.time, one.history.time[4:] - 0.2, atol=1e-12)
    for col in ("x", "y", "rotation"):
        np.testing.assert_allclose(
            np.vstack([ha.columns[col], hb.columns[col][1:]]),
            one.history.columns[col],
            rtol=0,
            atol=1e-12,
        )
    # the first row of stage b is the last of stage a, bit for bit
    for col in ("x", "y", "rotation", "vx", "vy", "omega"):
        assert np.array_equal(hb.columns[col][0], ha.columns[col][-1])
    # Each stage has its own energy ledger, starting at the stage: stage b's balance residual
    # is the single run's residual accumulated over [0.2, 0.4] s, to 1e-6 J (since issue 12's
    # settled start and consistent face contacts the block no longer rocks: both are ~1e-11 J;
    # the as-placed block's rocking used to leave ~1e-3 J).
    half = rockdem.run(
        _scene(_incline().replace("duration = 2.0", "duration = 0.2"), tmp_path, "h.toml")[1]
    )
    grown = one.summary["energy"]["residual"] - half.summary["energy"]["residual"]
    assert two.stages[1].summary["energy"]["residual"] == pytest.approx(grown, abs=1e-6)
    assert two.stages[0].summary["energy"]["residual"] == half.summary["energy"]["residual"]


def test_excavation_rebound_of_the_block_below(tmp_path):
    """Stage 1 puts a 2 × 1 block B on a 2 × 1 block A on a fixed base in equilibrium; stage 2
    removes B (by a name pattern) and solves again. A rises by the unloaded overlap of its face
    contact, Δy = m_B g / (kn ΣL) (ΣL: the contact lengths of A on the base)."""
    text = """
[scene]
gravity = [0.0, -9.81]
[[material]]
name = "rock"
density = 2600.0
[[joint]]
name = "j"
law = "coulomb"
kn = 1e9
ks = 1e9
friction = 35.0
[[block]]
name = "base"
material = "rock"
fixed = true
vertices = [[-3.0, -1.0], [3.0, -1.0], [3.0, 0.0], [-3.0, 0.0]]
[[block]]
name = "A"
material = "rock"
vertices = [[-1.0, 0.0], [1.0, 0.0], [1.0, 1.0], [-1.0, 1.0]]
[[block]]
name = "B-top"
material = "rock"
vertices = [[-1.0, 1.0], [1.0, 1.0], [1.0, 2.0], [-1.0, 2.0]]
[solver]
method = "dem"
duration = 2.0
[output]
figure = false
[[stage]]
name = "load"
solve = "equilibrium"
unbalanced_ratio = 1e-8
[[stage]]
name = "dig"
solve = "equilibrium"
unbalanced_ratio = 1e-8
remove = ["B*"]
"""
    path, sc = _scene(text, tmp_path)
    out = tmp_path / "out"
    r = rockdem.run(sc, out=out)
    assert [s["equilibrium_reached"] for s in r.summary["stages"]] == [True, True]
    h1, h2 = r.stages[0].history, r.stages[1].history
    assert h2.names == ["base", "A"] and r.summary["stages"][1]["removed"] == ["B-top"]
    state = read_checkpoint(out / "stage-2-dig" / CHECKPOINT_FILE).solver
    cint, cgeo = state["cint"], state["cgeo"]
    on_base = (cint[:, CI_BLOCK_A] != cint[:, CI_BLOCK_B]) & np.isin(cint[:, CI_BLOCK_A], [0, 1])
    length = float(np.sum(cgeo[on_base, CG_LEN]))
    assert 2.0 <= length < 2.1
    expected = 2600.0 * 2.0 * G / (1e9 * length)
    rise = h2["A"]["y"][-1] - h1["A"]["y"][-1]
    assert rise == pytest.approx(expected, rel=2e-3)  # 1.27e-5 m
    assert h2["A"]["y"][0] == h1["A"]["y"][-1]  # the stage starts where the last one ended


def test_friction_lowered_in_a_stage_slides_from_equilibrium(tmp_path):
    """Stage 1: equilibrium at φ = 40° on 30°; stage 2 lowers φ to 20° (joint change) and runs
    0.5 s undamped: d = ½ g (sin 30° − cos 30° tan 20°) t² = 0.22660 m within 1 %, counted by
    the ux, uy columns from the stage's start (reset_displacements)."""
    stages = """
[[stage]]
name = "settle"
solve = "equilibrium"
[[stage]]
name = "weaken"
solve = "dynamic"
duration = 0.5
reset_displacements = true
[stage.joint.j]
friction = 20.0
"""
    _, sc = _scene(_incline(stages=stages), tmp_path)
    r = rockdem.run(sc)
    h = r.stages[1].history
    c, s = math.cos(math.radians(30.0)), math.sin(math.radians(30.0))
    k = h.names.index("block")
    assert h.columns["ux"][0, k] == h.columns["uy"][0, k] == 0.0
    d = -(h.columns["ux"][-1, k] * c + h.columns["uy"][-1, k] * s)
    expected = 0.5 * G * (s - c * math.tan(math.radians(20.0))) * 0.5**2
    assert d == pytest.approx(expected, rel=0.01)
    # settled by the equilibrium stage (damped, UDEC's default factor 0.8) and at rest there
    assert r.stages[0].summary["settings"]["local_damping"] == 0.8
    assert r.stages[1].summary["settings"]["local_damping"] == 0.0
    assert abs(r.stages[0].history["block"]["vx"][-1]) < 1e-4


def test_bolt_installed_in_a_stage_then_holds_the_block(tmp_path):
    """A bolt along the slope from the block to the fixed anchor, installed in stage 2 where
    the block rests (φ = 40°), is unloaded there; stage 3 makes the joint frictionless and
    solves: the bolt holds N = W sin 30° (force balance along the slope) within 0.1 %."""
    c, s = math.cos(math.radians(30.0)), math.sin(math.radians(30.0))
    a = [c * 1.5 - s * 0.5, s * 1.5 + c * 0.5]  # in the block
    b = [c * 6.0 - s * 0.5, s * 6.0 + c * 0.5]  # in the anchor, up-slope: axis ∥ slope
    stages = f"""
[[stage]]
name = "settle"
solve = "equilibrium"
[[stage]]
name = "bolt"
solve = "equilibrium"
[[stage.bolt]]
name = "b1"
a = {a}
b = {b}
blocks = ["block", "anchor"]
stiffness = 1e8
[[stage]]
name = "weaken"
solve = "equilibrium"
unbalanced_ratio = 1e-7
[stage.joint.j]
friction = 0.0
"""
    _, sc = _scene(_incline(stages=stages), tmp_path)
    r = rockdem.run(sc)
    assert [x["status"] for x in r.summary["stages"]] == ["equilibrium"] * 3
    weight = 2600.0 * 2.0 * G
    n2 = r.stages[1].summary["bolts"]["b1"]["axial_force"]
    assert abs(n2) < 1e-4 * weight  # installed unloaded where the block was
    n3 = r.stages[2].summary["bolts"]["b1"]["axial_force"]
    assert n3 == pytest.approx(weight * s, rel=1e-3)
    assert "bolt_force:b1" in r.stages[2].history.columns
    assert "bolt_force:b1" not in r.stages[0].history.columns


def test_water_added_and_removed_by_stages(tmp_path):
    """Water appears in the ledger of the stages that have it, and only there; each stage's
    balance closes (the water potential counted from the stage's start)."""
    stages = """
[[stage]]
name = "dry"
solve = "dynamic"
duration = 0.05
[[stage]]
name = "wet"
solve = "dynamic"
duration = 0.05
water = { surface = [[-10.0, 0.5], [10.0, 0.5]] }
[[stage]]
name = "drained"
solve = "dynamic"
duration = 0.05
water = "none"
"""
    _, sc = _scene(_incline(stages=stages), tmp_path)
    r = rockdem.run(sc)
    has = ["water_potential" in x.summary["energy"] for x in r.stages]
    assert has == [False, True, False]
    assert abs(r.stages[1].summary["energy"]["water_potential"]) > 0.0
    for x in r.stages:  # the as-placed block rocks (issue 12): ~5e-5, "good" is <= 1e-3
        assert abs(x.summary["energy"]["relative_residual"]) < 1e-3


# ------------------------------------------------------------------------------ the example
def _quick_example(folder: Path, stage2: str = "", quake: float = 0.4) -> Path:
    """cases/staged_slope.toml, short: the quake stage ``quake`` s, no figure, a checkpoint
    every 300 steps; ``stage2`` replaces the excavation stage's solve settings."""
    text = (CASES / "staged_slope.toml").read_text(encoding="utf-8")
    text = text.replace("duration = 3.0\ndamping", f"duration = {quake}\ndamping")
    text = text.replace(
        "frame_interval = 0.25",
        "frame_interval = 0.1\nfigure = false\ncheckpoint = { every_steps = 300 }",
    )
    # Records must lie in the scene's folder (issue 21 item 5): copy them next to the scene.
    import shutil

    shutil.copytree(CASES / "records", folder / "records", dirs_exist_ok=True)
    if stage2:
        text = text.replace(
            'name = "excavate-toe"\nsolve = "equilibrium"', f'name = "excavate-toe"\n{stage2}'
        )
    path = folder / "staged.toml"
    path.write_text(text, encoding="utf-8")
    return path


def test_staged_example_through_the_cli(tmp_path, capsys):
    """The shipped example: three folders, each a complete run folder; the stages chain (each
    starts where the previous ended, the toe is gone from stage 2 on); the base follows the
    record in stage time; the top-level summary lists the stages."""
    path = _quick_example(tmp_path, quake=0.25)
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out), "--no-progress"]) == 0
    printed = capsys.readouterr().out
    assert "stage 2 'excavate-toe' (equilibrium): equilibrium" in printed
    top = json.loads((out / "summary.json").read_text())
    assert top["staged"] and top["status"] == "completed" and top["stages_run"] == 3
    folders = [s["folder"] for s in top["stages"]]
    assert folders == ["stage-1-equilibrium", "stage-2-excavate-toe", "stage-3-earthquake"]
    assert [s["equilibrium_reached"] for s in top["stages"][:2]] == [True, True]
    hist = []
    for f in folders:
        for name in ("history.csv", "summary.json", "checkpoint.npz", "frames/series.pvd"):
            assert (out / f / name).exists(), (f, name)
        hist.append(read_history_csv(out / f / "history.csv"))
    (t1, n1, c1), (t2, n2, c2), (t3, n3, c3) = hist
    assert "toe1" in n1 and "toe1" not in n2 and n2 == n3
    rows = [n1.index(n) for n in n2]
    for col in ("x", "y", "rotation"):
        assert np.array_equal(c2[col][0], c1[col][-1, rows])
        assert np.array_equal(c3[col][0], c2[col][-1])
    assert np.all(c2["ux"][0] == 0.0)  # stage 2 resets displacements
    assert np.array_equal(c3["ux"][0], c2["ux"][-1])  # stage 3 does not
    start = top["stages"][2]["analysis_start_time"]
    assert start == pytest.approx(top["stages"][0]["time"] + top["stages"][1]["time"], abs=0)
    # The base: x(t) = ∫∫ a, a the record (piecewise linear, in g) from the stage's start.
    rec = np.loadtxt(CASES / "records" / "staged_slope_quake.csv", delimiter=",", skiprows=3)
    tt = np.linspace(0.0, t3[-1], 40001)
    acc = np.interp(tt, rec[:, 0], rec[:, 1]) * G
    v = np.concatenate([[0.0], np.cumsum(0.5 * (acc[1:] + acc[:-1]) * np.diff(tt))])
    x = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(tt))])
    k = n3.index("base")
    ux = c3["x"][:, k] - c3["x"][0, k]
    assert abs(ux[-1]) > 5e-4
    np.testing.assert_allclose(ux, np.interp(t3, tt, x), atol=1e-3 * abs(ux[-1]))
    assert np.all(c3["y"][:, k] == c3["y"][0, k])
    # stage summaries say which stage they are
    s2 = json.loads((out / folders[1] / "summary.json").read_text())
    assert s2["stage"]["index"] == 2 and s2["stage"]["removed"] == ["toe1", "toe2"]


def _compare_staged(ref: Path, other: Path) -> None:
    top_a, top_b = (json.loads((p / "summary.json").read_text()) for p in (ref, other))
    for d in (top_a, top_b):
        for f in STAGED_EXECUTION_FIELDS:
            d.pop(f)
    assert top_a == top_b
    for st in top_a["stages"]:
        a, b = ref / st["folder"], other / st["folder"]
        assert (a / "history.csv").read_bytes() == (b / "history.csv").read_bytes(), st
        fa = {p.name: p.read_bytes() for p in sorted((a / "frames").iterdir())}
        fb = {p.name: p.read_bytes() for p in sorted((b / "frames").iterdir())}
        assert fa == fb, st
        sa, sb = (json.loads((p / "summary.json").read_text()) for p in (a, b))
        for d in (sa, sb):
            for f in EXECUTION_FIELDS:
                d.pop(f)
        assert sa == sb, st
        ca, cb = read_checkpoint(a / CHECKPOINT_FILE), read_checkpoint(b / CHECKPOINT_FILE)
        for key in ca.solver:
            if key != "compute_seconds":
                x, y = np.asarray(ca.solver[key]), np.asarray(cb.solver[key])
                assert x.shape == y.shape and x.tobytes() == y.tobytes(), (st, key)


def test_sigkill_in_stage_2_then_resume_is_byte_identical(tmp_path):
    """`rockdem run` of the three-stage example killed (SIGKILL) inside stage 2, then
    `--resume`d: every stage's history.csv, frames, summary (apart from execution fields) and
    final state, and the top-level summary, are those of the uninterrupted run, byte for
    byte. (Stage 2 is made a 0.6 s damped dynamic stage so the kill lands inside it.)"""
    path = _quick_example(
        tmp_path,
        stage2='solve = "dynamic"\nduration = 0.6\ndamping = {kind = "local", factor = 0.8}',
        quake=0.05,
    )
    ref, killed = tmp_path / "ref", tmp_path / "killed"
    assert main(["run", str(path), "--out", str(ref), "--no-progress", "--quiet"]) == 0
    env = dict(os.environ, PYTHONPATH=str(Path(rockdem.__file__).parents[1]))
    proc = subprocess.Popen(
        [sys.executable, "-m", "rockdem.cli", "run", str(path), "--out", str(killed)],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    ck2 = killed / "stage-2-excavate-toe" / CHECKPOINT_FILE
    try:
        # A wall-clock wait, not a result: the child may compile kernels on a loaded machine.
        deadline = time.monotonic() + 600.0
        while not ck2.exists():
            assert proc.poll() is None, proc.stderr.read().decode()
            assert time.monotonic() < deadline, "no stage-2 checkpoint after 600 s"
            time.sleep(0.005)
        # Stage 2 takes ~0.2 s of wall time on an idle CI core: a kill up to 0.2 s after its
        # first checkpoint could land after its last one (seen in CI: "finished" at the kill).
        delay = random.uniform(0.0, 0.02)
        time.sleep(delay)
        assert proc.poll() is None, "the run finished before the kill"
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        proc.stderr.close()
    assert proc.returncode == -signal.SIGKILL
    at_kill = read_checkpoint(ck2)
    where = (
        f"killed {delay:.3f} s after stage 2's first checkpoint, step {at_kill.solver['isim'][0]}"
    )
    assert not at_kill.run["finished"], where
    assert not (killed / "stage-3-earthquake").exists(), where
    assert main(["run", str(path), "--out", str(killed), "--no-progress", "--resume"]) == 0
    top = json.loads((killed / "summary.json").read_text())
    assert top["resumed_from_stage"] == 2, where
    try:
        _compare_staged(ref, killed)
    except AssertionError as err:
        raise AssertionError(f"{where}: {err}") from None


def test_python_api_interrupt_and_resume(tmp_path, monkeypatch):
    """Through the Python API: interrupted at a checkpoint of stage 2 (KeyboardInterrupt),
    then rockdem.run(..., resume=True): the same outputs as the uninterrupted run; and a
    resume of a finished staged run rewrites the same outputs."""
    import rockdem.io.checkpoint as ck

    path = _quick_example(tmp_path, quake=0.05)
    sc = rockdem.load_scene(path)
    ref = rockdem.run(sc, out=tmp_path / "ref")
    assert isinstance(ref, rockdem.runner.stages.StagedResult) and len(ref.stages) == 3
    original = ck.write_checkpoint
    seen = {"n": 0}

    def stop_in_stage_2(path, **kw):
        original(path, **kw)
        if "stage-2" in str(path):
            seen["n"] += 1
            if seen["n"] == 3:
                raise KeyboardInterrupt

    monkeypatch.setattr(ck, "write_checkpoint", stop_in_stage_2)
    with pytest.raises(KeyboardInterrupt):
        rockdem.run(sc, out=tmp_path / "cut")
    monkeypatch.setattr(ck, "write_checkpoint", original)
    r = rockdem.run(sc, out=tmp_path / "cut", resume=True)
    assert r.summary["resumed_from_stage"] == 2
    _compare_staged(tmp_path / "ref", tmp_path / "cut")
    for a, b in zip(ref.stages, r.stages, strict=True):
        for col in a.history.columns:
            assert np.array_equal(a.history.columns[col], b.history.columns[col])
    rockdem.run(sc, out=tmp_path / "cut", resume=True)  # all stages finished: same files
    _compare_staged(tmp_path / "ref", tmp_path / "cut")


_TWO_SHORT = """
[[stage]]
name = "first"
solve = "dynamic"
duration = 0.02
[[stage]]
name = "second"
solve = "dynamic"
duration = 0.02
[stage.joint.j]
friction = 35.0
"""


def test_resume_refuses_an_edited_stage_naming_it(tmp_path, capsys):
    text = _incline(stages=_TWO_SHORT).replace('"none"', "{ every_steps = 100 }")
    path, _ = _scene(text, tmp_path)
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out), "--no-progress", "--quiet"]) == 0
    path.write_text(text.replace("friction = 35.0", "friction = 36.0"))
    assert main(["run", str(path), "--out", str(out), "--no-progress", "--resume"]) == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert err.startswith("error:") and "different scene" in err and str(path) in err
    assert "[[stage]] 'second' joint j friction: 35.0 -> 36.0" in err


def test_new_run_clears_the_stage_folders_of_an_earlier_run(tmp_path):
    path, _ = _scene(_incline(stages=_TWO_SHORT), tmp_path)
    from rockdem.io.atomic import prepare_output_dir
    from rockdem.io.outdir import OutputFolder

    out = tmp_path / "out"
    # An earlier run's folders, written as rockdem writes them (with their manifests: a
    # folder of files rockdem did not write is refused, issue 21 item 2).
    prepare_output_dir(out)
    prepare_output_dir(out / "stage-7-old")
    with OutputFolder.acquire(out / "stage-7-old") as od:
        od.open_manifest()
        with od.writing("summary.json") as p:
            p.write_text("{}")
    (out / "notes.txt").write_text("mine")
    assert main(["run", str(path), "--out", str(out), "--no-progress", "--quiet"]) == 0
    assert not (out / "stage-7-old").exists()
    assert (out / "notes.txt").read_text() == "mine"


# ------------------------------------------------------------------------------ input
def _error(text: str, tmp_path) -> str:
    path = tmp_path / "bad.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(SceneError) as err:
        sc = rockdem.load_scene(path)
        rockdem.run(sc)
    return str(err.value)


@pytest.mark.parametrize(
    "stages,expected",
    [
        ('[[stage]]\nname = "a"\nsolve = "equilibrium"\nremov = ["x"]\n',
         "[[stage]] 'a': unknown key 'remov'; did you mean 'remove'?"),
        ('[[stage]]\nname = "a"\n', "[[stage]] 'a': missing required key 'solve'"),
        ('[[stage]]\nname = "a"\nsolve = "static"\n', "key 'solve' = 'static'"),
        ('[[stage]]\nname = "a"\nsolve = "dynamic"\nunbalanced_ratio = 1e-5\n',
         "key 'unbalanced_ratio' belongs to solve = \"equilibrium\""),
        ('[[stage]]\nname = "a"\nsolve = "dynamic"\nremove = ["nope*"]\n',
         "[[stage]] 'a': key 'remove[0]' = 'nope*' matches no block"),
        ('[[stage]]\nname = "a"\nsolve = "dynamic"\n[stage.joint.j]\nlaw = "barton-bandis"\n',
         "key 'law' cannot change between stages"),
        ('[[stage]]\nname = "a"\nsolve = "dynamic"\n[stage.joint.j]\nfriction = 95.0\n',
         "[[stage]] 'a': [stage.joint.j]: key 'friction'"),
        ('[[stage]]\nname = "a"\nsolve = "dynamic"\n[stage.joint.k]\nfriction = 5.0\n',
         "[stage.joint.k] names no defined joint"),
        ('[[stage]]\nname = "a"\nsolve = "dynamic"\n[stage.motion.block]\n'
         "velocity = [[0.0, 1.0, 0.0]]\n", "block 'block' is free"),
        ('[[stage]]\nname = "a"\nsolve = "dynamic"\nremove_bolts = ["b9"]\n',
         "key 'remove_bolts' names 'b9'"),
        ('[[stage]]\nname = "a"\nsolve = "dynamic"\n[stage.output]\nintervall = 0.1\n',
         "[[stage]] 'a'.output: unknown key 'intervall'"),
        ('[[stage]]\nname = "a"\nsolve = "dynamic"\n[[stage]]\nname = "a"\nsolve = "dynamic"\n',
         "duplicate stage name 'a'"),
    ],
)  # fmt: skip
def test_stage_input_errors_name_file_stage_and_key(tmp_path, stages, expected):
    msg = _error(_incline(stages=stages), tmp_path)
    assert "bad.toml" in msg and expected in msg, msg


def test_staged_scene_refusals(tmp_path):
    st = '[[stage]]\nname = "a"\nsolve = "dynamic"\n'
    dda = _incline(stages=st).replace('method = "dem"', 'method = "dda"')
    msg = _error(
        dda.replace("density = 2600.0", "density = 2600.0\nyoung = 1e9\npoisson = 0.2"), tmp_path
    )
    assert "[[stage]] 'a'" in msg and 'method = "dem" only' in msg and "'dda'" in msg
    moving = _incline(stages=st).replace(
        'name = "anchor"\nmaterial = "rock"\nfixed = true\n',
        'name = "anchor"\nmaterial = "rock"\nmotion = { velocity = [[0.0, 0.0, 0.0]] }\n',
    )
    assert "[stage.motion.anchor]" in _error(moving, tmp_path)
    bolted = """
[[stage]]
name = "a"
solve = "dynamic"
duration = 0.01
[[stage.bolt]]
name = "b1"
a = [0.8, 0.9]
b = [0.8, -0.5]
stiffness = 1e7
[[stage]]
name = "dig"
solve = "dynamic"
duration = 0.01
remove = ["block"]
"""
    msg = _error(_incline(stages=bolted), tmp_path)
    assert "[[stage]] 'dig'" in msg and "carries bolt 'b1'" in msg


def test_scene_without_stages_keeps_its_fingerprint():
    """No [[stage]]: the canonical scene text (hence checkpoints) is what it was."""
    sc = rockdem.load_scene(CASES / "sliding_block.toml")
    _, text = scene_fingerprint(sc)
    assert "stages" not in json.loads(text)
    data = tomllib.loads((CASES / "sliding_block.toml").read_text())
    assert scene_fingerprint(scene_from_dict(data))[0] == scene_fingerprint(sc)[0]


# ------------------------------------------------------------------------------ fos
def test_fos_of_the_final_stage_state(tmp_path):
    """V2 (Hoek & Bray plane failure, FS = 1.347) with a buttress at the toe: stage 1 solves
    with the buttress, stage 2 excavates it. `rockdem fos` reduces the final state (no
    buttress): 1.347 within 2 %; with the buttress (a one-stage scene) it is higher."""
    text = (CASES / "v2_planar_slide.toml").read_text(encoding="utf-8")
    text = text.replace(
        '[[block]]\nname = "base"',
        '[[joint]]\nname = "other"\nlaw = "coulomb"\nkn = 1e10\nks = 1e10\nfriction = 45.0\n\n'
        '[[block]]\nname = "buttress"\nmaterial = "base"\n'
        "vertices = [[-8.0, 0.0], [0.0, 0.0], [4.0, 6.928203230275509], [-8.0, 6.928203230275509]]"
        '\n\n[[block]]\nname = "base"',
    )
    text += (
        '\n[[stage]]\nname = "buttressed"\nsolve = "equilibrium"\n'
        '\n[[stage]]\nname = "excavated"\nsolve = "equilibrium"\nremove = ["buttress"]\n'
    )
    path = tmp_path / "v2_staged.toml"
    path.write_text(text, encoding="utf-8")
    r = rockdem.factor_of_safety(path, joints=["plane"], tolerance=0.02)
    assert r.factor == pytest.approx(1.347, rel=0.02)
    assert any("stage 2 'excavated'" in n for n in r.notes)
    with pytest.raises(RockdemError, match="needs solver 'dem'"):
        rockdem.factor_of_safety(path, joints=["plane"], solver="dda")


def test_stages_built_in_python(tmp_path):
    """The same stages built with rockdem.Stage objects: validated by the same code, run by
    rockdem.run; a stage lowering φ below the slope angle sets the resting block sliding."""
    _, sc = _scene(_incline(), tmp_path)
    sc.stages = [
        rockdem.Stage(name="settle", solve="equilibrium"),
        rockdem.Stage(
            name="weaken", solve="dynamic", duration=0.1, joint={"j": {"friction": 20.0}}
        ),
    ]
    r = rockdem.run(sc)
    assert [x.summary["stage"]["name"] for x in r.stages] == ["settle", "weaken"]
    speed = np.hypot(r.history["block"]["vx"], r.history["block"]["vy"])
    a = G * (0.5 - math.cos(math.radians(30.0)) * math.tan(math.radians(20.0)))
    assert speed[-1] == pytest.approx(a * 0.1, rel=0.02)
    with pytest.raises(SceneError, match="key 'solve' = 'static'"):
        rockdem.Stage(name="x", solve="static")
    sc.stages.append(rockdem.Stage(name="x", solve="dynamic", joint={"nope": {"friction": 1.0}}))
    with pytest.raises(SceneError, match=r"\[stage.joint.nope\] names no defined joint"):
        rockdem.run(sc)
