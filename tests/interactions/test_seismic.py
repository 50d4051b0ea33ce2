"""Seismic loading: pseudo-static coefficients ([seismic]) and base acceleration records (CSV).

Checks: kh, kv give a block on a flat base the acceleration g (kh − tanφ (1 − kv)); a record
read from CSV drives a base exactly like the equal ``acceleration`` table (bit-identical
history), in m/s² and in g; the Newmark rectangular pulse N1 (VALIDATION.md V3) from a CSV
record; bad records give one SceneError naming the file and the line.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import block, coulomb

import rockdem
from rockdem.analysis.newmark import newmark_pulse
from rockdem.core.errors import SceneError
from rockdem.model.model import build_model
from rockdem.scene.toml import load_scene

G = 9.81


def flat_scene(seismic, friction, duration=0.5):
    return rockdem.Scene(
        scene=rockdem.SceneInfo(name="pseudo-static", gravity=(0.0, -G)),
        materials=[rockdem.Material(name="rock", density=2500.0)],
        joints=[coulomb(kn=1e10, ks=1e10, friction=friction)],
        blocks=[
            block("b", [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]),
            block("base", [[-5.0, -1.0], [10.0, -1.0], [10.0, 0.0], [-5.0, 0.0]], fixed=True),
        ],
        solver=rockdem.Solver(method="dem", duration=duration),
        output=rockdem.Output(
            interval=duration / 5, figure=False, contacts=False, checkpoint="none"
        ),
        seismic=seismic,
    )


def test_pseudo_static_coefficients_add_to_gravity():
    m = build_model(flat_scene(rockdem.Seismic(kh=-0.3, kv=0.1), 20.0))
    assert np.allclose(m.gravity, [-0.3 * G, -G + 0.1 * G], rtol=1e-15)


def test_pseudo_static_block_slides_at_the_hand_acceleration():
    kh, kv, mu = 0.5, 0.1, 0.2
    r = rockdem.run(flat_scene(rockdem.Seismic(kh=kh, kv=kv), math.degrees(math.atan(mu))))
    a = G * (kh - mu * (1.0 - kv))
    h = r.history["b"]
    d = h["x"] - h["x"][0]
    t = r.history.time
    assert math.isclose(d[-1], 0.5 * a * t[-1] ** 2, rel_tol=0.01), (d[-1], 0.5 * a * t[-1] ** 2)
    # Below the yield coefficient (kh < μ (1 − kv)) nothing slides.
    r = rockdem.run(flat_scene(rockdem.Seismic(kh=0.15, kv=0.1), math.degrees(math.atan(mu))))
    assert np.max(np.abs(r.history["b"]["x"] - r.history["b"]["x"][0])) < 1e-3


def test_seismic_needs_gravity_and_strict_keys():
    with pytest.raises(SceneError, match="declare \\[scene\\] gravity"):
        s = flat_scene(rockdem.Seismic(kh=0.1), 30.0)
        s.scene = rockdem.SceneInfo(name="x")
        s.validate()
    with pytest.raises(SceneError, match="expected a fraction of g"):
        rockdem.Seismic(kh=9.81)


SCENE = """
[scene]
gravity = [0.0, -9.81]
[[material]]
name = "rock"
density = 2500.0
[[joint]]
name = "j"
law = "coulomb"
kn = 1e10
ks = 1e10
friction = {friction}
[[block]]
name = "b"
material = "rock"
vertices = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]
[[block]]
name = "base"
material = "rock"
vertices = [[-5.0, -1.0], [10.0, -1.0], [10.0, 0.0], [-5.0, 0.0]]
motion = {motion}
[solver]
method = "dem"
duration = 0.6
[output]
interval = 0.05
figure = false
contacts = false
checkpoint = "none"
"""

#: N1 (VALIDATION.md V3): μ = 0.2, pulse A = 0.5 g for t0 = 0.2 s.
MU = 0.2
PULSE = [[0.0, 0.5 * G], [0.1, 0.5 * G], [0.2, 0.5 * G]]


def write_scene(tmp_path, motion, name="s.toml"):
    f = tmp_path / name
    friction = math.degrees(math.atan(MU))
    f.write_text(SCENE.format(friction=repr(friction), motion=motion))
    return f


def relative_slip(r):
    b, base = r.history["b"], r.history["base"]
    return (b["x"] - b["x"][0]) - (base["x"] - base["x"][0])


def test_csv_record_equals_the_acceleration_table_bit_for_bit(tmp_path):
    table = "{ acceleration = [" + ", ".join(f"[{t!r}, {a!r}, 0.0]" for t, a in PULSE) + "] }"
    (tmp_path / "pulse.csv").write_text(
        "time_s,acc_m_s2\n" + "".join(f"{t!r},{a!r}\n" for t, a in PULSE)
    )
    (tmp_path / "pulse_g.csv").write_text(
        "# N1 pulse in g\n" + "".join(f"{t!r},{a / G!r}\n" for t, a in PULSE)
    )
    r_table = rockdem.run(load_scene(write_scene(tmp_path, table, "table.toml")))
    # The record path is relative to the scene file's folder.
    rec = '{ record = "pulse.csv", unit = "m/s2" }'
    r_csv = rockdem.run(load_scene(write_scene(tmp_path, rec, "csv.toml")))
    rec_g = '{ record = "pulse_g.csv", unit = "g", direction = [1.0, 0.0] }'
    r_g = rockdem.run(load_scene(write_scene(tmp_path, rec_g, "g.toml")))
    for r in (r_csv, r_g):
        for col, values in r_table.history.columns.items():
            assert np.array_equal(r.history.columns[col], values), col
    # And it is the Newmark pulse: d = V² / (2 g N) (1 − N / A) = 0.14715 m.
    expected = newmark_pulse(0.5, 0.2, MU).displacement
    assert math.isclose(expected, 0.14715, rel_tol=1e-4)
    slip = -relative_slip(r_csv)[-1]  # the block lags behind the base
    assert math.isclose(slip, expected, rel_tol=0.02), (slip, expected)


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("t,a\n0.0,1.0\n0.2,1.0\n0.1,1.0\n", r"bad.csv, line 4: time 0.1 s is not after"),
        # The file's text is not quoted (issue 21 item 5): line and column only.
        ("t,a\n0.0,1.0\n0.2\n", r"bad.csv, line 3: 1 column\(s\); expected 2"),
        ("0.0,1.0\n0.1,x\n", r"bad.csv, line 2: the acceleration \(column 2\) is not a decimal"),
        ("0.0,1.0\n0.0,2.0\n", r"bad.csv, line 2: time 0 s is not after"),
        ("0.0,1.0\n", r"bad.csv: 1 sample\(s\); expected at least 2"),
    ],
)
def test_bad_record_is_one_error_naming_file_and_line(tmp_path, content, message):
    (tmp_path / "bad.csv").write_text(content)
    f = write_scene(tmp_path, '{ record = "bad.csv", unit = "g" }')
    with pytest.raises(SceneError, match=message) as err:
        load_scene(f)
    assert str(tmp_path / "bad.csv") in str(err.value)


def test_record_needs_a_unit_and_an_existing_file(tmp_path):
    (tmp_path / "ok.csv").write_text("0,1\n1,1\n")
    with pytest.raises(SceneError, match="needs 'unit'"):
        load_scene(write_scene(tmp_path, '{ record = "ok.csv" }'))
    with pytest.raises(SceneError, match=r"key 'unit' = 'gal'"):
        load_scene(write_scene(tmp_path, '{ record = "ok.csv", unit = "gal" }'))
    with pytest.raises(SceneError, match="cannot read the acceleration record"):
        load_scene(write_scene(tmp_path, '{ record = "missing.csv", unit = "g" }'))
    with pytest.raises(SceneError, match="belongs to a 'record'"):
        load_scene(write_scene(tmp_path, "{ acceleration = [[0.0, 1.0, 0.0]], unit = 'g' }"))
    with pytest.raises(SceneError, match="not several"):
        load_scene(
            write_scene(
                tmp_path, '{ record = "ok.csv", unit = "g", acceleration = [[0.0, 1.0, 0.0]] }'
            )
        )


def test_record_direction_is_normalised(tmp_path):
    (tmp_path / "ok.csv").write_text("0,1\n1,1\n")
    s = load_scene(write_scene(tmp_path, '{ record = "ok.csv", unit = "g", direction = [3, 4] }'))
    motion = s.blocks[1].motion
    assert np.allclose(motion.acceleration, [[0, 0.6 * G, 0.8 * G], [1, 0.6 * G, 0.8 * G]])
