"""The scene: what a user declares, as validated dataclasses, one module per section.

* :mod:`~rockdem.scene.scene` — :class:`Scene` (the whole model), ``[scene]`` and the
  cross-checks between tables;
* :mod:`~rockdem.scene.materials`, :mod:`~rockdem.scene.joints`, :mod:`~rockdem.scene.blocks`,
  :mod:`~rockdem.scene.mesh`, :mod:`~rockdem.scene.loads`, :mod:`~rockdem.scene.solver`,
  :mod:`~rockdem.scene.output` — one module per section of the file;
* :mod:`~rockdem.scene.scene3d` — the tables of a 3D scene (``[scene] dim = 3``): blocks,
  domain and joint sets as polyhedra and planes (:mod:`~rockdem.scene.checks3d` their value
  checks), :mod:`~rockdem.scene.dims` — keys and tables kept to their dimension;
* :mod:`~rockdem.scene.stages` — the ``[[stage]]`` tables of a staged analysis;
* :mod:`~rockdem.scene.schema` — the field tables and the one checker the sections share,
  :mod:`~rockdem.scene.checks` — the value checks behind them;
* :mod:`~rockdem.scene.toml` — the strict TOML reader.
"""

from rockdem.scene.blocks import Block, Domain, Motion
from rockdem.scene.checks import with_source
from rockdem.scene.joints import Joint, JointSet
from rockdem.scene.loads import Bolt, Load, Seismic, Water
from rockdem.scene.materials import DENSITY_RANGE, YOUNG_RANGE, Material
from rockdem.scene.mesh import BOND_LAWS, BOND_PLANES, MESH_CELLS, Bond, Mesh
from rockdem.scene.output import (
    DEFAULT_CHECKPOINT_SECONDS,
    MAX_FRAMES,
    MAX_HISTORY_RECORDS,
    Checkpoints,
    Output,
)
from rockdem.scene.scene import MAX_GRAVITY, MAX_JOINTSET_LINES, Scene, SceneInfo
from rockdem.scene.scene3d import Block3D, Domain3D, JointSet3D, Motion3D
from rockdem.scene.solver import (
    DDA_CG_PRECONDITIONERS,
    DDA_FIXED_BLOCKS,
    DDA_LINEAR_SOLVERS,
    DDA_MAX_PENALTY,
    DDA_PLANES,
    DURATION_RANGE,
    MAX_DT_STEPS,
    SOLVER_METHODS,
    SOLVER_MODES,
    START_CHOICES,
    Contact,
    Damping,
    Solver,
)
from rockdem.scene.stages import EQUILIBRIUM_DAMPING, STAGE_SOLVES, Stage, folder_name
from rockdem.scene.toml import load_scene, scene_from_dict

__all__ = [
    "BOND_LAWS",
    "BOND_PLANES",
    "DDA_CG_PRECONDITIONERS",
    "DDA_FIXED_BLOCKS",
    "DDA_LINEAR_SOLVERS",
    "DDA_MAX_PENALTY",
    "DDA_PLANES",
    "DEFAULT_CHECKPOINT_SECONDS",
    "DENSITY_RANGE",
    "DURATION_RANGE",
    "EQUILIBRIUM_DAMPING",
    "MAX_DT_STEPS",
    "MAX_FRAMES",
    "MAX_GRAVITY",
    "MAX_HISTORY_RECORDS",
    "MAX_JOINTSET_LINES",
    "MESH_CELLS",
    "SOLVER_METHODS",
    "SOLVER_MODES",
    "STAGE_SOLVES",
    "START_CHOICES",
    "YOUNG_RANGE",
    "Block",
    "Block3D",
    "Bolt",
    "Bond",
    "Checkpoints",
    "Contact",
    "Damping",
    "Domain",
    "Domain3D",
    "Joint",
    "JointSet",
    "JointSet3D",
    "Load",
    "Material",
    "Mesh",
    "Motion",
    "Motion3D",
    "Output",
    "Scene",
    "SceneInfo",
    "Seismic",
    "Solver",
    "Stage",
    "Water",
    "folder_name",
    "load_scene",
    "scene_from_dict",
    "with_source",
]
