"""3D scenes (``[scene] dim = 3``): the tables, the errors of the other dimension's keys, the
model built from them.

Every error case is checked from a scene file (one SceneError naming file, table, key and
value; the CLI prints one ``error:`` line and exits 2) and, where the table can be built in
Python, through the API. The model checks compare with closed forms: mass ρV of boxes, the
joint normal of the dip/dip-direction convention, trapezoidal velocity of an acceleration
table, and the local origin of a far-away scene.
"""

from __future__ import annotations

import dataclasses
import math
import pathlib

import numpy as np
import pytest

import rockdem
from rockdem.cli import main
from rockdem.core import methods
from rockdem.core.errors import SceneError
from rockdem.model.model import build_model

VALID3D = """\
[scene]
name = "cube3d"
dim = 3
gravity = [0.0, 0.0, -9.81]

[[material]]
name = "rock"
density = 2600.0

[[joint]]
name = "rough"
law = "coulomb"
kn = 1e9
ks = 1e9
friction = 20.0

[[block]]
name = "base"
material = "rock"
fixed = true
vertices = [[-2, -2, -1], [2, -2, -1], [2, 2, -1], [-2, 2, -1],
            [-2, -2, 0], [2, -2, 0], [2, 2, 0], [-2, 2, 0]]

[[block]]
name = "cube"
material = "rock"
vertices = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]]
velocity = [0.1, 0.0, 0.0]
omega = [0.0, 0.0, 0.5]

[[block]]
name = "slab"
material = "rock"
pieces = [
  { vertices = [[3, 0, 0], [4, 0, 0], [4, 1, 0], [3, 1, 0],
                [3, 0, 1], [4, 0, 1], [4, 1, 1], [3, 1, 1]] },
  { vertices = [[4, 0, 0], [5, 0, 0], [5, 1, 0], [4, 1, 0],
                [4, 0, 1], [5, 0, 1], [5, 1, 1], [4, 1, 1]] },
]
motion = { acceleration = [[0.0, 0.0, 0.0, 1.0], [2.0, 0.0, 0.0, 3.0]] }

[solver]
method = "dem"
duration = 0.01

[output]
figure = false
"""

JOINTSET3D = """\
[[jointset]]
name = "set1"
joint = "rough"
dip = 30.0
dip_direction = 90.0
spacing = 0.5
origin = [0.0, 0.0, 0.0]
"""

DOMAIN3D = """\
[domain]
material = "rock"
name = "d"
vertices = [[10, 0, 0], [12, 0, 0], [12, 2, 0], [10, 2, 0],
            [10, 0, 2], [12, 0, 2], [12, 2, 2], [10, 2, 2]]

"""

CUBE_VERTS = (
    "vertices = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [1, 1, 1], "
    "[0, 1, 1]]"
)
CUBE_FACES = (
    "faces = [[0, 3, 2, 1], [4, 5, 6, 7], [0, 1, 5, 4], [1, 2, 6, 5], [2, 3, 7, 6], [3, 0, 4, 7]]"
)


@pytest.fixture(autouse=True)
def dem_runs_3d(monkeypatch):
    """Until the 3D DEM solver is registered, let ``dem`` accept 3D scenes here: these tests
    check scenes and models, never the solver."""
    dem = methods.METHODS["dem"]
    if 3 not in dem.dims:
        monkeypatch.setitem(
            methods.METHODS, "dem", dataclasses.replace(dem, solver_class_3d="unregistered:X")
        )


def edit(text: str, *pairs) -> str:
    for old, new in pairs:
        assert old in text, old
        text = text.replace(old, new, 1)
    return text


def v3(*pairs) -> str:
    return edit(VALID3D, *pairs)


def write(tmp_path, text):
    path = tmp_path / "scene.toml"
    path.write_text(text, encoding="utf-8")
    return path


def check_message(err: SceneError, path, fragments) -> str:
    msg = str(err)
    assert "\n" not in msg, f"message is not one line: {msg!r}"
    if path is not None:
        assert msg.startswith(f"{path}: "), msg
    for frag in fragments:
        assert frag in msg, f"{frag!r} missing from: {msg}"
    return msg


# ------------------------------------------------------------------ valid scenes and model


def test_3d_file_loads_into_3d_tables():
    import tomllib

    text = VALID3D + DOMAIN3D + JOINTSET3D
    scene = rockdem.scene_from_dict(tomllib.loads(text), source="v.toml")
    assert scene.scene.dim == 3 and scene.scene.gravity == (0.0, 0.0, -9.81)
    assert all(isinstance(b, rockdem.Block3D) for b in scene.blocks)
    cube = scene.blocks[1]
    assert cube.velocity == (0.1, 0.0, 0.0) and cube.omega == (0.0, 0.0, 0.5)
    assert cube.vertices[6] == (1.0, 1.0, 1.0) and cube.faces is None
    slab = scene.blocks[2]
    assert len(slab.pieces) == 2 and isinstance(slab.motion, rockdem.Motion3D)
    assert slab.motion.acceleration[1] == (2.0, 0.0, 0.0, 3.0)
    assert isinstance(scene.jointsets[0], rockdem.JointSet3D)
    assert isinstance(scene.domain, rockdem.Domain3D) and scene.domain.vertices[1] == (12.0, 0, 0)


@pytest.mark.parametrize(
    ("dip", "dip_direction", "normal"),
    [
        (30.0, 90.0, (0.5, 0.0, math.sqrt(3) / 2)),  # dips toward east: normal leans east
        (90.0, 0.0, (0.0, 1.0, 0.0)),  # vertical, striking east-west
        (0.0, 217.0, (0.0, 0.0, 1.0)),  # horizontal
        (45.0, 180.0, (0.0, -math.sqrt(0.5), math.sqrt(0.5))),
    ],
)
def test_jointset_normal_follows_dip_and_dip_direction(dip, dip_direction, normal):
    s = rockdem.JointSet3D(joint="j", dip=dip, dip_direction=dip_direction)
    np.testing.assert_allclose(s.normal, normal, atol=1e-15)
    # The dip vector (steepest descent) lies in the plane and points down.
    d, a = math.radians(dip), math.radians(dip_direction)
    dip_vector = (math.cos(d) * math.sin(a), math.cos(d) * math.cos(a), -math.sin(d))
    assert abs(np.dot(dip_vector, s.normal)) < 1e-15


def test_model_of_a_3d_scene(tmp_path):
    model = build_model(rockdem.load_scene(write(tmp_path, VALID3D)))
    b = model.blocks
    assert b.dim == 3 and b.names == ["base", "cube", "slab"]
    # Boxes: V = product of the sides, m = ρ V, centroid at the centre.
    np.testing.assert_allclose(b.volume, [16.0, 1.0, 2.0], rtol=1e-12)
    np.testing.assert_allclose(b.mass, 2600.0 * b.volume, rtol=1e-12)
    np.testing.assert_allclose(
        b.centroid, [[0, 0, -0.5], [0.5, 0.5, 0.5], [4, 0.5, 0.5]], atol=1e-12
    )
    # Cube: I = m a² / 6 about every axis; 2 × 1 × 1 slab: m (1 + 1)/12 and m (4 + 1)/12.
    np.testing.assert_allclose(b.inertia[1], [2600.0 / 6] * 3, rtol=1e-12)
    np.testing.assert_allclose(np.sort(b.inertia[2]), 5200.0 * np.array([2, 5, 5]) / 12, rtol=1e-12)
    assert list(b.kind) == [
        rockdem.core.codes.FIXED,
        rockdem.core.codes.FREE,
        rockdem.core.codes.DRIVEN,
    ]
    # The two pieces of the slab meet on an internal face (never a contact).
    assert np.sum(b.face_joint == -2) == 2
    np.testing.assert_array_equal(model.velocity0[1], [0.1, 0, 0, 0, 0, 0.5])
    assert model.velocity0.shape == (3, 6) and not model.velocity0[[0, 2]].any()
    np.testing.assert_array_equal(model.gravity, [0.0, 0.0, -9.81])
    np.testing.assert_array_equal(model.origin, np.zeros(3))
    # Acceleration table: v(t_k) = v0 + ∫ a dt (trapezoid), the first row holding from t = 0.
    m = model.motion
    assert list(m.block) == [2] and list(m.kind) == [0]
    np.testing.assert_array_equal(m.table, [[0, 0, 0, 1], [2, 0, 0, 3]])
    np.testing.assert_allclose(m.cumulative, [[0, 0, 0], [0, 0, 4.0]], atol=1e-15)
    # Contact defaults: no rounding, tolerance 1 % and margin 10 % of the median radius.
    r = float(np.median(b.radius))
    assert model.contact.rounding == 0.0
    assert model.contact.tolerance == pytest.approx(0.01 * r)
    assert model.contact.margin == pytest.approx(0.1 * r)


def test_hull_and_explicit_faces_give_the_same_block(tmp_path):
    hull = build_model(rockdem.load_scene(write(tmp_path, VALID3D))).blocks
    faces = build_model(
        rockdem.load_scene(write(tmp_path, v3((CUBE_VERTS, CUBE_VERTS + "\n" + CUBE_FACES))))
    ).blocks
    for key in ("volume", "mass", "inertia", "centroid", "radius"):
        np.testing.assert_allclose(getattr(faces, key), getattr(hull, key), rtol=1e-12, atol=1e-15)


def test_far_away_scene_gets_a_local_origin(tmp_path):
    """UTM-like coordinates: the model is built about a local origin (a multiple of 1e4 m);
    local centroid + origin = the world centroid of the near scene moved by the offset."""
    import tomllib

    offset = np.array([5.0e6, 4.2e6, 1200.0])
    near = rockdem.scene_from_dict(tomllib.loads(VALID3D))
    far = rockdem.scene_from_dict(tomllib.loads(VALID3D))
    for b in far.blocks:
        if b.pieces is not None:
            b.pieces = tuple((tuple(tuple(np.add(p, offset)) for p in vs), f) for vs, f in b.pieces)
        else:
            b.vertices = tuple(tuple(np.add(p, offset)) for p in b.vertices)
    m_near, m_far = build_model(near), build_model(far)
    assert np.all(m_far.origin % 1e4 == 0) and m_far.origin[0] > 0
    np.testing.assert_allclose(
        m_far.blocks.centroid + m_far.origin, m_near.blocks.centroid + offset, rtol=0, atol=1e-9
    )
    assert np.max(np.abs(m_far.blocks.centroid)) < 2e4
    np.testing.assert_allclose(m_far.blocks.mass, m_near.blocks.mass, rtol=1e-9)


def test_domain_without_joint_sets_is_one_block(tmp_path):
    text = v3(
        (
            "[solver]",
            '[domain]\nmaterial = "rock"\nvertices = [[0, 0, 0], [2, 0, 0], [0, 3, 0], '
            '[0, 0, 4], [2, 3, 4]]\nname = "d"\n\n[solver]',
        ),
    )
    model = build_model(rockdem.load_scene(write(tmp_path, text)))
    assert model.blocks.names[-1] == "d1"
    # Hull of the points: the tetrahedron (V = 2·3·4/6 = 4 m³) plus the corner (2, 3, 4).
    from scipy.spatial import ConvexHull

    pts = [[0, 0, 0], [2, 0, 0], [0, 3, 0], [0, 0, 4], [2, 3, 4]]
    assert model.blocks.volume[-1] == pytest.approx(ConvexHull(pts).volume, rel=1e-12)


# ------------------------------------------------------------------ errors: file and CLI

FILE_CASES = [
    # --- keys of the other dimension -------------------------------------------------------
    (
        "2d-jointset-key-in-3d",
        v3(("[solver]", JOINTSET3D.replace("dip = 30.0", "angle = 30.0") + "\n[solver]")),
        ["[[jointset]] 'set1'", "key 'angle' = 30.0", "2D key", "3D scene", "'dip'"],
    ),
    (
        "2d-trace-key-in-3d",
        v3(("[solver]", JOINTSET3D + "trace_length = 2.0\n\n[solver]")),
        ["[[jointset]] 'set1'", "trace_length", "2.0", "'extent'"],
    ),
    (
        "2d-vertices-in-3d",
        v3(("vertices = [[0, 0, 0], [1, 0, 0]", "vertices = [[0, 0], [1, 0, 0]")),
        ["[[block]] 'cube'", "vertices[0]", "[0, 0]", "3D scene", "[x, y, z]"],
    ),
    (
        "scalar-omega-in-3d",
        v3(("omega = [0.0, 0.0, 0.5]", "omega = 0.5")),
        ["[[block]] 'cube'", "omega", "0.5", "[ωx, ωy, ωz]"],
    ),
    (
        "2d-velocity-in-3d",
        v3(("velocity = [0.1, 0.0, 0.0]", "velocity = [0.1, 0.0]")),
        ["[[block]] 'cube'", "velocity", "[0.1, 0.0]", "[vx, vy, vz]"],
    ),
    (
        "2d-gravity-in-3d",
        v3(("gravity = [0.0, 0.0, -9.81]", "gravity = [0.0, -9.81]")),
        ["[scene]", "gravity", "[0.0, -9.81]", "[gx, gy, gz]"],
    ),
    (
        "2d-motion-rows-in-3d",
        v3(("[[0.0, 0.0, 0.0, 1.0], [2.0", "[[0.0, 0.0, 1.0], [2.0")),
        ["[[block]] 'slab'.motion", "acceleration[0]", "[0.0, 0.0, 1.0]", "[t, x, y, z]"],
    ),
    (
        "2d-jointset-origin-in-3d",
        v3(("[solver]", JOINTSET3D.replace("[0.0, 0.0, 0.0]", "[0.0, 0.0]") + "\n[solver]")),
        ["[[jointset]] 'set1'", "origin", "[0.0, 0.0]", "[x, y, z]"],
    ),
    (
        "3d-faces-in-2d",
        None,  # built from the 2D scene below
        ["[[block]] 'top'", "key 'faces'", "3D key", "2D scene"],
    ),
    (
        "3d-dip-in-2d",
        None,
        ["[[jointset]] #1", "key 'dip' = 30.0", "3D key", "'angle'"],
    ),
    (
        "3d-gravity-in-2d",
        None,
        ["[scene]", "gravity", "[0.0, 0.0, -9.81]", "2 numbers", "dim = 3"],
    ),
    (
        "3d-vertices-in-2d",
        None,
        ["[[block]] 'top'", "vertices[0]", "2 numbers", "[x, y, z] needs [scene] dim = 3"],
    ),
    # --- what 3D scenes do not have (yet) --------------------------------------------------
    (
        "rbsm-in-3d",
        v3(('method = "dem"', 'method = "rbsm"')),
        ["[solver]", "method", "'rbsm'", "does not run 3D scenes", "'dem'"],
    ),
    (
        "dda-in-3d",
        v3(('method = "dem"', 'method = "dda"')),
        ["[solver]", "method", "'dda'", "does not run 3D scenes"],
    ),
    (
        "water-in-3d",
        v3(("[solver]", "[water]\nsurface = [[0.0, 1.0], [5.0, 1.0]]\n\n[solver]")),
        ["[water]", "not available in 3D scenes"],
    ),
    (
        "stage-in-3d",
        v3(("[output]", '[[stage]]\nname = "s"\n\n[output]')),
        ["[[stage]]", "not available in 3D scenes"],
    ),
    # --- 3D values --------------------------------------------------------------------------
    (
        "faces-bad-index",
        v3((CUBE_VERTS, CUBE_VERTS + "\n" + CUBE_FACES.replace("[0, 3, 2, 1]", "[0, 3, 2, 9]"))),
        ["[[block]] 'cube'", "faces[0]", "[0, 3, 2, 9]", "0 … 7"],
    ),
    (
        "vertices-and-pieces",
        v3(("pieces = [", CUBE_VERTS + "\npieces = [")),
        ["[[block]] 'slab'", "either 'vertices'", "or 'pieces'"],
    ),
    (
        "no-vertices",
        v3((CUBE_VERTS + "\n", "")),
        ["[[block]] 'cube'", "needs 'vertices'", "'pieces'"],
    ),
    (
        "repeated-vertex",
        v3(("[0, 1, 0], [0, 0, 1], [1, 0, 1]", "[0, 1, 0], [0, 0, 0], [1, 0, 1]")),
        ["[[block]] 'cube'", "vertices[4]", "repeats 'vertices[0]'"],
    ),
    (
        "dip-out-of-range",
        v3(("[solver]", JOINTSET3D.replace("dip = 30.0", "dip = 95.0") + "\n[solver]")),
        ["[[jointset]] 'set1'", "dip", "95", "0 … 90"],
    ),
    (
        "dip-direction-out-of-range",
        v3(("[solver]", JOINTSET3D.replace("= 90.0", "= 400.0") + "\n[solver]")),
        ["[[jointset]] 'set1'", "dip_direction", "400", "0 … 360"],
    ),
    (
        "fixed-with-omega",
        v3(("fixed = true", "fixed = true\nomega = [0.0, 0.0, 1.0]")),
        ["[[block]] 'base'", "omega", "[0.0, 0.0, 1.0]", "fixed block"],
    ),
    (
        "motion-and-omega",
        v3(("motion = {", "omega = [0.0, 1.0, 0.0]\nmotion = {")),
        ["[[block]] 'slab'", "omega", "translates without rotating"],
    ),
    (
        "record-direction-2d",
        v3(
            (
                "motion = { acceleration = [[0.0, 0.0, 0.0, 1.0], [2.0, 0.0, 0.0, 3.0]] }",
                'motion = { record = "r.csv", unit = "g", direction = [1.0, 0.0] }',
            )
        ),
        ["[[block]] 'slab'.motion", "direction", "3 numbers"],
    ),
]

VALID2D = """\
[scene]
name = "mini"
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
name = "top"
material = "rock"
vertices = [[1.0, 1.0], [2.0, 1.0], [2.0, 2.0], [1.0, 2.0]]

[solver]
method = "dem"
duration = 0.01
"""

_2D_EDITS = {
    "3d-faces-in-2d": ("[solver]", "faces = [[0, 1, 2, 3]]\n\n[solver]"),
    "3d-dip-in-2d": (
        "[solver]",
        '[domain]\nmaterial = "rock"\nvertices = [[0.0, 0.0], [4.0, 0.0], [4.0, 4.0]]\n\n'
        '[[jointset]]\njoint = "j"\ndip = 30.0\n\n[solver]',
    ),
    "3d-gravity-in-2d": ("gravity = [0.0, -9.81]", "gravity = [0.0, 0.0, -9.81]"),
    "3d-vertices-in-2d": ("[[1.0, 1.0], [2.0", "[[1.0, 1.0, 0.0], [2.0"),
}
FILE_CASES = [
    (c, text if text is not None else edit(VALID2D, _2D_EDITS[c]), f) for c, text, f in FILE_CASES
]
_IDS = [c[0] for c in FILE_CASES]


def test_case_names_are_unique():
    assert len(set(_IDS)) == len(_IDS)


@pytest.mark.parametrize(("case", "text", "fragments"), FILE_CASES, ids=_IDS)
def test_file_error(tmp_path, case, text, fragments):
    path = write(tmp_path, text)
    (tmp_path / "r.csv").write_text("time,acceleration\n0.0,0.1\n1.0,0.2\n")
    with pytest.raises(SceneError) as info:
        rockdem.load_scene(path)
    check_message(info.value, path, fragments)


@pytest.mark.parametrize(("case", "text", "fragments"), FILE_CASES, ids=_IDS)
def test_cli_error_exit_2(tmp_path, capsys, case, text, fragments):
    path = write(tmp_path, text)
    (tmp_path / "r.csv").write_text("time,acceleration\n0.0,0.1\n1.0,0.2\n")
    assert main(["run", str(path), "--out", str(tmp_path / "out"), "--no-progress"]) == 2
    captured = capsys.readouterr()
    lines = captured.err.splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith(f"error: {path}: ")
    for frag in fragments:
        assert frag in lines[0]
    assert "Traceback" not in captured.err + captured.out
    assert not (tmp_path / "out").exists()


# Geometry faults are found when the model is built (rockdem run: exit 2 as well).
MODEL_CASES = [
    (
        "flat-block",
        v3((CUBE_VERTS, "vertices = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]")),
        ["[[block]] 'cube'", "no volume"],
    ),
    (
        "inward-faces",
        v3(
            (
                CUBE_VERTS,
                CUBE_VERTS
                + "\nfaces = "
                + str(
                    [
                        f[::-1]
                        for f in [
                            [0, 3, 2, 1],
                            [4, 5, 6, 7],
                            [0, 1, 5, 4],
                            [1, 2, 6, 5],
                            [2, 3, 7, 6],
                            [3, 0, 4, 7],
                        ]
                    ]
                ),
            )
        ),
        ["[[block]] 'cube'", "inward"],
    ),
    (
        "open-shell",
        v3(
            (
                CUBE_VERTS,
                CUBE_VERTS + "\nfaces = [[0, 3, 2, 1], [4, 5, 6, 7], [0, 1, 5, 4], [1, 2, 6, 5], "
                "[2, 3, 7, 6]]",
            )
        ),
        ["[[block]] 'cube'", "open shell", "edge"],
    ),
]


@pytest.mark.parametrize(
    ("case", "text", "fragments"), MODEL_CASES, ids=[c[0] for c in MODEL_CASES]
)
def test_model_error(tmp_path, capsys, case, text, fragments):
    path = write(tmp_path, text)
    try:
        scene = rockdem.load_scene(path)
    except SceneError as err:  # a shape fault the table itself finds first
        check_message(err, path, fragments)
    else:
        with pytest.raises(SceneError) as info:
            build_model(scene)
        check_message(info.value, path, fragments)
    assert main(["run", str(path), "--out", str(tmp_path / "out"), "--no-progress"]) == 2
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {path}: "), lines


# ------------------------------------------------------------------ errors: Python API

CUBE = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]]
SQUARE = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]


def _scene(dim: int, blocks, **kw):
    return rockdem.Scene(
        scene=rockdem.SceneInfo(dim=dim),
        solver=kw.pop("solver", rockdem.Solver(method="dem", duration=1.0)),
        materials=[rockdem.Material(name="r", density=1.0)],
        joints=[
            rockdem.Joint(name="j", law="coulomb", params={"kn": 1e9, "ks": 1e9, "friction": 30.0})
        ],
        blocks=blocks,
        **kw,
    )


API_CASES = [
    (
        "2d-block-in-3d-scene",
        lambda: _scene(3, [rockdem.Block(name="b", material="r", vertices=SQUARE)]).validate(),
        ["[[block]] 'b'", "Block table in a 3D scene", "expected a Block3D"],
    ),
    (
        "3d-block-in-2d-scene",
        lambda: _scene(2, [rockdem.Block3D(name="b", material="r", vertices=CUBE)]).validate(),
        ["[[block]] 'b'", "Block3D table in a 2D scene", "expected a Block"],
    ),
    (
        "2d-jointset-in-3d-scene",
        lambda: _scene(
            3,
            [],
            domain=rockdem.Domain3D(material="r", vertices=CUBE),
            jointsets=[rockdem.JointSet(joint="j", angle=30.0)],
        ).validate(),
        ["[[jointset]] 'j'", "JointSet table in a 3D scene", "JointSet3D"],
    ),
    (
        "water-in-3d-scene",
        lambda: _scene(
            3,
            [rockdem.Block3D(name="b", material="r", vertices=CUBE)],
            water=rockdem.Water(surface=[[0.0, 1.0], [5.0, 1.0]]),
        ).validate(),
        ["[water]", "not available in 3D scenes"],
    ),
    (
        "rbsm-in-3d-scene",
        lambda: _scene(
            3,
            [rockdem.Block3D(name="b", material="r", vertices=CUBE)],
            solver=rockdem.Solver(method="rbsm", duration=1.0),
        ).validate(),
        ["[solver]", "'rbsm' does not run 3D scenes"],
    ),
    (
        "gravity-2d-in-3d",
        lambda: rockdem.SceneInfo(dim=3, gravity=(0.0, -9.81)),
        ["[scene]", "gravity", "(0.0, -9.81)", "[gx, gy, gz]"],
    ),
    (
        "gravity-3d-in-2d",
        lambda: rockdem.SceneInfo(dim=2, gravity=(0.0, 0.0, -9.81)),
        ["[scene]", "gravity", "2 numbers", "dim = 3"],
    ),
    (
        "block3d-2d-vertices",
        lambda: rockdem.Block3D(name="b", material="r", vertices=SQUARE),
        ["[[block]] 'b'", "vertices[0]", "[x, y, z]"],
    ),
    (
        "block3d-scalar-omega",
        lambda: rockdem.Block3D(name="b", material="r", vertices=CUBE, omega=1.0),
        ["[[block]] 'b'", "omega", "[ωx, ωy, ωz]"],
    ),
    (
        "motion3d-2d-rows",
        lambda: rockdem.Motion3D(velocity=[[0.0, 1.0, 0.0]]),
        ["motion", "velocity[0]", "[t, x, y, z]"],
    ),
    (
        "jointset3d-dip",
        lambda: rockdem.JointSet3D(joint="j", dip=-5.0, dip_direction=0.0),
        ["[[jointset]] 'j'", "dip", "-5", "0 … 90"],
    ),
    (
        "domain3d-too-few",
        lambda: rockdem.Domain3D(material="r", vertices=CUBE[:3]),
        ["[domain]", "vertices", "at least 4 [x, y, z] points"],
    ),
]


@pytest.mark.parametrize(("case", "make", "fragments"), API_CASES, ids=[c[0] for c in API_CASES])
def test_api_error(case, make, fragments):
    with pytest.raises(SceneError) as info:
        make()
    check_message(info.value, None, fragments)


def test_scene_edited_after_loading_is_checked_again(tmp_path):
    scene = rockdem.load_scene(write(tmp_path, VALID3D))
    scene.blocks[1].omega = 2.0
    with pytest.raises(SceneError) as info:
        scene.validate()
    check_message(
        info.value, write(tmp_path, VALID3D), ["[[block]] 'cube'", "omega", "[ωx, ωy, ωz]"]
    )


# ------------------------------------------------------------------ domain cut, cases, docs


def test_domain_cut_by_joint_sets(tmp_path):
    """A 3 × 2 × 2 m box cut by a vertical set (spacing 1 m, planes at x = 0.5, 1.5, 2.5) and
    one horizontal plane (z = 1): 8 blocks of the expected volumes, named bottom to top, the
    first fixed, the faces on the planes tagged with their joint."""
    text = v3(
        (
            "[solver]",
            '[domain]\nmaterial = "rock"\nname = "d"\nvertices = [[0, 0, 0], [3, 0, 0], '
            "[3, 2, 0], [0, 2, 0], [0, 0, 2], [3, 0, 2], [3, 2, 2], [0, 2, 2]]\n"
            'fixed_blocks = ["d1"]\n\n'
            '[[jointset]]\njoint = "rough"\ndip = 90.0\ndip_direction = 90.0\nspacing = 1.0\n'
            "origin = [0.5, 0.0, 0.0]\n\n"
            '[[jointset]]\njoint = "rough"\ndip = 0.0\ndip_direction = 0.0\n'
            "origin = [0.0, 0.0, 1.0]\n\n[solver]",
        ),
    )
    model = build_model(rockdem.load_scene(write(tmp_path, text)))
    b = model.blocks
    names = b.names[3:]
    assert names == [f"d{k}" for k in range(1, 9)]
    vol = b.volume[3:]
    assert sorted(vol) == pytest.approx([1, 1, 1, 1, 2, 2, 2, 2], rel=1e-12)
    assert vol.sum() == pytest.approx(12.0, rel=1e-12)
    # Bottom layer first (z < 1), then the top layer.
    assert np.all(b.centroid[3:7, 2] < 1.0) and np.all(b.centroid[7:, 2] > 1.0)
    assert b.kind[3] == rockdem.core.codes.FIXED and np.all(b.kind[4:] == rockdem.core.codes.FREE)
    # Face areas by tag: joint 0 ("rough") makes the cut faces, -1 the domain's own faces.
    faces = np.arange(b.face_offsets[b.piece_offsets[3]], b.face_offsets[-1])
    on_joint = b.face_area[faces][b.face_joint[faces] == 0].sum()
    # Cuts: 3 vertical planes × 2 × 2 m, twice (both sides); one horizontal 3 × 2 m, twice.
    assert on_joint == pytest.approx(2 * (3 * 4.0 + 6.0), rel=1e-12)
    assert b.face_area[faces][b.face_joint[faces] == -1].sum() == pytest.approx(32.0, rel=1e-12)


def test_finite_joint_leaves_bonded_faces(tmp_path):
    """A single horizontal joint of radius 0.5 m in the middle of a 4 × 4 × 2 m box: the cut
    faces outside the disc are bonded (tag -3 - joint), those on the disc the joint's."""
    text = v3(
        (
            "[solver]",
            '[domain]\nmaterial = "rock"\nname = "d"\nvertices = [[0, 0, 0], [4, 0, 0], '
            "[4, 4, 0], [0, 4, 0], [0, 0, 2], [4, 0, 2], [4, 4, 2], [0, 4, 2]]\n\n"
            '[[jointset]]\njoint = "rough"\ndip = 0.0\ndip_direction = 0.0\n'
            "origin = [2.0, 2.0, 1.0]\nextent = 0.5\n\n"
            '[[jointset]]\njoint = "rough"\ndip = 90.0\ndip_direction = 90.0\nspacing = 1.0\n'
            "origin = [0.0, 0.0, 0.0]\n\n[solver]",
        ),
    )
    model = build_model(rockdem.load_scene(write(tmp_path, text)))
    b = model.blocks
    from rockdem.geometry.cutting3d import bonded_tag

    horizontal = np.abs(b.face_normal[:, 2]) > 0.999
    inside = (b.face_joint == 0) & horizontal
    bonded = b.face_joint == bonded_tag(0)
    assert bonded.any() and inside.any()
    assert np.all(np.abs(b.face_normal[bonded, 2]) > 0.999)  # only the horizontal cut
    # Not bonded by the 3D DEM yet: the model says so.
    assert any(f"{int(bonded.sum())} block faces" in w and "not bond" in w for w in model.warnings)


CASES = pathlib.Path(__file__).resolve().parents[2] / "cases"


def test_cases_build():
    """The 3D example cases build; their blocks have the volumes of their closed forms."""
    cube = build_model(rockdem.load_scene(CASES / "cube_incline_3d.toml")).blocks
    assert cube.names == ["base", "cube"]
    np.testing.assert_allclose(cube.volume, [28.0, 1.0], rtol=1e-9)
    # The cube sits on the plane dipping 30° toward 090°: its lowest face's normal is -n.
    n = rockdem.JointSet3D(joint="j", dip=30.0, dip_direction=90.0).normal
    c = cube.centroid[1] - cube.centroid[0]
    assert np.dot(c, n) == pytest.approx(0.5 + 0.5, abs=1e-9)  # cube half-height + slab half
    wedge = build_model(rockdem.load_scene(CASES / "wedge_3d.toml")).blocks
    w = wedge.index("wedge")
    # Tetrahedron toe (0,0,0), crest points (±4.525, 3.640, 10), top (0, 8.165, 10).
    assert wedge.volume[w] == pytest.approx(68.26003147, rel=1e-8)
    assert list(wedge.kind) == [rockdem.core.codes.FIXED] * 2 + [rockdem.core.codes.FREE]
    slope = build_model(rockdem.load_scene(CASES / "jointed_slope_3d.toml"))
    sb = slope.blocks
    rock = sb.material == slope.material_names.index("rock")
    # Trapezoidal section (bases 8 and 8 − 6/tan 65°, height 6) × 8 m width.
    area = 0.5 * (8.0 + 8.0 - 6.0 / math.tan(math.radians(65.0))) * 6.0
    assert sb.volume[rock].sum() == pytest.approx(8.0 * area, rel=1e-9)
    assert rock.sum() > 20


def test_doc_lists_every_3d_key():
    text = (pathlib.Path(__file__).resolve().parents[2] / "docs" / "scene-format.md").read_text()
    classes = [rockdem.Block3D, rockdem.Motion3D, rockdem.Domain3D, rockdem.JointSet3D]
    keys = {f for c in classes for f in c.__dataclass_fields__} - {"where"}
    missing = sorted(k for k in keys if f"`{k}`" not in text)
    assert not missing, f"docs/scene-format.md does not describe {missing}"
