"""The parts of the static RBSM's event-by-event path that need no solver state.

Per Gauss point (arrays of shape (np,)): the failure index of a stress state and the first
crossing of the strength envelope along a linear stress path; per driven block: the prescribed
displacement u(t) = ∫₀ᵗ v dt of its velocity table. Stresses in Pa, compression positive;
``ft`` tensile strength (Pa), ``c`` cohesion (Pa), ``tan_phi`` friction coefficient (–).
"""

from __future__ import annotations

import numpy as np


def failure_index(sn, ts, ft, c, tan_phi):
    """max(−σn/ft, (|τ| − σn tan φ)/c): ≥ 1 means the point's strength is exceeded."""
    with np.errstate(divide="ignore", invalid="ignore"):
        it = np.where(ft > 0.0, -sn / ft, np.where(sn < 0.0, np.inf, 0.0))
        excess = np.abs(ts) - sn * tan_phi
        ish = np.where(
            np.isinf(c), 0.0, np.where(c > 0.0, excess / c, np.where(excess > 0, np.inf, 0.0))
        )
    return np.maximum(np.nan_to_num(it, nan=0.0), np.nan_to_num(ish, nan=0.0))


def first_crossing(s0, t0, s1, t1, ft, c, tan_phi):
    """Fraction η ∈ [0, ∞) of the linear path (s0, t0) → (s1, t1) at which each point first
    reaches its tension cut-off or Mohr–Coulomb envelope (inf: never on this line)."""
    ds = s1 - s0
    dt = t1 - t0
    eta = np.full(len(s0), np.inf)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        m = (ds < 0.0) & np.isfinite(ft)
        e = np.where(m, (-ft - s0) / ds, np.inf)
        eta = np.minimum(eta, np.where(m, np.maximum(e, 0.0), np.inf))
        fin = np.isfinite(c)
        for s in (1.0, -1.0):
            den = s * dt - ds * tan_phi
            num = c + s0 * tan_phi - s * t0
            m = fin & (den > 0.0)
            e = np.where(m, num / den, np.inf)
            eta = np.minimum(eta, np.where(m, np.maximum(e, 0.0), np.inf))
    return eta


def velocity_displacement(tab: np.ndarray, t: float) -> np.ndarray:
    """∫₀ᵗ v dt of a piecewise-linear velocity table [[t, vx, vy], ...] (ends held), exact."""
    times = tab[:, 0]
    inner = times[(times > min(0.0, t)) & (times < max(0.0, t))]
    knots = np.unique(np.concatenate([[0.0, t], inner]))
    vx = np.interp(knots, times, tab[:, 1])
    vy = np.interp(knots, times, tab[:, 2])
    dk = np.diff(knots)
    d = np.array([np.sum(0.5 * (vx[1:] + vx[:-1]) * dk), np.sum(0.5 * (vy[1:] + vy[:-1]) * dk)])
    return d if t >= 0.0 else -d
