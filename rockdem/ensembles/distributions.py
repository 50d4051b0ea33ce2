"""Distributions of uncertain scene values, each a map from uniform numbers to values.

A distribution is written in a scene as an inline table in place of a number::

    friction = { dist = "normal", mean = 35.0, std = 3.0, min = 20.0, max = 50.0 }

Kinds and their keys (SI units, or the unit of the key they replace):

``normal``            mean, std; optional ``min``, ``max`` (truncation)
``truncated_normal``  mean, std, min, max (all four required)
``lognormal``         mean, std of the *variable* (not of its logarithm), > 0; optional min, max.
                      ln X ~ N(μ, σ²) with σ² = ln(1 + (std/mean)²), μ = ln(mean) − σ²/2
``uniform``           min, max
``fisher``            dip, dip_direction (degrees), kappa (> 0): Fisher distribution of the
                      plane's pole on the sphere, density ∝ exp(κ cos θ) about the mean pole;
                      ``give`` = ``"dip"`` (default), ``"dip_direction"``, ``"both"``
                      ([dip, dip_direction]) or ``"apparent"`` (the apparent dip
                      atan(tan δ cos(α − s)) in a vertical section of azimuth ``section`` s,
                      default the mean dip direction: the 2D angle of a joint set)

Every scalar distribution is sampled by its quantile function, x = F⁻¹(u) with u uniform in
(0, 1); bounds are a truncation, u ↦ F(min) + u (F(max) − F(min)), so a sample never leaves
[min, max] and the shape inside is kept. Going through u is what lets Latin hypercube
stratification and the Gaussian-copula correlation (rockdem.ensembles.sampling) act on every
kind alike. The Fisher pole takes two uniforms: cos θ = 1 + ln(u₁ + (1 − u₁) e^(−2κ)) / κ
(inverse CDF of the colatitude θ from the mean pole), azimuth 2π u₂.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import stats

from rockdem.core.errors import RockdemError

__all__ = ["Distribution", "EnsembleError", "KINDS", "parse_distribution"]


class EnsembleError(RockdemError):
    """An ensemble input (a distribution, a key path, the [ensemble] table) is invalid."""


#: Required and optional keys of each kind (besides ``dist``).
KINDS = {
    "normal": (("mean", "std"), ("min", "max")),
    "truncated_normal": (("mean", "std", "min", "max"), ()),
    "lognormal": (("mean", "std"), ("min", "max")),
    "uniform": (("min", "max"), ()),
    "fisher": (("dip", "dip_direction", "kappa"), ("give", "section")),
}
_GIVE = ("dip", "dip_direction", "both", "apparent")


@dataclass(frozen=True)
class Distribution:
    """One uncertain value.

    Attributes
    ----------
    kind : str
        A key of :data:`KINDS`.
    params : dict
        The table's numbers (and ``give`` for Fisher).
    where : str
        The key path it was given at, for messages.
    """

    kind: str
    params: dict
    where: str

    @property
    def n_uniforms(self) -> int:
        """Uniform numbers one sample consumes (2 for a Fisher pole, else 1)."""
        return 2 if self.kind == "fisher" else 1

    @property
    def scalar(self) -> bool:
        """A scalar distribution (takes part in the rank correlation); Fisher does not."""
        return self.kind != "fisher"

    def _frozen(self):
        p = self.params
        if self.kind in ("normal", "truncated_normal"):
            return stats.norm(loc=p["mean"], scale=p["std"])
        if self.kind == "lognormal":
            s2 = math.log1p((p["std"] / p["mean"]) ** 2)
            return stats.lognorm(s=math.sqrt(s2), scale=math.exp(math.log(p["mean"]) - s2 / 2))
        return stats.uniform(loc=p["min"], scale=p["max"] - p["min"])

    def values(self, u: np.ndarray):
        """Samples from uniforms ``u`` of shape (n, n_uniforms) in (0, 1).

        Returns
        -------
        (n,) float64 — or (n, 2) [dip, dip_direction] for Fisher with ``give = "both"``.
        """
        u = np.asarray(u, dtype=np.float64)
        if self.kind == "fisher":
            return self._fisher(u[:, 0], u[:, 1])
        d = self._frozen()
        lo, hi = self.params.get("min", -np.inf), self.params.get("max", np.inf)
        f_lo, f_hi = d.cdf(lo), d.cdf(hi)
        x = d.ppf(f_lo + u[:, 0] * (f_hi - f_lo))
        # The quantile at a CDF of ~1e-17 beyond a far bound can round outside it.
        return np.clip(x, lo, hi)

    def _fisher(self, u1: np.ndarray, u2: np.ndarray):
        p = self.params
        k = p["kappa"]
        cos_t = 1.0 + np.log(u1 + (1.0 - u1) * math.exp(-2.0 * k)) / k
        sin_t = np.sqrt(np.clip(1.0 - cos_t**2, 0.0, None))
        phi = 2.0 * math.pi * u2
        # Local frame about the mean (downward-free) pole: upward normal of the mean plane.
        d0, a0 = math.radians(p["dip"]), math.radians(p["dip_direction"])
        n0 = np.array([math.sin(d0) * math.sin(a0), math.sin(d0) * math.cos(a0), math.cos(d0)])
        e1 = np.cross([0.0, 0.0, 1.0], n0) if abs(n0[2]) < 1 - 1e-12 else np.array([1.0, 0, 0])
        e1 = e1 / np.linalg.norm(e1)
        e2 = np.cross(n0, e1)
        n = (
            cos_t[:, None] * n0
            + (sin_t * np.cos(phi))[:, None] * e1
            + (sin_t * np.sin(phi))[:, None] * e2
        )
        n[n[:, 2] < 0] *= -1.0  # the upward normal of the same plane
        dip = np.degrees(np.arccos(np.clip(n[:, 2], -1.0, 1.0)))
        ddir = np.degrees(np.arctan2(n[:, 0], n[:, 1])) % 360.0
        give = p.get("give", "dip")
        if give == "dip":
            return dip
        if give == "dip_direction":
            return ddir
        if give == "both":
            return np.column_stack([dip, ddir])
        s = math.radians(p.get("section", p["dip_direction"]))
        return np.degrees(np.arctan(np.tan(np.radians(dip)) * np.cos(np.radians(ddir) - s)))


def _number(where: str, key: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise EnsembleError(f"{where}: '{key}' must be a finite number, got {value!r}")
    return float(value)


def parse_distribution(table: dict, where: str) -> Distribution:
    """Check a ``{dist = ..., ...}`` table and return its :class:`Distribution`.

    Raises
    ------
    EnsembleError
        Unknown kind, a missing or unknown key, std ≤ 0, min ≥ max, a mean outside the bounds,
        a lognormal mean ≤ 0, kappa ≤ 0; the message names the key path ``where``.
    """
    kind = table.get("dist")
    if kind not in KINDS:
        raise EnsembleError(
            f"{where}: unknown distribution {kind!r}; expected one of {', '.join(KINDS)}"
        )
    required, optional = KINDS[kind]
    missing = [k for k in required if k not in table]
    unknown = [k for k in table if k != "dist" and k not in required + optional]
    if missing or unknown:
        what = f"missing {missing}" if missing else f"unknown keys {unknown}"
        raise EnsembleError(
            f"{where}: {kind} distribution: {what}; keys: {', '.join(required)}"
            + (f" (optional {', '.join(optional)})" if optional else "")
        )
    p = {}
    for k, v in table.items():
        if k == "give":
            if v not in _GIVE:
                raise EnsembleError(f"{where}: give = {v!r}; expected one of {', '.join(_GIVE)}")
            p[k] = v
        elif k != "dist":
            p[k] = _number(where, k, v)
    if "std" in p and p["std"] <= 0:
        raise EnsembleError(f"{where}: std = {p['std']:g} must be > 0")
    if "min" in p and "max" in p and not p["min"] < p["max"]:
        raise EnsembleError(f"{where}: min = {p['min']:g} must be < max = {p['max']:g}")
    if kind == "lognormal" and (p["mean"] <= 0 or p.get("min", 0.0) < 0):
        raise EnsembleError(f"{where}: a lognormal needs mean > 0 and min >= 0")
    if "mean" in p and not p.get("min", -np.inf) <= p["mean"] <= p.get("max", np.inf):
        raise EnsembleError(f"{where}: mean = {p['mean']:g} lies outside [min, max]")
    if kind == "fisher" and p["kappa"] <= 0:
        raise EnsembleError(f"{where}: kappa = {p['kappa']:g} must be > 0")
    return Distribution(kind, p, where)
