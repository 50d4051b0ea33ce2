"""Which joint governs a contact: joint-set faces, material pairs, the default joint."""

from __future__ import annotations

import numpy as np
from helpers import coulomb, rect

import rockdem
from rockdem.core.layout import CI_BLOCK_A, CI_BLOCK_B, CI_JOINT
from rockdem.model.model import build_model
from rockdem.solvers.dem.driver import DemSolver


def _scene():
    """A 4 m × 2 m domain of material 'rock' cut by one horizontal joint (set 'bed') at y = 1,
    standing on a fixed base of material 'concrete'."""
    return rockdem.Scene(
        scene=rockdem.SceneInfo(name="assign", gravity=(0.0, -9.81)),
        materials=[
            rockdem.Material(name="rock", density=2500.0),
            rockdem.Material(name="concrete", density=2400.0),
        ],
        joints=[
            coulomb("default", friction=45.0),
            coulomb("bed", friction=10.0),
            rockdem.Joint(
                name="interface",
                law="coulomb",
                between=("rock", "concrete"),
                params=dict(kn=1e9, ks=1e9, friction=25.0),
            ),
        ],
        blocks=[
            rockdem.Block(
                name="base", material="concrete", fixed=True, vertices=rect(-1.0, -1.0, 6.0, 1.0)
            )
        ],
        domain=rockdem.Domain(name="d", material="rock", vertices=rect(0.0, 0.0, 4.0, 2.0)),
        jointsets=[rockdem.JointSet(joint="bed", angle=0.0, origin=(0.0, 1.0))],
        solver=rockdem.Solver(method="dem", duration=0.01),
        output=rockdem.Output(figure=False, contacts=False),
    )


def test_joint_set_faces_material_pairs_and_default():
    solver = DemSolver(build_model(_scene()))
    n = solver._detect_now()
    cint = solver.new.cint[:n]
    names = solver.model.blocks.names
    joints = solver.model.joint_names
    seen = {}
    for a, b, j in cint[:, [CI_BLOCK_A, CI_BLOCK_B, CI_JOINT]]:
        pair = frozenset((names[a], names[b]))
        seen.setdefault(pair, set()).add(joints[j])
    assert names == ["base", "d1", "d2"]
    assert seen[frozenset(("d1", "d2"))] == {"bed"}
    assert seen[frozenset(("base", "d1"))] == {"interface"}
    assert frozenset(("base", "d2")) not in seen


def test_generated_blocks_keep_the_joint_tags_of_their_faces():
    model = build_model(_scene())
    b = model.blocks
    d1 = b.names.index("d1")
    piece = b.piece_offsets[d1]
    tags = b.edge_joint[b.vertex_offsets[piece] : b.vertex_offsets[piece + 1]]
    # d1 (the lower block): three boundary edges (-1) and its top face on joint 'bed' (index 1).
    assert sorted(tags.tolist()) == [-1, -1, -1, 1]
    assert np.isclose(b.area[d1], 4.0)


def _thin_top_scene(with_default: bool, thickness: float = 0.2):
    """Issue 21.4: a 10 m × 10 m domain cut by one horizontal joint ``thickness`` below its top,
    the lower block fixed. The 0.2 m top slab's rounding is limited to ¼ of its 0.2 m side
    (0.05 m) while the lower block keeps 1 % of the median edge (0.098 m), so the slab's core
    corners lie beyond the lower core's top edge: its end contacts are corner–corner, with an
    arc-centre normal tilted ~18° off the joint face."""
    joints = [coulomb("bed", friction=10.0)]
    if with_default:
        joints.insert(0, coulomb("default", friction=45.0))
    return rockdem.Scene(
        scene=rockdem.SceneInfo(name="thin", gravity=(0.0, -9.81)),
        materials=[rockdem.Material(name="rock", density=2500.0)],
        joints=joints,
        domain=rockdem.Domain(
            name="d", material="rock", vertices=rect(0.0, 0.0, 10.0, 10.0), fixed_blocks=("d1",)
        ),
        jointsets=[rockdem.JointSet(joint="bed", angle=0.0, origin=(0.0, 10.0 - thickness))],
        solver=rockdem.Solver(method="dem", duration=0.002),
        output=rockdem.Output(figure=False, contacts=False),
    )


def test_thin_slab_on_a_joint_is_not_refused_and_gets_the_sets_law():
    """Without a default joint the scene used to be refused ("touch but no joint law"); with
    one, the slab's corner–corner contacts silently got the default law. Every contact between
    the two blocks must carry the set's joint, and the corner–corner ones must exist (the
    configuration is the one the fix is about)."""
    from rockdem.core.layout import CI_KIND, KIND_CORNER

    for with_default in (False, True):
        model = build_model(_thin_top_scene(with_default))
        assert model.blocks.rounding.max() > 1.5 * model.blocks.rounding.min()
        solver = DemSolver(model)  # raised SceneError "no joint law applies" before the fix
        n = solver._detect_now()
        cint = solver.new.cint[:n]
        joints = {model.joint_names[j] for j in cint[:, CI_JOINT]}
        assert joints == {"bed"}, (with_default, joints)
        assert np.any(cint[:, CI_KIND] == KIND_CORNER)
    # And it runs: the slab stays on its joint (friction 10° on a level face).
    result = rockdem.run(_thin_top_scene(False))
    assert result.status == "completed"
    assert abs(result.history["d2"]["y"][-1] - result.history["d2"]["y"][0]) < 1e-4
