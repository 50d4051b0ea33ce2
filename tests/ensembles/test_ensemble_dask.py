"""Ensembles on Dask (rockdem.ensemble): PoF of the planar slide by LE members against an
independent Monte Carlo of Hoek & Bray's formula, byte-identical members.csv on 1 and 2
workers and after a kill + rerun, failed members recorded, ``run`` members against the
sliding-block solution, and a separate-process scheduler + worker through ``--scheduler``."""

from __future__ import annotations

import math
import os
import signal
import socket
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

import rockdem
from rockdem.cli import main as cli_main

ROOT = Path(__file__).resolve().parents[2]
CASE = ROOT / "cases" / "ensembles" / "planar_ensemble.toml"
PY = sys.executable


@pytest.fixture(scope="module")
def client():
    """One 2-worker LocalCluster for the module (the default cluster, sized down)."""
    from rockdem.ensembles.cluster import dask_client

    with dask_client(workers=2) as c:
        yield c


def _hoek_bray_fs(phi_deg, c):
    """Independent planar FS of the case's block: W and A from its vertices (shoelace), dry,
    FS = (c A + W cos ψp tan φ) / (W sin ψp)."""
    data = tomllib.loads(CASE.read_text())
    v = np.array(next(b for b in data["block"] if b["name"] == "wedge")["vertices"])
    area = 0.5 * abs(np.dot(v[:, 0], np.roll(v[:, 1], -1)) - np.dot(v[:, 1], np.roll(v[:, 0], -1)))
    w = area * 2599.388379204893 * 9.81
    a_len = np.hypot(*(v[1] - v[0]))  # toe (vertex 0) to crack bottom (vertex 1)
    psi = math.radians(30.0)
    return (c * a_len + w * math.cos(psi) * np.tan(np.radians(phi_deg))) / (w * math.sin(psi))


def test_le_pof_matches_independent_monte_carlo(client, tmp_path):
    n = 20_000
    r = rockdem.ensemble(CASE, n, out=tmp_path / "le", client=client, progress=False)
    assert r.summary["n_ok"] == n and r.summary["n_error"] == 0
    # every member's FS is Hoek & Bray's for its own inputs
    fs = np.array([m["fs"] for m in r.records])
    assert np.allclose(fs, _hoek_bray_fs(r.inputs[:, 0], r.inputs[:, 1]), rtol=1e-9, atol=0)
    # independent Monte Carlo: scipy's truncated normal and lognormal, 2e6 samples
    rng = np.random.default_rng(2026)
    phi = stats.truncnorm(-5, 5, loc=35.0, scale=3.0).rvs(2_000_000, random_state=rng)
    s2 = math.log1p(0.5**2)
    c = stats.lognorm(math.sqrt(s2), scale=20e3 * math.exp(-s2 / 2)).rvs(
        4_000_000, random_state=rng
    )
    c = c[c <= 200e3][: len(phi)]
    p_mc = float(np.mean(_hoek_bray_fs(phi, c) < 1.0))
    lo, hi = r.summary["pof_ci95"]
    assert lo <= p_mc <= hi, (r.pof, (lo, hi), p_mc)
    assert r.summary["n_failed"] > 20  # the comparison is not vacuous
    sens = r.summary["sensitivity"]["spearman"]
    assert sens["joint.plane.friction"] > sens["joint.plane.cohesion"] > 0
    for name in ("fs.png", "convergence.png", "tornado.png", "ensemble.json"):
        assert (tmp_path / "le" / name).stat().st_size > 0


def test_members_csv_identical_on_1_and_2_workers(client, tmp_path):
    from rockdem.ensembles.cluster import dask_client

    kw = dict(batch=37, progress=False, figures=False)
    rockdem.ensemble(CASE, 500, out=tmp_path / "two", client=client, **kw)
    with dask_client(workers=1) as one:
        rockdem.ensemble(CASE, 500, out=tmp_path / "one", client=one, **kw)
        # DEM run members too (the sliding block of test_run_members_...)
        slide = tmp_path / "slide.toml"
        slide.write_text(SLIDE)
        rockdem.ensemble(slide, 4, out=tmp_path / "run1", client=one, progress=False)
    rockdem.ensemble(slide, 4, out=tmp_path / "run2", client=client, progress=False)
    run1 = (tmp_path / "run1" / "members.csv").read_bytes()
    assert run1 == (tmp_path / "run2" / "members.csv").read_bytes()
    a = (tmp_path / "one" / "members.csv").read_bytes()
    assert a == (tmp_path / "two" / "members.csv").read_bytes()
    assert (tmp_path / "one" / "ensemble.json").read_bytes() == (
        tmp_path / "two" / "ensemble.json"
    ).read_bytes()
    # a rerun runs nothing and rewrites the same bytes
    r = rockdem.ensemble(CASE, 500, out=tmp_path / "one", client=client, **kw)
    assert r.timing["members_run"] == 0
    assert (tmp_path / "one" / "members.csv").read_bytes() == a


def test_kill_and_rerun_gives_identical_members(client, tmp_path):
    n, batch = 3000, 10
    ref = tmp_path / "ref"
    rockdem.ensemble(CASE, n, out=ref, client=client, batch=batch, progress=False, figures=False)
    out = tmp_path / "killed"
    # the same ensemble, batch size from the [ensemble] table (10 LE members a batch), run by
    # the CLI in its own session so that the kill takes its LocalCluster workers too
    case = tmp_path / "case.toml"
    case.write_text(CASE.read_text().replace("[ensemble]\n", f"[ensemble]\nbatch = {batch}\n"))
    argv = ["ensemble", str(case), "--samples", str(n), "--workers", "1", "--out", str(out)]
    cmd = [PY, "-c", f"from rockdem.cli import main; main({argv!r})"]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(cmd, env=env, start_new_session=True, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 120
        while len(list((out / "members").glob("batch_*.json"))) < 3:
            assert proc.poll() is None and time.monotonic() < deadline, "no batch before kill"
            time.sleep(0.05)
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(30)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    done = len(list((out / "members").glob("batch_*.json")))
    assert 3 <= done < n // batch, done  # killed part-way
    assert not (out / "members.csv").exists()
    r = rockdem.ensemble(case, n, out=out, client=client, progress=False, figures=False)
    assert r.timing["members_skipped"] == done * batch
    assert (out / "members.csv").read_bytes() == (ref / "members.csv").read_bytes()


def test_failed_members_are_recorded_with_reason(client, tmp_path):
    case = tmp_path / "bad.toml"
    # friction uniform in [-5, 40] deg: planar LE refuses the negative ones
    text = CASE.read_text().replace(
        'friction = { dist = "normal", mean = 35.0, std = 3.0, min = 20.0, max = 50.0 }',
        'friction = { dist = "uniform", min = -5.0, max = 40.0 }',
    )
    case.write_text(text)
    r = rockdem.ensemble(case, 400, out=tmp_path / "bad", client=client, progress=False)
    s = r.summary
    neg = int(np.sum(r.inputs[:, 0] < 0))
    assert neg > 0 and s["n_error"] == neg and s["n_ok"] == 400 - neg
    bad = [m for m in r.records if m["status"] == "error"]
    assert all("friction" in m["reason"] for m in bad)
    rows = (tmp_path / "bad" / "members.csv").read_text().splitlines()
    assert len(rows) == 401 and sum(",error," in x for x in rows) == neg


SLIDE = """
[ensemble]
method = "run"
runout_limit = 0.05
[scene]
name = "slide"
gravity = [0.0, -9.81]
[[material]]
name = "rock"
density = 2500.0
[[joint]]
name = "incline"
law = "coulomb"
kn = 1e10
ks = 1e10
friction = { dist = "uniform", min = 15.0, max = 25.0 }
[[block]]
name = "base"
material = "rock"
fixed = true
vertices = [[0.0, 0.0], [40.0, 0.0], [0.0, 23.0940]]
[[block]]
name = "block"
material = "rock"
vertices = [[1.7321, 22.0940], [3.4641, 21.0940], [3.9641, 21.9600], [2.2321, 22.9600]]
[solver]
method = "dem"
duration = 0.4
[output]
interval = 0.1
"""


def test_run_members_match_the_sliding_block(client, tmp_path):
    case = tmp_path / "slide.toml"
    case.write_text(SLIDE)
    r = rockdem.ensemble(case, 6, out=tmp_path / "slide", client=client, progress=False)
    assert r.summary["n_ok"] == 6, [m["reason"] for m in r.records]
    phi = np.radians(r.inputs[:, 0])
    a = 9.81 * (math.sin(math.radians(30)) - math.cos(math.radians(30)) * np.tan(phi))
    d = 0.5 * a * 0.4**2
    runout = np.array([m["runout"] for m in r.records])
    # V1 accuracy of the DEM slide (cases/sliding_block.toml): within 1 % + 1 mm
    assert np.allclose(runout, d, rtol=0.01, atol=1e-3), (runout, d)
    assert r.summary["n_failed"] == int(np.sum(d > 0.05))


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_separate_process_scheduler_and_worker(tmp_path):
    port = _free_port()
    addr = f"tcp://127.0.0.1:{port}"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    dask = str(Path(PY).parent / "dask")
    procs = []
    try:
        procs.append(subprocess.Popen(
            [dask, "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            start_new_session=True))  # fmt: skip
        procs.append(subprocess.Popen(
            [dask, "worker", addr, "--nthreads", "1", "--nworkers", "1", "--no-dashboard"],
            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            start_new_session=True))  # fmt: skip
        from dask.distributed import Client

        with Client(addr, timeout=60) as c:
            c.wait_for_workers(1, timeout=60)
        out = tmp_path / "remote"
        argv = ["ensemble", str(CASE), "--samples", "2000", "--scheduler", addr]
        assert cli_main([*argv, "--out", str(out), "--no-progress", "--quiet"]) == 0
        local = tmp_path / "local"
        assert cli_main(["ensemble", str(CASE), "--samples", "2000", "--workers", "1",
                         "--out", str(local), "--no-progress", "--quiet"]) == 0  # fmt: skip
        assert (out / "members.csv").read_bytes() == (local / "members.csv").read_bytes()
    finally:
        for p in procs:
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGTERM)
        for p in procs:
            try:
                p.wait(20)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)


def test_fos_members_match_their_le_members(client, tmp_path):
    """DEM strength-reduction members of the planar case: each member's FS within 2 % of
    Hoek & Bray's for its own sampled φ and c (the ± 2 % of tests/fos/test_fos_cases.py);
    member k has the same inputs as LE member k."""
    n = 3
    r = rockdem.ensemble(CASE, n, method="fos", out=tmp_path / "fos", client=client)
    assert r.summary["n_ok"] == n, [m["reason"] for m in r.records]
    fs = np.array([m["fs"] for m in r.records])
    le = rockdem.ensemble(CASE, 50, out=tmp_path / "le", client=client, figures=False)
    assert np.array_equal(le.inputs[:n], r.inputs)
    assert np.allclose(fs, [m["fs"] for m in le.records[:n]], rtol=0.02, atol=0)


def test_cli_errors_are_one_clear_message(tmp_path, capsys):
    plain = str(ROOT / "cases" / "v2_planar_slide.toml")
    assert cli_main(["ensemble", plain, "--samples", "1", "--out", str(tmp_path / "a")]) == 2
    assert "needs an [ensemble.le] table" in capsys.readouterr().err
    assert cli_main(["ensemble", plain, "--fos", "--samples", "1", "--out", str(tmp_path)]) == 2
    assert "no distribution in the scene" in capsys.readouterr().err
    assert cli_main(["ensemble", str(CASE), "--samples", "0", "--out", str(tmp_path / "b")]) == 2
    assert "samples = 0" in capsys.readouterr().err


def test_another_spec_in_the_folder_is_refused(client, tmp_path):
    rockdem.ensemble(CASE, 20, out=tmp_path, client=client, figures=False)
    with pytest.raises(rockdem.RockdemError, match="another scene, method, N or seed"):
        rockdem.ensemble(CASE, 20, seed=5, out=tmp_path, client=client, figures=False)
    r = rockdem.ensemble(CASE, 20, seed=5, out=tmp_path, client=client, overwrite=True)
    assert r.timing["members_run"] == 20


def _le_case(tmp_path, le: str) -> Path:
    """The planar case with its [ensemble.le] table replaced by ``le`` (TOML lines)."""
    text = CASE.read_text()
    i = text.index("\n[ensemble.le]") + 1
    case = tmp_path / "le_case.toml"
    case.write_text(text[:i] + le + "\n" + text[text.index("[scene]") :])
    return case


def test_wedge_le_members_scale_with_tan_phi(client, tmp_path):
    """V5 wedge (Hoek & Bray: FS = 1.7407 dry at φ1 = φ2 = 35°), φ1 = φ2 sampled, c = 0: FS is
    proportional to tan φ, so FS = 1.7407 tan φ / tan 35° (± 1e-4, the published 4 decimals);
    plane 1's dip direction sampled inside its list moves the FS."""
    le = """[ensemble.le]
analysis = "wedge"
plane1 = [45.0, 105.0]
plane2 = [70.0, 235.0]
face = [65.0, 185.0]
top = [12.0, 195.0]
height = 40.0
unit_weight = 25e3
friction1 = { dist = "normal", mean = 35.0, std = 3.0, min = 25.0, max = 45.0 }
friction2 = { ref = "ensemble.le.friction1" }
"""
    r = rockdem.ensemble(_le_case(tmp_path, le), 40, out=tmp_path / "w", client=client)
    phi = r.inputs[:, r.names.index("ensemble.le.friction1")]
    fs = np.array([m["fs"] for m in r.records])
    expected = 1.7407 * np.tan(np.radians(phi)) / math.tan(math.radians(35.0))
    assert np.allclose(fs, expected, rtol=1e-4, atol=0)
    moved = le.replace("plane1 = [45.0, 105.0]", 'plane1 = [45.0, { dist = "uniform", '
                       "min = 100.0, max = 110.0 }]")  # fmt: skip
    r2 = rockdem.ensemble(_le_case(tmp_path, moved), 40, out=tmp_path / "w2", client=client)
    assert r2.names[-2:] == ["ensemble.le.plane1.1", "ensemble.le.friction1"]
    assert r2.summary["n_ok"] == 40
    assert abs(r2.summary["sensitivity"]["spearman"]["ensemble.le.plane1.1"]) > 0.1


def test_toppling_le_members_against_the_critical_friction(client, tmp_path):
    """Goodman–Bray example (φ_crit = 38.134° from the published equations, VALIDATION.md
    V4): FS = tan φ / tan φ_crit (± 1e-4: φ_crit to 3 decimals), failed exactly when φ < φ_crit."""
    le = """[ensemble.le]
analysis = "toppling"
example = true
friction_angle = { dist = "uniform", min = 34.0, max = 42.0 }
"""
    r = rockdem.ensemble(_le_case(tmp_path, le), 30, out=tmp_path / "t", client=client)
    phi = r.inputs[:, r.names.index("ensemble.le.friction_angle")]
    fs = np.array([m["fs"] for m in r.records])
    assert np.allclose(fs, np.tan(np.radians(phi)) / math.tan(math.radians(38.134)), rtol=1e-4)
    far = np.abs(phi - 38.134) > 0.01
    failed = np.array([m["failed"] for m in r.records])
    assert np.array_equal(failed[far], (phi < 38.134)[far])
