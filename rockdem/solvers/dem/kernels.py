"""The compiled kernels of the explicit DEM, as one namespace (the driver, the settle, the
runner, the benchmarks and the tests read K.OK, K.A_RATIO, K.run_chunk, ...).

Nothing is defined here; each name has one definition:

- :mod:`.step`: :func:`run_chunk` (a chunk of steps with its checks and undo) — the physics of
  one step is described there;
- :mod:`.forces`: :func:`contact_forces`, :func:`contact_elastic_energy`, :func:`face_ends`;
- :mod:`.integrate`: :func:`integrate`, :func:`world_vertices`, :func:`motion_velocity`,
  :func:`needs_rebuild`;
- :mod:`.state`: the columns of ``sim``, ``isim``, ``acc``, ``diag``, ``cfg``,
  ``chat`` and the ``pack_*`` functions of the kernels' argument tuples;
- :mod:`rockdem.core.codes`: status codes and block kinds.
"""

from __future__ import annotations

# ruff: noqa: F401  (re-exports)
from rockdem.core.codes import (
    CONTACT_OVERFLOW,
    DRIVEN,
    EQUILIBRIUM,
    FIXED,
    FREE,
    NO_LAW,
    OK,
    PAIR_OVERFLOW,
    PAUSED,
    SCRATCH_OVERFLOW,
    UNSTABLE_ENERGY,
    UNSTABLE_NAN,
    UNSTABLE_OVERLAP,
)
from rockdem.solvers.dem.forces import (
    FACE_ANGLE,
    FACE_COS,
    contact_elastic_energy,
    contact_forces,
    face_ends,
    update_traction,
)
from rockdem.solvers.dem.integrate import (
    integrate,
    motion_velocity,
    needs_rebuild,
    world_vertices,
)
from rockdem.solvers.dem.state import *  # noqa: F403  (every column name and pack_*)
from rockdem.solvers.dem.step import UNSTABLE, run_chunk
