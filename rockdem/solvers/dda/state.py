"""Layout of the DDA time loop's scalar state: statuses, phases and the four scalar arrays.

The compiled loop (:mod:`rockdem.solvers.dda.step`, :mod:`rockdem.solvers.dda.phases`) keeps
everything that survives a chunk in four small arrays owned by the driver and saved in the
checkpoint: ``sim`` (N_SIM,) float64 scalars, ``isim`` (N_ISIM,) int64 counters, ``acc``
(N_ACC,) float64 energy accumulators (J per m unless noted) and ``cfg`` (N_CFG,) float64
settings. Their column names are defined here, once; the driver and the set-up read them as
``S.<NAME>``.
"""

from __future__ import annotations

# Status codes: one definition for every solver (rockdem.core.codes). DDA's meanings:
# UNSTABLE_OVERLAP is a penetration beyond ``cfg[C_OVL_LIMIT]`` x the smaller block size that the
# penalty raise cannot cure (penalty at its cap), or blocks placed inside one another at the
# start; UNSTABLE_ENERGY is the kinetic energy of an accepted step above ``cfg[C_KE_FACTOR]`` x
# the energy available (initial kinetic + the most potential energy released + the most boundary
# and penalty-raise work so far) + a floor: a numerical blow-up (the implicit scheme itself only
# dissipates), the state kept being that step's, the first past the limit; UNSTABLE_OCI is the
# open-close iteration still changing contacts between open and closed after the last dt cut.
from rockdem.core.codes import (  # noqa: F401  (re-exported: S.OK, S.PAUSED, ...)
    CONTACT_OVERFLOW,
    EQUILIBRIUM,
    NO_LAW,
    OK,
    PAIR_OVERFLOW,
    PAUSED,
    SCRATCH_OVERFLOW,
    UNSTABLE_ENERGY,
    UNSTABLE_NAN,
    UNSTABLE_OCI,
    UNSTABLE_OVERLAP,
)

#: Statuses that end a run as "unstable" (the solver holds the state at the failing step's start).
UNSTABLE = (UNSTABLE_NAN, UNSTABLE_OVERLAP, UNSTABLE_ENERGY, NO_LAW, UNSTABLE_OCI)
PROFILE_OVERFLOW = 20
COO_OVERFLOW = 21
NEED_SOLVE = 22
BCSR_OVERFLOW = 23

# Phases of the state machine.
PH_STEP, PH_SETUP, PH_ASSEMBLE, PH_EVAL = range(4)

# Linear solvers.
SOLVER_DIRECT, SOLVER_CG, SOLVER_SPLU = range(3)

# float64 scalars `sim`.
(
    S_TIME,
    S_DT,
    S_DT_TRY,
    S_DT_MAX,
    S_PENALTY,
    S_DT_MIN_USED,
    S_DT_MAX_USED,
    S_DT_SUM,
    S_RAISE_T,
    S_RAISE_RATIO,
    S_WORST_RATIO,
    S_DT_PREV,
    S_BAD_VALUE,
    S_BAD_LIMIT,
) = range(14)
N_SIM = 14
# int64 counters `isim`.
(
    I_STEP,
    I_NCONT,
    I_NPAIRS,
    I_REBUILD,
    I_NREBUILDS,
    I_MAXCONT,
    I_BAD,
    I_NEEDED,
    I_UPDATES,
    I_PHASE,
    I_ITER,
    I_CUTS_STEP,
    I_DT_CUTS,
    I_OCI_TOTAL,
    I_OCI_MAX,
    I_SOLVES,
    I_2CYCLES,
    I_UNCONVERGED,
    I_PEN_RAISES,
    I_CG_ITERS,
    I_CG_MAX,
    I_G2_CUTS,
    I_OCI_CUTS,
    I_FINAL,
    I_NCOO,
    I_SOLVE_FAIL,
    I_SLIP_CAPPED,
    I_CAPPED,
    I_BAD_BLOCK,
    I_REVERSED,
) = range(30)
N_ISIM = 30
# float64 accumulators `acc` (J per m unless noted).
(
    A_KINETIC,
    A_POTENTIAL,
    A_STRAIN,
    A_SPRING,
    A_FRICTION,
    A_DAMPING,
    A_ALGO,
    A_BOUNDARY,
    A_PENALTY_WORK,
    A_MAX_OVL_SIZE,
    A_MAX_OVL_LEN,
    A_RATIO,
    A_MEAN_FORCE,
    A_FIXED,
    A_MAX_RELEASED,
    A_MAX_WORK,
    A_WATER_WORK,
    A_BOLT_ELASTIC,
    A_BOLT_PLASTIC,
    A_BOLT_ALGO,
    A_BOND_ELASTIC,
    A_BOND_FRACTURE,
    A_BOND_ALGO,
    A_BOND_BROKEN,
    A_ELASTIC0,
) = range(25)
N_ACC = 25
# float64 settings `cfg`.
(
    C_GX,
    C_GY,
    C_K01,
    C_MAX_OCI,
    C_EXACT,
    C_TOL_SCALE,
    C_PEN_RATIO,
    C_PEN_MAX,
    C_SHEAR_RATIO,
    C_CG_TOL,
    C_CG_MAXIT,
    C_FP_FACTOR,
    C_MARGIN,
    C_CELL,
    C_QUASI,
    C_UNBAL_RATIO,
    C_SOLVER,
    C_DET_TOL,
    C_CUT,
    C_MAX_CUTS,
    C_FN_TOL,
    C_CG_SGS,
    C_OVL_LIMIT,
    C_KINETIC0,
    C_KE_FACTOR,
    C_KE_FLOOR,
    C_WATER,
    C_GAMMA_W,
    C_REV_TOL,
    C_REV_FRAC,
) = range(30)
N_CFG = 30

# What a phase kernel tells the loop (never returned by run_chunk; statuses are ≥ 0): LOOP —
# the phase is set, go round the loop again; PROCEED — go on to the next phase of this one.
LOOP = -1
PROCEED = -2
