"""Joint sets with trace length, rock bridges (gap) and seeded scatter (rockdem.geometry.cutting).

Checks: zero scatter and no trace length give exactly the persistent set (lines and blocks);
a seed reproduces the joints and another seed changes them; the spacings and angles have the
declared mean and standard deviation (statistical tolerances at ~4 standard errors); traces
cover L / (L + G) of each line; a trace that stops inside intact rock does not cut, a trace
that crosses completely does, and T-junctions cut only the side they close; every generated
block is a valid polygon and the blocks tile the domain.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import coulomb

import rockdem
from rockdem.geometry.cutting import JointLine, cut_domain, jointset_lines, jointset_traces
from rockdem.model.model import build_model

SQUARE = [[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]]


def areas(pieces):
    out = []
    for v, _ in pieces:
        x, y = v[:, 0], v[:, 1]
        out.append(0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)))
    return np.array(out)


def test_zero_scatter_is_the_persistent_set_exactly():
    kw = dict(trace_length=None, gap=0.0, spacing_scatter=0.0, angle_scatter=0.0, seed=7)
    for angle, spacing, origin in ((30.0, 1.3, (0.2, 0.1)), (90.0, 2.0, (0.0, 0.0))):
        assert jointset_traces(SQUARE, angle, spacing, origin, 3, **kw) == jointset_lines(
            SQUARE, angle, spacing, origin, 3
        )


def domain_scene(*sets):
    return rockdem.Scene(
        scene=rockdem.SceneInfo(name="jointed", gravity=(0.0, -9.81)),
        materials=[rockdem.Material(name="rock", density=2500.0)],
        joints=[coulomb(name="j1"), coulomb(name="j2")],
        domain=rockdem.Domain(material="rock", vertices=SQUARE),
        jointsets=list(sets),
        solver=rockdem.Solver(method="dem", duration=0.01),
        output=rockdem.Output(figure=False, contacts=False, checkpoint="none"),
    )


def test_scene_with_zero_scatter_builds_the_same_blocks():
    plain = build_model(domain_scene(rockdem.JointSet(joint="j1", angle=35.0, spacing=1.7)))
    keyed = build_model(
        domain_scene(
            rockdem.JointSet(
                joint="j1", angle=35.0, spacing=1.7, spacing_scatter=0.0, angle_scatter=0.0, seed=3
            )
        )
    )
    assert plain.blocks.names == keyed.blocks.names
    assert np.array_equal(plain.blocks.vertices, keyed.blocks.vertices)
    assert np.array_equal(plain.blocks.edge_joint, keyed.blocks.edge_joint)


def scattered(seed, **kw):
    kw.setdefault("spacing_scatter", 0.3)
    kw.setdefault("angle_scatter", 5.0)
    return jointset_traces(SQUARE, 20.0, 1.0, (5.0, 5.0), 0, seed=seed, **kw)


def test_seed_reproduces_and_changes_the_joints():
    assert scattered(1) == scattered(1)
    assert scattered(1) != scattered(2)
    a = build_model(
        domain_scene(
            rockdem.JointSet(
                joint="j1", angle=20.0, spacing=1.0, spacing_scatter=0.3, angle_scatter=5.0,
                trace_length=6.0, gap=1.0, seed=11, origin=(5.0, 5.0),
            )
        )
    )  # fmt: skip
    b = build_model(a.scene)
    assert np.array_equal(a.blocks.vertices, b.blocks.vertices)


BIG = [[0.0, 0.0], [4000.0, 0.0], [4000.0, 1.0], [0.0, 1.0]]


def test_spacing_statistics():
    """Vertical joints across a 4 km strip: ~4000 spacings of mean 1 m, sd 0.4 m."""
    mean, sd = 1.0, 0.4
    lines = jointset_traces(BIG, 90.0, mean, (2000.0, 0.5), 0, spacing_scatter=sd, seed=5)
    x = np.sort([ln.point[0] for ln in lines])
    s = np.diff(x)
    n = len(s)
    assert n > 3500
    assert np.all(s > 0.0)
    assert abs(s.mean() - mean) < 4.0 * sd / math.sqrt(n)
    # Standard error of the sample sd ≈ sd / √(2n) × √(kurtosis factor); log-normal with
    # cv 0.4 has excess kurtosis ≈ 2.5, so allow 4 × sd √((2 + 2.5) / (4 n)).
    assert abs(s.std(ddof=1) - sd) < 4.0 * sd * math.sqrt(4.5 / (4 * n))
    # Zero scatter: exactly k × spacing.
    even = jointset_traces(BIG, 90.0, mean, (2000.0, 0.5), 0, seed=5)
    assert np.allclose(np.diff(np.sort([ln.point[0] for ln in even])), mean, rtol=0, atol=1e-9)


def test_angle_statistics():
    sd = 4.0
    lines = jointset_traces(BIG, 90.0, 1.0, (2000.0, 0.5), 0, angle_scatter=sd, seed=9)
    ang = np.array([ln.angle for ln in lines])
    n = len(ang)
    assert abs(ang.mean() - 90.0) < 4.0 * sd / math.sqrt(n)
    assert abs(ang.std(ddof=1) - sd) < 4.0 * sd / math.sqrt(2 * n)


def test_traces_cover_their_share_of_each_line():
    trace, gap = 3.0, 1.5
    strip = [[0.0, 0.0], [3000.0, 0.0], [3000.0, 10.0], [0.0, 10.0]]
    lines = jointset_traces(strip, 0.0, 2.0, (0.0, 1.0), 0, trace_length=trace, gap=gap, seed=4)
    on_line = {}
    for ln in lines:
        assert ln.extent is not None and math.isclose(ln.extent[1] - ln.extent[0], trace)
        t0, t1 = max(ln.extent[0], 0.0), min(ln.extent[1], 3000.0)
        on_line[ln.point] = on_line.get(ln.point, 0.0) + max(0.0, t1 - t0)
    cover = np.array(list(on_line.values())) / 3000.0
    assert len(cover) == 5  # lines at y = 1, 3, 5, 7, 9
    assert np.allclose(cover, trace / (trace + gap), atol=(trace + gap) / 3000.0)


def test_trace_ending_inside_rock_does_not_cut():
    # One horizontal trace from the left side to the middle: a rock bridge keeps the block whole.
    half = JointLine(point=(0.0, 5.0), angle=0.0, joint=0, extent=(-1.0, 5.0))
    pieces = cut_domain(SQUARE, [half], "test")
    assert len(pieces) == 1
    # The same trace reaching across cuts.
    full = JointLine(point=(0.0, 5.0), angle=0.0, joint=0, extent=(-1.0, 11.0))
    assert len(cut_domain(SQUARE, [full], "test")) == 2
    # T-junction: a persistent vertical joint at x = 4 and the half trace: the trace closes the
    # left part only (0 … 4), so three blocks; the right part stays whole across y = 5.
    vertical = JointLine(point=(4.0, 0.0), angle=90.0, joint=1)
    pieces = cut_domain(SQUARE, [vertical, half], "test")
    assert sorted(np.round(areas(pieces), 9)) == [20.0, 20.0, 60.0]
    # Order of the traces does not matter.
    assert sorted(np.round(areas(cut_domain(SQUARE, [half, vertical], "test")), 9)) == [
        20.0,
        20.0,
        60.0,
    ]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_two_random_nonpersistent_sets_give_valid_blocks_tiling_the_domain(seed):
    m = build_model(
        domain_scene(
            rockdem.JointSet(
                joint="j1", angle=30.0, spacing=1.2, spacing_scatter=0.4, angle_scatter=6.0,
                trace_length=5.0, gap=1.5, seed=seed,
            ),
            rockdem.JointSet(
                joint="j2", angle=-60.0, spacing=1.5, spacing_scatter=0.5, angle_scatter=6.0,
                trace_length=4.0, gap=2.0, seed=seed + 100,
            ),
        )
    )  # fmt: skip
    b = m.blocks
    assert b.n_blocks > 5
    assert math.isclose(float(b.area.sum()), 100.0, rel_tol=1e-9)
    assert np.all(b.area > 0.0)
    # Every piece is convex and counter-clockwise (what contact detection relies on).
    for p in range(b.n_pieces):
        v = b.vertices[b.vertex_offsets[p] : b.vertex_offsets[p + 1]]
        e = np.roll(v, -1, axis=0) - v
        cross = e[:, 0] * np.roll(e[:, 1], -1) - e[:, 1] * np.roll(e[:, 0], -1)
        assert np.all(cross > -1e-12 * np.max(np.abs(v)) ** 2)
    # Some faces carry each set's joint (tags survive the trace cutting).
    assert {0, 1} <= set(np.unique(b.edge_joint[b.edge_joint >= 0]).tolist())


def test_jointset_key_errors():
    from rockdem.core.errors import SceneError

    with pytest.raises(SceneError, match="needs 'trace_length'"):
        rockdem.JointSet(joint="j1", angle=0.0, spacing=1.0, gap=1.0)
    with pytest.raises(SceneError, match="needs 'spacing'"):
        rockdem.JointSet(joint="j1", angle=0.0, spacing_scatter=0.1)
    with pytest.raises(SceneError, match="angle_scatter"):
        rockdem.JointSet(joint="j1", angle=0.0, spacing=1.0, angle_scatter=60.0)
    with pytest.raises(SceneError, match="seed"):
        rockdem.JointSet(joint="j1", angle=0.0, spacing=1.0, seed=-1)


def test_v2_slope_cut_by_a_finite_plane_and_a_finite_crack():
    """Hoek & Bray's V2 block from a [domain]: the sliding plane is one trace from the toe to
    (just past) the crack bottom and the crack one trace from (just below) there up through the
    surface; the rock is not cut anywhere else, and each face carries its own joint (so the
    crack can be strengthless while the plane's strength is reduced)."""
    from rockdem.analysis.planar import plane_geometry

    geo = plane_geometry(30.0, 60.0, 30.0, crack_offset=9.0)
    toe, crack_bottom, crack_top, crest = geo.vertices
    s = rockdem.Scene(
        scene=rockdem.SceneInfo(name="v2", gravity=(0.0, -9.81)),
        materials=[rockdem.Material(name="rock", density=2599.4)],
        joints=[coulomb(name="plane", friction=30.0), coulomb(name="crack", friction=0.0)],
        domain=rockdem.Domain(
            material="rock",
            vertices=[
                [-10.0, 0.0],
                [0.0, 0.0],
                list(crest),
                [60.0, 30.0],
                [60.0, -10.0],
                [-10.0, -10.0],
            ],
            fixed_blocks=("block1",),
        ),  # fmt: skip
        jointsets=[
            # Traces that must meet overshoot by 1 m: the overshoots end in rock (dangles) and
            # cut nothing, while an exact end point could miss the other trace by round-off.
            rockdem.JointSet(
                joint="plane", angle=30.0, origin=(0.0, 0.0), trace_length=geo.plane_length + 1.0
            ),
            rockdem.JointSet(
                joint="crack",
                angle=90.0,
                origin=tuple(crack_bottom),
                trace_offset=-1.0,
                trace_length=20.0,
            ),
        ],
        solver=rockdem.Solver(method="dem", duration=0.01),
        output=rockdem.Output(figure=False, contacts=False, checkpoint="none"),
    )
    b = build_model(s).blocks
    assert b.names == ["block1", "block2"]
    assert math.isclose(b.area[1], geo.area, rel_tol=1e-12)
    assert math.isclose(b.area[0] + b.area[1], 70.0 * 40.0 - 0.5 * 17.320508075688775 * 30.0
                        - 30.0 * 10.0, rel_tol=1e-12)  # fmt: skip
    slide = b.outline_vertices[b.outline_offsets[1] : b.outline_offsets[2]] + b.centroid[1]
    expected = np.array(geo.vertices)
    assert all(np.min(np.hypot(*(slide - p).T)) < 1e-9 for p in expected)
    # Tags of the slide block's pieces: the plane and the crack joints, and free surfaces.
    tags = set(b.edge_joint[b.vertex_offsets[b.piece_offsets[1]] : b.vertex_offsets[-1]].tolist())
    assert {0, 1} <= tags
