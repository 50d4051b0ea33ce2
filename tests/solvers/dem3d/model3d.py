"""Test helper: a 3D Model for the dem3d driver until the scene helper parses 3D scenes.

The [solver], [[joint]], [[material]] and [contact] tables are parsed as in 2D (a 2D-style
Scene); the blocks are built here as Blocks3D (rockdem.geometry.blocks3d) and put in the Model
with the 3D shapes of SPEC_3D (velocity0 (nb, 6), gravity (3,), origin (3,), 3-component motion
tables).
"""

from __future__ import annotations

import numpy as np

import rockdem
from rockdem.core.codes import DRIVEN, FIXED, FREE
from rockdem.geometry.blocks3d import assemble_blocks3d
from rockdem.geometry.polyhedron import PolyhedronGeometry, box_polyhedron
from rockdem.model.model import ContactSettings, Model, MotionTables, _joint_tables


def rotation(axis, angle_deg):
    """Rotation matrix (3, 3) by ``angle_deg`` about ``axis``."""
    from scipy.spatial.transform import Rotation

    axis = np.asarray(axis, float)
    return Rotation.from_rotvec(np.radians(angle_deg) * axis / np.linalg.norm(axis)).as_matrix()


def box(name, lo, hi, *, material="rock", fixed=False, rot=None, about=(0, 0, 0), **kw):
    """A block dict: the box lo..hi, optionally turned by ``rot`` (3, 3) about ``about``."""
    v, faces = box_polyhedron(lo, hi)
    if rot is not None:
        v = (v - about) @ np.asarray(rot).T + about
    return dict(name=name, vertices=v, faces=faces, material=material, fixed=fixed, **kw)


def coulomb(name="j", kn=1e9, ks=1e9, friction=30.0, **kw):
    return rockdem.Joint(
        name=name, law="coulomb", params=dict(kn=kn, ks=ks, friction=friction, **kw)
    )


def model3d(
    blocks, *, joints=None, gravity=(0.0, 0.0, -9.81), duration=0.1, damping="none",
    density=2500.0, contact=None, **solver,
):  # fmt: skip
    """Model with Blocks3D from block dicts (:func:`box`; keys name, vertices, faces, material,
    fixed, velocity (3,), omega (3,), motion = (kind 0|1, table (n, 4)))."""
    contact = contact or rockdem.Contact()
    scene = rockdem.Scene(
        scene=rockdem.SceneInfo(name="test3d"),
        materials=[rockdem.Material(name="rock", density=density)],
        joints=joints or [coulomb()],
        solver=rockdem.Solver(method="dem", duration=duration, damping=damping, **solver),
        output=rockdem.Output(interval=duration / 10, figure=False, contacts=False),
        contact=contact,
    )
    material_names = [m.name for m in scene.materials]
    mat_index = {m: k for k, m in enumerate(material_names)}
    geoms, kinds = [], []
    for b in blocks:
        tags = np.full(len(b["faces"]), -1, np.int64)
        geoms.append(PolyhedronGeometry(b["name"], [(np.asarray(b["vertices"]), b["faces"], tags)]))
        kinds.append(FIXED if b["fixed"] else (DRIVEN if "motion" in b else FREE))
    nb = len(blocks)
    b3 = assemble_blocks3d(
        geoms, np.full(nb, density), np.array([mat_index[b["material"]] for b in blocks]),
        np.array(kinds, np.int8), 0.0,
    )  # fmt: skip
    joint_names, law_ids, params, pair_joint = _joint_tables(scene, material_names)
    velocity0 = np.zeros((nb, 6))
    rows, offsets, idx, mkind, cum = [], [0], [], [], []
    for k, b in enumerate(blocks):
        velocity0[k, :3] = b.get("velocity", (0, 0, 0))
        velocity0[k, 3:] = b.get("omega", (0, 0, 0))
        if "motion" in b:
            kind, tab = b["motion"]
            tab = np.asarray(tab, float)
            c = np.zeros((len(tab), 3))
            if kind == 0:
                c[0] = velocity0[k, :3] + tab[0, 1:] * tab[0, 0]
                for r in range(1, len(tab)):
                    c[r] = c[r - 1] + 0.5 * (tab[r, 1:] + tab[r - 1, 1:]) * (
                        tab[r, 0] - tab[r - 1, 0]
                    )
            rows.append(tab)
            cum.append(c)
            offsets.append(offsets[-1] + len(tab))
            idx.append(k)
            mkind.append(kind)
    motion = MotionTables(
        block=np.asarray(idx, np.int64), kind=np.asarray(mkind, np.int64),
        offsets=np.asarray(offsets, np.int64),
        table=np.concatenate(rows) if rows else np.zeros((1, 4)),
        cumulative=np.concatenate(cum) if cum else np.zeros((1, 3)),
    )  # fmt: skip
    g = None if gravity is None else np.asarray(gravity, float)
    median_radius = float(np.median(b3.radius))
    return Model(
        scene=scene, blocks=b3, joint_names=joint_names, joint_law=law_ids, params=params,
        pair_joint=pair_joint, material_names=material_names, velocity0=velocity0,
        motion=motion, gravity=g,
        contact=ContactSettings(
            0.0, contact.margin or 0.1 * median_radius, contact.tolerance or 0.0,
            contact.max_initial_overlap,
        ),
        origin=np.zeros(3),
    )  # fmt: skip
