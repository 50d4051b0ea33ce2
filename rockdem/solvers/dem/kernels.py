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
from rockdem.solvers.dem.state import (
    A_BOUNDARY,
    A_CLOSED0,
    A_DAMPING,
    A_ELASTIC,
    A_ELASTIC0,
    A_FRICTION,
    A_KINETIC,
    A_MAX_OVL_LEN,
    A_MAX_OVL_SIZE,
    A_MAX_RELEASED,
    A_MAX_UNBAL,
    A_MAX_WORK,
    A_MEAN_FORCE,
    A_NCLOSED,
    A_OPENINGS,
    A_OVL_SIZE_NOW,
    A_POTENTIAL,
    A_RATIO,
    A_SLIDE_CAPACITY,
    A_SLIDE_FRICTION,
    A_SLIDE_STEPS,
    A_VISCOUS,
    C_BORN_FAILED0,
    C_CELL,
    C_DAMPING,
    C_FACES,
    C_GX,
    C_GY,
    C_HAS_GRAVITY,
    C_KE_FACTOR,
    C_KE_FLOOR,
    C_KINETIC0,
    C_LOCK,
    C_MARGIN,
    C_NORMAL_DAMPING,
    C_OVL_LIMIT,
    C_QUASI_STATIC,
    C_RATIO,
    C_TOL,
    CH_FLIGHT_STEPS,
    CH_FLIGHTS,
    CH_PREV,
    CH_TOUCH,
    CH_TRACKED,
    D_LIMIT,
    D_VALUE,
    I_BAD,
    I_BAD2,
    I_MAXCONT,
    I_NCONT,
    I_NEEDED,
    I_NPAIRS,
    I_NREBUILDS,
    I_REBUILD,
    I_STEP,
    I_UPDATES,
    KE_FACTOR,
    KE_FLOOR_SPEED,
    N_ACC,
    N_CFG,
    N_CHAT,
    N_DIAG,
    N_ISIM,
    N_SIM,
    S_DT,
    S_DT_PREV,
    S_TIME,
    pack_blocks,
    pack_grid,
    pack_laws,
    pack_motion,
    pack_state,
    pack_undo,
)
from rockdem.solvers.dem.step import UNSTABLE, run_chunk
