"""Gathered result of an ensemble: probability of failure, FS distribution, sensitivities.

From the members with status ``ok`` and a defined ``failed`` (n of them, k failed):

* **PoF** p̂ = k / n, with the exact (Clopper–Pearson) 95 % interval
  [B(0.025; k, n − k + 1), B(0.975; k + 1, n − k)] (B the beta quantile), which holds its
  coverage even at k = 0 or for small n, where the normal approximation does not.
* **FS distribution**: mean μ, standard deviation σ, percentiles 1, 5, 50, 95, 99 (finite FS).
* **Reliability index** β = (μ − 1) / σ (the first-order index of a normal FS) and the index
  implied by the PoF, β_p = −Φ⁻¹(p̂) (equal when FS is normal).
* **Convergence**: p̂ and its interval over the first m members, m = 10, 20, 50, 100, …, n.
* **Sensitivity**: Spearman's rank correlation of each input with FS (with ``run``: with the
  runout), the tornado's bars.
* **Runout**: mean, σ, percentiles of the runout (``run``).

Members with status ``error`` are counted (``n_error``) and their reasons tallied, never
dropped silently; they enter no estimate (a member whose sampled input the scene refuses has
no FS).
"""

from __future__ import annotations

import math
from collections import Counter

import numpy as np
from scipy import stats

__all__ = ["clopper_pearson", "gather"]


def clopper_pearson(k: int, n: int, level: float = 0.95) -> tuple[float, float]:
    """Exact binomial confidence interval of a proportion k / n (module docstring)."""
    if n == 0:
        return (math.nan, math.nan)
    a = 1.0 - level
    lo = 0.0 if k == 0 else float(stats.beta.ppf(a / 2, k, n - k + 1))
    hi = 1.0 if k == n else float(stats.beta.ppf(1 - a / 2, k + 1, n - k))
    return lo, hi


def _summary(x: np.ndarray) -> dict:
    if len(x) == 0:
        return {"n": 0}
    p = np.percentile(x, [1, 5, 50, 95, 99])
    return {
        "n": int(len(x)),
        "mean": float(np.mean(x)),
        "std": float(np.std(x, ddof=1)) if len(x) > 1 else 0.0,
        "min": float(np.min(x)),
        "max": float(np.max(x)),
        "percentiles": dict(zip(("p01", "p05", "p50", "p95", "p99"), map(float, p), strict=True)),
    }


def _convergence(failed: np.ndarray) -> list[dict]:
    n = len(failed)
    sizes, m = [], 10
    while m < n:
        sizes += [s for s in (m, 2 * m, 5 * m) if s < n]
        m *= 10
    out = []
    csum = np.cumsum(failed)
    for s in [*sizes, n] if n else []:
        k = int(csum[s - 1])
        out.append({"n": s, "pof": k / s, "ci95": list(clopper_pearson(k, s))})
    return out


def gather(names: list[str], inputs: np.ndarray, records: list[dict], n_total: int) -> dict:
    """The ensemble.json dictionary (module docstring).

    Parameters
    ----------
    names : list of str
        Input key paths (columns of ``inputs``).
    inputs : (N, n_inputs) float64
        Every member's inputs.
    records : list of dict
        Stored member results in member order (rockdem.ensembles.jobs.run_members).
    n_total : int
        N asked for (members without a record are reported as missing).
    """
    ok = [r for r in records if r["status"] == "ok"]
    errors = [r for r in records if r["status"] != "ok"]
    judged = [r for r in ok if r["failed"] is not None]
    failed = np.array([r["failed"] for r in judged], dtype=bool)
    k, n = int(failed.sum()), len(judged)
    fs_rec = [r for r in ok if r["fs"] is not None and math.isfinite(r["fs"])]
    fs = np.array([r["fs"] for r in fs_rec])
    out_rec = [r for r in ok if r["runout"] is not None]
    runout = np.array([r["runout"] for r in out_rec])
    res = {
        "n_asked": int(n_total),
        "n_finished": len(records),
        "n_missing": int(n_total - len(records)),
        "n_ok": len(ok),
        "n_error": len(errors),
        "error_reasons": dict(Counter(r["reason"].split(":")[0] for r in errors)),
        "n_judged": n,
        "n_failed": k,
        "pof": k / n if n else None,
        "pof_ci95": list(clopper_pearson(k, n)) if n else None,
        "n_fs_infinite": sum(1 for r in ok if r["fs"] is not None and not math.isfinite(r["fs"])),
        "fs": _summary(fs),
        "runout": _summary(runout) if len(runout) else None,
        "convergence": _convergence(failed),
    }
    s = res["fs"]
    if s.get("n", 0) > 1 and s["std"] > 0:
        res["reliability_index"] = (s["mean"] - 1.0) / s["std"]
    if n and 0 < k < n:
        res["reliability_index_from_pof"] = float(-stats.norm.ppf(k / n))
    target, rows = (fs, fs_rec) if len(fs) > 2 else (runout, out_rec)
    sens = {}
    if len(target) > 2:
        x = inputs[[r["member"] for r in rows]]
        for j, name in enumerate(names):
            if np.ptp(x[:, j]) > 0:
                sens[name] = float(stats.spearmanr(x[:, j], target)[0])
    res["sensitivity"] = {"of": "fs" if len(fs) > 2 else "runout", "spearman": sens}
    return res
