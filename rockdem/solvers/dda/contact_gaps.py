"""DDA contact geometry: gaps, their gradients and the penalty of each contact.

At the step start every contact's relative geometry is taken from the body-frame cores and the
blocks' deformation gradients (:func:`contact_geometry`: Shi's linearisation, tolerances,
penalties, initial states); after each solve the gap is re-evaluated exactly on the geometry
the update will produce (:func:`exact_gap`). The formulation is in the module docstring of
:mod:`rockdem.solvers.dda.contacts`, which also holds the column layout.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from rockdem.core.layout import (
    CF_STATE,
    CG_NX,
    CG_NY,
    CI_BLOCK_A,
    CI_BLOCK_B,
    CI_FEATURE,
    CI_KIND,
    CI_PAIR,
    CI_VERTEX,
    KIND_EDGE,
)
from rockdem.solvers.dda.blocks import (
    BS_UX,
    BS_UY,
    body_to_current,
    stretch_minus_identity,
    t_row,
)
from rockdem.solvers.dda.contacts import (
    CH_DDA_SGN,
    CS_CODE0,
    CS_UA,
    CS_UB,
    CW_EX,
    CW_EY,
    CW_GA,
    CW_GA0,
    CW_GAP0,
    CW_GB,
    CW_GB0,
    CW_KIND,
    CW_P,
    CW_PLIM,
    CW_RND,
    CW_RSUM,
    CW_SA,
    CW_SB,
    CW_TOL,
    CW_UX0,
    CW_UY0,
    CW_XA,
    CW_XAS,
    CW_XB,
    CW_XBS,
    CW_YA,
    CW_YAS,
    CW_YB,
    CW_YBS,
    LOCKED,
    OPEN,
    PRECISION_ULPS,
    SLIDE_NEG,
    SLIDE_POS,
)


@njit(cache=True)
def _two_sum(a, b):
    """a + b and its exact rounding error (Knuth)."""
    s = a + b
    bb = s - a
    return s, (a - (s - bb)) + (b - bb)


@njit(cache=True)
def _rel(ca, cb, xb, xa, du):
    """(ca − cb) − xb + xa + du with compensated sums: the relative position of two contact
    points from their blocks' initial centroids ca, cb, their offsets xa, xb from the centroids
    and the difference du of the blocks' displacements, exact to a few ulps of the result."""
    s1, e1 = _two_sum(ca, -cb)
    s2, e2 = _two_sum(s1, -xb)
    s3, e3 = _two_sum(s2, xa)
    s4, e4 = _two_sum(s3, du)
    return s4 + (e1 + e2 + e3 + e4)


@njit(cache=True)
def contact_geometry(
    nc, cur, shape, blocks, weight_scale, pfac, tol_scale, pen_ratio, first_step, cw, cs
):
    """Gradients, tolerances and initial states of all contacts at the start of a step.

    Parameters
    ----------
    nc : int
        Number of contacts (the first ``nc`` rows of every array).
    cur : tuple
        The current contact arrays (cint, cgeo, chist, cflag) (rockdem.core.layout).
    shape : tuple
        (core_body (nv, 2) m: body-frame core vertices, vertex_offsets (np + 1,) int64: CSR of
        the pieces' vertices, rounding (np,) m: rounding radius of each piece).
    blocks : tuple
        (bs (nb, N_BS): block states, pos0 (nb, 2) m: initial centroids, uidx (nb,) int64:
        unknown index of each block (-1: fixed or driven), size (nb,) m: block size √area,
        young (nb,) Pa: Young's modulus (0 where none: rigid fixed blocks), mass (nb,) kg per m:
        block masses).
    weight_scale : float
        |g| (m/s², 0: no gravity, no precision guard).
    pfac : float
        Penalty factor: the contact's penalty is pfac × the larger modulus of its two blocks.
    tol_scale : float
        Open–close tolerance per unit block size (the contact's tolerance is tol_scale × the
        smaller block size, plus a round-off floor).
    pen_ratio : float
        Penetration limit per unit block size.
    first_step : bool
        Contacts touching (gap ≤ tol) at the first step start locked (born intact).
    cw : (C, N_CW) float64 out ; cs : (C, N_CS) int64 out
        Contact work rows (rockdem.solvers.dda.contacts).

    Returns
    -------
    int
        The number of contacts whose penalty the precision guard lowered.
    """
    cint, cgeo, chist, cflag = cur
    core_body, vertex_offsets, rounding = shape
    bs, pos0, uidx, size, young, mass = blocks
    n_pieces = vertex_offsets.shape[0] - 1
    ga = np.empty(6)
    gb = np.empty(6)
    jac = np.empty(12)
    zero6 = np.zeros(6)
    capped = 0
    for c in range(nc):
        a = cint[c, CI_BLOCK_A]
        b = cint[c, CI_BLOCK_B]
        v = cint[c, CI_VERTEX]
        f = cint[c, CI_FEATURE]
        code = cint[c, CI_PAIR]
        lo = code // n_pieces
        hi = code - lo * n_pieces
        if vertex_offsets[lo] <= v < vertex_offsets[lo + 1]:
            pa = lo
            pb = hi
        else:
            pa = hi
            pb = lo
        ra = rounding[pa]
        rb = rounding[pb]
        # Relative geometry from the body-frame cores and the deformation gradients, the
        # centroid offset taken with a compensated difference: gaps keep their digits far
        # from the world origin and between blocks of very different sizes.
        xa_c, ya_c = body_to_current(bs, a, core_body[v, 0], core_body[v, 1])
        if cint[c, CI_KIND] == KIND_EDGE:
            b0 = vertex_offsets[pb]
            nbv = vertex_offsets[pb + 1] - b0
            f2 = b0 + (f - b0 + 1) % nbv
            xb, yb = body_to_current(bs, b, core_body[f, 0], core_body[f, 1])
            ex, ey = body_to_current(
                bs, b, core_body[f2, 0] - core_body[f, 0], core_body[f2, 1] - core_body[f, 1]
            )
            ln = math.sqrt(ex * ex + ey * ey)
            nx = ey / ln
            ny = -ex / ln
            # B's surface edge: the core edge offset by r_B (a material line of B), the offset
            # stretched with B (the surface of F (core ⊕ disc)); A's arc centre likewise sits
            # r_A from A's stretched surface (stretch_minus_identity: consistent with the
            # solve, which moves the surface points with the strain).
            xb += rb * nx
            yb += rb * ny
            if uidx[b] >= 0:
                ox, oy = stretch_minus_identity(bs, b, rb * nx, rb * ny)
                xb += ox
                yb += oy
            if uidx[a] >= 0:
                ox, oy = stretch_minus_identity(bs, a, ra * nx, ra * ny)
                xa_c -= ox
                ya_c -= oy
            cw[c, CW_XB] = xb
            cw[c, CW_YB] = yb
            cw[c, CW_XBS] = xb
            cw[c, CW_YBS] = yb
            cw[c, CW_EX] = ex
            cw[c, CW_EY] = ey
            cw[c, CW_RSUM] = ra
            cw[c, CW_KIND] = 0.0
            ux = _rel(pos0[a, 0], pos0[b, 0], xb, xa_c, bs[a, BS_UX] - bs[b, BS_UX])
            uy = _rel(pos0[a, 1], pos0[b, 1], yb, ya_c, bs[a, BS_UY] - bs[b, BS_UY])
            dist = (ux * ey - uy * ex) / ln + rb
        else:
            xb, yb = body_to_current(bs, b, core_body[f, 0], core_body[f, 1])
            for _ in range(2):
                # (second pass: the arc centres of the stretched surfaces, see corner–edge)
                ux = _rel(pos0[a, 0], pos0[b, 0], xb, xa_c, bs[a, BS_UX] - bs[b, BS_UX])
                uy = _rel(pos0[a, 1], pos0[b, 1], yb, ya_c, bs[a, BS_UY] - bs[b, BS_UY])
                dist = math.sqrt(ux * ux + uy * uy)
                if dist > 0.0:
                    nx = ux / dist
                    ny = uy / dist
                else:
                    nx = cgeo[c, CG_NX]
                    ny = cgeo[c, CG_NY]
                if _ == 1 or (uidx[a] < 0 and uidx[b] < 0):
                    break
                if uidx[b] >= 0:
                    ox, oy = stretch_minus_identity(bs, b, rb * nx, rb * ny)
                    xb += ox
                    yb += oy
                if uidx[a] >= 0:
                    ox, oy = stretch_minus_identity(bs, a, ra * nx, ra * ny)
                    xa_c -= ox
                    ya_c -= oy
            cw[c, CW_XB] = xb
            cw[c, CW_YB] = yb
            cw[c, CW_XBS] = xb + rb * nx
            cw[c, CW_YBS] = yb + rb * ny
            cw[c, CW_RSUM] = ra + rb
            cw[c, CW_KIND] = 1.0
        cw[c, CW_UX0] = ux
        cw[c, CW_UY0] = uy
        cw[c, CW_XA] = xa_c
        cw[c, CW_YA] = ya_c
        cw[c, CW_XAS] = xa_c - ra * nx
        cw[c, CW_YAS] = ya_c - ra * ny
        smin = min(size[a], size[b])
        big_b = abs(xb) + abs(yb) if uidx[b] >= 0 else 0.0
        cw[c, CW_RND] = 4e-16 * (abs(ux) + abs(uy) + abs(xa_c) + abs(ya_c) + big_b + smin)
        # Gradients at the start (the exact gap's, at D = 0: Shi's linearisation).
        exact_gap(c, cw, zero6, zero6, True, ga, gb, jac)
        for k in range(6):
            cw[c, CW_GA + k] = ga[k]
            cw[c, CW_GB + k] = gb[k]
            cw[c, CW_GA0 + k] = ga[k]
            cw[c, CW_GB0 + k] = gb[k]
        gap = dist - ra - rb
        cw[c, CW_GAP0] = gap
        # Shear: relative displacement along t of the two surface points in contact (B's is
        # the foot of A's arc centre on B's surface edge, or B's corner surface point).
        if cint[c, CI_KIND] == KIND_EDGE:
            w = (ux * ex + uy * ey) / (ln * ln)
            bpx = xb + w * ex
            bpy = yb + w * ey
        else:
            bpx = cw[c, CW_XBS]
            bpy = cw[c, CW_YBS]
        tx = -ny
        ty = nx
        t_row(xa_c - ra * nx, ya_c - ra * ny, tx, ty, ga)
        t_row(bpx, bpy, -tx, -ty, gb)
        for k in range(6):
            cw[c, CW_SA + k] = ga[k]
            cw[c, CW_SB + k] = gb[k]
        p_c = pfac * max(young[a], young[b])
        m = min(mass[a] if uidx[a] >= 0 else math.inf, mass[b] if uidx[b] >= 0 else math.inf)
        if weight_scale > 0.0:
            # Precision guard: the penetration under the lighter block's weight must span many
            # ulps of the gap, or the contact force is round-off (a 1 mm block 500 m from its
            # neighbour's reference point would see its weight resolved to ~50 %).
            mag = abs(ux) + abs(uy) + abs(xa_c) + abs(ya_c) + abs(xb) + abs(yb) + smin
            cap = m * weight_scale / (PRECISION_ULPS * 2.2e-16 * mag)
            if cap < p_c:
                p_c = cap
                capped += 1
        cw[c, CW_P] = p_c
        # Open–close band in force terms: OCI_FORCE_BAND × E × size, at most 1e-3 of the lighter
        # block's weight; as a gap it is band / p plus a round-off floor.
        band = tol_scale * pfac * max(young[a], young[b]) * smin
        if weight_scale > 0.0:
            band = min(band, 1e-3 * m * weight_scale)
        cw[c, CW_TOL] = band / p_c + 0.1 * cw[c, CW_RND]
        cw[c, CW_PLIM] = pen_ratio * smin
        cs[c, CS_UA] = uidx[a]
        cs[c, CS_UB] = uidx[b]
        st = cflag[c, CF_STATE]
        if st == 0:
            tol = cw[c, CW_TOL]
            closed = gap < -tol or (first_step and gap <= tol)
            cs[c, CS_CODE0] = LOCKED if closed else OPEN
        elif st == 1:
            cs[c, CS_CODE0] = LOCKED
        else:
            cs[c, CS_CODE0] = SLIDE_POS if chist[c, CH_DDA_SGN] >= 0.0 else SLIDE_NEG
    return capped


@njit(cache=True)
def _delta(d, xc, yc, xs, ys, exact):
    """Displacement over the step of a rounded contact point: d0 + (R(r0) − I) Xc + E Xs, with
    Xc its arc centre (a rounded corner's gap does not change when it turns about it) and Xs
    its surface point (the strain acts with the surface's lever arm); R − I → r0 J without the
    exact-rotation update. cos r0 − 1 is taken as −2 sin²(r0/2) (no cancellation)."""
    r0 = d[2]
    if exact:
        si = math.sin(r0)
        h = math.sin(0.5 * r0)
        cm = -2.0 * h * h
    else:
        si = r0
        cm = 0.0
    return (
        d[0] + cm * xc - si * yc + d[3] * xs + 0.5 * d[5] * ys,
        d[1] + si * xc + cm * yc + d[4] * ys + 0.5 * d[5] * xs,
    )


@njit(cache=True)
def _dpoint(d, xc, yc, xs, ys, exact, translate, out):
    """∂/∂D of :func:`_delta` (2 × 6, row-major into ``out`` (12,)); ``translate = False`` for
    a vector (no translation columns)."""
    for k in range(12):
        out[k] = 0.0
    if exact:
        co = math.cos(d[2])
        si = math.sin(d[2])
        out[2] = -si * xc - co * yc
        out[8] = co * xc - si * yc
    else:
        out[2] = -yc
        out[8] = xc
    if translate:
        out[0] = 1.0
        out[7] = 1.0
    out[3] = xs
    out[5] = 0.5 * ys
    out[10] = ys
    out[11] = 0.5 * xs


@njit(cache=True)
def exact_gap(c, cw, da, db, exact, ga, gb, jac):
    """Gap of contact c (m) after the blocks move by their step increments as the update will
    move them, and its gradients ``ga``, ``gb`` (6,) with respect to D_A, D_B there.

    The relative vector u = A's arc centre − B's reference point is its start value plus the
    two points' displacements (:func:`_delta`), so no world coordinate enters. Corner–edge:
    distance of A's arc centre from B's surface edge line (the edge vector moved with B, its
    length re-measured) − r_A; corner–corner: |u| − r_A − r_B. ``jac`` (12,) is work space. At
    D = 0 the gradients are Shi's linearisation with the strain columns at the surfaces.
    """
    dax, day = _delta(da, cw[c, CW_XA], cw[c, CW_YA], cw[c, CW_XAS], cw[c, CW_YAS], exact)
    dbx, dby = _delta(db, cw[c, CW_XB], cw[c, CW_YB], cw[c, CW_XBS], cw[c, CW_YBS], exact)
    ux = cw[c, CW_UX0] + dax - dbx
    uy = cw[c, CW_UY0] + day - dby
    if cw[c, CW_KIND] != 0.0:
        dist = math.sqrt(ux * ux + uy * uy)
        nx = ux / dist
        ny = uy / dist
        _dpoint(da, cw[c, CW_XA], cw[c, CW_YA], cw[c, CW_XAS], cw[c, CW_YAS], exact, True, jac)
        for k in range(6):
            ga[k] = nx * jac[k] + ny * jac[6 + k]
        _dpoint(db, cw[c, CW_XB], cw[c, CW_YB], cw[c, CW_XBS], cw[c, CW_YBS], exact, True, jac)
        for k in range(6):
            gb[k] = -(nx * jac[k] + ny * jac[6 + k])
        return dist - cw[c, CW_RSUM]
    e0x = cw[c, CW_EX]
    e0y = cw[c, CW_EY]
    dex, dey = _delta(db, e0x, e0y, e0x, e0y, exact)
    ex = e0x + dex - db[0]
    ey = e0y + dey - db[1]
    ln = math.sqrt(ex * ex + ey * ey)
    delta = ux * ey - uy * ex
    # ∂dist/∂u = n; ∂dist/∂e = (−uy, ux)/l − Δ e / l³.
    nx = ey / ln
    ny = -ex / ln
    gex = -uy / ln - delta * ex / ln**3
    gey = ux / ln - delta * ey / ln**3
    _dpoint(da, cw[c, CW_XA], cw[c, CW_YA], cw[c, CW_XAS], cw[c, CW_YAS], exact, True, jac)
    for k in range(6):
        ga[k] = nx * jac[k] + ny * jac[6 + k]
    _dpoint(db, cw[c, CW_XB], cw[c, CW_YB], cw[c, CW_XBS], cw[c, CW_YBS], exact, True, jac)
    for k in range(6):
        gb[k] = -(nx * jac[k] + ny * jac[6 + k])
    _dpoint(db, e0x, e0y, e0x, e0y, exact, False, jac)
    for k in range(6):
        gb[k] += gex * jac[k] + gey * jac[6 + k]
    return delta / ln - cw[c, CW_RSUM]
