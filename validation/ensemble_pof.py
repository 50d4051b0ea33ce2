"""Probability of failure of the V2 planar slide by ensembles (issue 16), and ensemble scaling.

    python validation/ensemble_pof.py [--quick] [--le N] [--fos N] [--scaling N]

1. ``--le N`` (default 100 000; 20 000 with ``--quick``) LE members of
   cases/ensembles/planar_ensemble.toml (φ ~ normal(35°, 3°) on [20°, 50°], c ~ lognormal(20 kPa,
   10 kPa) on [0, 200 kPa]) on a 2-worker LocalCluster; gating: the PoF of an independent
   numpy Monte Carlo (scipy's truncnorm and lognorm, 4e6 samples, Hoek & Bray's FS written
   here from the block's vertices) lies in the ensemble's Clopper–Pearson 95 % interval.
2. ``--fos N`` (default 0: a DEM member costs minutes) strength-reduction members of the same
   file (the first N members, the same inputs as LE members 0 … N−1); gating: the LE PoF lies
   in the DEM estimate's 95 % interval, and per member |FS_dem − FS_le| is printed.
3. ``--scaling N`` (default 24; 8 with ``--quick``) ``run`` members of cases/jointed_slope.toml
   (1 s of DEM, bedding friction uniform in [25°, 35°]) on 1 and then 2 local workers:
   members per minute and their ratio (info: the machine is shared, so the ratio says as much
   about the load as about rockdem).

Exits 1 if a gating row fails.
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
import tomllib
from pathlib import Path

import numpy as np
from scipy import stats

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import rockdem  # noqa: E402
from rockdem.ensembles.cluster import dask_client  # noqa: E402

CASE = ROOT / "cases" / "ensembles" / "planar_ensemble.toml"


def hoek_bray_fs(phi_deg, c):
    """Dry plane failure of the case's block: FS = (c A + W cos ψp tan φ) / (W sin ψp), W and
    A from its vertices (toe, crack bottom, crack top, crest), γ = ρ g."""
    data = tomllib.loads(CASE.read_text())
    v = np.array(next(b for b in data["block"] if b["name"] == "wedge")["vertices"])
    area = 0.5 * abs(np.dot(v[:, 0], np.roll(v[:, 1], -1)) - np.dot(v[:, 1], np.roll(v[:, 0], -1)))
    w = area * 2599.388379204893 * 9.81
    a_len = math.hypot(*(v[1] - v[0]))
    psi = math.radians(30.0)
    return (c * a_len + w * math.cos(psi) * np.tan(np.radians(phi_deg))) / (w * math.sin(psi))


def independent_pof(n: int = 4_000_000, seed: int = 2026) -> float:
    rng = np.random.default_rng(seed)
    phi = stats.truncnorm(-5, 5, loc=35.0, scale=3.0).rvs(n, random_state=rng)
    s2 = math.log1p(0.5**2)
    c = stats.lognorm(math.sqrt(s2), scale=20e3 * math.exp(-s2 / 2)).rvs(2 * n, random_state=rng)
    c = c[c <= 200e3][:n]
    return float(np.mean(hoek_bray_fs(phi, c) < 1.0))


def le_rows(client, n: int, out: Path) -> tuple[bool, dict]:
    r = rockdem.ensemble(CASE, n, out=out / "le", client=client, progress=False)
    s = r.summary
    p_mc = independent_pof()
    lo, hi = s["pof_ci95"]
    ok = lo <= p_mc <= hi
    print(f"LE members: N = {n}, failed {s['n_failed']}, PoF = {s['pof']:.5f} "
          f"(95 %: {lo:.5f} … {hi:.5f}); FS mean {s['fs']['mean']:.4f}, std "
          f"{s['fs']['std']:.4f}, β = {s['reliability_index']:.3f}, β(PoF) = "
          f"{s.get('reliability_index_from_pof', float('nan')):.3f}")  # fmt: skip
    print(f"  independent numpy Monte Carlo (4e6): PoF = {p_mc:.5f}  -> {'PASS' if ok else 'FAIL'}")
    print(f"  sensitivity (Spearman with FS): {s['sensitivity']['spearman']}")
    print(f"  {r.timing['members_per_minute']:.0f} LE members/minute on 2 workers "
          f"(wall {r.timing['wall_s']:.1f} s incl. sampling and gathering)")  # fmt: skip
    return ok, s


def fos_rows(client, n: int, le: dict, out: Path) -> bool:
    r = rockdem.ensemble(CASE, n, method="fos", out=out / "fos", client=client, progress=False)
    s = r.summary
    fs_dem = np.array([m["fs"] if m["fs"] is not None else np.nan for m in r.records])
    fs_le = hoek_bray_fs(r.inputs[:, 0], r.inputs[:, 1])
    dev = np.abs(fs_dem - fs_le) / fs_le
    lo, hi = s["pof_ci95"] if s["pof_ci95"] else (math.nan, math.nan)
    ok = s["n_error"] == 0 and lo <= le["pof"] <= hi
    print(f"DEM fos members: N = {n}, ok {s['n_ok']}, errors {s['n_error']}, failed "
          f"{s['n_failed']}, PoF = {s['pof']} (95 %: {lo:.4f} … {hi:.4f}); LE PoF "
          f"{le['pof']:.5f} -> {'PASS' if ok else 'FAIL'}")  # fmt: skip
    same = int(np.sum((fs_dem < 1) == (fs_le < 1)))
    print(f"  the same {n} members by LE: PoF = {np.mean(fs_le < 1):.4f}; classified alike "
          f"(FS < 1 or not) by both: {same} of {n}")  # fmt: skip
    print(f"  |FS_dem − FS_le| / FS_le: mean {np.nanmean(dev):.4f}, max {np.nanmax(dev):.4f}; "
          f"{r.timing['members_per_minute']:.2f} members/minute on 2 workers")  # fmt: skip
    return ok


def scaling_rows(n: int, out: Path) -> None:
    """Members per minute of ``run`` members (cases/jointed_slope.toml for 1 s, its bedding
    friction ~ uniform(25°, 35°): seconds of DEM each) on 1 and 2 local workers, after a
    warm-up ensemble that makes every worker load the compiled kernels."""
    text = (ROOT / "cases" / "jointed_slope.toml").read_text()
    text = text.replace(
        "friction = 30.0", 'friction = { dist = "uniform", min = 25.0, max = 35.0 }', 1
    )
    case = out / "jointed_slope_ensemble.toml"
    case.write_text(text.replace("duration = 2.0", "duration = 1.0"))
    rate, cpu, wall = {}, {}, {}
    for w in (1, 2):
        with dask_client(workers=w) as c:
            kw = dict(method="run", client=c, progress=False, figures=False)
            rockdem.ensemble(case, w, seed=99, out=out / f"warm{w}", **kw)
            t0 = time.perf_counter()
            r = rockdem.ensemble(case, n, out=out / f"run{w}", **kw)
            rate[w] = 60.0 * n / (time.perf_counter() - t0)
            assert r.summary["n_ok"] == n, [m["reason"] for m in r.records]
            cpu[w] = float(np.mean([m["cpu_s"] for m in r.records]))
            wall[w] = float(np.mean([m["wall_s"] for m in r.records]))
    print(
        f"scaling ({n} DEM run members, jointed slope, 1 s): {rate[1]:.2f} members/min on 1 "
        f"worker, {rate[2]:.2f} on 2, ratio {rate[2] / rate[1]:.2f} (info; shared machine)"
    )
    print(
        f"  per member: CPU {cpu[1]:.2f} s / wall {wall[1]:.2f} s on 1 worker, CPU {cpu[2]:.2f} s"
        f" / wall {wall[2]:.2f} s on 2 (wall/CPU > 1: the cores are shared with other work)"
    )


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--quick", action="store_true")
    p.add_argument("--le", type=int)
    p.add_argument("--fos", type=int, default=0)
    p.add_argument("--scaling", type=int)
    a = p.parse_args()
    n_le = a.le or (20_000 if a.quick else 100_000)
    n_sc = a.scaling if a.scaling is not None else (8 if a.quick else 24)
    ok = True
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        with dask_client(workers=2) as c:
            good, le = le_rows(c, n_le, out)
            ok &= good
            if a.fos:
                ok &= fos_rows(c, a.fos, le, out)
        if n_sc:
            scaling_rows(n_sc, out)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
