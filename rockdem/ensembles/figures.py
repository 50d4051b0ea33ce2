"""Figures of an ensemble (matplotlib, Agg): FS histogram and CDF, PoF convergence, tornado.

``fs.png``           histogram of the finite FS (or of the runout for ``run`` members) and its
                     empirical CDF, FS = 1 marked
``convergence.png``  PoF over the first m members with its Clopper–Pearson 95 % band
``tornado.png``      Spearman rank correlation of each input with FS, largest |ρ| on top
Written atomically (rockdem.io.atomic).
"""

from __future__ import annotations

import numpy as np

from rockdem.io.atomic import commit_temporary, temporary_path

__all__ = ["plot_ensemble"]


def _save(fig, path) -> None:
    final, tmp = temporary_path(path)
    try:
        fig.savefig(tmp, dpi=110, format="png")
        commit_temporary(tmp, final)
    finally:
        tmp.unlink(missing_ok=True)


def plot_ensemble(summary: dict, names, inputs, records, folder) -> list:
    """Write the three figures into ``folder``; returns their paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []
    ok = [r for r in records if r["status"] == "ok"]
    fs = np.array([r["fs"] for r in ok if r["fs"] is not None and np.isfinite(r["fs"])])
    values, label = (fs, "factor of safety") if len(fs) else (
        np.array([r["runout"] for r in ok if r["runout"] is not None]), "runout (m)")  # fmt: skip
    if len(values):
        fig, (a, b) = plt.subplots(1, 2, figsize=(9, 3.6))
        a.hist(values, bins=min(60, max(5, int(np.sqrt(len(values))))), color="0.6")
        x = np.sort(values)
        b.plot(x, np.arange(1, len(x) + 1) / len(x), "k-")
        for ax in (a, b):
            ax.set_xlabel(label)
            if len(fs):
                ax.axvline(1.0, color="r", lw=1)
        a.set_ylabel("members")
        b.set_ylabel("cumulative fraction")
        pof = summary.get("pof")
        if pof is not None:
            lo, hi = summary["pof_ci95"]
            b.set_title(
                f"PoF = {pof:.3g} (95 %: {lo:.3g} … {hi:.3g}), N = {summary['n_judged']}",
                fontsize=9,
            )
        fig.tight_layout()
        paths.append(folder / "fs.png")
        _save(fig, paths[-1])
        plt.close(fig)
    conv = summary.get("convergence") or []
    if conv:
        fig, ax = plt.subplots(figsize=(5, 3.6))
        m = [c["n"] for c in conv]
        ax.fill_between(m, [c["ci95"][0] for c in conv], [c["ci95"][1] for c in conv], alpha=0.3)
        ax.plot(m, [c["pof"] for c in conv], "ko-")
        ax.set_xscale("log")
        ax.set_xlabel("members m")
        ax.set_ylabel("PoF of the first m (95 % band)")
        fig.tight_layout()
        paths.append(folder / "convergence.png")
        _save(fig, paths[-1])
        plt.close(fig)
    sens = summary.get("sensitivity", {}).get("spearman", {})
    if sens:
        order = sorted(sens, key=lambda k: abs(sens[k]))
        fig, ax = plt.subplots(figsize=(6, 0.5 * len(order) + 1.5))
        ax.barh(range(len(order)), [sens[k] for k in order], color="0.4")
        ax.set_yticks(range(len(order)), order)
        ax.axvline(0.0, color="k", lw=0.8)
        ax.set_xlim(-1, 1)
        ax.set_xlabel(f"Spearman rank correlation with {summary['sensitivity']['of']}")
        fig.tight_layout()
        paths.append(folder / "tornado.png")
        _save(fig, paths[-1])
        plt.close(fig)
    return paths
