"""From a validated 3D Scene (``[scene] dim = 3``) to the arrays of a 3D solver: the
:class:`~rockdem.model.model.Model` with a :class:`~rockdem.geometry.blocks3d.Blocks3D` inside.

The same model as in 2D where the quantities mean the same (joint parameter table, material
pair → joint table, block kinds, contact settings, the local origin rule), with the 3D shapes:

* ``velocity0 (n_blocks, 6)`` — [vx, vy, vz, ωx, ωy, ωz] (m/s, rad/s; ω in the world frame);
* ``gravity (3,)`` or None (m/s²);
* ``origin (3,)`` (m) — the local origin, by the 2D rule (:func:`local_origin3d`);
* ``motion`` — :class:`~rockdem.model.model.MotionTables` with rows [t, ax, ay, az] or
  [t, vx, vy, vz] and ``cumulative (n_rows, 3)`` the velocity at each row time.

Blocks: each ``[[block]]`` (:class:`~rockdem.scene.scene3d.Block3D`) is its convex pieces
(``vertices`` + ``faces``, or the convex hull of ``vertices``), validated as closed, outward
oriented, convex polyhedra (:func:`rockdem.geometry.polyhedron.block_from_pieces`); the
``[domain]`` (convex hull of its vertices) is cut by the ``[[jointset]]`` planes
(:mod:`rockdem.geometry.cutting3d`). Contact defaults in 3D: rounding 0 (sharp polyhedra) unless
``[contact] rounding``; tolerance = the rounding, or 1 % of the median block radius when there is
none; margin 10 % of the median block radius (as 2D).
"""

from __future__ import annotations

import copy
import math

import numpy as np

from rockdem.core.codes import DRIVEN, FIXED, FREE
from rockdem.core.errors import SceneError
from rockdem.core.methods import METHODS
from rockdem.geometry.blocks3d import assemble_blocks3d
from rockdem.geometry.cutting3d import BONDED_BASE
from rockdem.geometry.polyhedron import (
    PolyhedronGeometry,
    block_from_pieces,
    polyhedron_from_points,
)
from rockdem.model.model import (
    LOCAL_ORIGIN_BEYOND,
    ContactSettings,
    Model,
    _joint_tables,
    _motion_tables,
)
from rockdem.scene import Scene, with_source

#: Default detection tolerance without rounding, as a fraction of the median block radius.
TOLERANCE_OF_RADIUS = 0.01


def _pieces(polyhedra, where: str) -> list:
    """``(vertices, faces)`` of every convex part, faces from the hull where not given."""
    out = []
    for k, (vertices, faces) in enumerate(polyhedra):
        v = np.asarray(vertices, np.float64)
        if faces is None:
            try:
                v, faces = polyhedron_from_points(v)
            except SceneError as err:
                part = f" piece {k}" if len(polyhedra) > 1 else ""
                raise SceneError(f"{where}{part}: {err.detail}") from None
        out.append((v, [list(f) for f in faces]))
    return out


def _block_geometry(b) -> PolyhedronGeometry:
    where = f"[[block]] '{b.name}'"
    try:
        return block_from_pieces(b.name, _pieces(b.polyhedra, "vertices"))
    except SceneError as err:
        raise SceneError(err.detail, where) from None


def _domain_geometries(scene: Scene) -> tuple[list, list]:
    """The blocks of the ``[domain]``: its hull, cut by the joint sets; (geometries, names)."""
    d = scene.domain
    vertices, faces = _pieces([(d.vertices, None)], "[domain] vertices")[0]
    if not scene.jointsets:
        pieces = [(vertices, faces, np.full(len(faces), -1, np.int64))]
    else:
        from rockdem.geometry.cutting3d import cut_domain3d

        joint_index = {j.name: k for k, j in enumerate(scene.joints)}
        cut = cut_domain3d((vertices, faces), _plane_sets(scene, joint_index))
        pieces = [g.pieces[0] for g in cut]  # one convex piece each, sorted by position
    existing = {b.name for b in scene.blocks}
    geoms, names = [], []
    for k, (v, f, tags) in enumerate(pieces, start=1):
        name = f"{d.name}{k}"
        if name in existing:
            raise SceneError(
                f"generated block name {name!r} clashes with a [[block]]; change [domain] name",
                "[domain]",
            )
        names.append(name)
        geoms.append(PolyhedronGeometry(name, [(np.asarray(v), f, np.asarray(tags, np.int64))]))
    for f in d.fixed_blocks:
        if f not in names:
            raise SceneError(
                f"fixed_blocks names {f!r}, which the cut did not produce "
                f"(generated: {names[0]} … {names[-1]})",
                "[domain]",
            )
    return geoms, names


def _plane_sets(scene: Scene, joint_index: dict) -> list:
    """The joint sets as :func:`rockdem.geometry.cutting3d.cut_domain3d` takes them: a set with
    a spacing is a ``JointSet3D`` (its scatter as a coefficient of variation of the spacing), one
    without is a single ``JointPlane3D`` through the origin; ``extent`` is the disc radius."""
    from rockdem.geometry.cutting3d import JointPlane3D, JointSet3D

    out = []
    for s in scene.jointsets:
        joint = joint_index[s.joint]
        if s.spacing is None:
            out.append(JointPlane3D(s.origin, s.dip, s.dip_direction, joint, radius=s.extent))
        else:
            out.append(
                JointSet3D(
                    s.dip,
                    s.dip_direction,
                    s.spacing,
                    s.origin,
                    joint,
                    spacing_scatter=s.spacing_scatter / s.spacing,
                    seed=s.seed,
                    radius=s.extent,
                )
            )
    return out


def _geometries(scene: Scene):
    """Geometries, material names and kinds: explicit blocks first, then the domain's."""
    geoms = [_block_geometry(b) for b in scene.blocks]
    mats = [b.material for b in scene.blocks]
    kinds = [FIXED if b.fixed else (DRIVEN if b.motion is not None else FREE) for b in scene.blocks]
    if scene.domain is not None:
        d_geoms, names = _domain_geometries(scene)
        geoms += d_geoms
        mats += [scene.domain.material] * len(d_geoms)
        kinds += [FIXED if n in scene.domain.fixed_blocks else FREE for n in names]
    return geoms, mats, kinds


def local_origin3d(scene: Scene) -> np.ndarray:
    """The 3D model's local origin (m), by the rule of
    :func:`rockdem.model.model.local_origin`: when a coordinate of the blocks or the domain
    exceeds :data:`~rockdem.model.model.LOCAL_ORIGIN_BEYOND`, the centre of their bounding box
    floored to a multiple of it, else (0, 0, 0)."""
    pts = [np.asarray(v, np.float64) for b in scene.blocks for v, _ in b.polyhedra]
    if scene.domain is not None:
        pts.append(np.asarray(scene.domain.vertices, np.float64))
    p = np.concatenate(pts) if pts else None
    if p is None or float(np.max(np.abs(p))) <= LOCAL_ORIGIN_BEYOND:
        return np.zeros(3)
    centre = 0.5 * (p.min(axis=0) + p.max(axis=0))
    return np.floor(centre / LOCAL_ORIGIN_BEYOND) * LOCAL_ORIGIN_BEYOND


def translated3d(scene: Scene, offset) -> Scene:
    """A copy of ``scene`` with every coordinate (block and domain vertices, joint-set
    origins) minus ``offset`` (3,) m; the tables are copied, not re-validated."""
    o = tuple(float(c) for c in offset)

    def pts(vertices):
        return tuple(tuple(p[i] - o[i] for i in range(3)) for p in vertices)

    def moved(table, **changes):
        t = copy.copy(table)
        for key, value in changes.items():
            setattr(t, key, value)
        return t

    out = copy.copy(scene)
    out.blocks = [
        moved(b, pieces=tuple((pts(v), f) for v, f in b.pieces))
        if b.pieces is not None
        else moved(b, vertices=pts(b.vertices))
        for b in scene.blocks
    ]
    if scene.domain is not None:
        out.domain = moved(scene.domain, vertices=pts(scene.domain.vertices))
    out.jointsets = [moved(s, origin=pts([s.origin])[0]) for s in scene.jointsets]
    return out


def build_model3d(scene: Scene) -> Model:
    """Validate the 3D ``scene`` and build its :class:`~rockdem.model.model.Model`.

    Raises
    ------
    SceneError
        For any geometric or cross-reference problem (an invalid polyhedron names the block,
        the piece and the fault), with the file name.
    """
    try:
        scene.validate()
        origin = local_origin3d(scene)
        if np.any(origin):
            model = _build_local_model3d(translated3d(scene, origin))
            model.scene = scene
            model.origin = origin
            return model
        return _build_local_model3d(scene)
    except SceneError as err:
        raise with_source(err, scene.source) from None


def _build_local_model3d(scene: Scene) -> Model:
    material_names = [m.name for m in scene.materials]
    density = {m.name: m.density for m in scene.materials}
    mat_index = {m: k for k, m in enumerate(material_names)}
    geoms, mats, kinds = _geometries(scene)
    rounding = scene.contact.rounding or 0.0
    blocks = assemble_blocks3d(
        geoms,
        np.array([density[m] for m in mats]),
        np.array([mat_index[m] for m in mats], np.int64),
        np.array(kinds, np.int8),
        rounding,
    )
    joint_names, law_ids, params, pair_joint = _joint_tables(scene, material_names)
    method = METHODS.get(scene.solver.method)
    if not len(scene.joints) and (method is None or method.needs_joints):
        raise SceneError(
            "the scene defines no [[joint]]: contacts between blocks need a joint "
            'law (e.g. law = "coulomb")'
        )
    velocity0 = np.zeros((blocks.n_blocks, 6))
    for k, b in enumerate(scene.blocks):  # explicit blocks come first, in scene order
        if b.velocity is not None:
            velocity0[k, :3] = b.velocity
        if b.omega is not None:
            velocity0[k, 3:] = b.omega
    median_radius = float(np.median(blocks.radius))
    margin = scene.contact.margin or 0.1 * median_radius
    tolerance = scene.contact.tolerance or (rounding or TOLERANCE_OF_RADIUS * median_radius)
    gravity = None if scene.scene.gravity is None else np.asarray(scene.scene.gravity, float)
    if gravity is not None and not np.any(gravity):
        gravity = None
    warnings = []
    n_bonded = int(np.sum(blocks.face_joint <= BONDED_BASE))
    if n_bonded:
        # Said once per run (the CLI prints model warnings): the cut is through, the rock
        # bridge is not modelled yet.
        warnings.append(
            f"{n_bonded} block faces lie outside the discs of finite joints ('extent'): intact "
            "rock that the 3D DEM does not bond yet; they act as contacts with the joint of "
            "the two materials (or the default joint)"
        )
    return Model(
        scene=scene,
        blocks=blocks,
        joint_names=joint_names,
        joint_law=law_ids,
        params=params,
        pair_joint=pair_joint,
        material_names=material_names,
        velocity0=velocity0,
        motion=_motion_tables(scene, blocks, velocity0),
        gravity=gravity,
        contact=ContactSettings(rounding, margin, tolerance, scene.contact.max_initial_overlap),
        warnings=warnings,
        sites=blocks.centroid.copy(),
        origin=np.zeros(3),
    )


def predicted_blocks3d(scene: Scene) -> float:
    """Blocks the ``[[jointset]]`` planes would cut the 3D ``[domain]`` into, an upper estimate
    before cutting: each set has (range of n·x over the domain) / spacing planes (one without a
    spacing), and the count of cells of the arrangement is bounded by
    :func:`rockdem.geometry.cutting3d.estimate_block_count` (Π (n_s + 1) for three families
    cutting a box). 0 without a domain."""
    from rockdem.geometry.cutting3d import estimate_block_count

    if scene.domain is None or not scene.jointsets:
        return 0.0
    p = np.asarray(scene.domain.vertices, np.float64)
    counts = []
    for s in scene.jointsets:
        reach = p @ np.asarray(s.normal)
        counts.append(1.0 if s.spacing is None else float(np.ptp(reach)) / s.spacing)
    n = estimate_block_count(counts)
    return n if math.isfinite(n) else math.inf


__all__ = ["build_model3d", "local_origin3d", "predicted_blocks3d", "translated3d"]
