"""Compiled kernels of the explicit distinct-element solver (2D, rigid blocks).

One step, for positions x(t) and velocities v(t − Δt/2) (central differences, Cundall 1971):

    detect contacts at x(t) → carry history → tractions from Δus = (v_rel · t) Δt
    F = Σ contact forces (+ m g if declared) ;  F_d = −α |F| sign(v) (if declared, per DOF)
    v(t + Δt/2) = v(t − Δt/2) + (F + F_d) / m · Δt̄ ,  x(t + Δt) = x(t) + v(t + Δt/2) Δt

with Δt̄ = (Δt_prev + Δt)/2 (equal to Δt except at the one shortened final step). Driven blocks
take v(t + Δt/2) from their motion table; fixed blocks never move.

Energy ledger (J per m thickness), all evaluated at time t: kinetic ½ m v(t−½)·v(t+½) (the
leapfrog's second-order kinetic energy), gravitational potential −m g·(x − x0), elastic energy in
the contact springs, and cumulative friction dissipation, damping dissipation and work done on
the blocks by driven boundaries.

Kernels return a status code; they never raise (a numba traceback is never shown to a user).
A step that fails a check (non-finite force or velocity, runaway overlap, runaway kinetic
energy, a contact without a law) is undone before :func:`run_chunk` returns: positions,
velocities and accumulators are restored from a per-step copy and the contact arrays of the
step's start are kept, so the solver holds the last good state — the state at the start of the
failing step — which the runner writes as a checkpoint and a frame.

Runaway kinetic energy: no source can give the blocks more kinetic energy than the energy made
available to them, E_src(t) = KE(0) + elastic(0) + max over [0, t] of the potential energy
released + max over [0, t] of the boundary work. The leapfrog's kinetic energy
½ m v(t−½)·v(t+½) stays below its conserved shadow energy for linear springs, and contact
onset, damping and friction only change it by O(Δt²) of the energy exchanged or remove energy,
so ``KE(t) > KE_FACTOR × E_src(t) + KE_floor`` (checked every step, a handful of flops) is a
numerical blow-up. KE_floor = ½ Σ m (1e-9 size/Δt)² only matters when nothing can move
(E_src = 0).
Physics the scene does not declare is switched off by flags checked once per step, not per
contact: no gravity → no body force loop term, no damping → no damping term, no driven blocks →
no motion-table lookups.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from rockdem.contact.broadphase import find_pairs, piece_boxes
from rockdem.contact.face import face_forces
from rockdem.contact.history import carry_history
from rockdem.contact.narrowphase2d import detect_contacts_2d_kept

# Status codes and block kinds (defined once in rockdem.core.codes; re-exported here as part of
# the kernel module's interface: the driver and the runner read K.OK, K.PAUSED, ...).
from rockdem.core.codes import (  # noqa: F401  (re-exported: K.OK, K.PAUSED, ...)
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
from rockdem.core.layout import (
    CF_FAILED,
    CF_STATE,
    CG_FX,
    CG_FY,
    CG_GAP,
    CG_LEN,
    CG_NX,
    CG_NY,
    CG_PX,
    CG_PY,
    CH_LAW,
    CH_SN,
    CH_SV,
    CH_TS,
    CI_BLOCK_A,
    CI_BLOCK_B,
    CI_JOINT,
    CI_KIND,
    CI_PAIR,
    KIND_EDGE,
)
from rockdem.interactions.loads import P_SOURCE, apply_loads
from rockdem.laws.coulomb import LAW_ID as COULOMB_ID
from rockdem.laws.coulomb import STATE_SLIP, STATE_STICK, strength
from rockdem.laws.dispatch import (
    dilation_opening,
    elastic_energy_density,
    face_mode,
    update_traction,
)
from rockdem.solvers.rbsm import kernels as RK

#: Statuses that end a run as "unstable" (the solver holds the last good state).
UNSTABLE = (UNSTABLE_NAN, UNSTABLE_OVERLAP, UNSTABLE_ENERGY, NO_LAW)

#: Runaway kinetic energy: KE above this multiple of the energy available (module docstring).
KE_FACTOR = 10.0
#: Velocity scale of the kinetic-energy floor, in block sizes per step.
KE_FLOOR_SPEED = 1e-9


# Scalars of the simulation (float64 array `sim`).
S_TIME, S_DT, S_DT_PREV = range(3)
N_SIM = 3
# Integer counters (int64 array `isim`).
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
# Energy and accuracy accumulators (float64 array `acc`).
(
    A_FRICTION,
    A_DAMPING,
    A_BOUNDARY,
    A_ELASTIC,
    A_KINETIC,
    A_POTENTIAL,
    A_MAX_OVL_SIZE,
    A_MAX_OVL_LEN,
    A_RATIO,
    A_MEAN_FORCE,
    A_MAX_UNBAL,
    A_OVL_SIZE_NOW,
    A_ELASTIC0,
    A_VISCOUS,
    A_MAX_RELEASED,
    A_MAX_WORK,
    A_OPENINGS,
    A_NCLOSED,
    A_CLOSED0,
    A_SLIDE_FRICTION,
    A_SLIDE_CAPACITY,
    A_SLIDE_STEPS,
) = range(22)
N_ACC = 22
# Diagnostics of a failed step (float64 array `diag`, not state): offending value and limit.
D_VALUE, D_LIMIT = range(2)
N_DIAG = 2
# Settings (float64 array `cfg`).
(
    C_GX,
    C_GY,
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
    C_LOCK,
    C_FACES,
    C_BORN_FAILED0,
) = range(17)
N_CFG = 17
# C_BORN_FAILED0: failed flag of contacts new at step 0 — 0 at the start of a run (contacts
# present at the start are intact), 1 at the start of a later stage of a staged analysis
# (rockdem.runner.stages: the contacts present then are carried over, any other one has just
# formed).
# Chatter statistics per block (int64 array `chat`, state): touching now (a closed contact in
# this step; scratch, cleared at the end of the step), touching in the previous step, steps in
# flight, flights begun (touching → not touching), tracked (had a closed contact at step 0).
CH_TOUCH, CH_PREV, CH_FLIGHT_STEPS, CH_FLIGHTS, CH_TRACKED = range(5)
N_CHAT = 5

#: Two end contacts of one piece pair form a face (:func:`face_ends`) when their normals are
#: within this angle (rad) of parallel. A face whose end lifts becomes a lumped corner within
#: half the detection tolerance (contact/face.py), long before this angle for any edge longer
#: than the tolerance.
FACE_ANGLE = 0.25
FACE_COS = math.cos(FACE_ANGLE)


@njit(cache=True)
def world_vertices(pos, piece_block, vertex_offsets, body, world):
    """Rigid transform of body-frame vertices: x = c + R(θ) x_body.

    pos : (n_blocks, 3) [x, y, θ]; body, world : (n_vertices, 2).
    """
    for p in range(piece_block.shape[0]):
        b = piece_block[p]
        c = math.cos(pos[b, 2])
        s = math.sin(pos[b, 2])
        for k in range(vertex_offsets[p], vertex_offsets[p + 1]):
            world[k, 0] = pos[b, 0] + c * body[k, 0] - s * body[k, 1]
            world[k, 1] = pos[b, 1] + s * body[k, 0] + c * body[k, 1]


@njit(cache=True)
def face_ends(n, cint, cgeo, c):
    """The two end contacts of a face among the rows of contact ``c``'s piece pair.

    Rows of one piece pair are contiguous (sorted by pair code) and ``c`` is the first of them.
    They form one face (:mod:`rockdem.contact.face`) when exactly two of them are corner–edge
    contacts of the same joint whose normals are within FACE_ANGLE of parallel (two corners of
    A on one edge of B: the same normal; a corner of each piece on the other's edge: opposite
    normals).

    Returns
    -------
    e1, e2 : int
        The two rows, or -1, -1 when the pair is not a face.
    end : int
        The first row after the pair's rows.
    """
    code = cint[c, CI_PAIR]
    e1 = -1
    e2 = -1
    n_edge = 0
    k = c
    while k < n and cint[k, CI_PAIR] == code:
        if cint[k, CI_KIND] == KIND_EDGE:
            if n_edge == 0:
                e1 = k
            elif n_edge == 1:
                e2 = k
            n_edge += 1
        k += 1
    if n_edge != 2 or cint[e1, CI_JOINT] < 0 or cint[e1, CI_JOINT] != cint[e2, CI_JOINT]:
        return -1, -1, k
    dot = cgeo[e1, CG_NX] * cgeo[e2, CG_NX] + cgeo[e1, CG_NY] * cgeo[e2, CG_NY]
    if abs(dot) < FACE_COS:
        return -1, -1, k
    return e1, e2, k


@njit(cache=True, inline="always")
def _geometric_overlap(cgeo, c, size_a, size_b):
    """Overlap −gap (m) of contact ``c``; a gap of round-off size (coordinates ~1e-16
    relative) is contact, not an opening: a block resting exactly on another must not break a
    bond by round-off."""
    overlap = -cgeo[c, CG_GAP]
    if abs(overlap) < 1e-13 * (min(size_a, size_b) + abs(cgeo[c, CG_PX]) + abs(cgeo[c, CG_PY])):
        overlap = 0.0
    return overlap


@njit(cache=True, inline="always")
def _face_setup(cint, cgeo, chist, cflag, e1, e2, joint_law, params, size, blend):
    """Effective overlaps (m) of a face's two end rows e1, e2 (:mod:`rockdem.contact.face`),
    and the face's bed energy per unit kn (m³); the geometric overlaps when the law keeps
    lumped ends (``ok`` False)."""
    j = cint[e1, CI_JOINT]
    law = joint_law[j]
    m1 = face_mode(law, params[j], cflag[e1, CF_FAILED])
    m2 = face_mode(law, params[j], cflag[e2, CF_FAILED])
    o1 = _geometric_overlap(cgeo, e1, size[cint[e1, CI_BLOCK_A]], size[cint[e1, CI_BLOCK_B]])
    o2 = _geometric_overlap(cgeo, e2, size[cint[e2, CI_BLOCK_A]], size[cint[e2, CI_BLOCK_B]])
    if m1 == 0 or m2 == 0:
        return False, o1, o2, 0.0
    u1 = dilation_opening(law, chist, e1)
    u2 = dilation_opening(law, chist, e2)
    w1e, w2e, u = face_forces(
        o1 + u1, o2 + u2, cgeo[e1, CG_LEN], cgeo[e2, CG_LEN], m1 == 2 or m2 == 2, blend
    )
    return True, w1e - u1, w2e - u2, u


@njit(cache=True)
def contact_forces(
    n,
    cint,
    cgeo,
    chist,
    cflag,
    pos,
    vel,
    joint_law,
    params,
    dt,
    size,
    frc,
    acc,
    mass3,
    kind,
    beta,
    bonds,
    cfg,
    chat,
):
    """Tractions of all contacts and their resultant forces and moments on the blocks.

    Parameters
    ----------
    n : int
        Number of contacts.
    pos, vel : (n_blocks, 3)
        Positions x(t) and velocities v(t − Δt/2) [vx, vy, ω].
    joint_law : (n_joints,) int64 ; params : (n_joints, PARAM_WIDTH) float64
    dt : float
        Time step (s); Δus = (v_rel · t) Δt.
    size : (n_blocks,) float64
        Block size √area (m), for the overlap ratio.
    mass3 : (n_blocks, 3) ; kind : (n_blocks,) int8
        Masses and block kinds (for the effective mass of contact damping).
    beta : float
        Normal contact damping as a fraction of critical (0: none — the kernel then skips it).
        Viscous normal stress σ_v = −c_n v_n / L with c_n = 2 β √(m_eff kn L), m_eff the reduced
        mass of the two blocks (the free block's mass against a fixed or driven one); applied
        only to a compressed contact and never making its normal stress tensile.
    frc : (n_blocks, 3), out
        [Fx, Fy, M] from contacts (N/m, N·m/m), zeroed here.
    acc : (N_ACC,) accumulators (friction dissipation, openings and the sliding-friction sums
        added; overlap ratios, mean contact force and closed-contact count written). The
        elastic energy the contacts store is a function of their state alone:
        :func:`contact_elastic_energy` evaluates it when the ledger is read, not here in every
        step (a law branch per contact and step that a Coulomb-only scene would pay).
    bonds : tuple
        Bond tuple (rockdem.solvers.rbsm.cells): contacts of a block pair whose bond still
        carries the face are skipped (no force, state -1, marked failed: when the bond retires
        the contact takes over with its residual strength; the spring energy it starts with is
        the bond hand-over energy of the ledger).
    cfg : (N_CFG,) settings
        ``C_LOCK`` ≠ 0: friction locked (the settle of :meth:`DemSolver.equilibrate`): a step
        that would slip stays elastic, τ = τ_old + ks Δus, the law state and failed flag are
        kept; ``C_TOL``: the detection tolerance (a lifted face turns into a corner over half of
        it, :mod:`rockdem.contact.face`); ``C_FACES`` ≠ 0: face contacts share a spring bed
        (off in scenes with bonds).
    chat : (n_blocks, N_CHAT) int64
        Column CH_TOUCH set to 1 for every block with a closed contact (chatter statistics).

    The two end contacts of a face (:func:`face_ends`) get the consistent nodal forces of the
    face's linearly varying overlap (:mod:`rockdem.contact.face`).

    Returns
    -------
    int
        -1 when fine, else the contact index whose joint is missing (NO_LAW) — encoded as
        index — or ``-2 - index`` when a law returned NaN.
    """
    frc[:, :] = 0.0
    friction = 0.0
    viscous = 0.0
    max_ovl_size = 0.0
    max_ovl_len = 0.0
    sum_force = 0.0
    n_active = 0
    has_bonds = bonds[RK.B_PAIRS].shape[0] > 0
    handover = 0.0
    locked = cfg[C_LOCK] != 0.0
    faces = cfg[C_FACES] != 0.0
    blend = 0.5 * cfg[C_TOL]
    openings = 0
    n_closed = 0
    slide_friction = 0.0
    slide_capacity = 0.0
    slide_n = 0
    group_end = 0
    f1 = -1
    f2 = -1
    ov1 = 0.0
    ov2 = 0.0
    for c in range(n):
        if faces and c == group_end:
            f1, f2, group_end = face_ends(n, cint, cgeo, c)
            if f1 >= 0:
                ok, ov1, ov2, _u = _face_setup(
                    cint, cgeo, chist, cflag, f1, f2, joint_law, params, size, blend
                )
                if not ok:
                    f1 = -1
                    f2 = -1
        j = cint[c, CI_JOINT]
        if j < 0:
            return c
        a = cint[c, CI_BLOCK_A]
        b = cint[c, CI_BLOCK_B]
        handed = False
        if has_bonds:
            if RK.bonded_contact(bonds, a, b, pos.shape[0]):
                cgeo[c, CG_FX] = 0.0
                cgeo[c, CG_FY] = 0.0
                cflag[c, CF_STATE] = -1
                cflag[c, CF_FAILED] = 1
                continue
            if cflag[c, CF_STATE] == -1:  # first step after its bond retired
                cflag[c, CF_STATE] = 0
                handed = True
        px = cgeo[c, CG_PX]
        py = cgeo[c, CG_PY]
        nx = cgeo[c, CG_NX]
        ny = cgeo[c, CG_NY]
        tx = -ny
        ty = nx
        rax = px - pos[a, 0]
        ray = py - pos[a, 1]
        rbx = px - pos[b, 0]
        rby = py - pos[b, 1]
        vrx = (vel[a, 0] - vel[a, 2] * ray) - (vel[b, 0] - vel[b, 2] * rby)
        vry = (vel[a, 1] + vel[a, 2] * rax) - (vel[b, 1] + vel[b, 2] * rbx)
        dus = (vrx * tx + vry * ty) * dt
        geometric = _geometric_overlap(cgeo, c, size[a], size[b])
        overlap = geometric
        if c == f1:
            overlap = ov1
        elif c == f2:
            overlap = ov2
        length = cgeo[c, CG_LEN]
        law = joint_law[j]
        prev_state = cflag[c, CF_STATE]
        if locked:
            tau_lock = chist[c, CH_TS]
            failed_lock = cflag[c, CF_FAILED]
            s0 = chist[c, CH_LAW]
            s1 = chist[c, CH_LAW + 1]
            s2 = chist[c, CH_LAW + 2]
            s3 = chist[c, CH_LAW + 3]
        d = update_traction(law, params[j], chist, cflag, c, overlap, dus, dt, length)
        if d != d:
            return -2 - c
        if locked and cflag[c, CF_STATE] == STATE_SLIP:
            # Friction locked: the step stays elastic (no slip, no dilation, no failure).
            chist[c, CH_TS] = tau_lock + params[j, 1] * dus
            chist[c, CH_LAW] = s0
            chist[c, CH_LAW + 1] = s1
            chist[c, CH_LAW + 2] = s2
            chist[c, CH_LAW + 3] = s3
            cflag[c, CF_FAILED] = failed_lock
            cflag[c, CF_STATE] = STATE_STICK
            d = 0.0
        friction += d * length
        if handed:
            handover += length * elastic_energy_density(
                law, params[j], chist[c, CH_SN], chist[c, CH_TS]
            )
        sn = chist[c, CH_SN]
        ts = chist[c, CH_TS]
        state = cflag[c, CF_STATE]
        if state > 0:
            n_closed += 1
            chat[a, CH_TOUCH] = 1
            chat[b, CH_TOUCH] = 1
            if law == COULOMB_ID:
                # Sliding friction against capacity (chatter statistics): a contact counts as
                # sliding when its blocks' relative tangential velocity moves it past its whole
                # elastic shear range in one step and is not mostly rotation.
                vt = (vel[a, 0] - vel[b, 0]) * tx + (vel[a, 1] - vel[b, 1]) * ty
                spin = abs(vel[a, 2]) * math.sqrt(rax * rax + ray * ray) + abs(
                    vel[b, 2]
                ) * math.sqrt(rbx * rbx + rby * rby)
                tan_phi, coh, _ten = strength(params[j], cflag[c, CF_FAILED])
                cap = coh + sn * tan_phi
                if cap > 0.0 and abs(vt) * dt * params[j, 1] > cap and abs(vt) > 2.0 * spin:
                    slide_friction += abs(ts) * length
                    slide_capacity += cap * length
                    slide_n += 1
        elif prev_state > 0:
            openings += 1
        if beta > 0.0:
            vn = vrx * nx + vry * ny
            sv = 0.0
            if sn > 0.0:
                if kind[b] != FREE:
                    m_eff = mass3[a, 0]
                elif kind[a] != FREE:
                    m_eff = mass3[b, 0]
                else:
                    m_eff = mass3[a, 0] * mass3[b, 0] / (mass3[a, 0] + mass3[b, 0])
                cn = 2.0 * beta * math.sqrt(m_eff * params[j, 0] * length)
                sv = -cn * vn / length
                if sn + sv < 0.0:
                    sv = -sn
            # Trapezoid work of the viscous stress over the step (the leapfrog's work identity
            # pairs the forces at both ends of a step with the displacement between them).
            viscous -= 0.5 * (chist[c, CH_SV] + sv) * length * vn * dt
            chist[c, CH_SV] = sv
            sn += sv
        fx = length * (sn * nx - ts * tx)
        fy = length * (sn * ny - ts * ty)
        cgeo[c, CG_FX] = fx
        cgeo[c, CG_FY] = fy
        frc[a, 0] += fx
        frc[a, 1] += fy
        frc[a, 2] += rax * fy - ray * fx
        frc[b, 0] -= fx
        frc[b, 1] -= fy
        frc[b, 2] -= rbx * fy - rby * fx
        if cflag[c, CF_STATE] != 0:
            sum_force += math.sqrt(fx * fx + fy * fy)
            n_active += 1
        if geometric > 0.0:
            r = geometric / min(size[a], size[b])
            if r > max_ovl_size:
                max_ovl_size = r
            r = geometric / length
            if r > max_ovl_len:
                max_ovl_len = r
    acc[A_FRICTION] += friction
    if has_bonds:
        bonds[RK.B_HANDOVER][0] = handover
        # bond_step adds its points' forces: the mean force is the contacts' and bonds' together
        # (a fully bonded model has no active contact; its ratio would be infinite).
        bonds[RK.B_HANDOVER][1] = sum_force
        bonds[RK.B_HANDOVER][2] = n_active
    acc[A_VISCOUS] += viscous
    acc[A_OVL_SIZE_NOW] = max_ovl_size
    if max_ovl_size > acc[A_MAX_OVL_SIZE]:
        acc[A_MAX_OVL_SIZE] = max_ovl_size
    if max_ovl_len > acc[A_MAX_OVL_LEN]:
        acc[A_MAX_OVL_LEN] = max_ovl_len
    acc[A_MEAN_FORCE] = sum_force / n_active if n_active > 0 else 0.0
    acc[A_OPENINGS] += openings
    acc[A_NCLOSED] = n_closed
    acc[A_SLIDE_FRICTION] += slide_friction
    acc[A_SLIDE_CAPACITY] += slide_capacity
    acc[A_SLIDE_STEPS] += slide_n
    return -1


@njit(cache=True)
def contact_elastic_energy(n, cint, cgeo, chist, cflag, joint_law, params, size, tol, faces):
    """Elastic energy stored in the contact springs (J per m thickness): Σ over closed
    contacts of L × ``elastic_energy_density(law, σn, τ)`` — the same sum, in the same order,
    that a step's contact loop would form from the history it just wrote — except that the
    normal springs of a face's two end contacts (:func:`face_ends`) are booked as the face's
    spring bed, kn U (:func:`rockdem.contact.face.face_forces`; with a joint that carries
    tension and an end that has opened, as the two lumped ends).

    Parameters
    ----------
    n : int
    cint, cgeo, chist, cflag : current contact arrays (rows ``:n``)
    joint_law : (n_joints,) int64 ; params : (n_joints, PARAM_WIDTH) float64
    size : (n_blocks,) float64 ; tol : float
        Block sizes (m) and the detection tolerance (m), as in :func:`contact_forces`.
    faces : bool
        Face contacts share a spring bed (``cfg[C_FACES]``).
    """
    elastic = 0.0
    group_end = 0
    f1 = -1
    f2 = -1
    for c in range(n):
        if faces and c == group_end:
            f1, f2, group_end = face_ends(n, cint, cgeo, c)
            if f1 >= 0:
                j = cint[f1, CI_JOINT]
                ok, _o1, _o2, u = _face_setup(
                    cint, cgeo, chist, cflag, f1, f2, joint_law, params, size, 0.5 * tol
                )
                both = cflag[f1, CF_STATE] > 0 and cflag[f2, CF_STATE] > 0
                tension = (
                    face_mode(joint_law[j], params[j], cflag[f1, CF_FAILED]) == 2
                    or face_mode(joint_law[j], params[j], cflag[f2, CF_FAILED]) == 2
                )
                if not ok or (tension and not both):
                    f1 = -1
                    f2 = -1
                else:
                    elastic += params[j, 0] * u
        j = cint[c, CI_JOINT]
        # Open (0) and bond-skipped (-1, RBSM) contacts store nothing.
        if cflag[c, CF_STATE] > 0 and j >= 0:
            if c == f1 or c == f2:
                # Normal part booked with the face; the shear spring of this end (linear laws).
                elastic += cgeo[c, CG_LEN] * 0.5 * chist[c, CH_TS] ** 2 / params[j, 1]
            else:
                elastic += cgeo[c, CG_LEN] * elastic_energy_density(
                    joint_law[j], params[j], chist[c, CH_SN], chist[c, CH_TS]
                )
    return elastic


@njit(cache=True)
def motion_velocity(kind, tab, cum, s0, s1, t):
    """Prescribed velocity (vx, vy) at time t from rows tab[s0:s1] = [t, ax|vx, ay|vy].

    Acceleration tables (kind 0) are integrated exactly (piecewise-linear acceleration);
    ``cum[k]`` is the velocity at row k's time. Velocity tables (kind 1) are interpolated.
    Before the first row the first value holds; after the last, acceleration is zero.
    """
    if kind == 1:
        if t <= tab[s0, 0]:
            return tab[s0, 1], tab[s0, 2]
        for k in range(s0, s1 - 1):
            if t <= tab[k + 1, 0]:
                w = (t - tab[k, 0]) / (tab[k + 1, 0] - tab[k, 0])
                return (
                    tab[k, 1] + w * (tab[k + 1, 1] - tab[k, 1]),
                    tab[k, 2] + w * (tab[k + 1, 2] - tab[k, 2]),
                )
        return tab[s1 - 1, 1], tab[s1 - 1, 2]
    if t <= tab[s0, 0]:
        # cum[s0] is the velocity at the first row's time; integrate back with a0.
        dt0 = t - tab[s0, 0]
        return cum[s0, 0] + tab[s0, 1] * dt0, cum[s0, 1] + tab[s0, 2] * dt0
    for k in range(s0, s1 - 1):
        if t <= tab[k + 1, 0]:
            h = t - tab[k, 0]
            span = tab[k + 1, 0] - tab[k, 0]
            vx = cum[k, 0] + tab[k, 1] * h + 0.5 * (tab[k + 1, 1] - tab[k, 1]) / span * h * h
            vy = cum[k, 1] + tab[k, 2] * h + 0.5 * (tab[k + 1, 2] - tab[k, 2]) / span * h * h
            return vx, vy
    return cum[s1 - 1, 0], cum[s1 - 1, 1]


@njit(cache=True)
def integrate(
    pos,
    vel,
    vmid,
    frc,
    mass3,
    inv_m,
    kind,
    pos0,
    cfg,
    drv_block,
    drv_kind,
    drv_off,
    drv_tab,
    drv_cum,
    time,
    dt,
    dt_prev,
    acc,
):
    """Central-difference update of all blocks; energy ledger at time t.

    Returns -1, or the index of a block whose force or velocity is not finite.
    """
    dt_bar = 0.5 * (dt + dt_prev)
    alpha = cfg[C_DAMPING]
    has_g = cfg[C_HAS_GRAVITY] != 0.0
    gx = cfg[C_GX]
    gy = cfg[C_GY]
    kinetic = 0.0
    potential = 0.0
    damping = 0.0
    max_unbal = 0.0
    for b in range(pos.shape[0]):
        if kind[b] != FREE:
            continue
        fx = frc[b, 0]
        fy = frc[b, 1]
        if has_g:
            fx += mass3[b, 0] * gx
            fy += mass3[b, 0] * gy
            potential -= mass3[b, 0] * (
                gx * (pos[b, 0] - pos0[b, 0]) + gy * (pos[b, 1] - pos0[b, 1])
            )
        m = frc[b, 2]
        u = math.sqrt(fx * fx + fy * fy)
        if not (u < 1e300 and abs(m) < 1e300):
            return b
        if u > max_unbal:
            max_unbal = u
        for d in range(3):
            f = fx if d == 0 else (fy if d == 1 else m)
            v = vel[b, d]
            fd = 0.0
            if alpha > 0.0 and v != 0.0:
                fd = -alpha * abs(f) if v > 0.0 else alpha * abs(f)
            v_new = v + (f + fd) * inv_m[b, d] * dt_bar
            v_bar = 0.5 * (v + v_new)
            damping -= fd * v_bar * dt_bar
            kinetic += 0.5 * mass3[b, d] * v * v_new
            vel[b, d] = v_new
            vmid[b, d] = v_bar
            pos[b, d] += v_new * dt
    boundary = 0.0
    for k in range(drv_block.shape[0]):
        b = drv_block[k]
        vx, vy = motion_velocity(
            drv_kind[k], drv_tab, drv_cum, drv_off[k], drv_off[k + 1], time + 0.5 * dt
        )
        bx = 0.5 * (vel[b, 0] + vx)
        by = 0.5 * (vel[b, 1] + vy)
        # Work done by the driven block on the rest: minus the contact force on it times its
        # velocity.
        boundary -= (frc[b, 0] * bx + frc[b, 1] * by) * dt_bar
        vmid[b, 0] = bx
        vmid[b, 1] = by
        vel[b, 0] = vx
        vel[b, 1] = vy
        pos[b, 0] += vx * dt
        pos[b, 1] += vy * dt
    acc[A_KINETIC] = kinetic
    acc[A_POTENTIAL] = potential
    acc[A_DAMPING] += damping
    acc[A_BOUNDARY] += boundary
    acc[A_MAX_UNBAL] = max_unbal
    acc[A_RATIO] = max_unbal / acc[A_MEAN_FORCE] if acc[A_MEAN_FORCE] > 0.0 else np.inf
    return -1


@njit(cache=True)
def needs_rebuild(pos, ref_pos, radius, kind, half_margin):
    """True when a block moved more than half the margin since the last pair rebuild."""
    for b in range(pos.shape[0]):
        if kind[b] == FIXED:
            continue
        dx = pos[b, 0] - ref_pos[b, 0]
        dy = pos[b, 1] - ref_pos[b, 1]
        if math.sqrt(dx * dx + dy * dy) + abs(pos[b, 2] - ref_pos[b, 2]) * radius[b] > half_margin:
            return True
    return False


@njit(cache=True)
def _undo_step(chat, pos, vel, vmid, acc, bak, acc_bak, blocks_moved):
    """Restore the state saved at the start of the step (after a failed check); the touch
    flags the failed step's contacts set are cleared (chatter statistics)."""
    chat[:, CH_TOUCH] = 0
    if blocks_moved:
        pos[:, :] = bak[0]
        vel[:, :] = bak[1]
        vmid[:, :] = bak[2]
    acc[:] = acc_bak


@njit(cache=True)
def _worst_overlap(n, cint, cgeo, size):
    """Index of the contact with the largest overlap / smaller block size, and that ratio."""
    worst = -1
    ratio = -1.0
    for c in range(n):
        r = -cgeo[c, CG_GAP] / min(size[cint[c, CI_BLOCK_A]], size[cint[c, CI_BLOCK_B]])
        if r > ratio:
            ratio = r
            worst = c
    return worst, ratio


@njit(cache=True)
def _energy_bound(acc, cfg):
    """Most kinetic energy the blocks may have before it counts as a blow-up (J/m).

    Updates the running maxima of the potential energy released and of the boundary work:
    KE(t) ≤ KE(0) + elastic(0) + W(t) − PE(t) ≤ KE(0) + elastic(0) + max W + max(−PE), and the
    maxima (not the current values) also bound the integration error, which scales with the
    energy exchanged so far — near the top of a bounce both current values are ~0.
    """
    if -acc[A_POTENTIAL] > acc[A_MAX_RELEASED]:
        acc[A_MAX_RELEASED] = -acc[A_POTENTIAL]
    if acc[A_BOUNDARY] > acc[A_MAX_WORK]:
        acc[A_MAX_WORK] = acc[A_BOUNDARY]
    source = cfg[C_KINETIC0] + acc[A_ELASTIC0] + acc[A_MAX_RELEASED] + acc[A_MAX_WORK]
    return cfg[C_KE_FACTOR] * source + cfg[C_KE_FLOOR]


@njit(cache=True)
def _count_flights(chat, kind, first):
    """Chatter statistics of an accepted step: free blocks that had a closed contact at the
    first step are tracked; a tracked block without a closed contact is in flight (a flight
    begins when it loses its last one)."""
    for b in range(chat.shape[0]):
        touch = chat[b, CH_TOUCH]
        chat[b, CH_TOUCH] = 0
        if first:
            chat[b, CH_TRACKED] = 1 if (touch != 0 and kind[b] == FREE) else 0
            chat[b, CH_PREV] = touch
            continue
        if chat[b, CH_TRACKED] == 0:
            continue
        if touch == 0:
            chat[b, CH_FLIGHT_STEPS] += 1
            if chat[b, CH_PREV] != 0:
                chat[b, CH_FLIGHTS] += 1
        chat[b, CH_PREV] = touch


@njit(cache=True)
def _most_kinetic(vel, mass3, kind):
    """Free block with the largest kinetic energy ½ m v² (velocities v(t + Δt/2))."""
    worst = -1
    best = -1.0
    for b in range(vel.shape[0]):
        if kind[b] != FREE:
            continue
        e = 0.0
        for d in range(3):
            e += 0.5 * mass3[b, d] * vel[b, d] * vel[b, d]
        if not (e <= best):  # NaN counts as the largest
            best = e
            worst = b
    return worst, best


@njit(cache=True)
def run_chunk(
    n_steps,
    sim,
    isim,
    acc,
    cfg,
    pos,
    vel,
    vmid,
    frc,
    ref_pos,
    pos0,
    mass3,
    inv_m,
    kind,
    radius,
    size,
    piece_block,
    vertex_offsets,
    core_body,
    core_world,
    rounding,
    edge_joint,
    block_material,
    pair_joint,
    joint_law,
    params,
    pad,
    is_large,
    piece_free,
    boxes,
    pairs,
    scratch,
    cint,
    cgeo,
    chist,
    cflag,
    nint,
    ngeo,
    nhist,
    nflag,
    drv_block,
    drv_kind,
    drv_off,
    drv_tab,
    drv_cum,
    bak,
    acc_bak,
    diag,
    lcfg,
    lacc,
    outline_offsets,
    outline_body,
    surface,
    bolt_blocks,
    bolt_par,
    bolt_state,
    bonds,
    chat,
):
    """Run up to ``n_steps`` explicit steps; stop early on an event.

    ``bak`` (3, n_blocks, 3) and ``acc_bak`` (N_ACC,) are scratch: the state at the start of the
    current step, restored when the step fails a check. ``diag`` (N_DIAG,) receives the
    offending value and its limit of a failed check. ``lcfg`` … ``bolt_state``: water and bolt
    loads (:class:`rockdem.interactions.loads.LoadArrays`; flag-gated, no cost when absent).
    ``bonds``: the bond tuple
    (rockdem.solvers.rbsm.cells; zero points when the scene has no [[bond]]).
    ``chat`` (n_blocks, N_CHAT): chatter statistics per block (see N_CHAT), updated once a step
    is accepted.

    Returns
    -------
    status : int
        OK, CONTACT_OVERFLOW, PAIR_OVERFLOW, SCRATCH_OVERFLOW (buffers too small: the driver
        grows them and calls again — the interrupted step has not modified the state),
        UNSTABLE_NAN, UNSTABLE_OVERLAP, UNSTABLE_ENERGY, NO_LAW (the failing step is undone:
        the state is the last good one, at ``sim[S_TIME]``; ``isim[I_BAD]`` names the block, or
        ``isim[I_BAD]`` and ``isim[I_BAD2]`` the two blocks of the contact (-1: none);
        ``diag`` holds the offending value and its limit),
        or EQUILIBRIUM.
    swapped : int
        1 when the current contact arrays ended in the second buffer set (the driver swaps).
        A failed step does not count: its new contact list is dropped.
    """
    swapped = 0
    half_margin = 0.5 * cfg[C_MARGIN]
    tol = cfg[C_TOL]
    for _ in range(n_steps):
        if isim[I_REBUILD] != 0:
            # A rebuild is a function of the positions only: the state after it is as good a
            # start of the step as the state before it (restart and undo stay exact).
            piece_boxes(core_world, vertex_offsets, pad, boxes)
            n_pairs = find_pairs(
                boxes, piece_block, piece_free, is_large, cfg[C_CELL], pairs, scratch
            )
            if n_pairs < 0:
                isim[I_NEEDED] = -n_pairs
                return SCRATCH_OVERFLOW, swapped
            if n_pairs > pairs.shape[0]:
                isim[I_NEEDED] = n_pairs
                return PAIR_OVERFLOW, swapped
            isim[I_NPAIRS] = n_pairs
            ref_pos[:, :] = pos
            isim[I_REBUILD] = 0
            isim[I_NREBUILDS] += 1
        nc = detect_contacts_2d_kept(
            pairs,
            isim[I_NPAIRS],
            core_world,
            vertex_offsets,
            piece_block,
            rounding,
            edge_joint,
            block_material,
            pair_joint,
            tol,
            nint,
            ngeo,
            isim[I_NCONT],
            cint,
            chist,
            joint_law,
            params,
        )
        if nc > nint.shape[0]:
            isim[I_NEEDED] = nc
            return CONTACT_OVERFLOW, swapped
        born_failed = np.int64(cfg[C_BORN_FAILED0]) if isim[I_STEP] == 0 else 1
        # History goes into the new arrays; the previous ones stay untouched this step, so a
        # failed step can fall back on them.
        carry_history(isim[I_NCONT], cint, chist, cflag, nc, nint, nhist, nflag, born_failed)
        acc_bak[:] = acc
        dt = sim[S_DT]
        bad = contact_forces(
            nc,
            nint,
            ngeo,
            nhist,
            nflag,
            pos,
            vel,
            joint_law,
            params,
            dt,
            size,
            frc,
            acc,
            mass3,
            kind,
            cfg[C_NORMAL_DAMPING],
            bonds,
            cfg,
            chat,
        )
        apply_loads(
            isim[I_STEP], pos, kind, radius, frc, lcfg, lacc, outline_offsets, outline_body,
            surface, bolt_blocks, bolt_par, bolt_state,
        )  # fmt: skip
        if bad != -1:
            c = bad if bad >= 0 else -2 - bad
            _undo_step(chat, pos, vel, vmid, acc, bak, acc_bak, False)
            isim[I_BAD] = nint[c, CI_BLOCK_A]
            isim[I_BAD2] = nint[c, CI_BLOCK_B]
            return (NO_LAW if bad >= 0 else UNSTABLE_NAN), swapped
        # Bonds (RBSM): one more interaction, added into frc (double-buffered state: nothing to
        # undo on failure). A point index is returned when its stress is not finite.
        bad = RK.bond_step(bonds, pos, frc, sim[S_TIME], isim[I_STEP])
        if bad >= 0:
            _undo_step(chat, pos, vel, vmid, acc, bak, acc_bak, False)
            isim[I_BAD] = bonds[RK.B_A][bad]
            isim[I_BAD2] = bonds[RK.B_B][bad]
            diag[D_LIMIT] = -1.0  # marks a bond (not a contact) for the message
            return UNSTABLE_NAN, swapped
        if bonds[RK.B_A].shape[0] > 0:
            n_carrying = bonds[RK.B_HANDOVER][2]
            acc[A_MEAN_FORCE] = bonds[RK.B_HANDOVER][1] / n_carrying if n_carrying > 0 else 0.0
        if isim[I_STEP] == 0:
            acc[A_ELASTIC] = contact_elastic_energy(
                nc, nint, ngeo, nhist, nflag, joint_law, params, size, tol, cfg[C_FACES] != 0.0
            )
            # The initial elastic energy is that of the state before this first update: what the
            # update released (a settled start's locked shear stress above its strength drops
            # to the strength here) is booked as friction dissipation of this step.
            acc[A_ELASTIC0] = acc[A_ELASTIC] + acc[A_FRICTION]
            acc[A_CLOSED0] = acc[A_NCLOSED]
        if acc[A_OVL_SIZE_NOW] > cfg[C_OVL_LIMIT]:
            c, ratio = _worst_overlap(nc, nint, ngeo, size)
            _undo_step(chat, pos, vel, vmid, acc, bak, acc_bak, False)
            isim[I_BAD] = nint[c, CI_BLOCK_A]
            isim[I_BAD2] = nint[c, CI_BLOCK_B]
            diag[D_VALUE] = ratio
            diag[D_LIMIT] = cfg[C_OVL_LIMIT]
            return UNSTABLE_OVERLAP, swapped
        bak[0, :, :] = pos
        bak[1, :, :] = vel
        bak[2, :, :] = vmid
        bad = integrate(
            pos,
            vel,
            vmid,
            frc,
            mass3,
            inv_m,
            kind,
            pos0,
            cfg,
            drv_block,
            drv_kind,
            drv_off,
            drv_tab,
            drv_cum,
            sim[S_TIME],
            dt,
            sim[S_DT_PREV],
            acc,
        )
        if bad >= 0:
            _undo_step(chat, pos, vel, vmid, acc, bak, acc_bak, True)
            isim[I_BAD] = bad
            isim[I_BAD2] = -1
            return UNSTABLE_NAN, swapped
        limit = _energy_bound(acc, cfg) + lacc[P_SOURCE]
        if not (acc[A_KINETIC] <= limit):
            b, _e = _most_kinetic(vel, mass3, kind)
            ke = acc[A_KINETIC]
            _undo_step(chat, pos, vel, vmid, acc, bak, acc_bak, True)
            isim[I_BAD] = b
            isim[I_BAD2] = -1
            diag[D_VALUE] = ke
            diag[D_LIMIT] = limit
            return UNSTABLE_ENERGY, swapped
        # The step is good: the new contact list becomes the current one.
        _count_flights(chat, kind, isim[I_STEP] == 0)
        cint, nint = nint, cint
        cgeo, ngeo = ngeo, cgeo
        chist, nhist = nhist, chist
        cflag, nflag = nflag, cflag
        swapped ^= 1
        isim[I_NCONT] = nc
        if nc > isim[I_MAXCONT]:
            isim[I_MAXCONT] = nc
        isim[I_UPDATES] += nc
        world_vertices(pos, piece_block, vertex_offsets, core_body, core_world)
        sim[S_TIME] += dt
        sim[S_DT_PREV] = dt
        isim[I_STEP] += 1
        if needs_rebuild(pos, ref_pos, radius, kind, half_margin):
            isim[I_REBUILD] = 1
        if cfg[C_QUASI_STATIC] != 0.0 and isim[I_STEP] > 10 and acc[A_RATIO] < cfg[C_RATIO]:
            return EQUILIBRIUM, swapped
    return OK, swapped
