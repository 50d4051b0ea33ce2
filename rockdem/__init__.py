"""rockdem — block-based rock mechanics: explicit DEM (UDEC lineage), RBSM and DDA on one
geometry core.

Quick use::

    import rockdem
    scene = rockdem.load_scene("cases/sliding_block.toml")
    result = rockdem.run(scene, out="out/sliding_block")
    result.summary["status"], result.history["block"]["x"]
    fos = rockdem.factor_of_safety("cases/v2_planar_slide.toml", joints=["plane"])
    fos.factor, fos.bracket

Units are SI throughout: m, kg, s, Pa; joint stiffness in Pa/m; 2D quantities per metre of
thickness; angles in degrees in scene files.
"""

from __future__ import annotations

from rockdem._jit_cache import configure_jit_cache  # noqa: E402
from rockdem.core.version import __version__  # noqa: E402, F401

configure_jit_cache()

from rockdem.core.errors import RockdemError, SceneError, SolverError, UnstableRunError  # noqa: E402
from rockdem.scene import (  # noqa: E402
    Block,
    Block3D,
    Bolt,
    Contact,
    Damping,
    Domain,
    Domain3D,
    Joint,
    JointSet,
    JointSet3D,
    Material,
    Motion,
    Motion3D,
    Output,
    Scene,
    SceneInfo,
    Seismic,
    Solver,
    Stage,
    Water,
    load_scene,
    scene_from_dict,
)


def run(scene, out=None, progress=None, resume=False, allow_large=False, overwrite=False):
    """Run ``scene`` (a Scene or a path to a scene file); see :func:`rockdem.runner.runner.run`.

    ``resume=True`` continues from the checkpoint in ``out`` (as ``rockdem run --resume``);
    ``allow_large=True`` runs a scene above the step or block limits of :mod:`rockdem.model.limits`
    (as ``rockdem run --allow-large``); ``overwrite=True`` accepts an output folder rockdem did
    not write (``--overwrite``). A scene with ``[[stage]]`` tables runs stage by stage
    (:func:`rockdem.runner.stages.run_stages`) and returns a
    :class:`rockdem.runner.stages.StagedResult`.
    """
    import os

    from rockdem.runner.runner import run as _run

    if out is not None and not isinstance(out, str | os.PathLike):
        raise RockdemError(f"out must be a folder path (str or os.PathLike) or None, got {out!r}")
    if not isinstance(scene, Scene):
        scene = load_scene(scene)
    return _run(
        scene,
        out=out,
        progress=progress,
        resume=resume,
        allow_large=allow_large,
        overwrite=overwrite,
    )


def factor_of_safety(scene, joints=None, solver=None, tolerance=None, out=None, **kw):
    """Factor of safety of ``scene`` by strength reduction; see
    :func:`rockdem.fos.factor_of_safety` (returns a :class:`rockdem.fos.FosResult`)."""
    from rockdem.fos import factor_of_safety as _fos

    return _fos(scene, joints=joints, solver=solver, tolerance=tolerance, out=out, **kw)


def ensemble(scene, samples=None, *, out, **kw):
    """Ensemble of realisations of ``scene`` on Dask (probability of failure); see
    :func:`rockdem.ensembles.driver.ensemble` (returns a
    :class:`rockdem.ensembles.driver.EnsembleResult`)."""
    from rockdem.ensembles.driver import ensemble as _ensemble

    return _ensemble(scene, samples, out=out, **kw)


__all__ = [
    "Block",
    "Block3D",
    "Bolt",
    "Contact",
    "Damping",
    "Domain",
    "Domain3D",
    "Joint",
    "JointSet",
    "JointSet3D",
    "Material",
    "Motion",
    "Motion3D",
    "Output",
    "RockdemError",
    "Scene",
    "SceneError",
    "SceneInfo",
    "Seismic",
    "Solver",
    "SolverError",
    "Stage",
    "UnstableRunError",
    "Water",
    "ensemble",
    "factor_of_safety",
    "load_scene",
    "run",
    "scene_from_dict",
]
