"""DDA reliability (issue 7, DDA half): exact checkpoint/restore, blow-ups that stop the run with
status "unstable", a message naming the block or contact and the last good state kept (history
row, VTK frame, checkpoint), and the per-block stresses/strains and deformed outlines in the VTK
frames. The SIGKILL restart test is in tests/solvers/dem/test_reliability.py (one case per
solver)."""

from __future__ import annotations

import re
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[3] / "validation"))

from dda_common import block, incline_blocks, rect, scene, stack_blocks  # noqa: E402

import rockdem  # noqa: E402
from rockdem.io.checkpoint import CHECKPOINT_FILE, read_checkpoint  # noqa: E402
from rockdem.io.results import read_history_csv  # noqa: E402
from rockdem.model.model import build_model  # noqa: E402
from rockdem.runner import runner  # noqa: E402
from rockdem.solvers import make_solver  # noqa: E402
from rockdem.solvers.dda import blocks as B  # noqa: E402
from rockdem.solvers.dda import state as S  # noqa: E402
from rockdem.solvers.dda.driver import DdaSolver  # noqa: E402

E = 5e9  # the Young's modulus of dda_common's material (Pa)


def _same_bits(a, b) -> bool:
    a, b = np.atleast_1d(np.asarray(a)), np.atleast_1d(np.asarray(b))
    if a.shape != b.shape or a.dtype != b.dtype:
        return False
    if a.dtype.kind in "fc":
        return np.array_equal(a.view(np.uint8), b.view(np.uint8))
    return np.array_equal(a, b)


def _assert_same_state(sa: dict, sb: dict) -> None:
    assert set(sa) == set(sb)
    for key in sa:
        if key != "compute_seconds":
            assert _same_bits(sa[key], sb[key]), f"state '{key}' differs"


def _poison_workspaces(s: DdaSolver) -> None:
    """Fill every per-step work array with NaN / garbage: a restore must not depend on them."""
    for name in ("cw", "kx", "kb", "fb", "mw", "kd", "rhs", "dsol", "prof", "work", "cg_low"):
        getattr(s, name)[...] = np.nan
    for a in s.cg:
        a[...] = np.nan
    s.cs[...] = -7
    s.new.cgeo[...] = np.nan
    s.new.chist[...] = np.nan


def _tumbling_stack(duration=0.6, **solver):
    """Five blocks dropped 1 cm apart onto a base, the top ones offset and the top one thrown
    sideways at 2.5 m/s: impacts (contacts open and close), sliding, rotation, elastic stresses,
    g2 Δt cuts and regrowth (dt = 0.02 s); penalty 1e-4 × E, so it is raised on the way."""
    blocks = [block("base", rect(-2.0, -1.0, 5.0, 1.0), fixed=True)]
    blocks += [block(f"b{k}", rect(0.15 * k, 0.51 * k + 0.01, 1.0, 0.5)) for k in range(4)]
    blocks.append(block("b4", rect(0.6, 2.05, 1.0, 0.5), velocity=[2.5, 0.0]))
    return scene(blocks, duration=duration, friction=25.0, penalty=1e-4, dt=0.02, **solver)


# ------------------------------------------------------------------------------ checkpoint state
def test_restore_state_continues_bit_for_bit_mid_interval():
    """A state taken at step 37 of a tumbling stack (contacts opening and closing, Δt cuts,
    penalty raises) restored into a fresh solver whose work arrays hold NaN continues exactly
    like the original, to the same state bit for bit."""
    sc = _tumbling_stack()
    with pytest.warns(UserWarning):
        a = make_solver(build_model(sc))
        b = make_solver(build_model(sc))
    assert a.advance(0.6, pause_step=37) == S.PAUSED
    state = a.checkpoint_state()
    _poison_workspaces(b)
    b.restore_state(state)
    assert a.advance(0.6) == S.OK and b.advance(0.6) == S.OK
    led = a.ledger()
    assert led["penalty_raises"] >= 1 and led["dt_cuts"] >= 1 and led["oci_iterations_max"] > 2
    assert a.steps > 30 and a.isim[S.I_NREBUILDS] > 1
    _assert_same_state(a.checkpoint_state(), b.checkpoint_state())
    assert _same_bits(a.world_outline(), b.world_outline())


def test_restore_state_refuses_another_model_or_a_mid_step_state():
    a = DdaSolver(build_model(scene(stack_blocks(3), duration=0.1)))
    other = DdaSolver(build_model(scene(stack_blocks(2), duration=0.1)))
    with pytest.raises(rockdem.SolverError, match="n_blocks"):
        other.restore_state(a.checkpoint_state())
    state = a.checkpoint_state()
    state["isim"] = state["isim"].copy()
    state["isim"][S.I_PHASE] = S.PH_EVAL
    with pytest.raises(rockdem.SolverError, match="inside a step"):
        a.restore_state(state)
    dem = make_solver(build_model(scene(stack_blocks(3), duration=0.1, method="dem")))
    with pytest.raises(rockdem.SolverError, match="solver 'dem'"):
        a.restore_state(dem.checkpoint_state())


def test_runner_resume_of_a_dda_run_gives_the_same_files(tmp_path, monkeypatch):
    """Through the runner: a run stopped right after its 3rd checkpoint (every 10 steps, or
    at output events) and resumed gives the uninterrupted run's history.csv, frames, summary and
    final state, bit for bit."""
    sc = _tumbling_stack(duration=0.4)
    sc.output.interval = 0.05
    sc.output.frame_interval = 0.1
    ref = tmp_path / "ref"
    with pytest.warns(UserWarning):
        runner.run(sc, out=ref)
    sc.output.checkpoint = rockdem.scene.scene.Checkpoints(every_steps=10)
    import rockdem.io.checkpoint as ck

    original, count = ck.write_checkpoint, {"n": 0}

    def write_then_stop(*args, **kw):
        original(*args, **kw)
        count["n"] += 1
        if count["n"] == 3:
            raise KeyboardInterrupt

    monkeypatch.setattr(ck, "write_checkpoint", write_then_stop)
    cut = tmp_path / "cut"
    with pytest.raises(KeyboardInterrupt), pytest.warns(UserWarning):
        runner.run(sc, out=cut)
    monkeypatch.setattr(ck, "write_checkpoint", original)
    at_cut = read_checkpoint(cut / CHECKPOINT_FILE)
    n_cut = int(at_cut.solver["isim"][S.I_STEP])
    assert not at_cut.run["finished"] and n_cut >= 20
    with pytest.warns(UserWarning):
        r = runner.run(sc, out=cut, resume=True)
    assert r.summary["resumed_from_step"] == n_cut < r.summary["steps"]
    from test_reliability import _compare_runs

    _compare_runs(ref, cut)


# ------------------------------------------------------------------------------ blow-ups
def _run_tweaked(monkeypatch, sc, out, tweak):
    def make(model):
        s = make_solver(model)
        tweak(s)
        return s

    monkeypatch.setattr(runner, "make_solver", make)
    return runner.run(sc, out=out)


def _assert_last_good_state(out: Path, summary: dict, finite=("x", "y", "rotation")) -> dict:
    """Checkpoint, last VTK frame and last history row hold the state at the reported time."""
    import meshio

    c = read_checkpoint(out / CHECKPOINT_FILE)
    assert c.run["finished"] and c.run["status"] in S.UNSTABLE
    assert c.run["message"] == summary["message"]
    s = c.solver
    assert s["sim"][S.S_TIME] == summary["time"] and s["isim"][S.I_PHASE] == S.PH_STEP
    assert np.all(np.isfinite(s["bs"][:, B.BS_X : B.BS_F22 + 1]))
    assert np.all(np.isfinite(s["cgeo"])) and np.all(np.isfinite(s["chist"]))
    last = sorted((out / "frames").glob("blocks_*.vtu"))[-1]
    mesh = meshio.read(last)
    assert np.all(np.isfinite(mesh.points))
    assert f'file="{last.name}"' in (out / "frames" / "series.pvd").read_text()
    times, _, cols = read_history_csv(out / "history.csv")
    assert times[-1] == summary["time"]
    for key in finite:
        assert np.all(np.isfinite(cols[key])), key
    return s


def test_non_finite_velocity_stops_naming_the_block(tmp_path, monkeypatch):
    """A NaN velocity makes every solve non-finite: after the Δt cuts the run stops, naming
    the block and what is not finite; the kept state is the (finite-position) start."""
    sc = scene(stack_blocks(3), duration=0.1)

    def nan_velocity(s):
        s.bs[2, B.BS_V + 1] = np.nan

    r = _run_tweaked(monkeypatch, sc, tmp_path, nan_velocity)
    assert r.status == "unstable"
    msg = r.summary["message"]
    assert "the velocity of block 'b1' is not finite" in msg and "step 0" in msg
    # No NaN ever leaves a run (issue 21.6): the start itself is not finite, so nothing of it
    # is written — no history row, frame or checkpoint — and the message says so.
    assert "'vy' of block 'b1' = nan" in msg and "nothing of it was written" in msg
    times, _, _ = read_history_csv(tmp_path / "history.csv")
    assert len(times) == 0 and "nan" not in (tmp_path / "history.csv").read_text()
    assert not (tmp_path / CHECKPOINT_FILE).exists()
    assert not list((tmp_path / "frames").glob("blocks_*.vtu"))


def test_singular_system_names_the_block(tmp_path, monkeypatch):
    """A block of zero mass and stiffness (a floating, untouched block: singular system) stops
    the run naming that block, not with a traceback or a silent result."""
    blocks = stack_blocks(1) + [block("float", rect(5.0, 5.0, 1.0, 1.0))]
    sc = scene(blocks, duration=0.1, gravity=(0.0, 0.0))

    def singular(s):
        k = s.model.blocks.index("float")
        s.bc[k, B.BC_MASS] = 0.0
        s.bc[k, B.BC_D11 : B.BC_D33 + 1] = 0.0

    r = _run_tweaked(monkeypatch, sc, tmp_path, singular)
    assert r.status == "unstable"
    msg = r.summary["message"]
    assert "could not be solved (block 'float')" in msg and "time-step cuts" in msg
    _assert_last_good_state(tmp_path, r.summary)


def _heavy_block(penalty):
    """A 1 m block of density 2.5e6 kg/m³ (weight 2.45e7 N/m) on a fixed base."""
    sc = scene(
        [block("base", rect(-2, -1, 4, 1), fixed=True), block("a", rect(-0.5, 0, 1, 1))],
        duration=0.5,
        penalty=penalty,
    )
    sc.materials[0].density = 2.5e6
    return sc


def test_penalty_far_too_low_is_raised_and_reported():
    """Penalty 1e-3 × E under a heavy block: the static contact penetration would be
    weight / (2 p) ≈ 2.45 m, far above max_penetration × size = 2 mm: the penalty is raised
    (× 10 per step that finds it) until the penetration is within the limit, with a warning —
    the result is not silently wrong. (The raise is the remedy, so the run completes; the next
    test has a penalty that may not be raised.) At rest (k01 = 0), each corner's penetration is
    the static one at the raised penalty, W / (2 p), to 1e-6."""
    sc = _heavy_block(1e-3)
    sc.solver.k01 = 0.0
    sc.solver.duration = 1.0
    with pytest.warns(UserWarning, match="penalty raised"):
        r = rockdem.run(sc)
    s = r.summary
    assert r.status == "completed" and s["penalty_raises"] >= 1
    assert s["penalty_factor"] == pytest.approx(1e-3 * 10 ** s["penalty_raises"])
    assert s["max_overlap_to_size"] <= 2e-3 * (1 + 1e-9)
    assert any("penetration reached" in w for w in s["warnings"])
    with pytest.warns(UserWarning):
        solver = DdaSolver(build_model(sc))
    assert solver.advance(1.0) == S.OK
    c = solver.contacts()
    weight = 2.5e6 * 9.81
    assert len(c["gap"]) == 2
    np.testing.assert_allclose(-c["gap"], weight / (2 * s["penalty"]), rtol=1e-6)


def test_runaway_penetration_with_the_penalty_at_its_cap_stops(tmp_path, monkeypatch):
    """The same heavy block with a penalty of 1e-5 × E that may not be raised (cap = the
    requested penalty): the block sinks into the base until the penetration passes half its
    size; the run stops unstable naming both blocks, the value and the limit, keeping the
    last accepted state (penetration below the limit)."""
    sc = _heavy_block(1e-5)
    sc.solver.duration = 2.0

    def no_raise(s):
        s.cfg[S.C_PEN_MAX] = s.sim[S.S_PENALTY]

    with pytest.warns(UserWarning):
        r = _run_tweaked(monkeypatch, sc, tmp_path, no_raise)
    assert r.status == "unstable" and r.summary["time"] > 0.0
    msg = r.summary["message"]
    assert "penetration between blocks 'a' and 'base'" in msg or "'base' and 'a'" in msg
    assert "of the smaller block's size (limit 0.5)" in msg and "far too low" in msg
    ratio = float(re.search(r"reached ([0-9.]+) of the smaller", msg).group(1))
    assert ratio > 0.5
    s = _assert_last_good_state(tmp_path, r.summary)
    # Kept: the last accepted step, still within the limit (block 'a' is 1 m).
    assert 0.0 < 0.5 - s["bs"][1, B.BS_Y] < 0.5 < ratio


def test_open_close_non_convergence_after_the_cuts_stops(tmp_path, monkeypatch):
    """A block landing on its corner with 2 open–close iterations and one Δt cut allowed: the
    contacts still open and close when the cut budget is spent; the run stops unstable naming
    a contact of the landing block, instead of accepting an inconsistent step."""
    v = np.array(rect(0, 0, 1, 1, angle_deg=30))
    v[:, 1] -= v[:, 1].min() - 0.02
    v[:, 0] += 2.0
    blocks = [block("base", rect(0, -1, 5, 1), fixed=True), block("b", v.tolist())]
    sc = scene(blocks, duration=1.0, max_oci_iterations=2)

    def one_cut(s):
        s.cfg[S.C_MAX_CUTS] = 1

    r = _run_tweaked(monkeypatch, sc, tmp_path, one_cut)
    assert r.status == "unstable"
    msg = r.summary["message"]
    assert "open-close iteration did not converge" in msg
    assert "between blocks 'base' and 'b'" in msg or "'b' and 'base'" in msg
    assert r.summary["oci_unconverged_steps"] == 1
    _assert_last_good_state(tmp_path, r.summary)


def test_block_spawned_inside_another_stops_at_the_start(tmp_path):
    """A small block inside a big one (initial-overlap check bypassed): unstable at t = 0,
    no step taken, the message names both blocks; the kept state is the initial one."""
    blocks = [
        block("base", rect(-2, -1, 4, 1), fixed=True),
        block("big", rect(-1, 0, 2, 2)),
        block("inner", rect(-0.2, 0.6, 0.4, 0.4)),
    ]
    sc = scene(blocks, duration=0.1)
    sc.contact = rockdem.Contact(max_initial_overlap=100.0)
    r = runner.run(sc, out=tmp_path)
    assert r.status == "unstable" and r.summary["time"] == 0.0 and r.summary["steps"] == 0
    msg = r.summary["message"]
    assert "'big'" in msg and "'inner'" in msg and "at the start" in msg
    s = _assert_last_good_state(tmp_path, r.summary)
    assert _same_bits(s["bs"][:, :2], build_model(sc).blocks.centroid)
    assert len(r.history.time) == 1


# ------------------------------------------------------------------------------ VTK frames
def _polygon_area(p: np.ndarray) -> float:
    x, y = p[:, 0], p[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def test_frames_hold_deformed_outlines_and_stresses(tmp_path):
    """Frames of a loaded stack read back with meshio: cell data sxx, syy, sxy, exx, eyy, gxy
    equal the history's values at the frame time bit for bit; the outlines are DDA's deformed
    ones: each polygon's area is S0 × det F (area_ratio) to 1e-12, and the bottom block's
    height shrinks by its strain eyy, compounded (its syy is the weight above / width)."""
    import meshio

    sc = scene(stack_blocks(4), duration=3.0, k01=0.0, young=1e7)
    sc.output.interval = 0.5
    sc.output.frame_interval = 1.0
    r = runner.run(sc, out=tmp_path)
    assert r.status == "completed"
    last = sorted((tmp_path / "frames").glob("blocks_*.vtu"))[-1]
    mesh = meshio.read(last)
    cell = {k: np.concatenate(v) for k, v in mesh.cell_data.items()}
    hist = r.history
    for key in ("sxx", "syy", "sxy", "exx", "eyy", "gxy", "area_ratio"):
        assert _same_bits(cell[key], hist.columns[key][-1]), key
    polys = [mesh.points[c, :2] for cb in mesh.cells for c in cb.data]
    area0 = build_model(sc).blocks.area
    for k, p in enumerate(polys):
        assert _polygon_area(p) == pytest.approx(area0[k] * cell["area_ratio"][k], rel=1e-12)
    bottom = polys[1]
    height = bottom[:, 1].max() - bottom[:, 1].min()
    assert cell["eyy"][1] < -1e-5
    # The accumulated small-strain increments compound: F22 = Π(1 + Δεyy) ≈ exp(εyy).
    assert height == pytest.approx(0.5 * np.exp(cell["eyy"][1]), rel=1e-6)
    weight_above = 3 * 0.5 * 2500.0 * 9.81  # three 1 × 0.5 blocks (N/m)
    # Constant-strain block at rest (k01 = 0, settled by t = 3 s): virtual work with the
    # uniform strain mode gives σyy w h = −(2 W_above + W_own) h / 2.
    assert cell["syy"][1] == pytest.approx(-(weight_above + 0.5 * 1250.0 * 9.81), rel=1e-3)


def test_dem_frames_are_unchanged_by_the_generic_cell_columns(tmp_path):
    """DEM adds no columns: its frames keep exactly the seven foundation fields."""
    import meshio

    sc = scene(list(incline_blocks()), duration=0.05, method="dem")
    runner.run(sc, out=tmp_path)
    mesh = meshio.read(sorted((tmp_path / "frames").glob("blocks_*.vtu"))[-1])
    assert set(mesh.cell_data) == {
        "block_id", "kind", "material", "displacement", "velocity", "rotation", "omega",
    }  # fmt: skip


def test_runaway_kinetic_energy_stops_naming_the_block(tmp_path, monkeypatch):
    """A spin of 1e4 rad/s given to a resting block after the solver was built (so the energy
    ledger has no source for it): the first step's kinetic energy is far above 10 × the energy
    available; the run stops unstable after that step naming the block, keeping that step's
    state (the first past the limit: finite, readable)."""
    sc = scene(stack_blocks(3), duration=0.1)

    def spin(s):
        s.bs[2, B.BS_V + 2] = 1e4

    r = _run_tweaked(monkeypatch, sc, tmp_path, spin)
    assert r.status == "unstable" and r.summary["steps"] == 1
    msg = r.summary["message"]
    assert "kinetic energy reached" in msg and "energy available" in msg
    assert "block 'b1' moves fastest" in msg
    value = float(re.search(r"reached ([0-9.e+-]+) J/m", msg).group(1))
    limit = float(re.search(r"limit ([0-9.e+-]+) J/m", msg).group(1))
    assert value > 1e3 * limit
    _assert_last_good_state(tmp_path, r.summary)


def test_stable_runs_never_trip_the_energy_check():
    """The bound leaves ample room in ordinary DDA runs: impacts, sliding, driven base (V3 N2)."""
    from dda_common import newmark_scene

    for sc in (_tumbling_stack(), newmark_scene("N2")[0], scene(stack_blocks(20), duration=1.0)):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            r = rockdem.run(sc)
        assert r.status == "completed", r.summary["message"]


def test_repeat_dda_runs_are_byte_identical(tmp_path):
    """Determinism: the same DDA scene twice gives byte-identical history.csv and frames, and
    the same summary apart from the execution fields."""
    from test_reliability import _frames, _summary_without_execution

    sc = _tumbling_stack(duration=0.3)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        runner.run(sc, out=tmp_path / "a")
        runner.run(sc, out=tmp_path / "b")
    a, b = tmp_path / "a", tmp_path / "b"
    assert (a / "history.csv").read_bytes() == (b / "history.csv").read_bytes()
    assert _frames(a) == _frames(b)
    assert _summary_without_execution(a / "summary.json") == _summary_without_execution(
        b / "summary.json"
    )


def test_jointed_slope_with_a_larger_open_close_cap_completes(tmp_path):
    """The undamped jointed slope by DDA with max_oci_iterations = 20 completes without creating
    energy through friction. It used to stop on the runaway-energy check (this 0.2 s form at
    t = 0.081 s; a 1 s run at 0.041 s with friction_dissipated = −1.8e6 J/m): the pinning
    rules (sliding direction kept) and 2-cycle breaks accepted sliding contacts whose slip ran
    against their friction force; such solves are now refused (Δt cut, dt_cuts_reversed_slip;
    issue 22)."""
    text = (Path(__file__).resolve().parents[3] / "cases" / "jointed_slope.toml").read_text()
    text = text.replace("density = 2600.0", "density = 2600.0\nyoung = 1e10\npoisson = 0.25")
    text = text.replace('method = "dem"', 'method = "dda"\nmax_oci_iterations = 20')
    # 0.2 s at dt = 0.01 s (the old failure came at 0.041 s; 1 s takes ~27 s and gives the same)
    text = text.replace("duration = 2.0", "duration = 0.2\ndt = 0.01")
    text = text.replace('damping = { kind = "local", factor = 0.8 }\n', "")
    path = tmp_path / "slope.toml"
    path.write_text(text, encoding="utf-8")
    r = rockdem.run(rockdem.load_scene(path))
    assert r.status == "completed", r.summary["message"]
    e = r.summary["energy"]
    assert e["friction_dissipated"] >= 0.0
    assert abs(e["relative_residual"]) < 1e-2
