"""A model that nothing loads is told so (issue 19.9), and DDA books the spring energy of
blocks placed overlapping (the runaway-energy bound and the ledger's ``initial_elastic``)."""

from __future__ import annotations

import pytest

import rockdem
from rockdem.solvers.accuracy import assess


def _scene(method, gravity=None, velocity=None, overlap=0.0):
    """A 0.1 × 0.3 m post on a fixed slab (touching, or ``overlap`` m into it)."""
    return rockdem.Scene(
        scene=rockdem.SceneInfo(name="still", gravity=gravity),
        materials=[rockdem.Material(name="rock", density=2500.0, young=10e9, poisson=0.25)],
        joints=[
            rockdem.Joint(name="j", law="coulomb", params=dict(kn=1e10, ks=1e9, friction=40.0))
        ],
        blocks=[
            rockdem.Block(
                name="slab",
                material="rock",
                fixed=True,
                vertices=[[-1.0, -0.2], [1.0, -0.2], [1.0, 0.0], [-1.0, 0.0]],
            ),
            rockdem.Block(
                name="post",
                material="rock",
                vertices=[
                    [-0.05, -overlap],
                    [0.05, -overlap],
                    [0.05, 0.3 - overlap],
                    [-0.05, 0.3 - overlap],
                ],
                velocity=velocity,
            ),
        ],
        solver=rockdem.Solver(method=method, duration=0.05),
        output=rockdem.Output(interval=0.05, figure=False, contacts=False),
    )


def test_unloaded_summary_is_not_graded_on_its_round_off():
    s = {
        "status": "completed",
        "solver": "dda",
        "mode": "dynamic",
        "loads": [],
        "energy": {"relative_residual": 0.236, "initial_kinetic": 0.0, "initial_elastic": 0.0},
        "max_overlap_to_size": 5e-18,
        "max_overlap_to_length": 2e-17,
    }
    out = assess(s)
    assert out["verdict"] == "check"
    assert len(out["notes"]) == 1 and "nothing loads the model" in out["notes"][0]
    assert "time step" not in out["notes"][0]
    # loaded (or a summary without the key, e.g. an old one): graded as before
    for loads in (["gravity"], None):
        s2 = (
            dict(s, loads=loads)
            if loads is not None
            else {k: v for k, v in s.items() if k != "loads"}
        )
        assert assess(s2)["verdict"] == "poor"


@pytest.mark.parametrize("method", ["dda", "dem"])
def test_run_with_nothing_that_loads_it_says_so(method):
    """Before: DDA's ledger of touching blocks is ~1e-20 J/m of round-off and its residual 0.24
    of it: "poor: … reduce the time step"."""
    r = rockdem.run(_scene(method))
    s = r.summary
    assert s["status"] == "completed" and s["loads"] == []
    assert s["accuracy"]["verdict"] == "check"
    assert any("nothing loads the model" in n for n in s["accuracy"]["notes"])


def test_an_initial_velocity_is_a_load():
    r = rockdem.run(_scene("dda", velocity=(0.01, 0.0)))
    s = r.summary
    assert s["loads"] == ["initial velocity"]
    assert not any("nothing loads" in n for n in s["accuracy"]["notes"])
    r = rockdem.run(_scene("dda", gravity=(0.0, -9.81)))
    assert r.summary["loads"] == ["gravity"]


def test_dda_blocks_placed_overlapping_start_with_their_spring_energy():
    """The post 1e-5 m into the slab (within max_initial_overlap × 0.173 m), no gravity: two
    corner springs of p = 50 E hold E0 = 2 × ½ p δ² = 5 J/m. They push the post off; the run
    completes (before: no energy source for the runaway check, "numerically unstable") and the
    ledger starts from E0 and closes."""
    delta = 1e-5
    r = rockdem.run(_scene("dda", overlap=delta))
    s = r.summary
    assert s["status"] == "completed", s["message"]
    e = s["energy"]
    # the slab's edge is the contact surface, offset by the rounding: the corner's arc centre
    # sits d above the post's bottom, so the gap is −δ exactly
    assert e["initial_elastic"] == pytest.approx(2 * 0.5 * 50 * 10e9 * delta**2, rel=1e-6)
    assert abs(e["relative_residual"]) < 1e-3
    assert 0.0 < e["kinetic"] <= e["initial_elastic"]
    assert s["loads"] == [] and not any("nothing loads" in n for n in s["accuracy"]["notes"])
