"""Single-joint laboratory tests driven through the solvers' own compiled law update.

Every step calls :func:`rockdem.laws.dispatch.update_traction` — the function the DEM contact
loop calls — on a one-row contact history, so a laboratory curve *is* the law as the solvers see
it. The normal condition is enforced by solving for the overlap each step:

* constant normal load (CNL): the law's normal stress after the update equals σn0;
* constant normal stiffness (CNS, ``normal_stiffness`` = K in Pa/m): σn = σn0 + K v, with v the
  normal displacement (dilation, opening positive) since the start of shearing.

The overlap is found by a safeguarded Newton iteration on the law's normal response, using the
law's own tangent (:func:`rockdem.laws.dispatch.tangent_stiffness`) as the slope: each trial
restores the contact row, updates it at the trial overlap and compares σn with the target (the
normal stress of every law is a function of the overlap for a given state, so 1–3 trials
suffice). It stops when σn is within 1e-12 of the target or the overlap is bracketed to its
floating-point resolution (a tiny σn on a much dilated joint: σn = kn (un + u_dil) with
un ≈ −u_dil). The accepted trial's state is the new state.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from rockdem.core.errors import SceneError
from rockdem.core.layout import CF_FAILED, CF_STATE, CH_SN, CH_TS, CH_US, N_CFLAG, N_CHIST
from rockdem.laws import STATE_WIDTH, JointLaw, get_law
from rockdem.laws.dispatch import (
    elastic_energy_density,
    hydraulic_aperture,
    tangent_stiffness,
    update_traction,
)

# Columns of the compiled driver's output rows.
O_US, O_TAU, O_SIG, O_OV, O_T, O_DISS, O_WORK, O_ELASTIC, O_E, O_EH, O_ITER = range(11)
N_OUT = 11
MAX_ITER = 200


@njit(cache=True)
def _solve_normal(law_id, prm, chist, cflag, bh, bf, ov, dus, dt, s0, k_cns, ov_ref):
    """Overlap at which the updated normal stress meets the target; the row is left updated
    there. Returns (overlap, dissipated energy of the accepted update, trials or -1)."""
    width = chist.shape[1]
    for k in range(width):
        bh[k] = chist[0, k]
    bf[0] = cflag[0, CF_STATE]
    bf[1] = cflag[0, CF_FAILED]
    lo = -math.inf
    hi = math.inf
    d = 0.0
    for it in range(MAX_ITER):
        for k in range(width):
            chist[0, k] = bh[k]
        cflag[0, CF_STATE] = bf[0]
        cflag[0, CF_FAILED] = bf[1]
        kn_t, _, _ = tangent_stiffness(law_id, prm, chist, cflag, 0, ov)
        # the test shears along one direction of the contact plane: a one-component increment
        d = update_traction(law_id, prm, chist, cflag, 0, ov, (dus,), dt, 1.0)
        target = s0 + k_cns * (ov_ref - ov)
        r = chist[0, CH_SN] - target
        scale = abs(target) if abs(target) > 1.0 else 1.0
        # within 1e-12 of the target, or of what one ulp of the overlap changes σn by
        if abs(r) <= 1e-12 * scale + 8.9e-16 * (kn_t + k_cns) * abs(ov):
            return ov, d, it + 1
        if r > 0.0:
            hi = ov
        else:
            lo = ov
        if hi < math.inf and lo > -math.inf and hi - lo <= 4e-16 * max(abs(lo), abs(hi)):
            return ov, d, it + 1  # bracketed to the resolution of the overlap
        slope = kn_t + k_cns
        ov_new = ov - r / slope if slope > 0.0 else math.nan
        if abs(ov_new - ov) <= 4.4e-16 * abs(ov):
            return ov, d, it + 1  # the Newton step is below the overlap's resolution
        if not (lo < ov_new < hi):
            if hi == math.inf:
                ov_new = ov + max(abs(ov), 1e-9)
            elif lo == -math.inf:
                ov_new = ov - max(abs(ov), 1e-9)
            else:
                ov_new = 0.5 * (lo + hi)
        if ov_new == ov:
            return ov, d, it + 1
        ov = ov_new
    return ov, d, -1


@njit(cache=True)
def _record(law_id, prm, chist, out, state, flags, cflag, row, ov, t, diss, work, iters):
    out[row, O_US] = chist[0, CH_US]
    out[row, O_TAU] = chist[0, CH_TS]
    out[row, O_SIG] = chist[0, CH_SN]
    out[row, O_OV] = ov
    out[row, O_T] = t
    out[row, O_DISS] = diss
    out[row, O_WORK] = work
    if cflag[0, CF_STATE] != 0:
        out[row, O_ELASTIC] = elastic_energy_density(law_id, prm, chist[0, CH_SN], chist[0, CH_TS])
    else:
        out[row, O_ELASTIC] = 0.0
    e_mech, e_hyd = hydraulic_aperture(law_id, prm, chist, 0, ov)
    out[row, O_E] = e_mech
    out[row, O_EH] = e_hyd
    out[row, O_ITER] = iters
    for k in range(state.shape[1]):
        state[row, k] = chist[0, chist.shape[1] - state.shape[1] + k]
    flags[row, 0] = cflag[0, CF_STATE]
    flags[row, 1] = cflag[0, CF_FAILED]


@njit(cache=True)
def _run_shear(law_id, prm, chist, cflag, dus, dts, s0, k_cns, out, state, flags):
    bh = np.empty(chist.shape[1])
    bf = np.empty(2, np.int8)
    ov, d, it = _solve_normal(law_id, prm, chist, cflag, bh, bf, 0.0, 0.0, 0.0, s0, 0.0, 0.0)
    ov_ref = ov
    diss = 0.0
    work = 0.0
    t = 0.0
    _record(law_id, prm, chist, out, state, flags, cflag, 0, ov, t, diss, work, it)
    for k in range(dus.shape[0]):
        sig_o = chist[0, CH_SN]
        tau_o = chist[0, CH_TS]
        ov_o = ov
        ov, d, it = _solve_normal(
            law_id, prm, chist, cflag, bh, bf, ov, dus[k], dts[k], s0, k_cns, ov_ref
        )
        t += dts[k]
        diss += d
        work += 0.5 * (tau_o + chist[0, CH_TS]) * dus[k] + 0.5 * (sig_o + chist[0, CH_SN]) * (
            ov - ov_o
        )
        _record(law_id, prm, chist, out, state, flags, cflag, k + 1, ov, t, diss, work, it)


@njit(cache=True)
def _run_closure(law_id, prm, chist, cflag, targets, out, state, flags):
    bh = np.empty(chist.shape[1])
    bf = np.empty(2, np.int8)
    ov = 0.0
    for k in range(targets.shape[0]):
        ov, d, it = _solve_normal(
            law_id, prm, chist, cflag, bh, bf, ov, 0.0, 0.0, targets[k], 0.0, 0.0
        )
        _record(law_id, prm, chist, out, state, flags, cflag, k, ov, 0.0, 0.0, 0.0, it)


# --------------------------------------------------------------------------- Python API
def _law_row(law, params: dict | None, kw: dict, where: str) -> tuple[JointLaw, dict, np.ndarray]:
    jl = law if isinstance(law, JointLaw) else get_law(law, where)
    if "traction" not in jl.provides:
        raise SceneError(
            f"joint law '{jl.name}' has no traction update: the laboratory driver cannot run it",
            where,
        )
    values = dict(params or {})
    values.update(kw)
    v = jl.validate(values, where)
    return jl, v, np.ascontiguousarray(jl.pack(v), dtype=np.float64)


def _fresh_contact(failed: bool) -> tuple[np.ndarray, np.ndarray]:
    chist = np.zeros((1, N_CHIST))
    cflag = np.zeros((1, N_CFLAG), np.int8)
    cflag[0, CF_FAILED] = 1 if failed else 0
    return chist, cflag


@dataclass
class ShearTest:
    """Result of :func:`direct_shear`: one row per step, row 0 after normal loading (us = 0).

    Attributes (SI units, compression and opening positive)
    ----------
    shear_displacement : (n+1,) m — accumulated shear displacement us of the contact
    shear_stress : (n+1,) Pa
    normal_stress : (n+1,) Pa
    normal_displacement : (n+1,) m — dilation: opening since the start of shearing
    overlap : (n+1,) m — the contact's overlap un (closure of the law's normal spring, minus
        dilation for laws that dilate)
    time : (n+1,) s
    dissipated : (n+1,) J/m² — cumulative energy dissipated (the law's own count)
    work : (n+1,) J/m² — cumulative work of the tractions on the joint since row 0
        (trapezoid over each step, as the leapfrog counts it)
    elastic : (n+1,) J/m² — energy stored in the springs (the law's elastic_energy_density)
    mechanical_aperture, hydraulic_aperture : (n+1,) m, or None for laws without them
    state : (n+1, STATE_WIDTH) — the law's state columns (see the law's module)
    flags : (n+1, 2) int8 — contact state (0 open, 1 stick, 2 slip) and failed flag
    iterations : (n+1,) int — trials of the normal solve (−1: not converged)
    law : str ; params : dict
    """

    shear_displacement: np.ndarray
    shear_stress: np.ndarray
    normal_stress: np.ndarray
    normal_displacement: np.ndarray
    overlap: np.ndarray
    time: np.ndarray
    dissipated: np.ndarray
    work: np.ndarray
    elastic: np.ndarray
    mechanical_aperture: np.ndarray | None
    hydraulic_aperture: np.ndarray | None
    state: np.ndarray
    flags: np.ndarray
    iterations: np.ndarray
    law: str = ""
    params: dict = field(default_factory=dict)

    def __getitem__(self, key: str):
        return getattr(self, key)

    def keys(self):
        return [f for f in self.__dataclass_fields__ if f not in ("law", "params")]

    def as_dict(self) -> dict:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}

    def peak(self) -> tuple[float, float]:
        """(us, τ) at the largest |τ| (m, Pa)."""
        k = int(np.argmax(np.abs(self.shear_stress)))
        return float(self.shear_displacement[k]), float(self.shear_stress[k])

    @property
    def energy_residual(self) -> np.ndarray:
        """work − (elastic − elastic[0]) − (dissipated − dissipated[0]) (J/m²): 0 when the
        law's dissipation is consistent with what its springs store."""
        return self.work - (self.elastic - self.elastic[0]) - (self.dissipated - self.dissipated[0])


@dataclass
class ClosureTest:
    """Result of :func:`normal_closure`: closure (overlap, m) at each normal stress (Pa)."""

    normal_stress: np.ndarray
    closure: np.ndarray
    mechanical_aperture: np.ndarray | None
    hydraulic_aperture: np.ndarray | None
    iterations: np.ndarray
    law: str = ""
    params: dict = field(default_factory=dict)

    def __getitem__(self, key: str):
        return getattr(self, key)


def _path(shear_displacement, steps: int) -> np.ndarray:
    u = np.asarray(shear_displacement, dtype=float)
    if u.ndim == 0:
        if steps < 1:
            raise ValueError(f"steps = {steps}; expected >= 1")
        u = np.linspace(0.0, float(u), steps + 1)[1:]
    if u.ndim != 1 or len(u) == 0 or not np.all(np.isfinite(u)):
        raise ValueError("shear_displacement must be a finite number or a 1D array of positions")
    return u


def direct_shear(
    law,
    normal_stress: float,
    shear_displacement,
    normal_stiffness: float | None = None,
    params: dict | None = None,
    *,
    steps: int = 1000,
    velocity: float = 1e-6,
    time=None,
    failed: bool = False,
    initial_shear_stress: float = 0.0,
    **kw,
) -> ShearTest:
    """Direct shear of one joint at constant normal load or constant normal stiffness.

    Parameters
    ----------
    law : str or JointLaw
        Law name (or alias) or description; its parameters as keywords and/or ``params``.
    normal_stress : float
        σn0 (Pa, ≥ 0): applied first (at us = 0), then held (CNL) or the CNS starting value.
    shear_displacement : float or array
        A number u: shear monotonically from 0 to u in ``steps`` equal increments. An array:
        the successive shear positions (m) of the path from 0 (cyclic shear: 0 → u → −u → ...).
    normal_stiffness : float or None
        CNS stiffness K (Pa/m): σn = σn0 + K × dilation. None: constant normal load.
    velocity : float
        Shear rate (m/s) giving each step's Δt = |Δus|/velocity (rate-dependent laws).
    time : array or None
        Instead of ``velocity``: the time (s) of each position of the path (same length).
    failed : bool
        Start from a failed ("born failed", unmated) contact instead of an intact one.
    initial_shear_stress : float
        Shear stress (Pa) the contact starts with (e.g. a rate-and-state joint at its steady
        sliding stress σn μss(V), to probe the stability of steady sliding); 0 by default.

    Returns
    -------
    ShearTest
    """
    where = "rockdem.lab.direct_shear"
    jl, values, prm = _law_row(law, params, kw, where)
    s0 = float(normal_stress)
    if not (math.isfinite(s0) and s0 >= 0.0):
        raise ValueError(f"normal_stress = {normal_stress!r}; expected a finite value >= 0 Pa")
    k_cns = 0.0 if normal_stiffness is None else float(normal_stiffness)
    if not (math.isfinite(k_cns) and k_cns >= 0.0):
        raise ValueError(f"normal_stiffness = {normal_stiffness!r}; expected >= 0 Pa/m")
    u = _path(shear_displacement, steps)
    dus = np.diff(np.concatenate([[0.0], u]))
    if time is not None:
        t = np.asarray(time, dtype=float)
        if t.shape != u.shape:
            raise ValueError(f"time has shape {t.shape}; expected {u.shape} (one per position)")
        dts = np.diff(np.concatenate([[0.0], t]))
        if np.any(dts < 0.0):
            raise ValueError("time must be non-decreasing")
    else:
        if not velocity > 0.0:
            raise ValueError(f"velocity = {velocity!r}; expected > 0 m/s")
        dts = np.abs(dus) / float(velocity)
    n = len(dus)
    out = np.zeros((n + 1, N_OUT))
    state = np.zeros((n + 1, STATE_WIDTH))
    flags = np.zeros((n + 1, 2), np.int8)
    chist, cflag = _fresh_contact(failed)
    chist[0, CH_TS] = float(initial_shear_stress)
    _run_shear(jl.law_id, prm, chist, cflag, dus, dts, s0, k_cns, out, state, flags)
    has_aperture = bool(np.all(np.isfinite(out[:, O_E])))
    return ShearTest(
        shear_displacement=out[:, O_US].copy(),
        shear_stress=out[:, O_TAU].copy(),
        normal_stress=out[:, O_SIG].copy(),
        normal_displacement=out[0, O_OV] - out[:, O_OV],
        overlap=out[:, O_OV].copy(),
        time=out[:, O_T].copy(),
        dissipated=out[:, O_DISS].copy(),
        work=out[:, O_WORK].copy(),
        elastic=out[:, O_ELASTIC].copy(),
        mechanical_aperture=out[:, O_E].copy() if has_aperture else None,
        hydraulic_aperture=out[:, O_EH].copy() if has_aperture else None,
        state=state,
        flags=flags,
        iterations=out[:, O_ITER].astype(np.int64),
        law=jl.name,
        params=values,
    )


def normal_closure(law, normal_stress, params: dict | None = None, **kw) -> ClosureTest:
    """Normal closure of one joint (no shear) along a path of normal stresses.

    ``normal_stress``: a number (Pa: 100 equal steps from 0 to it) or an array of successive
    stresses (loading and unloading). Returns the closure (the overlap, m) at each.
    """
    where = "rockdem.lab.normal_closure"
    jl, values, prm = _law_row(law, params, kw, where)
    s = np.asarray(normal_stress, dtype=float)
    if s.ndim == 0:
        s = np.linspace(0.0, float(s), 101)[1:]
    if s.ndim != 1 or not np.all(np.isfinite(s)) or np.any(s < 0.0):
        raise ValueError("normal_stress must be a number or a 1D array of values >= 0 Pa")
    n = len(s)
    out = np.zeros((n, N_OUT))
    state = np.zeros((n, STATE_WIDTH))
    flags = np.zeros((n, 2), np.int8)
    chist, cflag = _fresh_contact(False)
    _run_closure(jl.law_id, prm, chist, cflag, s, out, state, flags)
    has_aperture = bool(np.all(np.isfinite(out[:, O_E])))
    return ClosureTest(
        normal_stress=out[:, O_SIG].copy(),
        closure=out[:, O_OV].copy(),
        mechanical_aperture=out[:, O_E].copy() if has_aperture else None,
        hydraulic_aperture=out[:, O_EH].copy() if has_aperture else None,
        iterations=out[:, O_ITER].astype(np.int64),
        law=jl.name,
        params=values,
    )


def law_row(law, params: dict | None = None, **kw) -> np.ndarray:
    """The packed parameter row (PARAM_WIDTH,) of ``law`` with these parameters (validated)."""
    return _law_row(law, params, kw, "rockdem.lab.law_row")[2]
