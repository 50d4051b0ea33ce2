"""Contact forces of the explicit DEM step: tractions of every contact and their resultants.

For positions x(t) and velocities v(t − Δt/2), each contact gets its shear increment
Δus = (v_rel · t) Δt, the joint law updates its tractions (σn, τ) from the overlap and Δus, and
the force L (σn n − τ t) (N/m) and its moments are added to the two blocks. The two end contacts
of a face (:func:`face_ends`) get the consistent nodal forces of the face's linearly varying
overlap (:mod:`rockdem.contact.face`). The elastic energy the contacts store is evaluated only
when the ledger is read (:func:`contact_elastic_energy`).
"""

from __future__ import annotations

import math

from numba import njit

from rockdem.contact.face import face_forces
from rockdem.core.codes import FREE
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
from rockdem.laws.coulomb import LAW_ID as COULOMB_ID
from rockdem.laws.coulomb import STATE_SLIP, STATE_STICK, strength
from rockdem.laws.dispatch import (
    dilation_opening,
    elastic_energy_density,
    face_mode,
    update_traction,
)
from rockdem.solvers.dem.state import (
    A_FRICTION,
    A_MAX_OVL_LEN,
    A_MAX_OVL_SIZE,
    A_MEAN_FORCE,
    A_NCLOSED,
    A_OPENINGS,
    A_OVL_SIZE_NOW,
    A_SLIDE_CAPACITY,
    A_SLIDE_FRICTION,
    A_SLIDE_STEPS,
    A_VISCOUS,
    C_FACES,
    C_LOCK,
    C_NORMAL_DAMPING,
    C_TOL,
    CH_TOUCH,
    S_DT,
)
from rockdem.solvers.rbsm import kernels as RK

#: Two end contacts of one piece pair form a face (:func:`face_ends`) when their normals are
#: within this angle (rad) of parallel. A face whose end lifts becomes a lumped corner within
#: half the detection tolerance (contact/face.py), long before this angle for any edge longer
#: than the tolerance.
FACE_ANGLE = 0.25
FACE_COS = math.cos(FACE_ANGLE)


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


@njit(cache=True, inline="always")
def _lock_save(chist, cflag, c):
    """Shear stress, failed flag and the first four law-state columns of contact ``c``, kept
    across a friction-locked update (the settle)."""
    return (
        chist[c, CH_TS],
        cflag[c, CF_FAILED],
        chist[c, CH_LAW],
        chist[c, CH_LAW + 1],
        chist[c, CH_LAW + 2],
        chist[c, CH_LAW + 3],
    )


@njit(cache=True, inline="always")
def _lock_restore(chist, cflag, c, saved, ks_dus):
    """Friction locked: the step stays elastic, τ = τ_old + ks Δus (``ks_dus``, Pa), the law
    state and the failed flag are put back (no slip, no dilation, no failure)."""
    tau_lock, failed_lock, s0, s1, s2, s3 = saved
    chist[c, CH_TS] = tau_lock + ks_dus
    chist[c, CH_LAW] = s0
    chist[c, CH_LAW + 1] = s1
    chist[c, CH_LAW + 2] = s2
    chist[c, CH_LAW + 3] = s3
    cflag[c, CF_FAILED] = failed_lock
    cflag[c, CF_STATE] = STATE_STICK


@njit(cache=True, inline="always")
def _viscous_stress(mass_a, mass_b, kind_a, kind_b, beta, kn, length, sn, vn):
    """Viscous normal stress σ_v = −c_n v_n / L (Pa), c_n = 2 β √(m_eff kn L), of a compressed
    contact (0 when open); it never makes the normal stress tensile. m_eff is the reduced mass
    of the two blocks (the free block's mass against a fixed or driven one). Scalars only: an
    array passed to an inlined helper costs a reference count per contact."""
    sv = 0.0
    if sn > 0.0:
        if kind_b != FREE:
            m_eff = mass_a
        elif kind_a != FREE:
            m_eff = mass_b
        else:
            m_eff = mass_a * mass_b / (mass_a + mass_b)
        cn = 2.0 * beta * math.sqrt(m_eff * kn * length)
        sv = -cn * vn / length
        if sn + sv < 0.0:
            sv = -sn
    return sv


@njit(cache=True)
def _store_sums(
    acc, friction, viscous, max_ovl_size, max_ovl_len, sum_force, n_active, openings,
    n_closed, slide_friction, slide_capacity, slide_n,
):  # fmt: skip
    """Book the contact loop's sums into the accumulators ``acc`` (N_ACC,)."""
    acc[A_FRICTION] += friction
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


@njit(cache=True)
def contact_forces(n, contacts, state, blocks, laws, cfg, bonds):
    """Tractions of all contacts and their resultant forces and moments on the blocks.

    Parameters
    ----------
    n : int
        Number of contacts (rows of ``contacts``).
    contacts : tuple
        (cint, cgeo, chist, cflag) of this step's detection (:mod:`rockdem.core.layout`); the
        history is updated, the forces CG_FX, CG_FY (N/m) written.
    state : tuple
        :func:`~rockdem.solvers.dem.state.pack_state`. Reads x(t), v(t − Δt/2) and Δt
        (``sim[S_DT]``; Δus = (v_rel · t) Δt); writes ``frc`` (zeroed here: [Fx, Fy, M] from
        the contacts), ``chat[:, CH_TOUCH]`` (1 for every block with a closed contact) and
        ``acc`` (friction dissipation, contact damping, openings and the sliding-friction sums
        added; overlap ratios, mean contact force and closed-contact count written).
    blocks : tuple
        :func:`~rockdem.solvers.dem.state.pack_blocks` (masses, kinds, sizes).
    laws : tuple
        :func:`~rockdem.solvers.dem.state.pack_laws`.
    cfg : (N_CFG,) settings
        ``C_NORMAL_DAMPING``: normal contact damping β as a fraction of critical (0: none, the
        loop then skips it); ``C_LOCK`` ≠ 0: friction locked (the settle of
        :meth:`DemSolver.equilibrate`); ``C_TOL``: the detection tolerance (a lifted face
        turns into a corner over half of it); ``C_FACES`` ≠ 0: face contacts share a spring bed
        (off in scenes with bonds).
    bonds : tuple
        Bond tuple (rockdem.solvers.rbsm.cells): contacts of a block pair whose bond still
        carries the face are skipped (no force, state -1, marked failed: when the bond retires
        the contact takes over with its residual strength; the spring energy it starts with is
        the bond hand-over energy of the ledger).

    Returns
    -------
    int
        -1 when fine, else the contact index whose joint is missing (NO_LAW) — encoded as
        index — or ``-2 - index`` when a law returned NaN.
    """
    cint, cgeo, chist, cflag = contacts
    sim, _isim, acc, pos, vel, _vmid, frc, _ref, _pos0, _world, chat = state
    (
        mass3, _inv_m, kind, _radius, size, _piece_block, _offsets, _body, _rounding,
        _edge_joint, _material, _piece_free, _is_large, _pad,
    ) = blocks  # fmt: skip
    _pair_joint, joint_law, params = laws
    dt = sim[S_DT]
    beta = cfg[C_NORMAL_DAMPING]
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
            saved = _lock_save(chist, cflag, c)
        d = update_traction(law, params[j], chist, cflag, c, overlap, dus, dt, length)
        if d != d:
            return -2 - c
        if locked and cflag[c, CF_STATE] == STATE_SLIP:
            _lock_restore(chist, cflag, c, saved, params[j, 1] * dus)
            d = 0.0
        friction += d * length
        if handed:
            handover += length * elastic_energy_density(
                law, params[j], chist[c, CH_SN], chist[c, CH_TS]
            )
        sn = chist[c, CH_SN]
        ts = chist[c, CH_TS]
        if cflag[c, CF_STATE] > 0:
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
            sv = _viscous_stress(
                mass3[a, 0], mass3[b, 0], kind[a], kind[b], beta, params[j, 0], length, sn, vn
            )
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
    if has_bonds:
        bonds[RK.B_HANDOVER][0] = handover
        # bond_step adds its points' forces: the mean force is the contacts' and bonds' together
        # (a fully bonded model has no active contact; its ratio would be infinite).
        bonds[RK.B_HANDOVER][1] = sum_force
        bonds[RK.B_HANDOVER][2] = n_active
    _store_sums(
        acc, friction, viscous, max_ovl_size, max_ovl_len, sum_force, n_active, openings,
        n_closed, slide_friction, slide_capacity, slide_n,
    )  # fmt: skip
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
