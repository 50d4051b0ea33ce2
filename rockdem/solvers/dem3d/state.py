"""Layout of the 3D explicit DEM's compiled state: array columns and kernel argument tuples.

As :mod:`rockdem.solvers.dem.state`: the kernels take their arrays bundled into a few tuples
(numba passes a tuple of arrays by reference), built by the ``pack_*`` functions below. Tuples
of fixed-shape arrays are built once by the driver; those holding growable buffers are packed
at every chunk call.

Block state (n_blocks rows):

``pos`` (nb, 7)   x(t): centroid [x, y, z] (m), orientation q = [qw, qx, qy, qz] (principal
                  frame → world, unit)
``vel`` (nb, 6)   [v, ω] at t − Δt/2 (m/s, rad/s, ω in the WORLD frame; ω is the mean
                  angular velocity of the last rotation drift, :func:`.rigid.free_rotor_drift`).
                  Before the first step: the velocities at t = 0 (the first kick is a half kick,
                  ``sim[S_DT_PREV] = 0``: the velocity-Verlet start).
``mom`` (nb, 3)   world angular momentum L at t − Δt/2 (kg·m²/s), the rotation's state
``vmid`` (nb, 6)  [v, ω] at the step's time t (outputs): ½ (v(t−½) + v(t+½)), I_w(t)⁻¹ L̄
``frc`` (nb, 6)   [F (N), M (N·m)] of the step's contacts about the centroid, world frame
"""

from __future__ import annotations

#: Runaway kinetic energy factor and the velocity scale of its floor, as 2D.
KE_FACTOR = 10.0
KE_FLOOR_SPEED = 1e-9

#: Status of run_chunk3 (not a core code: never leaves the driver): the Verlet pair list must
#: be rebuilt before the next step (the driver rebuilds it and resumes the chunk).
REBUILD_PAIRS = 100

S_TIME, S_DT, S_DT_PREV = range(3)
N_SIM = 3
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
    I_BAD2,
) = range(10)
N_ISIM = 10
(
    A_FRICTION,
    A_DAMPING,
    A_BOUNDARY,
    A_ELASTIC,
    A_KINETIC,
    A_POTENTIAL,
    A_MAX_OVL_SIZE,
    A_RATIO,
    A_MEAN_FORCE,
    A_MAX_UNBAL,
    A_OVL_SIZE_NOW,
    A_ELASTIC0,
    A_VISCOUS,
    A_MAX_RELEASED,
    A_MAX_WORK,
    A_NCLOSED,
) = range(16)
N_ACC = 16
D_VALUE, D_LIMIT = range(2)
N_DIAG = 2
(
    C_GX,
    C_GY,
    C_GZ,
    C_HAS_GRAVITY,
    C_DAMPING,
    C_MARGIN,
    C_TOL,
    C_RATIO,
    C_QUASI_STATIC,
    C_OVL_LIMIT,
    C_CELL,
    C_NORMAL_DAMPING,
    C_KINETIC0,
    C_KE_FACTOR,
    C_KE_FLOOR,
    C_BORN_FAILED0,
    C_LOCK,
) = range(17)
N_CFG = 17


def pack_state(sim, isim, acc, pos, vel, mom, vmid, frc, ref_pos, pos0) -> tuple:
    """The state the steps advance (every member written by the kernels).

    sim (N_SIM,), isim (N_ISIM,) int64, acc (N_ACC,); pos (nb, 7), vel (nb, 6), mom (nb, 3),
    vmid (nb, 6), frc (nb, 6) as the module docstring; ref_pos (nb, 7) positions at the last
    pair rebuild (Verlet reference); pos0 (nb, 3) reference centroids (m) of the potential
    energy.
    """
    return (sim, isim, acc, pos, vel, mom, vmid, frc, ref_pos, pos0)


def pack_blocks(mass, inertia, inv_m, kind, radius, size, material) -> tuple:
    """Per-block constants (never written by the kernels).

    mass (nb,) kg; inertia (nb, 3) principal moments kg·m²; inv_m (nb,) 1/m, 0 for a block that
    is not free; kind (nb,) int64 (FREE / FIXED / DRIVEN); radius (nb,) m, largest vertex
    distance from the centroid (rebuild test); size (nb,) m = volume^(1/3), the scale of the
    overlap ratio; material (nb,) int64.
    """
    return (mass, inertia, inv_m, kind, radius, size, material)


def pack_laws(pair_joint, joint_law, params) -> tuple:
    """The joints, as 2D (:func:`rockdem.solvers.dem.state.pack_laws`); kn, ks in Pa/m."""
    return (pair_joint, joint_law, params)


def pack_motion(block, kind, offsets, table, cumulative) -> tuple:
    """Motion tables of the driven blocks: ``block`` (n_driven,) int64, ``kind`` (n_driven,)
    int64 (0 acceleration, 1 velocity table), ``offsets`` (n_driven + 1,), ``table`` (n_rows, 4)
    [t (s), ax|vx, ay|vy, az|vz], ``cumulative`` (n_rows, 3) velocity (m/s) at each row's time
    (acceleration tables). Driven blocks translate; they do not rotate."""
    return (block, kind, offsets, table, cumulative)


def pack_undo(bak, mom_bak, acc_bak, diag) -> tuple:
    """Scratch of a step's checks: ``bak`` (3, nb, 7) (pos, vel, vmid at the start of the step;
    vel and vmid in the first 6 columns), ``mom_bak`` (nb, 3), ``acc_bak`` (N_ACC,), ``diag``
    (N_DIAG,) offending value and limit of a failed check."""
    return (bak, mom_bak, acc_bak, diag)
