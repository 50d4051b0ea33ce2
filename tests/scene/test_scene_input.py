"""Malformed scene input: every mistake gives one SceneError naming file, table, key and value.

Each case starts from a valid minimal scene text (:data:`VALID`, or :data:`DOMAIN` for the
domain-cutting tables) and applies textual edits, so a case reads like the mistake a user makes.
The rule under test: bad input raises :class:`rockdem.core.errors.SceneError` (never a KeyError,
TypeError, numpy/shapely/numba error, and never a silent default), the message is one line that
contains the file name and the fragments listed with the case (table/block/joint name, key,
offending value, what was expected), and the CLI prints one ``error:`` line and exits 2.
"""

from __future__ import annotations

import copy
import io
import json
import math
import pathlib
import re
import tomllib

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import rockdem
from rockdem.cli import main
from rockdem.core.errors import SceneError
from rockdem.model.model import build_model

VALID = """\
# A block resting on a fixed base (short run, no figure).
[scene]
name = "mini"
dim = 2
gravity = [0.0, -9.81]

[[material]]
name = "rock"
density = 2500.0

[[joint]]
name = "rough"
law = "coulomb"
kn = 1e9
ks = 1e9
friction = 30.0

[[block]]
name = "base"
material = "rock"
fixed = true
vertices = [[0.0, 0.0], [4.0, 0.0], [4.0, 1.0], [0.0, 1.0]]

[[block]]
name = "top"
material = "rock"
vertices = [[1.0, 1.0], [2.0, 1.0], [2.0, 2.0], [1.0, 2.0]]

[contact]
max_initial_overlap = 1e-3

[solver]
method = "dem"
duration = 0.01
dt_safety = 0.5
damping = { kind = "local", factor = 0.5 }
mode = "dynamic"

[output]
interval = 0.005
figure = false
contacts = true
"""

DOMAIN = """\
[scene]
name = "cut"
gravity = [0.0, -9.81]

[[material]]
name = "rock"
density = 2500.0

[[joint]]
name = "bedding"
law = "coulomb"
kn = 1e9
ks = 1e9
friction = 30.0

[domain]
material = "rock"
vertices = [[0.0, 0.0], [4.0, 0.0], [4.0, 3.0], [0.0, 3.0]]
fixed_blocks = ["block1"]

[[jointset]]
name = "beds"
joint = "bedding"
angle = 0.0
spacing = 1.0
origin = [0.0, 0.5]

[solver]
method = "dem"
duration = 0.01

[output]
figure = false
"""

TOP = 'name = "top"\nmaterial = "rock"\n'
TOP_VERTS = "vertices = [[1.0, 1.0], [2.0, 1.0], [2.0, 2.0], [1.0, 2.0]]"
BASE = 'name = "base"\nmaterial = "rock"\nfixed = true\n'


def edit(text: str, *pairs: tuple[str, str]) -> str:
    """Apply (old, new) replacements, each of which must match exactly once."""
    for old, new in pairs:
        assert text.count(old) == 1, f"edit target {old!r} found {text.count(old)} times"
        text = text.replace(old, new)
    return text


def v(*pairs):
    """Edits of VALID."""
    return edit(VALID, *pairs)


def d(*pairs):
    """Edits of DOMAIN."""
    return edit(DOMAIN, *pairs)


def top_motion(motion: str) -> str:
    return v((TOP, TOP + f"motion = {motion}\n"))


SECOND_JOINT = """
[[joint]]
name = "smooth"
law = "coulomb"
kn = 1e9
ks = 1e9
friction = 10.0
"""

# (id, scene text, fragments the message must contain besides the file name)
LOAD_CASES = [
    # --- unknown or misspelled keys, every table -------------------------------------------
    (
        "scene-key",
        v(("dim = 2", "dimension = 2")),
        ["[scene]", "'dimension'", "accepted keys: name, dim, gravity"],
    ),
    (
        "material-key",
        v(("density = 2500.0", "densty = 2500.0")),
        ["[[material]] 'rock'", "'densty'", "did you mean 'density'"],
    ),
    (
        "material-extra-key",
        v(("density = 2500.0", "density = 2500.0\nyoungs = 1e9")),
        ["[[material]] 'rock'", "'youngs'", "young"],
    ),
    (
        "joint-key",
        v(("friction = 30.0", "frictoin = 30.0")),
        ["[[joint]] 'rough'", "'frictoin'", "did you mean 'friction'"],
    ),
    (
        "joint-key-between",
        v(('law = "coulomb"', 'law = "coulomb"\nbetwen = ["rock", "rock"]')),
        ["[[joint]] 'rough'", "'betwen'", "did you mean 'between'"],
    ),
    (
        "block-key",
        v((TOP, TOP + "velocty = [1.0, 0.0]\n")),
        ["[[block]] 'top'", "'velocty'", "did you mean 'velocity'"],
    ),
    (
        "block-key-fixed",
        v((BASE, BASE.replace("fixed", "fixd"))),
        ["[[block]] 'base'", "'fixd'", "'fixed'"],
    ),
    (
        "domain-key",
        d(('[domain]\nmaterial = "rock"', '[domain]\nmaterial = "rock"\nmaterail = 1')),
        ["[domain]", "'materail'"],
    ),
    ("domain-key-fixed", d(("fixed_blocks", "fixed_block")), ["[domain]", "'fixed_block'"]),
    ("jointset-key", d(("spacing = 1.0", "spacin = 1.0")), ["[[jointset]] 'beds'", "'spacin'"]),
    (
        "contact-key",
        v(("max_initial_overlap", "max_inital_overlap")),
        ["[contact]", "'max_inital_overlap'", "did you mean 'max_initial_overlap'"],
    ),
    ("solver-key", v(("dt_safety = 0.5", "dt_safty = 0.5")), ["[solver]", "'dt_safty'"]),
    (
        "damping-key",
        v(("factor = 0.5", "factr = 0.5")),
        ["[solver].damping", "'factr'", "factor"],
    ),
    ("output-key", v(("figure = false", "figures = false")), ["[output]", "'figures'"]),
    (
        "motion-key",
        top_motion("{ velocty = [[0.0, 1.0, 0.0]] }"),
        ["[[block]] 'top'.motion", "'velocty'", "velocity"],
    ),
    ("top-table", VALID + "\n[solvers]\nmethod = 'dem'\n", ["unknown table", "'solvers'"]),
    ("top-key", "duration = 1.0\n" + VALID, ["unknown table or key", "'duration'"]),
    ("scene-as-array", v(("[scene]", "[[scene]]")), ["'scene'", "[scene]"]),
    (
        "block-as-table",
        VALID[: VALID.index('[[block]]\nname = "top"')].replace("[[block]]", "[block]")
        + VALID[VALID.index("[contact]") :],
        ["'block'", "[[block]]"],
    ),
    # --- non-numeric values ----------------------------------------------------------------
    ("density-str", v(("2500.0", '"2500"')), ["[[material]] 'rock'", "density", "'2500'"]),
    ("kn-bool", v(("kn = 1e9", "kn = true")), ["[[joint]] 'rough'", "kn", "True"]),
    ("friction-str", v(("friction = 30.0", 'friction = "30 deg"')), ["friction", "'30 deg'"]),
    (
        "duration-list",
        v(("duration = 0.01", "duration = [0.01]")),
        ["[solver]", "duration", "[0.01]"],
    ),
    ("gravity-str", v(("[0.0, -9.81]", '[0.0, "down"]')), ["[scene]", "gravity[1]", "'down'"]),
    ("gravity-short", v(("[0.0, -9.81]", "[-9.81]")), ["[scene]", "gravity", "[-9.81]"]),
    (
        "vertex-str",
        v((TOP_VERTS, 'vertices = [[1.0, 1.0], [2.0, "1"], [2.0, 2.0], [1.0, 2.0]]')),
        ["[[block]] 'top'", "vertices[1][1]", "'1'"],
    ),
    (
        "vertex-3d",
        v((TOP_VERTS, "vertices = [[1.0, 1.0, 0.0], [2.0, 1.0, 0.0], [2.0, 2.0, 0.0]]")),
        ["[[block]] 'top'", "vertices[0]", "2 numbers"],
    ),
    (
        "vertices-str",
        v((TOP_VERTS, 'vertices = "square"')),
        ["[[block]] 'top'", "vertices", "'square'"],
    ),
    (
        "interval-str",
        v(("interval = 0.005", 'interval = "0.005"')),
        ["[output]", "interval", "'0.005'"],
    ),
    (
        "fixed-str",
        v(("fixed = true", 'fixed = "yes"')),
        ["[[block]] 'base'", "fixed", "'yes'", "true or false"],
    ),
    ("figure-int", v(("figure = false", "figure = 0")), ["[output]", "figure", "0"]),
    ("dim-str", v(("dim = 2", 'dim = "2"')), ["[scene]", "dim", "'2'"]),
    ("dim-float", v(("dim = 2", "dim = 2.5")), ["[scene]", "dim", "2.5"]),
    ("name-int", v(('name = "rock"', "name = 7")), ["[[material]]", "name", "7"]),
    (
        "density-huge-int",
        v(("2500.0", "1" + "0" * 400)),
        ["[[material]] 'rock'", "density", "too large"],
    ),
    (
        "kn-huge-int",
        v(("kn = 1e9", "kn = 1" + "0" * 400)),
        ["[[joint]] 'rough'", "kn", "too large"],
    ),
    # --- NaN / inf --------------------------------------------------------------------------
    ("density-nan", v(("2500.0", "nan")), ["[[material]] 'rock'", "density", "nan", "finite"]),
    ("kn-inf", v(("kn = 1e9", "kn = inf")), ["[[joint]] 'rough'", "kn", "inf", "finite"]),
    (
        "friction-nan",
        v(("friction = 30.0", "friction = nan")),
        ["[[joint]] 'rough'", "friction", "NaN"],
    ),
    ("duration-inf", v(("duration = 0.01", "duration = inf")), ["[solver]", "duration", "inf"]),
    ("gravity-nan", v(("[0.0, -9.81]", "[0.0, nan]")), ["[scene]", "gravity[1]", "nan"]),
    (
        "vertex-inf",
        v((TOP_VERTS, TOP_VERTS.replace("[2.0, 2.0]", "[2.0, inf]"))),
        ["[[block]] 'top'", "vertices[2][1]", "inf"],
    ),
    # --- issue 21: hostile magnitudes (coordinates, denormals, nesting, physical bounds) -----
    (
        "vertices-1e300",
        v(
            (
                TOP_VERTS,
                "vertices = [[1e300, 1e300], [2e300, 1e300], [2e300, 2e300], [1e300, 2e300]]",
            )
        ),
        ["[[block]] 'top'.vertices", "vertices[0]", "too far from the origin", "1e+09 m"],
    ),
    (
        "vertices-one-huge",
        v(("[4.0, 0.0], [4.0, 1.0]", "[4e300, 0.0], [4e300, 1.0]")),
        ["[[block]] 'base'.vertices", "vertices[1]", "too far from the origin"],
    ),
    (
        "vertices-tiny-far",
        v(
            (
                TOP_VERTS,
                "vertices = [[5e8, 5e8], [500000000.001, 5e8], [500000000.001, 500000000.001], "
                "[5e8, 500000000.001]]",
            )
        ),
        ["[[block]] 'top'.vertices", "too small for its distance from the origin", "6 significant"],
    ),
    (
        "vertices-nested-500",
        v((TOP_VERTS, "vertices = " + "[" * 500 + "]" * 500)),
        ["nested too deeply"],
    ),
    (
        "origin-far",
        d(("origin = [0.0, 0.5]", "origin = [0.0, 1e300]")),
        ["[[jointset]] 'beds'", "origin", "too far from the origin"],
    ),
    (
        "density-denormal",
        v(("2500.0", "5e-324")),
        ["[[material]] 'rock'", "density", "5e-324", "physical range", "0.1"],
    ),
    ("density-huge", v(("2500.0", "1e12")), ["[[material]] 'rock'", "density", "1e+12"]),
    (
        "kn-1e300",
        v(("kn = 1e9", "kn = 1e300")),
        ["[[joint]] 'rough'", "kn", "1e+300", "physical range of stiffness", "1e+16"],
    ),
    ("ks-denormal", v(("ks = 1e9", "ks = 5e-324")), ["[[joint]] 'rough'", "ks", "5e-324"]),
    (
        "dt-denormal",
        v(("dt_safety = 0.5", "dt = 5e-324")),
        ["[solver]", "'dt'", "5e-324", "steps", "1e+12"],
    ),
    (
        "duration-denormal",
        v(("duration = 0.01", "duration = 5e-324")),
        ["[solver]", "duration", "5e-324", "physical range"],
    ),
    (
        "gravity-huge",
        v(("[0.0, -9.81]", "[0.0, -1e300]")),
        ["[scene]", "gravity", "-1e+300", "|g| <= 100000 m/s²"],
    ),
    # --- zero or negative values ------------------------------------------------------------
    ("density-zero", v(("2500.0", "0.0")), ["[[material]] 'rock'", "density", "= 0", "> 0"]),
    ("density-neg", v(("2500.0", "-2500.0")), ["[[material]] 'rock'", "density", "-2500", "> 0"]),
    ("kn-zero", v(("kn = 1e9", "kn = 0.0")), ["[[joint]] 'rough'", "kn", "= 0", "> 0"]),
    ("ks-neg", v(("ks = 1e9", "ks = -1e9")), ["[[joint]] 'rough'", "ks", "-1e+09", "> 0"]),
    (
        "duration-zero",
        v(("duration = 0.01", "duration = 0.0")),
        ["[solver]", "duration", "= 0", "> 0"],
    ),
    (
        "duration-neg",
        v(("duration = 0.01", "duration = -1")),
        ["[solver]", "duration", "-1", "> 0"],
    ),
    ("dt-zero", v(("dt_safety = 0.5", "dt = 0.0")), ["[solver]", "'dt'", "= 0", "> 0"]),
    ("dt-neg", v(("dt_safety = 0.5", "dt = -1e-6")), ["[solver]", "'dt'", "-1e-06", "> 0"]),
    (
        "interval-zero",
        v(("interval = 0.005", "interval = 0")),
        ["[output]", "interval", "= 0", "> 0"],
    ),
    (
        "interval-neg",
        v(("interval = 0.005", "interval = -0.005")),
        ["[output]", "interval", "-0.005"],
    ),
    (
        "frame-interval-neg",
        v(("interval = 0.005", "frame_interval = -1.0")),
        ["[output]", "frame_interval", "-1"],
    ),
    (
        "spacing-zero",
        d(("spacing = 1.0", "spacing = 0.0")),
        ["[[jointset]] 'beds'", "spacing", "= 0", "> 0"],
    ),
    (
        "spacing-neg",
        d(("spacing = 1.0", "spacing = -1.0")),
        ["[[jointset]] 'beds'", "spacing", "-1"],
    ),
    (
        "rounding-neg",
        v(("max_initial_overlap = 1e-3", "rounding = -0.01")),
        ["[contact]", "rounding", "-0.01"],
    ),
    (
        "overlap-limit-zero",
        v(("max_initial_overlap = 1e-3", "max_initial_overlap = 0")),
        ["[contact]", "max_initial_overlap", "= 0"],
    ),
    (
        "cohesion-neg",
        v(("friction = 30.0", "friction = 30.0\ncohesion = -1.0")),
        ["[[joint]] 'rough'", "cohesion", "-1", ">= 0"],
    ),
    # --- ranges -----------------------------------------------------------------------------
    (
        "friction-90",
        v(("friction = 30.0", "friction = 90.0")),
        ["[[joint]] 'rough'", "friction", "90", "<= 89.999"],
    ),
    (
        "friction-neg",
        v(("friction = 30.0", "friction = -5.0")),
        ["[[joint]] 'rough'", "friction", "-5", ">= 0"],
    ),
    (
        "dilation-95",
        v(("friction = 30.0", "friction = 30.0\ndilation = 95.0")),
        ["dilation", "95", "<= 89"],
    ),
    (
        "poisson",
        v(("density = 2500.0", "density = 2500.0\npoisson = 0.7")),
        ["[[material]] 'rock'", "poisson", "0.7"],
    ),
    (
        "damping-one",
        v(("factor = 0.5", "factor = 1.0")),
        ["[solver].damping", "factor", "1", "< 1"],
    ),
    (
        "damping-neg",
        v(("factor = 0.5", "factor = -0.1")),
        ["[solver].damping", "factor", "-0.1", ">= 0"],
    ),
    (
        "damping-kind",
        v(('kind = "local"', 'kind = "viscous"')),
        ["[solver].damping", "kind", "'viscous'", "'local'"],
    ),
    (
        "damping-str",
        v(('{ kind = "local", factor = 0.5 }', '"local"')),
        ["[solver]", "damping", "'local'", "none"],
    ),
    (
        "dt-safety",
        v(("dt_safety = 0.5", "dt_safety = 1.5")),
        ["[solver]", "dt_safety", "1.5", "<= 1"],
    ),
    (
        "unbalanced-zero",
        v(("dt_safety = 0.5", "unbalanced_ratio = 0.0")),
        ["[solver]", "unbalanced_ratio", "= 0"],
    ),
    (
        "interval-tiny",
        v(("interval = 0.005", "interval = 1e-12")),
        ["[output]", "interval", "1e-12", "1e+10 history records", "at most 1000000"],
    ),
    (
        "frames-too-many",
        v(("interval = 0.005", "interval = 0.005\nframe_interval = 5e-8")),
        ["[output]", "frame_interval", "5e-08", "VTK frames", "at most 100000"],
    ),
    (
        "spacing-tiny",
        d(("spacing = 1.0", "spacing = 1e-9")),
        ["[[jointset]] 'beds'", "spacing", "1e-09", "at most"],
    ),
    (
        "spacing-denormal",
        d(("spacing = 1.0", "spacing = 1e-320")),
        ["[[jointset]] 'beds'", "spacing", "at most"],
    ),
    (
        "normal-damping-big",
        v(("max_initial_overlap = 1e-3", "normal_damping = 1.5")),
        ["[contact]", "normal_damping", "1.5", "<= 1"],
    ),
    (
        "normal-damping-neg",
        v(("max_initial_overlap = 1e-3", "normal_damping = -0.1")),
        ["[contact]", "normal_damping", "-0.1", ">= 0"],
    ),
    # --- missing required keys / tables -----------------------------------------------------
    (
        "material-no-name",
        v(('name = "rock"\n', "")),
        ["[[material]] #1", "missing required key 'name'"],
    ),
    (
        "material-no-density",
        v(("density = 2500.0\n", "")),
        ["[[material]] 'rock'", "missing required key 'density'"],
    ),
    (
        "block-no-material",
        v((TOP, 'name = "top"\n')),
        ["[[block]] 'top'", "missing required key 'material'"],
    ),
    (
        "block-no-vertices",
        v((TOP_VERTS, "")),
        ["[[block]] 'top'", "missing required key 'vertices'"],
    ),
    ("block-no-name", v(('name = "top"\n', "")), ["[[block]] #2", "missing required key 'name'"]),
    (
        "joint-no-law",
        v(('law = "coulomb"\n', "")),
        ["[[joint]] 'rough'", "missing required key 'law'"],
    ),
    (
        "joint-no-kn",
        v(("kn = 1e9\n", "")),
        ["[[joint]] 'rough'", "missing key 'kn'", "normal stiffness"],
    ),
    ("joint-no-friction", v(("friction = 30.0\n", "")), ["[[joint]] 'rough'", "'friction'"]),
    (
        "solver-no-method",
        v(('method = "dem"\n', "")),
        ["[solver]", "missing required key 'method'"],
    ),
    (
        "solver-no-duration",
        v(("duration = 0.01\n", "")),
        ["[solver]", "missing required key 'duration'"],
    ),
    ("no-solver", VALID[: VALID.index("[solver]")], ["missing required table [solver]"]),
    (
        "domain-no-material",
        d(('[domain]\nmaterial = "rock"\n', "[domain]\n")),
        ["[domain]", "missing required key 'material'"],
    ),
    (
        "jointset-no-angle",
        d(("angle = 0.0\n", "")),
        ["[[jointset]] 'beds'", "missing required key 'angle'"],
    ),
    (
        "nothing-to-simulate",
        VALID[: VALID.index("[[block]]")] + VALID[VALID.index("[contact]") :],
        ["no [[block]], [domain] or [[mesh]]"],
    ),
    # --- polygons ---------------------------------------------------------------------------
    (
        "bow-tie",
        v((TOP_VERTS, "vertices = [[1.0, 1.0], [2.0, 2.0], [2.0, 1.0], [1.0, 2.0]]")),
        ["[[block]] 'top'.vertices", "self-intersecting", "edges 0 and 2"],
    ),
    (
        "collinear",
        v((TOP_VERTS, "vertices = [[1.0, 1.0], [2.0, 1.5], [3.0, 2.0]]")),
        ["[[block]] 'top'.vertices", "zero area"],
    ),
    (
        "two-vertices",
        v((TOP_VERTS, "vertices = [[1.0, 1.0], [2.0, 1.0]]")),
        ["[[block]] 'top'", "vertices", "at least 3", "[[1.0, 1.0], [2.0, 1.0]]"],
    ),
    (
        "duplicate-vertices",
        v((TOP_VERTS, "vertices = [[1.0, 1.0], [2.0, 1.0], [2.0, 1.0]]")),
        ["[[block]] 'top'.vertices", "2 distinct vertices"],
    ),
    (
        "domain-bow-tie",
        d(
            (
                "[[0.0, 0.0], [4.0, 0.0], [4.0, 3.0], [0.0, 3.0]]",
                "[[0.0, 0.0], [4.0, 3.0], [4.0, 0.0], [0.0, 3.0]]",
            )
        ),
        ["[domain].vertices", "self-intersecting"],
    ),
    # --- names and cross references ---------------------------------------------------------
    ("duplicate-block", v(('name = "top"', 'name = "base"')), ["duplicate block name 'base'"]),
    (
        "duplicate-material",
        v(("[[joint]]", '[[material]]\nname = "rock"\ndensity = 2600.0\n\n[[joint]]')),
        ["[[material]] 'rock'", "duplicate material name 'rock'"],
    ),
    (
        "duplicate-joint",
        VALID + SECOND_JOINT.replace('"smooth"', '"rough"'),
        ["[[joint]] 'rough'", "duplicate joint name 'rough'"],
    ),
    (
        "unknown-material",
        v((TOP, 'name = "top"\nmaterial = "granite"\n')),
        ["[[block]] 'top'", "material", "'granite'", "defined materials: rock"],
    ),
    (
        "unknown-law",
        v(('law = "coulomb"', 'law = "mohr"')),
        ["[[joint]] 'rough'", "'mohr'", "coulomb"],
    ),
    ("law-int", v(('law = "coulomb"', "law = 1")), ["[[joint]] 'rough'", "law", "1"]),
    (
        "unknown-joint-in-set",
        d(('joint = "bedding"', 'joint = "bedding2"')),
        ["[[jointset]] 'beds'", "joint", "'bedding2'", "defined joints: bedding"],
    ),
    (
        "jointset-without-domain",
        VALID + '\n[[jointset]]\njoint = "rough"\nangle = 30.0\n',
        ["[[jointset]] 'rough'", "needs a [domain]"],
    ),
    (
        "domain-unknown-material",
        d(('[domain]\nmaterial = "rock"', '[domain]\nmaterial = "granite"')),
        ["[domain]", "'granite'"],
    ),
    (
        "between-unknown",
        v(('law = "coulomb"', 'law = "coulomb"\nbetween = ["rock", "granite"]')),
        ["[[joint]] 'rough'", "between", "'granite'"],
    ),
    (
        "between-one",
        v(('law = "coulomb"', 'law = "coulomb"\nbetween = ["rock"]')),
        ["[[joint]] 'rough'", "between", "['rock']"],
    ),
    (
        "two-defaults",
        VALID + SECOND_JOINT,
        ["[[joint]]", "several default joints", "rough", "smooth"],
    ),
    (
        "fixed-blocks-str",
        d(('fixed_blocks = ["block1"]', 'fixed_blocks = "block1"')),
        ["[domain]", "fixed_blocks", "'block1'"],
    ),
    (
        "name-newline",
        v(('name = "top"', 'name = "to\\np"')),
        ["[[block]]", "name", "'to\\np'", "control"],
    ),
    # --- block kinds and motion -------------------------------------------------------------
    (
        "fixed-and-motion",
        v((BASE, BASE + "motion = { velocity = [[0.0, 1.0, 0.0]] }\n")),
        ["[[block]] 'base'", "both fixed and driven"],
    ),
    (
        "fixed-and-velocity",
        v((BASE, BASE + "velocity = [1.0, 0.0]\n")),
        ["[[block]] 'base'", "velocity"],
    ),
    (
        "motion-both",
        top_motion("{ velocity = [[0.0, 1.0, 0.0]], acceleration = [[0.0, 1.0, 0.0]] }"),
        ["[[block]] 'top'.motion", "exactly one of 'acceleration' or 'velocity'"],
    ),
    ("motion-neither", top_motion("{}"), ["[[block]] 'top'.motion", "exactly one of"]),
    ("motion-str", top_motion('"up"'), ["[[block]] 'top'", "motion", "'up'", "table"]),
    (
        "motion-equal-times",
        top_motion("{ velocity = [[0.0, 0.0, 0.0], [0.5, 1.0, 0.0], [0.5, 2.0, 0.0]] }"),
        ["[[block]] 'top'.motion", "velocity[2]", "0.5 s", "strictly increasing"],
    ),
    (
        "motion-decreasing-times",
        top_motion("{ acceleration = [[1.0, 0.0, 0.0], [0.25, 1.0, 0.0]] }"),
        ["[[block]] 'top'.motion", "acceleration", "0.25", "strictly increasing"],
    ),
    (
        "motion-row-width",
        top_motion("{ velocity = [[0.0, 1.0]] }"),
        ["[[block]] 'top'.motion", "velocity[0]", "[0.0, 1.0]"],
    ),
    (
        "motion-empty-table",
        top_motion("{ velocity = [] }"),
        ["[[block]] 'top'.motion", "velocity", "[]"],
    ),
    (
        "motion-and-omega",
        v((TOP, TOP + "omega = 1.0\nmotion = { velocity = [[0.0, 1.0, 0.0]] }\n")),
        ["[[block]] 'top'", "omega", "1"],
    ),
    (
        "velocity-table-and-velocity",
        v((TOP, TOP + "velocity = [2.0, 0.0]\nmotion = { velocity = [[0.0, 1.0, 0.0]] }\n")),
        ["[[block]] 'top'", "velocity", "[2.0, 0.0]"],
    ),
    # --- scene-level choices ----------------------------------------------------------------
    ("dim-4", v(("dim = 2", "dim = 4")), ["[scene]", "dim", "4", "expected the integer 2 or 3"]),
    ("method", v(('method = "dem"', 'method = "udec"')), ["[solver]", "method", "'udec'", "dem"]),
    (
        "mode",
        v(('mode = "dynamic"', 'mode = "static"')),
        ["[solver]", "mode", "'static'", "quasi-static"],
    ),
]

# Errors only detectable when the run is set up (geometry of the assembled blocks, dt_crit).
RUN_CASES = [
    (
        "dt-above-critical",
        v(("dt_safety = 0.5", "dt = 1.0")),
        ["[solver]", "'dt'", "1 s", "above the critical time step"],
    ),
    (
        "initial-overlap",
        v((TOP_VERTS, "vertices = [[1.0, 0.9], [2.0, 0.9], [2.0, 1.9], [1.0, 1.9]]")),
        ["'base'", "'top'", "overlap", "0.1"],
    ),
    (
        "touch-without-law",
        v(
            ('law = "coulomb"', 'law = "coulomb"\nbetween = ["rock", "rock"]'),
            ("[[joint]]", '[[material]]\nname = "soft"\ndensity = 1800.0\n\n[[joint]]'),
            (TOP, 'name = "top"\nmaterial = "soft"\n'),
        ),
        ["'base'", "'rock'", "'top'", "'soft'", "no joint law"],
    ),
]

RUN_CASES.append(
    (
        # Each value within its physical bounds, together 1.8e13 steps (issue 21.10: such a run
        # failed after 60 s in checkpoint packing, its step count beyond int64).
        "steps-too-many",
        v(
            ("2500.0", "0.1"),
            ("kn = 1e9", "kn = 1e16"),
            ("ks = 1e9", "ks = 1e16"),
            ("duration = 0.01", "duration = 1e4"),
            ("interval = 0.005", "interval = 100.0"),
        ),
        ["[solver] duration", "time steps", "more than the limit", "density", "kn/ks"],
    )
)

# Errors raised while building the model (rockdem/model/model.py), prefixed with the file name.
MODEL_CASES = [
    pytest.param(
        "fixed-blocks-unknown",
        d(('fixed_blocks = ["block1"]', 'fixed_blocks = ["block9"]')),
        ["[domain]", "fixed_blocks", "'block9'"],
    ),
    pytest.param(
        "generated-name-clash",
        d(
            (
                "[solver]",
                '[[block]]\nname = "block2"\nmaterial = "rock"\n'
                "vertices = [[10.0, 0.0], [11.0, 0.0], [11.0, 1.0]]\n\n[solver]",
            )
        ),
        ["[domain]", "'block2'", "clashes"],
    ),
    pytest.param(
        "no-joint",
        VALID[: VALID.index("[[joint]]")] + VALID[VALID.index("[[block]]") :],
        ["no [[joint]]"],
    ),
]


def _ids(cases):
    return [getattr(c, "values", c)[0] for c in cases]  # plain tuples or pytest.param


def write(tmp_path, text: str, name: str = "scene.toml"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def load_error(path) -> SceneError:
    """The SceneError of loading ``path`` (fails the test if loading succeeds)."""
    with pytest.raises(SceneError) as info:
        rockdem.load_scene(path)
    return info.value


def run_error(path) -> SceneError:
    """The SceneError of loading and setting up a run of ``path`` (no outputs written)."""
    with pytest.raises(SceneError) as info:
        rockdem.run(rockdem.load_scene(path))
    return info.value


def check_message(err: SceneError, path, fragments) -> str:
    msg = str(err)
    assert "\n" not in msg, f"message is not one line: {msg!r}"
    assert msg.startswith(f"{path}: "), f"message does not start with the file name: {msg}"
    for frag in fragments:
        assert frag in msg, f"{frag!r} missing from: {msg}"
    return msg


# ------------------------------------------------------------------------------------ base


def test_valid_scenes_load_and_build():
    for text in (VALID, DOMAIN):
        scene = rockdem.scene_from_dict(tomllib.loads(text), source="valid.toml")
        model = build_model(scene)
        assert model.blocks.n_blocks == (2 if text is VALID else 4)
    model = build_model(rockdem.scene_from_dict(tomllib.loads(DOMAIN)))
    assert model.blocks.names == ["block1", "block2", "block3", "block4"]
    assert list(model.blocks.kind) == [1, 0, 0, 0]


def test_valid_scene_runs(tmp_path):
    result = rockdem.run(write(tmp_path, VALID))
    assert result.summary["status"] == "completed"
    assert result.summary["n_blocks"] == 2


# ------------------------------------------------------------------------------------ cases


@pytest.mark.parametrize(("case", "text", "fragments"), LOAD_CASES, ids=_ids(LOAD_CASES))
def test_load_error(tmp_path, case, text, fragments):
    path = write(tmp_path, text)
    check_message(load_error(path), path, fragments)


@pytest.mark.parametrize(("case", "text", "fragments"), RUN_CASES, ids=_ids(RUN_CASES))
def test_run_setup_error(tmp_path, case, text, fragments):
    path = write(tmp_path, text)
    rockdem.load_scene(path)  # the file itself is well formed
    check_message(run_error(path), path, fragments)


@pytest.mark.parametrize(("case", "text", "fragments"), MODEL_CASES, ids=_ids(MODEL_CASES))
def test_model_error(tmp_path, case, text, fragments):
    path = write(tmp_path, text)
    check_message(run_error(path), path, fragments)


def test_case_ids_are_unique():
    ids = _ids(LOAD_CASES + RUN_CASES + MODEL_CASES)
    assert len(ids) == len(set(ids))


# ------------------------------------------------------------------------------------ files


def test_invalid_toml_syntax(tmp_path):
    path = write(tmp_path, v(("density = 2500.0", "density = = 2500.0")))
    msg = check_message(load_error(path), path, ["invalid TOML"])
    assert "line 9" in msg


def test_duplicate_toml_key(tmp_path):
    path = write(tmp_path, v(("density = 2500.0", "density = 2500.0\ndensity = 2600.0")))
    check_message(load_error(path), path, ["invalid TOML"])


def test_not_utf8(tmp_path):
    path = tmp_path / "latin1.toml"
    path.write_bytes(v(('name = "mini"', 'name = "d\u00e9blai"')).encode("latin-1"))
    check_message(load_error(path), path, ["not UTF-8"])


def test_missing_file(tmp_path):
    path = tmp_path / "absent.toml"
    check_message(load_error(path), path, ["cannot read scene file", "No such file"])


def test_directory_instead_of_file(tmp_path):
    check_message(load_error(tmp_path), tmp_path, ["cannot read scene file"])


def test_empty_file(tmp_path):
    path = write(tmp_path, "")
    check_message(load_error(path), path, ["missing required table [solver]"])


# ------------------------------------------------------------------------------------ CLI


CLI_CASES = {
    "unknown-key": v(("density = 2500.0", "densty = 2500.0")),
    "bow-tie": v((TOP_VERTS, "vertices = [[1.0, 1.0], [2.0, 2.0], [2.0, 1.0], [1.0, 2.0]]")),
    "syntax": v(("[solver]", "[solver")),
    "dt-above-critical": RUN_CASES[0][1],
    "initial-overlap": RUN_CASES[1][1],
}


@pytest.mark.parametrize("case", sorted(CLI_CASES))
def test_cli_one_error_line(tmp_path, capsys, case):
    path = write(tmp_path, CLI_CASES[case])
    assert main(["run", str(path), "--out", str(tmp_path / "out"), "--no-progress"]) == 2
    captured = capsys.readouterr()
    lines = captured.err.splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith(f"error: {path}: ")
    assert "Traceback" not in captured.err + captured.out


def test_cli_missing_file(tmp_path, capsys):
    path = tmp_path / "nope.toml"
    assert main(["run", str(path), "--out", str(tmp_path / "out")]) == 2
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and str(path) in lines[0]


def test_cli_valid_scene(tmp_path, capsys):
    path = write(tmp_path, VALID)
    assert main(["run", str(path), "--out", str(tmp_path / "out"), "--quiet"]) == 0
    assert capsys.readouterr().err == ""
    assert (tmp_path / "out" / "history.csv").is_file()
    assert (tmp_path / "out" / "summary.json").is_file()


# ------------------------------------------------------------------------------------ Python API


SQUARE = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]

CONSTRUCTOR_CASES = [
    (
        "material-density",
        lambda: rockdem.Material(name="r", density=-1),
        ["[[material]] 'r'", "density", "-1"],
    ),
    ("material-name", lambda: rockdem.Material(name="", density=1.0), ["[[material]]", "name"]),
    (
        "joint-missing",
        lambda: rockdem.Joint(name="j", law="coulomb", params={"kn": 1e9, "ks": 1e9}),
        ["[[joint]] 'j'", "friction"],
    ),
    (
        "joint-unknown-param",
        lambda: rockdem.Joint(
            name="j", law="coulomb", params={"kn": 1, "ks": 1, "friction": 1, "phi": 1}
        ),
        ["[[joint]] 'j'", "'phi'"],
    ),
    ("joint-law", lambda: rockdem.Joint(name="j", law="mohr"), ["[[joint]] 'j'", "'mohr'"]),
    (
        "joint-params-type",
        lambda: rockdem.Joint(name="j", law="coulomb", params=[1, 2]),
        ["[[joint]] 'j'", "params"],
    ),
    (
        "block-bow-tie",
        lambda: rockdem.Block(name="b", material="r", vertices=[[0, 0], [1, 1], [1, 0], [0, 1]]),
        ["[[block]] 'b'.vertices", "self-intersecting"],
    ),
    (
        "block-two-points",
        lambda: rockdem.Block(name="b", material="r", vertices=[[0, 0], [1, 1]]),
        ["[[block]] 'b'", "vertices", "at least 3"],
    ),
    (
        "block-fixed-motion",
        lambda: rockdem.Block(
            name="b",
            material="r",
            vertices=SQUARE,
            fixed=True,
            motion=rockdem.Motion(velocity=[[0.0, 1.0, 0.0]]),
        ),
        ["[[block]] 'b'", "both fixed and driven"],
    ),
    ("motion-none", lambda: rockdem.Motion(), ["motion", "exactly one of"]),
    (
        "solver-duration",
        lambda: rockdem.Solver(method="dem", duration=-1.0),
        ["[solver]", "duration", "-1"],
    ),
    (
        "solver-method",
        lambda: rockdem.Solver(method="udec", duration=1.0),
        ["[solver]", "method", "'udec'"],
    ),
    ("damping", lambda: rockdem.Damping(factor=1.0), ["[solver].damping", "factor"]),
    ("scene-dim", lambda: rockdem.SceneInfo(dim=4), ["[scene]", "dim", "4"]),
    (
        "jointset-spacing",
        lambda: rockdem.JointSet(joint="j", angle=30.0, spacing=0.0),
        ["[[jointset]] 'j'", "spacing"],
    ),
    ("output-interval", lambda: rockdem.Output(interval="x"), ["[output]", "interval", "'x'"]),
    ("contact-rounding", lambda: rockdem.Contact(rounding=0.0), ["[contact]", "rounding"]),
    (
        "scene-duplicate-blocks",
        lambda: rockdem.Scene(
            solver=rockdem.Solver(method="dem", duration=1.0),
            materials=[rockdem.Material(name="r", density=1.0)],
            blocks=[rockdem.Block(name="b", material="r", vertices=SQUARE)] * 2,
        ).validate(),
        ["duplicate block name 'b'"],
    ),
    (
        "scene-wrong-type",
        lambda: rockdem.Scene(
            solver=rockdem.Solver(method="dem", duration=1.0),
            blocks=[{"name": "b", "material": "r", "vertices": SQUARE}],
        ).validate(),
        ["Scene.blocks", "Block"],
    ),
]


@pytest.mark.parametrize(
    ("case", "make", "fragments"), CONSTRUCTOR_CASES, ids=_ids(CONSTRUCTOR_CASES)
)
def test_constructor_error(case, make, fragments):
    with pytest.raises(SceneError) as info:
        make()
    msg = str(info.value)
    assert "\n" not in msg
    for frag in fragments:
        assert frag in msg, f"{frag!r} missing from: {msg}"


def test_constructor_and_file_give_the_same_message(tmp_path):
    with pytest.raises(SceneError) as from_python:
        rockdem.Material(name="rock", density=-1)
    path = write(tmp_path, v(("2500.0", "-1")))
    assert str(load_error(path)) == f"{path}: {from_python.value}"


def test_scene_source_prefixes_validate_errors():
    scene = rockdem.scene_from_dict(tomllib.loads(VALID), source="mine.toml")
    scene.blocks[1].material = "granite"
    with pytest.raises(SceneError, match=r"^mine\.toml: \[\[block\]\] 'top': .*'granite'"):
        scene.validate()


def test_scene_edited_after_loading_is_checked_again():
    """Issue 21.10: validate() re-runs every table's own checks, so a value edited on a loaded
    scene is refused like the same value in the file (the file name stays in front)."""
    edits = [
        (lambda sc: setattr(sc.materials[0], "density", -5), "[[material]] 'rock'", "density"),
        (lambda sc: sc.joints[0].params.update(kn=0.0), "[[joint]] 'rough'", "kn"),
        (lambda sc: setattr(sc.solver, "duration", 5e-324), "[solver]", "duration"),
        (lambda sc: setattr(sc.solver.damping, "factor", 2.0), "[solver].damping", "factor"),
        (
            lambda sc: setattr(sc.blocks[1], "vertices", [[0, 0], [1, 1], [1, 0], [0, 1]]),
            "[[block]] 'top'.vertices",
            "self-intersecting",
        ),
    ]
    for change, where, key in edits:
        scene = rockdem.scene_from_dict(tomllib.loads(VALID), source="mine.toml")
        scene.validate()  # valid as loaded
        change(scene)
        with pytest.raises(SceneError) as info:
            scene.validate()
        msg = str(info.value)
        assert msg.startswith(f"mine.toml: {where}") and key in msg, msg
        with pytest.raises(SceneError):
            build_model(scene)  # the run refuses it too


def test_api_arguments_of_the_wrong_type():
    """Issue 21.10: rockdem.load_scene(None), run(out=5) and factor_of_safety(joints="rough")
    gave a TypeError traceback / took "rough" as joints 'r', 'o', ...."""
    from rockdem.core.errors import RockdemError
    from rockdem.fos import FosError, _reducible

    for bad in (None, 5, ""):
        with pytest.raises(SceneError, match="load_scene needs the path of a scene file"):
            rockdem.load_scene(bad)
    scene = rockdem.scene_from_dict(tomllib.loads(VALID), source="mine.toml")
    with pytest.raises(RockdemError, match="out must be a folder path"):
        rockdem.run(scene, out=5)
    assert _reducible(scene, "rough") == [0] == _reducible(scene, ["rough"])
    with pytest.raises(FosError, match="joints must be a list"):
        rockdem.factor_of_safety(scene, joints=5)
    with pytest.raises(FosError, match="joints must be"):
        _reducible(scene, [3])


def _finished_run(tmp_path):
    path = write(tmp_path, VALID)
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out), "--quiet"]) == 0
    assert (out / "checkpoint.npz").is_file()
    return path, out


def _resume_error(capsys, path, out) -> str:
    assert main(["run", str(path), "--out", str(out), "--resume", "--quiet"]) == 2
    captured = capsys.readouterr()
    lines = captured.err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), captured.err
    assert "Traceback" not in captured.err + captured.out
    return lines[0]


def test_damaged_checkpoints_give_one_error_line(tmp_path, capsys):
    """Issue 21.10: a truncated or bit-flipped checkpoint.npz (BadZipFile) and a crafted one
    missing a key (KeyError) gave tracebacks on --resume."""
    path, out = _finished_run(tmp_path)
    ckpt = out / "checkpoint.npz"
    good = ckpt.read_bytes()
    ckpt.write_bytes(good[: len(good) // 2])  # truncated (a killed copy)
    assert "truncated or damaged" in _resume_error(capsys, path, out)
    flipped = bytearray(good)
    flipped[len(good) // 3] ^= 0x10  # one bit in the middle of the data
    ckpt.write_bytes(bytes(flipped))
    assert "truncated or damaged" in _resume_error(capsys, path, out)
    with np.load(io.BytesIO(good)) as z:
        parts = {k: z[k] for k in z.files}
    for key in ("run.history_bytes", "meta.scene_sha256", "solver.pos"):
        crafted = {k: a for k, a in parts.items() if k != key}
        buf = io.BytesIO()
        np.savez(buf, **crafted)
        ckpt.write_bytes(buf.getvalue())
        line = _resume_error(capsys, path, out)
        assert key.partition(".")[2] in line, line


def test_non_finite_state_never_reaches_the_outputs(tmp_path, capsys, monkeypatch):
    """Issue 21.6: the last guard before writing. A solver state that turns non-finite without
    the solver noticing is not written (history.csv, VTK, figure): the run ends unstable at the
    last good state, the CLI says so in one line and exits 3."""
    from rockdem.solvers.dem.driver import DemSolver

    advance = DemSolver.advance

    def poisoned(self, t_target, **kw):
        status = advance(self, t_target, **kw)
        if self.time > 0.007:
            self.pos[1, 0] = math.nan
        return status

    monkeypatch.setattr(DemSolver, "advance", poisoned)
    path = write(tmp_path, v(("interval = 0.005", "interval = 0.002"), ("figure = false", "")))
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out), "--no-progress"]) == 3
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and "non-finite" in err[0] and "'x' of block 'top'" in err[0], err
    text = (out / "history.csv").read_text()
    assert "nan" not in text.lower() and "inf" not in text.lower()
    times = sorted({float(r.split(",")[0]) for r in text.splitlines()[1:]})
    assert times == pytest.approx([0.0, 0.002, 0.004, 0.006])
    for frame in (out / "frames").glob("*.vtu"):
        assert "nan" not in frame.read_text(errors="replace").lower(), frame
    assert (out / "figure.png").stat().st_size > 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "unstable" and "non-finite" in summary["message"]


def test_constructors_accept_numpy():
    b = rockdem.Block(name="b", material="r", vertices=np.array(SQUARE), velocity=np.zeros(2))
    assert b.vertices == tuple(map(tuple, SQUARE)) and b.velocity == (0.0, 0.0)
    m = rockdem.Material(name="r", density=np.int64(2500))
    assert m.density == 2500.0 and isinstance(m.density, float)
    j = rockdem.Joint(
        name="j", law="coulomb", params=dict(kn=np.int64(10**9), ks=1e9, friction=np.float32(30))
    )
    assert j.params["kn"] == 1e9 and j.params["friction"] == 30.0


# ------------------------------------------------------------------------------------ fuzz

_BASE = tomllib.loads(VALID)
_DOMAIN_BASE = tomllib.loads(DOMAIN)

_values = st.one_of(
    st.text(max_size=6),
    st.integers(min_value=-(10**30), max_value=10**30),
    st.floats(allow_nan=True, allow_infinity=True),
    st.booleans(),
    st.none(),
    st.lists(st.one_of(st.floats(-10, 10), st.integers(-3, 3), st.text(max_size=2)), max_size=4),
    st.sampled_from([0, -1, -1e300, 1e300, 1e-320, 10**400, [], {}, [[]], [[0.0, 0.0]], "none"]),
)


def _paths(obj, prefix=()):
    """Every (container path, key) in a parsed scene, nested lists included."""
    items = obj.items() if isinstance(obj, dict) else enumerate(obj)
    for key, value in items:
        yield prefix, key
        if isinstance(value, dict | list):
            yield from _paths(value, (*prefix, key))


def _get(obj, path):
    for key in path:
        obj = obj[key]
    return obj


@st.composite
def mutated_scenes(draw):
    d = copy.deepcopy(draw(st.sampled_from([_BASE, _DOMAIN_BASE])))
    for _ in range(draw(st.integers(1, 3))):
        paths = list(_paths(d))
        if not paths:
            break
        prefix, key = draw(st.sampled_from(paths))
        parent = _get(d, prefix)
        op = draw(st.sampled_from(["delete", "rename", "replace", "replace", "drop-table"]))
        if op == "delete":
            del parent[key]
        elif op == "rename" and isinstance(parent, dict):
            parent[key + draw(st.sampled_from(["s", "_", "x", "1"]))] = parent.pop(key)
        elif op == "drop-table" and prefix:
            top = _get(d, prefix[:1])
            if isinstance(top, list) and top:
                top.pop(draw(st.integers(0, len(top) - 1)))
            else:
                del d[prefix[0]]
        else:
            parent[key] = draw(_values)
    return d


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mutated_scenes())
def test_fuzz_parse_and_build(d):
    try:
        scene = rockdem.scene_from_dict(d, source="fuzz.toml")
        build_model(scene)
    except SceneError as err:
        msg = str(err)
        assert "\n" not in msg
        # Errors from the reader carry the file name (model.py's do not yet, see MODEL_CASES).
        assert msg.startswith("fuzz.toml") or "[domain]" in msg or "no [[joint]]" in msg, msg


def test_fuzz_valid_variants_run():
    """A handful of valid edits of the base scene run to completion."""
    variants = [
        v(
            (
                "friction = 30.0",
                "friction = 30.0\ncohesion = 1e5\ndilation = 5.0\ndilation_limit = inf",
            )
        ),
        v((TOP, TOP + "motion = { velocity = [[0.0, 0.1, 0.0], [0.005, 0.0, 0.0]] }\n")),
        v(
            (TOP, TOP + "velocity = [0.1, 0.0]\nomega = 0.5\n"),
            ('mode = "dynamic"', 'mode = "quasi-static"'),
        ),
    ]
    for text in variants:
        scene = rockdem.scene_from_dict(tomllib.loads(text), source="ok.toml")
        assert rockdem.run(scene).summary["status"] in ("completed", "equilibrium")
    params = rockdem.scene_from_dict(tomllib.loads(variants[0])).joints[0].params
    assert math.isinf(params["dilation_limit"])


# ------------------------------------------------------------------------------------ docs

DOC = pathlib.Path(__file__).resolve().parents[2] / "docs" / "scene-format.md"


def test_doc_example_loads_and_builds(tmp_path):
    example = re.findall(r"```toml\n(.*?)```", DOC.read_text(encoding="utf-8"), re.S)[-1]
    model = build_model(rockdem.load_scene(write(tmp_path, example)))
    assert model.blocks.names == ["pusher", "b1", "b2", "b3", "b4"]
    assert list(model.blocks.kind) == [2, 1, 0, 0, 0]


def test_doc_lists_every_key():
    from rockdem.laws import LAWS

    text = DOC.read_text(encoding="utf-8")
    classes = [
        rockdem.SceneInfo, rockdem.Material, rockdem.Joint, rockdem.Block, rockdem.Motion,
        rockdem.Domain, rockdem.JointSet, rockdem.Contact, rockdem.Solver, rockdem.Damping,
        rockdem.Output,
    ]  # fmt: skip
    keys = {f for c in classes for f in c.__dataclass_fields__} - {"where", "params"}
    keys |= {p for law in LAWS.values() for p in law.param_names}
    missing = sorted(k for k in keys if f"`{k}`" not in text)
    assert not missing, f"docs/scene-format.md does not describe {missing}"
