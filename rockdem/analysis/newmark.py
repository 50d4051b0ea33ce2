"""Newmark (1965) sliding block: permanent displacement of a rigid block on a shaking base.

A rigid block rests on a base that accelerates with a(t) (m/s²) along the sliding direction.
The block moves with the base until a(t) exceeds the yield acceleration N g; then it slides, its
velocity relative to the base obeying

    dv/dt = a(t) − N g      while v > 0,

and it sticks again when v returns to 0. The permanent displacement is ∫ v dt.

Conventions
-----------
* ``yield_coefficient`` N is the yield acceleration in units of g.
* Flat base with friction μ: N = μ; a is the base acceleration in one direction and the block
  slides the opposite way relative to the base (the displacement is reported positive).
* Incline of dip θ with friction φ, base acceleration **parallel to the plane, positive
  up-slope** (VALIDATION.md V3): in the base's frame the block feels gravity's down-slope
  component g sin θ and the inertial force m a down-slope, the normal force m g cos θ is not
  changed, so it slides down-slope when a > N g with N = cos θ tan φ − sin θ
  (:func:`incline_yield`); gravity's down-slope component is inside N. Its relative
  acceleration while sliding is a − N g, so after the input stops it decelerates at N g. With
  θ = 20°, φ = 30°: N = 0.20051.
* Sliding is one-directional (down-slope) unless a ``reverse_yield`` is given (yield
  coefficient for sliding the other way, μ on a flat base, cos θ tan φ + sin θ up an incline;
  :func:`incline_yield_upslope`); then the block slides backwards when a < −N_r g.
* A record is followed by zero base acceleration: a block still sliding when the input ends
  decelerates at N g and its run-out is included (the stop time says when).

Closed forms (VALIDATION.md V3): a rectangular pulse A g for t0 gives d = V²/(2 g N)(1 − N/A),
V = A g t0, stopping at t0 A/N; a sinusoid K g sin(2π f t) slides once per cycle, each
episode solved exactly (:func:`newmark_sinusoid`). :func:`newmark_record` integrates an
arbitrary record exactly for a piecewise-linear acceleration between the samples (a repeated
time is a jump).

References
----------
Newmark, N.M. (1965), Effects of earthquakes on dams and embankments, Géotechnique 15(2),
139–160 (the rigid sliding block and its rectangular-pulse solution).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.optimize import brentq

from rockdem.analysis._checks import AnalysisError, G, angle, non_negative, positive
from rockdem.core.errors import SceneError


@dataclass(frozen=True)
class SlidingEpisode:
    """One episode of sliding: start and stop time (s) and its displacement (m, signed)."""

    start: float
    end: float
    displacement: float


@dataclass(frozen=True)
class NewmarkResult:
    """Permanent displacement of a Newmark block.

    Attributes
    ----------
    displacement : float
        Net permanent displacement relative to the base (m), positive in the main sliding
        direction (down-slope).
    stop_time : float
        When the last episode ended (s); NaN if the block never slid.
    max_velocity : float
        Largest relative speed (m/s).
    episodes : tuple of SlidingEpisode
    yield_coefficient : float
        N used (fraction of g).
    """

    displacement: float
    stop_time: float
    max_velocity: float
    episodes: tuple
    yield_coefficient: float


def incline_yield(slope_angle: float, friction_angle: float) -> float:
    """N = cos θ tan φ − sin θ: yield coefficient (in g) for down-slope sliding on an incline
    under up-slope base acceleration parallel to the plane.

    Raises
    ------
    AnalysisError
        φ ≤ θ (N ≤ 0: the block slides without shaking, Newmark's model does not apply).
    """
    where = "incline_yield"
    th = angle(where, "slope_angle", slope_angle, 0.0, 90.0, closed_lo=True)
    phi = angle(where, "friction_angle", friction_angle, 0.0, 90.0, closed_lo=True)
    n = math.cos(math.radians(th)) * math.tan(math.radians(phi)) - math.sin(math.radians(th))
    if not n > 0.0:
        raise AnalysisError(
            f"{where}: friction_angle = {phi:g}° <= slope_angle = {th:g}°; the block slides "
            f"under gravity alone (yield coefficient {n:.4g} <= 0)"
        )
    return n


def incline_yield_upslope(slope_angle: float, friction_angle: float) -> float:
    """N_r = cos θ tan φ + sin θ: yield coefficient (in g) for sliding **up** the incline
    (down-slope base acceleration); use as ``reverse_yield``."""
    where = "incline_yield_upslope"
    th = angle(where, "slope_angle", slope_angle, 0.0, 90.0, closed_lo=True)
    phi = angle(where, "friction_angle", friction_angle, 0.0, 90.0, closed_lo=True)
    return math.cos(math.radians(th)) * math.tan(math.radians(phi)) + math.sin(math.radians(th))


def _no_slide(n: float) -> NewmarkResult:
    return NewmarkResult(0.0, math.nan, 0.0, (), n)


def newmark_pulse(
    amplitude: float, duration: float, yield_coefficient: float, g: float = G
) -> NewmarkResult:
    """Rectangular pulse A g lasting t0 (closed form).

    Parameters
    ----------
    amplitude : float
        A, pulse acceleration in g (≥ 0).
    duration : float
        t0 (s), > 0.
    yield_coefficient : float
        N (in g), > 0.
    g : float, optional
        m/s², default 9.81.

    Returns
    -------
    NewmarkResult
        d = V²/(2 g N)(1 − N/A) with V = A g t0, stopping at t0 A/N; no sliding when A ≤ N.

    Examples
    --------
    >>> r = newmark_pulse(0.5, 0.2, 0.2)
    >>> round(r.displacement, 5), round(r.stop_time, 3)
    (0.14715, 0.5)
    """
    where = "newmark_pulse"
    A = non_negative(where, "amplitude", amplitude, "g")
    t0 = positive(where, "duration", duration, "s")
    n = positive(where, "yield_coefficient", yield_coefficient, "g")
    g = positive(where, "g", g, "m/s²")
    if A <= n:
        return _no_slide(n)
    v = A * g * t0
    d = v * v / (2.0 * g * n) * (1.0 - n / A)
    t_end = t0 * A / n
    return NewmarkResult(d, t_end, (A - n) * g * t0, (SlidingEpisode(0.0, t_end, d),), n)


def newmark_sinusoid(
    amplitude: float, frequency: float, cycles: float, yield_coefficient: float, g: float = G
) -> NewmarkResult:
    """Base acceleration K g sin(2π f t) for ``cycles`` cycles from t = 0, then zero.

    Each cycle's episode starts where K sin(2π f t) = N and ends where the relative velocity
    v(t) = g [K (cos ω t1 − cos ω t)/ω − N (t − t1)] returns to 0 (root found to machine
    precision); that is within one period of the start, so episodes never merge.

    Parameters
    ----------
    amplitude : float
        K, in g (≥ 0).
    frequency : float
        f (Hz), > 0.
    cycles : float
        Number of cycles n (> 0; the input lasts n / f).
    yield_coefficient : float
        N (in g), > 0.
    g : float, optional
        m/s².

    Returns
    -------
    NewmarkResult
        ``episodes[k].displacement`` is the displacement of cycle k.
    """
    where = "newmark_sinusoid"
    K = non_negative(where, "amplitude", amplitude, "g")
    f = positive(where, "frequency", frequency, "Hz")
    cycles = positive(where, "cycles", cycles)
    n = positive(where, "yield_coefficient", yield_coefficient, "g")
    g = positive(where, "g", g, "m/s²")
    if K <= n:
        return _no_slide(n)
    w, period, t_end = 2.0 * math.pi * f, 1.0 / f, cycles / f
    phase = math.asin(n / K) / w

    def vel(t, t1):  # relative velocity during the input, m/s
        return g * (K / w * (math.cos(w * t1) - math.cos(w * t)) - n * (t - t1))

    def disp(t, t1):  # ∫ v from t1 to t, m
        return g * (
            K / w * (math.cos(w * t1) * (t - t1) - (math.sin(w * t) - math.sin(w * t1)) / w)
            - 0.5 * n * (t - t1) ** 2
        )

    episodes, vmax, k = [], 0.0, 0
    while (t1 := k * period + phase) < t_end:
        # the velocity peaks where K sin ωt = N again (half a period minus the phase later)
        t_peak = min(k * period + 0.5 * period - phase, t_end)
        vmax = max(vmax, vel(t_peak, t1))
        if vel(t_end, t1) > 0.0 and t_end < t1 + period:
            # still sliding when the input stops: run-out at deceleration N g
            v_e = vel(t_end, t1)
            d = disp(t_end, t1) + v_e * v_e / (2.0 * g * n)
            t2 = t_end + v_e / (n * g)
        else:
            t2 = brentq(vel, t_peak, min(t1 + period, t_end), args=(t1,), xtol=1e-14, rtol=1e-15)
            d = disp(t2, t1)
        episodes.append(SlidingEpisode(t1, t2, d))
        k += 1
    total = math.fsum(e.displacement for e in episodes)
    return NewmarkResult(total, episodes[-1].end, vmax, tuple(episodes), n)


def _check_record(where, time, acceleration):
    try:
        t = np.asarray(time, dtype=float)
        a = np.asarray(acceleration, dtype=float)
    except (TypeError, ValueError):
        raise AnalysisError(f"{where}: time and acceleration must be arrays of numbers") from None
    if t.ndim != 1 or a.ndim != 1 or t.size != a.size or t.size < 2:
        raise AnalysisError(
            f"{where}: time {t.shape} and acceleration {a.shape} must be 1-D of the same length "
            ">= 2"
        )
    bad = np.flatnonzero(~(np.isfinite(t) & np.isfinite(a)))
    if bad.size:
        i = int(bad[0])
        raise AnalysisError(f"{where}: sample {i} (t = {t[i]!r}, a = {a[i]!r}) is not finite")
    back = np.flatnonzero(np.diff(t) < 0.0)
    if back.size:
        i = int(back[0])
        raise AnalysisError(
            f"{where}: time decreases at sample {i + 1} ({t[i]:g} s -> {t[i + 1]:g} s); "
            "expected non-decreasing times (a repeated time is a jump)"
        )
    return t, a


def _first_root(v0: float, r0: float, s: float, h: float) -> float | None:
    """Smallest u in (0, h] with v0 + r0 u + s u²/2 = 0 (v0 ≥ 0), or None."""
    roots = []
    if s == 0.0:
        if r0 < 0.0:
            roots.append(-v0 / r0)
    elif v0 == 0.0:
        roots.append(-2.0 * r0 / s)
    else:
        disc = r0 * r0 - 2.0 * s * v0
        if disc >= 0.0:
            q = -0.5 * (r0 + math.copysign(math.sqrt(disc), r0))
            if q != 0.0:
                roots += [q / (0.5 * s), v0 / q]
    good = [u for u in roots if 0.0 < u <= h]
    return min(good) if good else None


def newmark_record(
    time,
    acceleration,
    yield_coefficient: float,
    *,
    reverse_yield: float | None = None,
    g: float = G,
) -> NewmarkResult:
    """Permanent displacement under an acceleration record (exact for a piecewise-linear input).

    Parameters
    ----------
    time : array_like
        Sample times (s), non-decreasing; a repeated time is a jump of the acceleration.
    acceleration : array_like
        Base acceleration a (m/s²) at the samples, positive in the direction that drives the
        block down-slope relative to the base (up-slope base motion, see the module doc).
    yield_coefficient : float
        N (in g), > 0.
    reverse_yield : float, optional
        N_r (in g) for sliding backwards (a < −N_r g); default: one-directional sliding.
    g : float, optional
        m/s².

    Returns
    -------
    NewmarkResult
        The block starts at rest relative to the base at ``time[0]``; after the last sample the
        base acceleration is zero (run-out included).
    """
    where = "newmark_record"
    t_arr, a_arr = _check_record(where, time, acceleration)
    t, a = t_arr.tolist(), a_arr.tolist()  # Python floats: faster scalar loop, plain results
    n = positive(where, "yield_coefficient", yield_coefficient, "g")
    g = positive(where, "g", g, "m/s²")
    yields = [n * g, math.inf]
    if reverse_yield is not None:
        yields[1] = positive(where, "reverse_yield", reverse_yield, "g") * g

    v, d, vmax = 0.0, 0.0, 0.0  # v, d in the current direction's sign via `sign`
    sign, start, d_start = 0, math.nan, 0.0
    episodes = []
    for i in range(len(t) - 1):
        h = t[i + 1] - t[i]
        if h <= 0.0:
            continue
        slope = (a[i + 1] - a[i]) / h
        tau = 0.0
        while tau < h:
            a_tau = a[i] + slope * tau
            if sign == 0:  # stuck: find the next onset in this segment
                onset = None
                for sg, ay in ((1, yields[0]), (-1, yields[1])):
                    aa, ss = sg * a_tau, sg * slope
                    if aa > ay or (aa == ay and ss > 0.0):
                        u = tau
                    elif ss > 0.0 and aa + ss * (h - tau) > ay:
                        u = tau + (ay - aa) / ss
                    else:
                        continue
                    if onset is None or u < onset[0]:
                        onset = (u, sg)
                if onset is None:
                    break
                tau, sign = onset
                start, d_start, v = t[i] + tau, d, 0.0
                continue
            ay = yields[0] if sign > 0 else yields[1]
            r0, s = sign * a_tau - ay, sign * slope  # in the sliding direction
            if v == 0.0:  # just started: r0 is 0 up to round-off at a crossing onset
                r0 = max(r0, 0.0)
            u = _first_root(v, r0, s, h - tau)
            stop = u is not None
            u = u if stop else h - tau
            d += sign * (v * u + 0.5 * r0 * u * u + s * u**3 / 6.0)
            if s < 0.0 and r0 > 0.0 and -r0 / s < u:  # velocity peak inside the step
                up = -r0 / s
                vmax = max(vmax, v + r0 * up + 0.5 * s * up * up)
            v = 0.0 if stop else max(v + r0 * u + 0.5 * s * u * u, 0.0)
            vmax = max(vmax, v)
            tau += u
            if stop:
                episodes.append(SlidingEpisode(start, t[i] + tau, d - d_start))
                sign = 0
    if sign != 0:  # run-out after the record at deceleration ay (a = 0)
        ay = yields[0] if sign > 0 else yields[1]
        if v > 0.0:
            d += sign * v * v / (2.0 * ay)
        episodes.append(SlidingEpisode(start, t[-1] + v / ay, d - d_start))
    stop_time = episodes[-1].end if episodes else math.nan
    return NewmarkResult(d, stop_time, vmax, tuple(episodes), n)


_UNITS = {"m/s2": 1.0, "m/s^2": 1.0, "m/s²": 1.0, "g": None}


def read_acceleration_csv(path, *, unit: str, g: float = G) -> tuple[np.ndarray, np.ndarray]:
    """Read an acceleration record: two comma-separated columns, time (s) and acceleration.

    Parameters
    ----------
    path : str or Path
        CSV file (UTF-8). Blank lines and lines starting with ``#`` are ignored; the first
        other line may be a header (two non-numeric names).
    unit : {"m/s2", "g"}
        Unit of the acceleration column (required: a record in g read as m/s² is 10× off).
        ``"m/s^2"`` and ``"m/s²"`` are accepted for ``"m/s2"``.
    g : float, optional
        m/s² used to convert a record in g.

    Returns
    -------
    (time, acceleration) : tuple of ndarray
        Seconds and m/s².

    Raises
    ------
    SceneError
        Unknown unit, unreadable file, a line without exactly two numbers, a non-finite value,
        decreasing time or fewer than two samples; the message names the file and line.
    """
    p = Path(path)
    if unit not in _UNITS:
        raise SceneError(f"unit = {unit!r}; expected one of {sorted(_UNITS)}", where=str(p))
    scale = _UNITS[unit] or positive("read_acceleration_csv", "g", g, "m/s²")
    try:
        text = p.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise SceneError(f"cannot read the acceleration record: {exc}", where=str(p)) from None
    ts, acc, header_seen = [], [], False
    for k, raw in enumerate(text.splitlines(), 1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        fields = [f.strip() for f in line.split(",")]
        loc = f"{p}, line {k}"
        if len(fields) != 2:
            raise SceneError(
                f"{len(fields)} column(s) in {line!r}; expected 2: time, acceleration", where=loc
            )
        numeric = [_isfloat(f) for f in fields]
        if not any(numeric) and not ts and not header_seen:
            header_seen = True  # the header line: two column names
            continue
        if not all(numeric):
            bad = fields[numeric.index(False)]
            col = "time" if not numeric[0] else "acceleration"
            raise SceneError(f"{col} value {bad!r} is not a number", where=loc)
        tv, av = float(fields[0]), float(fields[1])
        if not (math.isfinite(tv) and math.isfinite(av)):
            raise SceneError(f"non-finite value in {line!r}", where=loc)
        if ts and tv < ts[-1]:
            raise SceneError(
                f"time {tv:g} s is before the previous sample's {ts[-1]:g} s; expected "
                "non-decreasing times",
                where=loc,
            )
        ts.append(tv)
        acc.append(av * scale)
    if len(ts) < 2:
        raise SceneError(f"{len(ts)} sample(s); expected at least 2", where=str(p))
    return np.array(ts), np.array(acc)


def _isfloat(s: str) -> bool:
    try:
        float(s)
    except ValueError:
        return False
    return True


__all__ = [
    "AnalysisError",
    "NewmarkResult",
    "SlidingEpisode",
    "incline_yield",
    "incline_yield_upslope",
    "newmark_pulse",
    "newmark_record",
    "newmark_sinusoid",
    "read_acceleration_csv",
]
