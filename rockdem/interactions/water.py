"""Hydrostatic water pressure below a static phreatic surface, on the faces of rigid blocks.

The idealisation (Hoek & Bray's, generalised): a phreatic surface z_w(x), piecewise linear
through the scene's points (constant beyond the first and last), and on every face of every
free block the pressure

    p(x, z) = γw max(0, z_w(x) − z)            (Pa; z = y, the vertical coordinate)

It is the pressure of still water below a horizontal surface and, below a sloping one, the
Dupuit-type assumption of the limit-equilibrium methods: the head is the height of the water
table above the point, whatever the flow. Nothing here solves for seepage; joints are not
checked to be connected to the water table, and a face is loaded whether or not water could
reach it (in a block model every face is a joint face or the ground surface). Blocks that are
fixed or driven get no water force (the water on fixed rock is irrelevant to the motion; a
driven block follows its table).

Each block's outline is loaded: the force on an edge element dl with outward normal n is
−p n dl. Along an edge the head h(s) = z_w(x(s)) − z(s) is linear between the polyline's kinks
and the point where it changes sign, so the edge is split there and each part integrated in
closed form (a trapezoidal load: resultant γw l (h0 + h1)/2 at the fraction
(h0 + 2 h1) / (3 (h0 + h1)) of the part, from its first end). The block receives the sum of the
forces and of their moments about its centroid. The contacts then carry the effective stress
σ' = σ − p: the water load is part of what the contact springs balance.

Potential (energy ledger). For a pressure field fixed in space, the force and moment on a
rigid block derive from Φ(q) = ∫_block p dA (J/m): F = −∂Φ/∂x_c, M = −∂Φ/∂θ (move the region of
integration). By the divergence theorem, with P(x, z) = −½ γw max(0, z_w(x) − z)² (∂P/∂z = p),

    Φ = ∮ P n_z dl = −½ γw Σ_edges n_z ∫ max(0, h)² dl,

again exact per part: ∫ h² dl = l (h0² + h0 h1 + h1²) / 3. The ledger books Φ(t) − Φ(0) as the
water's potential energy. Checks: a block fully below a horizontal surface gets the buoyancy
γw × area, upward, through its centroid; Hoek & Bray's planar block with the surface from the
crack's water level to the toe gets U = ½ γw zw A on the plane and V = ½ γw zw² in the crack.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

FREE = 0  # rockdem.geometry.blocks.FREE


@njit(cache=True)
def surface_height(xs, zs, x):
    """z_w(x) (m) of the phreatic polyline (xs strictly increasing; constant beyond its ends)."""
    n = xs.shape[0]
    if x <= xs[0]:
        return zs[0]
    if x >= xs[n - 1]:
        return zs[n - 1]
    lo = 0
    hi = n - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if xs[mid] <= x:
            lo = mid
        else:
            hi = mid
    w = (x - xs[lo]) / (xs[hi] - xs[lo])
    return zs[lo] + w * (zs[hi] - zs[lo])


@njit(cache=True)
def part_resultant(gamma, ax, ay, bx, by, ha, hb, nx, ny):
    """Resultant of the trapezoidal load on a straight part (ax, ay)–(bx, by) with linear head
    ha, hb >= 0 (m) and outward normal (nx, ny): shared by the DEM and DDA water loads.

    Returns
    -------
    (loaded, length, px, py, fx, fy)
        ``loaded`` False for a part of zero length or head (nothing else is then meaningful);
        the part's length (m), its centre of pressure P (m, at the fraction
        (ha + 2 hb) / (3 (ha + hb)) from the first end) and the force −R n (N/m),
        R = γw l (ha + hb) / 2.
    """
    lx = bx - ax
    ly = by - ay
    length = math.sqrt(lx * lx + ly * ly)
    hsum = ha + hb
    if length == 0.0 or hsum <= 0.0:
        return False, length, 0.0, 0.0, 0.0, 0.0
    resultant = gamma * length * 0.5 * hsum
    xi = (ha + 2.0 * hb) / (3.0 * hsum)
    px = ax + xi * lx
    py = ay + xi * ly
    return True, length, px, py, -resultant * nx, -resultant * ny


@njit(cache=True)
def wet_span(xs, zs, x0, y0, dx, dy, sa, sb):
    """The wet part of the edge (x0, y0) + s (dx, dy), sa <= s <= sb, where z_w is linear
    (no kink of the polyline inside): shared by the DEM and DDA water loads.

    Returns
    -------
    (wet, ax, ay, bx, by, ha, hb)
        ``wet`` False when the span is dry (head <= 0 at both ends); else the wet part's ends
        (m) and heads (m, >= 0): the whole span, or the side where the head is positive up to
        the point where it changes sign.
    """
    ax = x0 + sa * dx
    ay = y0 + sa * dy
    bx = x0 + sb * dx
    by = y0 + sb * dy
    ha = surface_height(xs, zs, ax) - ay
    hb = surface_height(xs, zs, bx) - by
    if ha <= 0.0 and hb <= 0.0:
        return False, ax, ay, bx, by, ha, hb
    if ha >= 0.0 and hb >= 0.0:
        return True, ax, ay, bx, by, ha, hb
    # The head changes sign at w in (0, 1): only the wet side is loaded.
    w = ha / (ha - hb)
    mx = ax + w * (bx - ax)
    my = ay + w * (by - ay)
    if ha > 0.0:
        return True, ax, ay, mx, my, ha, 0.0
    return True, mx, my, bx, by, 0.0, hb


@njit(cache=True)
def _span(gamma, xs, zs, x0, y0, dx, dy, sa, sb, nx, ny, cx, cy):
    """Load of the edge between parameters sa < sb (no kink inside): (fx, fy, m, phi) — force
    (N/m), moment about (cx, cy) (N·m/m) and potential (J/m) of its wet part."""
    wet, ax, ay, bx, by, ha, hb = wet_span(xs, zs, x0, y0, dx, dy, sa, sb)
    if not wet:
        return 0.0, 0.0, 0.0, 0.0
    loaded, length, px, py, fx, fy = part_resultant(gamma, ax, ay, bx, by, ha, hb, nx, ny)
    if not loaded:
        return 0.0, 0.0, 0.0, 0.0
    m = (px - cx) * fy - (py - cy) * fx
    phi = -0.5 * gamma * ny * length * (ha * ha + ha * hb + hb * hb) / 3.0
    return fx, fy, m, phi


@njit(cache=True)
def edge_frame(x0, y0, x1, y1):
    """(dx, dy, length, nx, ny) of the edge (x0, y0) → (x1, y1) of a counter-clockwise outline:
    its direction (m), length (m) and outward unit normal (dy, −dx) / length (0 for a
    zero-length edge, which carries no load). Shared by the DEM and DDA water loads."""
    dx = x1 - x0
    dy = y1 - y0
    length = math.sqrt(dx * dx + dy * dy)
    if length == 0.0:
        return dx, dy, length, 0.0, 0.0
    return dx, dy, length, dy / length, -dx / length


@njit(cache=True)
def next_kink(xs, x0, dx, sa, i):
    """End of the next span of the edge x0 + s dx that starts at parameter ``sa``: the next
    kink of the polyline (xs) strictly inside (sa, 1), visiting the kinks in the order the edge
    runs through them from the ``i``-th on; 1.0 (the edge's end) when none is left. Returns
    (index to continue from, span end). Shared by the DEM and DDA water loads."""
    n = xs.shape[0]
    if dx != 0.0:
        for j in range(i, n):
            k = j if dx > 0.0 else n - 1 - j
            s = (xs[k] - x0) / dx
            if sa < s < 1.0:
                return j + 1, s
    return n, 1.0


@njit(cache=True)
def edge_water(gamma, xs, zs, x0, y0, x1, y1, cx, cy):
    """Water load on the edge (x0, y0) → (x1, y1) of a counter-clockwise outline.

    Parameters
    ----------
    gamma : float
        γw (N/m³).
    xs, zs : (n_points,) float64
        Phreatic polyline (m).
    x0, y0, x1, y1 : float
        Edge ends (m); the block lies to the left of the edge (outward normal (dy, −dx)/L).
    cx, cy : float
        Moment centre (m), the block's centroid.

    Returns
    -------
    (fx, fy, m, phi) : force (N/m), moment (N·m/m), potential contribution (J/m).
    """
    dx, dy, length, nx, ny = edge_frame(x0, y0, x1, y1)
    fx = 0.0
    fy = 0.0
    m = 0.0
    phi = 0.0
    if length == 0.0:
        return fx, fy, m, phi
    sa, i = 0.0, 0
    while sa < 1.0:
        i, sb = next_kink(xs, x0, dx, sa, i)
        a, b, c, d = _span(gamma, xs, zs, x0, y0, dx, dy, sa, sb, nx, ny, cx, cy)
        fx += a
        fy += b
        m += c
        phi += d
        sa = sb
    return fx, fy, m, phi


@njit(cache=True)
def water_loads(pos, kind, radius, outline_offsets, outline_body, xs, zs, gamma, zmax, frc):
    """Add the water force and moment of every free block to ``frc``; return Φ (J/m).

    Parameters
    ----------
    pos : (n_blocks, 3) float64
        [x, y, θ] of the centroids (m, rad).
    kind : (n_blocks,) int8 ; radius : (n_blocks,) float64
        Block kinds; largest centroid-to-vertex distance (m), to skip dry blocks cheaply.
    outline_offsets : (n_blocks + 1,) int64 ; outline_body : (n_outline, 2) float64
        Counter-clockwise outlines in the body frame (m).
    xs, zs : (n_points,) float64 ; gamma : float ; zmax : float
        Phreatic polyline (m), γw (N/m³) and the polyline's highest z (m).
    frc : (n_blocks, 3) float64, in/out
        [Fx, Fy, M] (N/m, N·m/m); the water load is added.
    """
    phi = 0.0
    for b in range(pos.shape[0]):
        if kind[b] != FREE or pos[b, 1] - radius[b] >= zmax:
            continue
        c = math.cos(pos[b, 2])
        s = math.sin(pos[b, 2])
        cx = pos[b, 0]
        cy = pos[b, 1]
        k0 = outline_offsets[b]
        k1 = outline_offsets[b + 1]
        fx = 0.0
        fy = 0.0
        m = 0.0
        px = cx + c * outline_body[k1 - 1, 0] - s * outline_body[k1 - 1, 1]
        py = cy + s * outline_body[k1 - 1, 0] + c * outline_body[k1 - 1, 1]
        for k in range(k0, k1):
            qx = cx + c * outline_body[k, 0] - s * outline_body[k, 1]
            qy = cy + s * outline_body[k, 0] + c * outline_body[k, 1]
            a, bb, cc, d = edge_water(gamma, xs, zs, px, py, qx, qy, cx, cy)
            fx += a
            fy += bb
            m += cc
            phi += d
            px = qx
            py = qy
        frc[b, 0] += fx
        frc[b, 1] += fy
        frc[b, 2] += m
    return phi


def polygon_water(vertices, surface, unit_weight=9810.0, centre=None):
    """Water load on one polygon (Python entry point for checks and limit-equilibrium use).

    Parameters
    ----------
    vertices : array_like, shape (n, 2)
        Outline (m), either orientation.
    surface : array_like, shape (n_points, 2)
        Phreatic polyline [[x, z], ...] (m), x strictly increasing.
    unit_weight : float
        γw (N/m³).
    centre : array_like, shape (2,), optional
        Moment centre (m); default the polygon's area centroid.

    Returns
    -------
    dict
        ``force`` (2,) N/m, ``moment`` N·m/m about ``centre``, ``potential`` Φ = ∫ p dA (J/m)
        and ``edges``: (n, 2) force on each edge (edge k from vertex k to k+1, in the given
        order).
    """
    v = np.asarray(vertices, dtype=np.float64)
    sf = np.asarray(surface, dtype=np.float64)
    if v.ndim != 2 or v.shape[1] != 2 or len(v) < 3:
        raise ValueError(f"vertices has shape {v.shape}; expected (n >= 3, 2)")
    if sf.ndim != 2 or sf.shape[1] != 2 or len(sf) < 2 or np.any(np.diff(sf[:, 0]) <= 0):
        raise ValueError("surface must be (n >= 2, 2) points with strictly increasing x")
    x, y = v[:, 0], v[:, 1]
    area2 = float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
    order = np.arange(len(v)) if area2 > 0 else np.arange(len(v))[::-1]
    if centre is None:
        cr = x * np.roll(y, -1) - np.roll(x, -1) * y
        centre = np.array(
            [np.sum((x + np.roll(x, -1)) * cr), np.sum((y + np.roll(y, -1)) * cr)]
        ) / (3.0 * area2)
    cx, cy = (float(c) for c in centre)
    xs = np.ascontiguousarray(sf[:, 0])
    zs = np.ascontiguousarray(sf[:, 1])
    total = np.zeros(4)
    edges = np.zeros((len(v), 2))
    for i in range(len(v)):
        p, q = v[order[i]], v[order[(i + 1) % len(v)]]
        r = edge_water(float(unit_weight), xs, zs, p[0], p[1], q[0], q[1], cx, cy)
        total += r
        # Edge index in the caller's order: CCW edge i is order[i] → order[i+1]; reversed rings
        # run the caller's edge order[i+1] → order[i], i.e. caller edge order[i+1].
        edges[order[i] if area2 > 0 else order[(i + 1) % len(v)]] = r[:2]
    return {
        "force": total[:2].copy(),
        "moment": float(total[2]),
        "potential": float(total[3]),
        "edges": edges,
    }
