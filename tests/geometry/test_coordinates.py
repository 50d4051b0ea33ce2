"""Results do not depend on where a scene lies or on its scale (issue 21.1).

* Mass properties at real-world coordinates: the polar moment of a block was taken about the
  world origin and A |c|² subtracted, so at UTM coordinates the digits cancelled (0.1 m block at
  (5e5, 5e6): I = 0.0763 instead of 0.0417 kg m²/m; a 5 cm block got I = 0 and a
  ZeroDivisionError). Now it is taken about the block's first vertex.
* Translation: the same scene translated by 1e7 m gives the same motion under every solver
  (dem, dda, rbsm) to a stated tolerance.
* Similarity (hypothesis): a small scene translated by up to 1e7 m and scaled by 1e-3 … 1e3 —
  lengths × s, times × √s, Young's modulus × s (joint stiffness in Pa/m and density unchanged;
  then every dimensionless group is unchanged, Δt_crit ∝ √s and the step count is the same) —
  gives displacements × s and the same rotations, or is refused with a clear message when its
  blocks are too small for their distance from the origin (geometry/polygon.py MIN_DIGITS).
"""

from __future__ import annotations

import functools
import math
import warnings

import numpy as np
import pytest
from helpers import block, coulomb, rect
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import rockdem
from rockdem.core.errors import SceneError
from rockdem.model.model import build_model

UTM = (5e5, 5e6)
#: Largest difference of a translated (≤ 1e7 m) or scaled scene's motion, relative to the motion
#: (what is left is the rounding of the translated input coordinates, ulp(1e7) ≈ 2e-9 m).
RTOL_TRANSLATION = 1e-5


def _moved(vertices, shift=(0.0, 0.0), scale=1.0):
    return [[x * scale + shift[0], y * scale + shift[1]] for x, y in vertices]


@pytest.mark.parametrize("size", [0.05, 0.1, 10.0])
def test_inertia_of_a_square_block_at_utm_coordinates(size):
    """I = ρ a⁴ / 6 per unit thickness for an a × a square, at (5e5, 5e6) as at the origin."""
    rho = 2500.0
    for where in ((0.0, 0.0), UTM, (-1e7, 1e7)):
        scene = rockdem.Scene(
            materials=[rockdem.Material(name="rock", density=rho)],
            joints=[coulomb()],
            blocks=[block("b", _moved(rect(0.0, 0.0, size, size), where))],
            solver=rockdem.Solver(method="dem", duration=0.01),
        )
        model = build_model(scene)
        b = model.blocks
        expected = rho * size**4 / 6.0
        # The vertices themselves are rounded at ulp(1e7) ~ 2e-9 m: 4e-8 of a 5 cm block.
        assert b.inertia[0] == pytest.approx(expected, rel=2e-7), where
        assert b.mass[0] == pytest.approx(rho * size * size, rel=2e-7)
        # Far from the world origin the model works relative to a local origin.
        assert np.any(model.origin) == (max(map(abs, where)) > 1e4)
        centroid = b.centroid[0] + model.origin
        np.testing.assert_allclose(centroid, np.add(where, size / 2), rtol=1e-15, atol=1e-9)


def test_a_block_too_small_for_its_coordinates_is_refused():
    """0.1 m at 1e8 m is ~7e6 float64 spacings across (fine); 1 mm at 5e8 m is 2e4 (refused)."""
    ok = rockdem.Block(name="b", material="r", vertices=_moved(rect(0, 0, 0.1, 0.1), (1e8, 1e8)))
    assert ok.vertices[0] == (1e8, 1e8)
    with pytest.raises(SceneError, match="too small for its distance from the origin"):
        rockdem.Block(name="b", material="r", vertices=_moved(rect(0, 0, 1e-3, 1e-3), (5e8, 0)))
    with pytest.raises(SceneError, match="too far from the origin"):
        rockdem.Block(name="b", material="r", vertices=_moved(rect(0, 0, 1.0, 1.0), (1e12, 0)))


# ------------------------------------------------------------------------------ translation


def _toppling(method, shift=(0.0, 0.0), scale=1.0, tilt=12.0, duration=0.3):
    """A 0.5 m × 2 m column tilted by ``tilt`` degrees on a fixed base, scaled by ``scale``
    (similarity: lengths × s, times × √s, E × s) and translated by ``shift``."""
    young = 5e9 * scale if method == "dda" else None
    column = rect(1.0, 1.0, 0.5, 2.0, angle_deg=tilt, about=(1.0, 1.0))
    t = duration * math.sqrt(scale)
    return rockdem.Scene(
        scene=rockdem.SceneInfo(name="topple", gravity=(0.0, -9.81)),
        materials=[
            rockdem.Material(
                name="rock", density=2500.0, young=young, poisson=0.25 if young else None
            )
        ],
        joints=[coulomb(kn=1e9, ks=1e9, friction=40.0)],
        blocks=[
            block("base", _moved(rect(0.0, 0.0, 4.0, 1.0), shift, scale), fixed=True),
            block("top", _moved(column, shift, scale)),
        ],
        solver=rockdem.Solver(method=method, duration=t),
        output=rockdem.Output(interval=t / 6, figure=False, contacts=False),
    )


def _motion(result, name="top", scale=1.0):
    """Displacement (m, divided by ``scale``) and rotation histories of one block, (n, 3)."""
    h = result.history[name]
    x, y = np.asarray(h["x"]), np.asarray(h["y"])
    return np.column_stack([(x - x[0]) / scale, (y - y[0]) / scale, np.asarray(h["rotation"])])


def _assert_same_motion(a, b, rtol, what):
    """Each column of ``b`` equals ``a``'s to ``rtol`` × the largest |value| of that column."""
    for k, name in enumerate(("dx", "dy", "rotation")):
        ref = float(np.max(np.abs(a[:, k])))
        err = float(np.max(np.abs(a[:, k] - b[:, k])))
        assert err <= rtol * ref, f"{what}: {name} differs by {err:.3g} (max {ref:.3g})"


@functools.cache
def _reference(method, tilt=12.0, duration=0.3):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return _motion(rockdem.run(_toppling(method, tilt=tilt, duration=duration)))


@pytest.mark.parametrize("method", ["dem", "dda"])
def test_toppling_column_is_invariant_under_a_1e7_m_translation(method, tmp_path):
    """0.3 s: the column rocks and slides by ~9 mm and turns by 5-8 mrad. Before the fixes
    DEM's rotation was 4 % off at (1e7, 1e7) and 0.6 % at UTM coordinates (inertia), and
    still 6e-5 off with the inertia fixed (absolute centroids integrated at ulp(1e7) ≈ 2e-9 m
    per step); in the model's local origin what is left is the rounding of the translated
    input (measured: see the tolerance). Outputs stay in world coordinates."""
    ref = _reference(method)
    assert np.max(np.abs(ref[:, 2])) > 2e-3  # it really rotates
    for k, shift in enumerate((UTM, (1e7, 1e7), (-1e7, 3e6))):
        out = tmp_path / f"out{k}" if k == 0 else None
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            result = rockdem.run(_toppling(method, shift), out=out)
        _assert_same_motion(ref, _motion(result), RTOL_TRANSLATION, f"{method} at {shift}")
        # World coordinates in the history and the final positions (centroid of the base).
        base_x = result.history["base"]["x"]
        assert base_x[0] == pytest.approx(shift[0] + 2.0, abs=1e-8)
        assert result.final_positions[0, 1] == pytest.approx(shift[1] + 0.5, abs=1e-8)
        if out is not None:
            import meshio

            pts = meshio.read(out / "frames" / "blocks_0000.vtu").points
            assert pts[:, 0].min() == pytest.approx(shift[0], abs=1e-6)
            a = math.radians(12.0)  # the column's top corner at t = 0
            top = 1.0 + 0.5 * math.sin(a) + 2.0 * math.cos(a)
            assert pts[:, 1].max() == pytest.approx(shift[1] + top, abs=1e-6)


RBSM_CANTILEVER = {
    "scene": {"name": "cantilever"},
    "material": [
        {"name": "rock", "density": 2500.0, "young": 1e9, "poisson": 0.0},
        {"name": "steel", "density": 7800.0},
    ],
    "block": [
        {
            "name": "clamp",
            "material": "steel",
            "vertices": [[-1.0, -0.5], [0.0, -0.5], [0.0, 1.5], [-1.0, 1.5]],
            "fixed": True,
        }
    ],
    "mesh": [
        {
            "name": "c",
            "material": "rock",
            "region": [[0.0, 0.0], [4.0, 0.0], [4.0, 1.0], [0.0, 1.0]],
            "cells": "quad",
            "size": 0.5,
        }
    ],
    "bond": [
        {"name": "rock", "between": ["rock", "rock"], "plane": "stress"},
        {"name": "clamp", "between": ["rock", "steel"], "plane": "stress"},
    ],
    "load": [
        {
            "name": "tip",
            "force": [[0.0, 0.0, 0.0], [1.0, 0.0, -1000.0]],
            "on": "edges",
            "region": [[3.99, -0.1], [4.1, -0.1], [4.1, 1.1], [3.99, 1.1]],
        }
    ],
    "solver": {"method": "rbsm", "duration": 1.0},
    "output": {"interval": 0.5, "figure": False},
}


def _rbsm_moved(shift):
    import copy

    d = copy.deepcopy(RBSM_CANTILEVER)
    for table, key in (("block", "vertices"), ("mesh", "region"), ("load", "region")):
        for t in d[table]:
            t[key] = _moved(t[key], shift)
    return rockdem.scene_from_dict(d)


def test_rbsm_cantilever_is_invariant_under_a_1e7_m_translation():
    """Static RBSM: the tip deflection of a clamped 4 m × 1 m cantilever of 0.5 m cells, at the
    origin and translated by 1e7 m (measured: 1e-7 relative)."""
    ref = rockdem.run(_rbsm_moved((0.0, 0.0)))
    names = ref.history.names
    for shift in (UTM, (1e7, -1e7)):
        moved = rockdem.run(_rbsm_moved(shift))
        assert moved.history.names == names
        for name in names:
            a, b = _motion(ref, name), _motion(moved, name)
            scale = float(np.max(np.abs(_motion(ref, "c8")[:, 1])))
            assert scale > 0
            assert np.max(np.abs(a[:, :2] - b[:, :2])) <= 1e-5 * scale, (name, shift)


# ------------------------------------------------------------------------------ similarity


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    tilt=st.sampled_from([8.0, 15.0]),
    exponent=st.floats(-3.0, 3.0),
    shift=st.tuples(st.floats(-1e7, 1e7), st.floats(-1e7, 1e7)),
)
def test_similar_scenes_anywhere_move_alike_or_are_refused(tilt, exponent, shift):
    """A tilted column translated by up to 1e7 m and scaled by s = 1e-3 … 1e3 moves like the
    unscaled one at the origin (displacements / s, rotations) to 1e-3 of the motion — or, when
    its blocks are too small for their coordinates, is refused with one clear SceneError."""
    scale = 10.0**exponent
    try:
        scene = _toppling("dem", shift, scale, tilt=tilt, duration=0.15)
    except SceneError as err:
        msg = str(err)
        assert "\n" not in msg and "too small for its distance from the origin" in msg
        # Refused only where the rule says (< 1e6 float64 spacings across; the column's
        # bounding box is ~2.3 s across, the base's 4.1 s).
        far = max(abs(shift[0]), abs(shift[1])) + 5.0 * scale
        assert 2.0 * scale < 1e6 * float(np.spacing(far)), (scale, shift)
        return
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        moved = _motion(rockdem.run(scene), scale=scale)
    # The translated input itself is rounded: by ε = ulp(coordinates) / (column width 0.5 s)
    # of the block size. The rocking column's motion amplifies such a perturbation of its
    # geometry by up to ~160 (measured); allow 1000 ε.
    eps = float(np.spacing(max(abs(shift[0]), abs(shift[1])) + 4.0 * scale)) / (0.5 * scale)
    rtol = max(RTOL_TRANSLATION, 1000.0 * eps)
    _assert_same_motion(_reference("dem", tilt, 0.15), moved, rtol, f"s={scale:.3g} {shift}")
