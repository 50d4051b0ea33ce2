"""3D against 2D and limit equilibrium on the shipped cases (issue 13, "done when"):

* a 2D case extruded into 3D — a prism 1 m deep between fixed, smooth side walls that touch it —
  gives the 2D DEM's runout within 0.5 %;
* the Hoek & Bray wedge of cases/wedge_3d.toml with φ above its limit (FS > 1 by
  rockdem.analysis.wedge) stays where it is.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import rockdem
from rockdem.analysis.wedge import plane_normal

CASES = Path(__file__).resolve().parents[3] / "cases"
DEPTH = 1.0  # m, the prism's depth (2D quantities are per metre of thickness)


def _prism(vertices_2d, y0, y1):
    """Corners (m) of the prism of a 2D outline (x, z) between the planes y = y0 and y = y1."""
    return [[x, y, z] for y in (y0, y1) for x, z in vertices_2d]


def _extruded_scene_toml(scene2d) -> str:
    """The sliding-block case in 3D: every 2D block as a prism y ∈ [0, 1 m] (2D y → 3D z), with
    fixed side walls touching both faces, joined to the rock by a frictionless joint."""
    joint = scene2d.joints[0]
    blocks = []
    for b in scene2d.blocks:
        blocks.append(
            f'[[block]]\nname = "{b.name}"\nmaterial = "rock"\nfixed = {str(b.fixed).lower()}\n'
            f"vertices = {_prism(np.asarray(b.vertices).tolist(), 0.0, DEPTH)}\n"
        )
    for name, (y0, y1) in (("wall_south", (-0.5, 0.0)), ("wall_north", (DEPTH, DEPTH + 0.5))):
        box = [[-1.0, -1.0], [41.0, -1.0], [41.0, 25.0], [-1.0, 25.0]]
        blocks.append(
            f'[[block]]\nname = "{name}"\nmaterial = "wall"\nfixed = true\n'
            f"vertices = {_prism(box, y0, y1)}\n"
        )
    given = ("kn", "ks", "friction")  # the case's keys (the rest are the law's defaults)
    params = "\n".join(f"{k} = {joint.params[k]!r}" for k in given)
    return f"""
[scene]
name = "extruded"
dim = 3
gravity = [0.0, 0.0, -9.81]

[[material]]
name = "rock"
density = {scene2d.materials[0].density!r}

[[material]]
name = "wall"
density = 2500.0

[[joint]]
name = "{joint.name}"
law = "{joint.law}"
{params}

[[joint]]
name = "smooth"
law = "coulomb"
between = ["rock", "wall"]
kn = {joint.params["kn"]!r}
ks = {joint.params["ks"]!r}
friction = 0.0

{chr(10).join(blocks)}
[solver]
method = "dem"
duration = {scene2d.solver.duration!r}

[output]
interval = 0.25
"""


def test_sliding_block_extruded_between_smooth_walls_reproduces_2d(tmp_path):
    """cases/sliding_block.toml (30° incline, φ 20°) for 1 s in 2D and as a 1 m prism in 3D:
    the runout (displacement of the block's centroid) agrees within 0.5 % and the 3D block
    stays in its plane (|Δy| below 1e-6 of the runout)."""
    scene2d = rockdem.load_scene(CASES / "sliding_block.toml")
    scene2d.solver.duration = 1.0
    scene2d.output.interval = 0.25
    h2 = rockdem.run(scene2d).history["block"]
    run2d = np.hypot(h2["x"][-1] - h2["x"][0], h2["y"][-1] - h2["y"][0])
    path = tmp_path / "extruded.toml"
    path.write_text(_extruded_scene_toml(scene2d))
    result = rockdem.run(rockdem.load_scene(path))
    assert result.status == "completed"
    h3 = result.history["block"]
    d3 = np.array([h3[c][-1] - h3[c][0] for c in "xyz"])
    run3d = np.hypot(d3[0], d3[2])
    assert run3d == pytest.approx(run2d, rel=5e-3)
    assert abs(d3[1]) < 1e-6 * run3d
    # and both against the rigid solution ½ g (sin 30° − cos 30° tan 20°) t²
    a = 9.81 * (np.sin(np.radians(30.0)) - np.cos(np.radians(30.0)) * np.tan(np.radians(20.0)))
    assert run2d == pytest.approx(0.5 * a, rel=1e-2)


def test_wedge_above_its_limit_friction_stays():
    """cases/wedge_3d.toml with φ = 50° on both joints: the vector method gives FS = 1.2308 > 1
    (limit φ 44.08°), so the wedge must hold: it moves less than 1 mm in 1 s (the V1 creep
    criterion) and its energy ledger closes."""
    scene = rockdem.load_scene(CASES / "wedge_3d.toml")
    n1, n2 = plane_normal(60.0, 135.0), plane_normal(60.0, 225.0)
    line = np.cross(n1, n2)
    line = line if line[2] < 0 else -line
    line /= np.linalg.norm(line)
    w_perp = np.array([0.0, 0.0, -1.0]) - (-line[2]) * line
    reactions = np.linalg.lstsq(np.stack([n1, n2], axis=1), -w_perp, rcond=None)[0]
    fs = reactions.sum() * np.tan(np.radians(50.0)) / -line[2]
    assert fs == pytest.approx(1.2308, abs=1e-4)
    for joint in scene.joints:
        joint.params["friction"] = 50.0
    scene.solver.duration = 1.0
    scene.output.interval = 0.5
    result = rockdem.run(scene)
    h = result.history["wedge"]
    moved = np.sqrt(sum((h[c][-1] - h[c][0]) ** 2 for c in "xyz"))
    assert moved < 1e-3, moved
    assert abs(result.summary["energy"]["relative_residual"]) < 1e-2
