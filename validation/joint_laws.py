"""V6 — joint laws: single-joint direct shear through the solvers' own law update.

    python validation/joint_laws.py [--out out/validation/joint_laws] [--quick]

Prints one table per law (expected vs obtained) and exits 1 if a gating row is outside its
tolerance; writes figures (matplotlib, Agg) into ``--out``.

1. Barton–Bandis, PHYSICS.md §5 worked example (JRC0 = 10, JCS0 = 100 MPa, φr = 28°, L0 = 0.1 m,
   Ln = 1 m): JRCn, JCSn, τp at σn = 1 and 5 MPa (± 0.5 %, the peaks of laboratory curves),
   δp ≈ 3.7 mm, Bandis closure tending to Vm, hydraulic aperture, cyclic shear (figure), and a
   shear box (a slab pushed across a base under its weight) run with DEM and with DDA against
   the laboratory curve (± 2 % of the peak). PHYSICS.md's numbers were re-derived from the
   formulas of Barton & Bandis (1982) and Barton & Choubey (1977): they agree (JRCn = 6.3096,
   JCSn = 50.119 MPa, τp = 0.80190 and 3.41273 MPa, δp = 3.673 mm).
2. Continuously yielding: φm − φ = (φm0 − φ) exp(−up/R) (± 1 %), with φm and up measured from
   the shear curve alone; the stiffness right after a reversal is ks (elastic restart).
3. Rate-and-state: Δμss = (a − b) ln(V2/V1) after velocity steps (± 1 %; aging, slip, and
   two state variables with b + b2); a quasi-static spring-slider (the law's elastic spring is
   the machine) is stable at k = 1.2 kc and stick-slips at 0.8 kc, kc = σn (b − a)/Dc; the
   stability threshold found by bisection (steady sliding perturbed by 1 % in θ) is within
   2 % of kc.
4. Bilinear Mohr–Coulomb: peak on each line and the residual envelope.

Tolerances are those of VALIDATION.md V6 and issue 4; ``--quick`` shortens the DEM run only
(the same tolerances).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from common import Check, print_table, print_verdict  # noqa: E402

import rockdem.lab as lab  # noqa: E402
from rockdem.laws.barton_bandis import (  # noqa: E402
    DELTA_P,
    JCSN,
    JRCN,
    peak_strength,
)
from rockdem.laws.bilinear_coulomb import envelope  # noqa: E402

MPA = 1e6
#: PHYSICS.md §5 worked example, with closure and stiffness parameters of a fresh granite joint.
BB = dict(
    jrc=10.0,
    jcs=100e6,
    residual_friction=28.0,
    sample_length=0.1,
    block_length=1.0,
    kni=1e10,  # 10 MPa/mm
    vm=3e-4,  # 0.3 mm
    ks=1e11,  # 100 MPa/mm: above the steepest slope of Barton's pre-peak curve here
)
CY = dict(kn=1e10, ks=1e10, friction=30.0, initial_friction=45.0, roughness=2e-3)
SIG_RS = 10e6
RS = dict(kn=1e12, ks=1e12, mu0=0.6, a=0.010, b=0.015, dc=1e-5, v0=1e-6)
BL = dict(kn=1e10, ks=1e10, friction=45.0, friction_high=30.0, transition_stress=2e6)


# --------------------------------------------------------------------------- Barton–Bandis
def bb_path(u_max: float, n: int, dp: float) -> np.ndarray:
    """Monotonic path with n steps that passes exactly through δp (the peak is a kink)."""
    return np.union1d(np.linspace(0.0, u_max, n + 1)[1:], [dp])


def cyclic_path(amplitude: float, cycles: int, n: int = 2000) -> np.ndarray:
    pts = [0.0]
    for _ in range(cycles):
        pts += [amplitude, -amplitude]
    pts.append(0.0)
    return np.concatenate(
        [np.linspace(a, b, n + 1)[1:] for a, b in zip(pts[:-1], pts[1:], strict=True)]
    )


def barton_bandis(quick: bool, figs: dict) -> list[Check]:
    rows: list[Check] = []
    prm = lab.law_row("barton-bandis", **BB)
    dp = prm[DELTA_P]
    rows.append(Check("JRCn (scale-corrected)", 6.31, prm[JRCN], 0.005, "abs", "-"))
    rows.append(Check("JCSn (scale-corrected)", 50.1, prm[JCSN] / MPA, 0.05, "abs", "MPa", note=""))
    curves = {}
    for s, tp in ((1 * MPA, 0.80), (5 * MPA, 3.41)):
        r = lab.direct_shear("barton-bandis", s, bb_path(0.02, 4000, dp), **BB)
        curves[s] = r
        u_p, t_p = r.peak()
        rows.append(
            Check(f"τp at σn = {s / MPA:g} MPa (lab curve)", tp, t_p / MPA, 0.005, "rel", "MPa")
        )
        exact = float(peak_strength(s, prm[JRCN], prm[JCSN], 28.0))
        rows.append(
            Check(
                f"  same vs Barton's formula (exact {exact / MPA:.5f})",
                exact / MPA,
                t_p / MPA,
                1e-9,
                "rel",
                "MPa",
                gate=False,
            )
        )
        if s == 1 * MPA:
            rows.append(
                Check(
                    "δp (peak of the 1 MPa curve)",
                    3.7,
                    u_p * 1e3,
                    0.05,
                    "abs",
                    "mm",
                    note="PHYSICS.md gives 3.7 mm; the formula 3.673 mm",
                )
            )
    figs["bb_curves"] = curves
    # Closure: Bandis hyperbola tending to Vm.
    kni, vm = BB["kni"], BB["vm"]
    c = lab.normal_closure(
        "barton-bandis", kni * vm * np.array([9.0, 99.0, 999.0]), **{**BB, "kn_max": 1e8 * kni}
    )
    for k, x in enumerate((0.9, 0.99, 0.999)):
        rows.append(
            Check(
                f"closure/Vm at σn = {[9, 99, 999][k]} Kni Vm",
                x,
                c.closure[k] / vm,
                1e-9,
                "rel",
                "-",
            )
        )
    d = lab.normal_closure("barton-bandis", np.geomspace(1e3, 1e9, 200), **BB)
    figs["bb_closure"] = (
        d,
        lab.normal_closure(
            "barton-bandis", np.geomspace(1e3, 1e9, 200), **{**BB, "kn_max": 1e8 * kni}
        ),
    )
    rows.append(
        Check(
            "closure/Vm at σ* (default cap kn_max = 100 Kni)",
            0.9,
            float(lab.normal_closure("barton-bandis", [9 * kni * vm], **BB).closure[0]) / vm,
            1e-9,
            "rel",
            "-",
        )
    )
    # Hydraulic aperture e = E²/JRC0^2.5 (µm) at 1 MPa, E0 = 500 µm.
    h = lab.normal_closure("barton-bandis", [1 * MPA], aperture=300e-6, **BB)
    big_e = 300.0 - h.closure[0] * 1e6
    rows.append(
        Check(
            f"hydraulic aperture e at 1 MPa, E0 = 300 µm (E = {big_e:.0f} µm)",
            min(big_e, big_e**2 / 10**2.5),
            h.hydraulic_aperture[0] * 1e6,
            1e-9,
            "rel",
            "µm",
            note="Barton, Bandis & Bakhtar 1985: e = E²/JRC0^2.5 (µm), E ≥ e",
        )
    )
    # Cyclic shear.
    cyc = lab.direct_shear("barton-bandis", 1 * MPA, cyclic_path(0.01, 2), aperture=500e-6, **BB)
    figs["bb_cyclic"] = cyc
    n = 2000
    first = np.max(np.abs(cyc.shear_stress[: n + 1]))
    later = max(np.max(np.abs(cyc.shear_stress[k * n + 1 : (k + 1) * n + 1])) for k in (1, 2, 3))
    rows.append(
        Check(
            "cyclic: largest later stroke / first peak",
            1.0,
            later / first,
            None,
            "info",
            "-",
            note="< 1: roughness damage carries over reversals",
        )
    )
    rows.append(
        Check(
            "cyclic: energy work − Δstored − dissipated",
            0.0,
            float(np.max(np.abs(cyc.energy_residual)) / cyc.work[-1]),
            1e-4,
            "max",
            "of work",
        )
    )
    # DEM and DDA shear boxes vs the laboratory curve (the default [contact] tolerance: the
    # narrow phase keeps the dilating contacts).
    u_dem = 6e-3 if quick else 12e-3
    ref = lab.direct_shear("barton-bandis", 1 * MPA, bb_path(0.015, 6000, dp), **BB)
    peak = ref.peak()[1]
    for method in ("dem", "dda"):
        name = method.upper()
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # DDA: "local damping is not used by DDA"
            box = lab.dem_direct_shear(
                "barton-bandis",
                BB,
                normal_stress=1 * MPA,
                shear_displacement=u_dem,
                velocity=4e-3 if quick else 2e-3,
                method=method,
            )
        wall = time.perf_counter() - t0
        figs[f"bb_{method}"] = (box, ref)
        u = box.shear_displacement
        live = box.pushing & (u > 1e-5)
        tau_lab = np.interp(u[live], ref.shear_displacement, ref.shear_stress)
        err = float(np.max(np.abs(box.shear_stress[live] - tau_lab)) / peak)
        extra = {"steps": box.steps, "wall s": round(wall, 2)}
        rows.append(
            Check(
                f"{name} vs lab: max |Δτ| / τp along the curve",
                0.0,
                err,
                0.02,
                "max",
                "-",
                extra=extra,
            )
        )
        rows.append(
            Check(
                f"{name} peak τ",
                peak / MPA,
                float(np.max(box.shear_stress)) / MPA,
                0.02,
                "rel",
                "MPa",
            )
        )
        dil = float(np.interp(u[-1], ref.shear_displacement, ref.normal_displacement))
        rows.append(
            Check(
                f"{name} dilation at us = {u[-1] * 1e3:.1f} mm",
                dil * 1e3,
                float(box.normal_displacement[-1]) * 1e3,
                0.02,
                "rel",
                "mm",
            )
        )
        rows.append(
            Check(
                f"{name} energy ledger relative residual",
                0.0,
                float(box.energy["relative_residual"]),
                1e-3,
                "max",
                "-",
            )
        )
    return rows


# --------------------------------------------------------------------------- CY
def continuously_yielding(figs: dict) -> list[Check]:
    rows: list[Check] = []
    ks, phi, phi0, rough = CY["ks"], CY["friction"], CY["initial_friction"], CY["roughness"]
    r = lab.direct_shear("continuously-yielding", 1 * MPA, 0.02, steps=4000, **CY)
    us, tau, sig = r.shear_displacement, r.shear_stress, r.normal_stress
    f = np.diff(tau) / (ks * np.diff(us))
    on_bound = f <= 0.0
    use = on_bound | (f < 0.9)
    tm = np.where(on_bound, tau[1:], tau[:-1] / (1.0 - np.minimum(f, 0.99)))
    phi_m = np.degrees(np.arctan(tm[use] / sig[1:][use]))
    up = (us - tau / ks)[:-1][use]
    keep = up < 5 * rough
    rel = (phi_m[keep] - phi) / ((phi0 - phi) * np.exp(-up[keep] / rough)) - 1.0
    figs["cy"] = (r, up, phi_m)
    rows.append(
        Check(
            "φm − φ vs (φm0 − φ) exp(−up/R): max rel. error, up ≤ 5R",
            0.0,
            float(np.max(np.abs(rel))),
            0.01,
            "max",
            "-",
            note="φm and up measured from the τ(us) curve, not read from the state",
        )
    )
    rows.append(
        Check(
            "residual friction reached (τ/σn at 10 R)",
            math.tan(math.radians(phi)),
            tau[-1] / sig[-1],
            1e-3,
            "rel",
            "-",
        )
    )
    a = 0.004
    path = np.concatenate([np.linspace(0, a, 1001)[1:], np.linspace(a, -a, 2001)[1:]])
    rv = lab.direct_shear("continuously-yielding", 1 * MPA, path, **CY)
    k = 1000
    slope = (rv.shear_stress[k + 1] - rv.shear_stress[k]) / (
        rv.shear_displacement[k + 1] - rv.shear_displacement[k]
    )
    figs["cy_rev"] = rv
    rows.append(Check("stiffness right after reversal / ks", 1.0, slope / ks, 1e-9, "rel", "-"))
    return rows


# --------------------------------------------------------------------------- rate-state
def velocity_step(v1, v2, slip, n, **kw):
    u1 = np.linspace(0.0, slip, n + 1)[1:]
    t1 = u1 / v1
    u = np.concatenate([u1, slip + u1])
    t = np.concatenate([t1, t1[-1] + u1 / v2])
    return lab.direct_shear("rate-state", SIG_RS, u, time=t, **{**RS, **kw}), n


def spring_slider(k_ratio, evolution="aging", slip=400e-5, n=40000):
    kc = SIG_RS * (RS["b"] - RS["a"]) / RS["dc"]
    u = np.linspace(0.0, slip, n + 1)[1:]
    r = lab.direct_shear(
        "rate-state",
        SIG_RS,
        u,
        velocity=RS["v0"],
        evolution=evolution,
        **{**RS, "ks": k_ratio * kc},
    )
    return r.state[:, 2] / RS["v0"], r


def growth(vr, n_win=10) -> float:
    """log10 of the late/early oscillation amplitude after sliding starts (< 0: decaying)."""
    w = np.array_split(vr, n_win)
    amp = np.array([np.ptp(x) for x in w])
    onset = int(np.argmax([np.max(x) > 0.5 for x in w]))
    amp = amp[onset + 1 :]
    return float(np.log10(max(amp[-1], 1e-300) / amp[0]))


def perturbation_growth(k_ratio, evolution="aging", slip=400e-5, n=40000) -> float:
    """log10 of the late/early amplitude of V after starting at steady sliding at V0 with θ
    1 % above θss (> 0: steady sliding is unstable)."""
    kc = SIG_RS * (RS["b"] - RS["a"]) / RS["dc"]
    u = np.linspace(0.0, slip, n + 1)[1:]
    params = {**RS, "ks": k_ratio * kc, "theta0": 1.01 * RS["dc"] / RS["v0"]}
    r = lab.direct_shear(
        "rate-state",
        SIG_RS,
        u,
        velocity=RS["v0"],
        evolution=evolution,
        initial_shear_stress=RS["mu0"] * SIG_RS,
        **params,
    )
    w = np.array_split(r.state[1:, 2] / RS["v0"], 8)
    return float(np.log10(np.ptp(w[-1]) / np.ptp(w[1])))


def rate_state(figs: dict) -> list[Check]:
    rows: list[Check] = []
    a, b, dc = RS["a"], RS["b"], RS["dc"]
    steps = {}
    for evol, v1, v2 in (("aging", 1e-6, 1e-5), ("slip", 1e-6, 1e-5), ("aging", 1e-5, 1e-7)):
        r, n = velocity_step(v1, v2, 40 * dc, 4000, evolution=evol)
        mu = r.shear_stress / r.normal_stress
        steps[(evol, v1, v2)] = r
        rows.append(
            Check(
                f"Δμss {evol}, V {v1:g} → {v2:g} m/s",
                (a - b) * math.log(v2 / v1),
                mu[-1] - mu[n],
                0.01,
                "rel",
                "-",
            )
        )
    b2, dc2 = 0.004, 4 * dc
    r, n = velocity_step(1e-6, 1e-5, 200 * dc, 8000, b2=b2, dc2=dc2)
    mu = r.shear_stress / r.normal_stress
    rows.append(
        Check(
            "Δμss two state variables (a − b − b2) ln 10",
            (a - b - b2) * math.log(10),
            mu[-1] - mu[n],
            0.01,
            "rel",
            "-",
        )
    )
    figs["rs_steps"] = steps
    kc = SIG_RS * (b - a) / dc
    sliders = {}
    for evol in ("aging", "slip"):
        for f in (1.2, 0.8):
            vr, rr = spring_slider(f, evol)
            sliders[(evol, f)] = (vr, rr)
            g = growth(vr)
            if f > 1:
                rows.append(
                    Check(
                        f"spring-slider k = {f} kc ({evol}): late/early amplitude",
                        0.0,
                        10**g,
                        1e-2,
                        "max",
                        "-",
                        note="stable: the oscillation decays",
                    )
                )
            else:
                late = vr[3 * len(vr) // 4 :]
                rows.append(
                    Check(
                        f"spring-slider k = {f} kc ({evol}): V_max/V_load late",
                        1.0,
                        float(np.max(late)),
                        None,
                        "info",
                        "-",
                        extra={"growth log10": round(g, 2)},
                        note="stick-slip: sustained bursts (growth ≥ 0)",
                    )
                )
                rows.append(
                    Check(
                        f"  stick-slip sustained ({evol}): −growth log10",
                        0.0,
                        max(0.0, -g),
                        0.3,
                        "max",
                        "-",
                    )
                )
    figs["rs_slider"] = sliders
    # Bisection for the numerical threshold (aging law): start at steady sliding with θ 1 %
    # above θss and classify the small oscillation as growing or decaying.
    lo, hi = 0.8, 1.2
    for _ in range(10):
        mid = 0.5 * (lo + hi)
        if perturbation_growth(mid) < 0.0:
            hi = mid
        else:
            lo = mid
    k_num = 0.5 * (lo + hi) * kc
    rows.append(
        Check(
            "spring-slider stability threshold (bisection) vs kc = σn(b − a)/Dc",
            kc / 1e9,
            k_num / 1e9,
            0.02,
            "rel",
            "GPa/m",
            note="from steady sliding perturbed by 1 % in θ (linear stability); load-point "
            "step 0.01 Dc",
        )
    )
    return rows


# --------------------------------------------------------------------------- bilinear
def bilinear(figs: dict) -> list[Check]:
    rows: list[Check] = []
    t1, t2 = math.tan(math.radians(45.0)), math.tan(math.radians(30.0))
    c2 = 2e6 * (t1 - t2)
    prm = lab.law_row("bilinear-coulomb", **BL)
    sig = np.linspace(0.0, 8e6, 81)
    figs["bl"] = (sig, [envelope(prm, s, 0)[0] for s in sig], [envelope(prm, s, 1)[0] for s in sig])
    for s in (1e6, 4e6):
        expected = min(s * t1, c2 + s * t2)
        # the peak envelope, measured as the sliding plateau of a joint whose residual envelope
        # is the peak one (with the default residual the first slip drops at once)
        same = dict(BL, residual_friction=45.0, residual_friction_high=30.0)
        p = lab.direct_shear("bilinear-coulomb", s, 0.004, steps=4000, **same)
        rows.append(
            Check(
                f"peak at σn = {s / MPA:g} MPa ({'low' if s < 2e6 else 'high'} line)",
                expected / MPA,
                p.shear_stress[-1] / MPA,
                1e-9,
                "rel",
                "MPa",
            )
        )
        r = lab.direct_shear("bilinear-coulomb", s, 0.004, steps=4000, **BL)
        rows.append(
            Check(
                f"residual at σn = {s / MPA:g} MPa",
                s * t2 / MPA,
                r.shear_stress[-1] / MPA,
                1e-12,
                "rel",
                "MPa",
            )
        )
    return rows


# --------------------------------------------------------------------------- figures
def write_figures(out: Path, figs: dict) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    written = []

    def save(fig, name):
        p = out / name
        fig.tight_layout()
        fig.savefig(p, dpi=120)
        plt.close(fig)
        written.append(p)

    if "bb_curves" in figs:
        fig, ax = plt.subplots(2, 1, figsize=(7, 7), sharex=True)
        for s, r in figs["bb_curves"].items():
            ax[0].plot(
                r.shear_displacement * 1e3, r.shear_stress / MPA, label=f"σn = {s / MPA:g} MPa"
            )
            ax[1].plot(r.shear_displacement * 1e3, r.normal_displacement * 1e3)
            u_p, t_p = r.peak()
            ax[0].plot([u_p * 1e3], [t_p / MPA], "ko", ms=4)
        ax[0].axvline(3.673, color="0.6", lw=0.8, ls="--")
        ax[0].set_ylabel("shear stress (MPa)")
        ax[0].legend()
        ax[0].set_title("Barton–Bandis, PHYSICS.md §5 example (CNL)")
        ax[1].set_xlabel("shear displacement (mm)")
        ax[1].set_ylabel("dilation (mm)")
        save(fig, "bb_monotonic.png")
    if "bb_cyclic" in figs:
        r = figs["bb_cyclic"]
        fig, ax = plt.subplots(3, 1, figsize=(7, 9), sharex=True)
        ax[0].plot(r.shear_displacement * 1e3, r.shear_stress / MPA)
        ax[0].set_ylabel("shear stress (MPa)")
        ax[0].set_title("Barton–Bandis cyclic shear, σn = 1 MPa (±10 mm, 2 cycles)")
        ax[1].plot(r.shear_displacement * 1e3, r.normal_displacement * 1e3)
        ax[1].set_ylabel("dilation (mm)")
        ax[2].plot(r.shear_displacement * 1e3, r.hydraulic_aperture * 1e6, label="hydraulic e")
        ax[2].plot(r.shear_displacement * 1e3, r.mechanical_aperture * 1e6, label="mechanical E")
        ax[2].set_ylabel("aperture (µm)")
        ax[2].set_xlabel("shear displacement (mm)")
        ax[2].legend()
        save(fig, "bb_cyclic.png")
    if "bb_closure" in figs:
        d, d2 = figs["bb_closure"]
        vm = BB["vm"]
        fig, ax = plt.subplots(figsize=(7, 4.5))
        ax.plot(d.closure * 1e3, d.normal_stress / MPA, label="default cap (kn_max = 100 Kni)")
        ax.plot(d2.closure * 1e3, d2.normal_stress / MPA, "--", label="kn_max = 1e8 Kni")
        ax.axvline(vm * 1e3, color="k", lw=0.8, label="Vm")
        ax.set_yscale("log")
        ax.set_xlabel("closure ΔV (mm)")
        ax.set_ylabel("normal stress (MPa)")
        ax.set_title("Bandis hyperbolic closure")
        ax.legend()
        save(fig, "bb_closure.png")
    if "bb_dem" in figs:
        dem, ref = figs["bb_dem"]
        fig, ax = plt.subplots(2, 1, figsize=(7, 7), sharex=True)
        ax[0].plot(ref.shear_displacement * 1e3, ref.shear_stress / MPA, label="laboratory driver")
        ax[1].plot(ref.shear_displacement * 1e3, ref.normal_displacement * 1e3)
        for key, mark, label in (("bb_dem", ".", "DEM shear box"), ("bb_dda", "x", "DDA")):
            if key not in figs:
                continue
            box = figs[key][0]
            m = box.pushing
            ax[0].plot(
                box.shear_displacement[m] * 1e3,
                box.shear_stress[m] / MPA,
                mark,
                ms=3,
                label=label,
            )
            ax[1].plot(
                box.shear_displacement[m] * 1e3, box.normal_displacement[m] * 1e3, mark, ms=3
            )
        ax[0].set_ylabel("shear stress (MPa)")
        ax[0].legend()
        ax[0].set_title("Barton–Bandis joint: DEM and DDA vs laboratory driver (σn = 1 MPa)")
        m = dem.pushing
        ax[1].set_xlim(0, dem.shear_displacement[-1] * 1e3 * 1.05)
        ax[1].set_ylim(-0.02, max(0.05, 1.2 * float(np.max(dem.normal_displacement[m])) * 1e3))
        ax[1].set_xlabel("shear displacement (mm)")
        ax[1].set_ylabel("dilation (mm)")
        save(fig, "bb_dem_vs_lab.png")
    if "cy" in figs:
        r, up, phi_m = figs["cy"]
        rv = figs["cy_rev"]
        fig, ax = plt.subplots(2, 1, figsize=(7, 7))
        ax[0].semilogy(up / CY["roughness"], phi_m - CY["friction"], ".", ms=3, label="from τ(us)")
        x = np.linspace(0, 6, 100)
        ax[0].semilogy(
            x, (CY["initial_friction"] - CY["friction"]) * np.exp(-x), label="(φm0 − φ) exp(−up/R)"
        )
        ax[0].set_xlim(0, 6)
        ax[0].set_ylim(1e-2, 20)
        ax[0].set_xlabel("up / R")
        ax[0].set_ylabel("φm − φ (deg)")
        ax[0].legend()
        ax[0].set_title("Continuously yielding joint")
        ax[1].plot(rv.shear_displacement * 1e3, rv.shear_stress / MPA)
        ax[1].set_xlabel("shear displacement (mm)")
        ax[1].set_ylabel("shear stress (MPa)")
        save(fig, "cy_decay_and_reversal.png")
    if "rs_steps" in figs:
        fig, ax = plt.subplots(figsize=(7, 4.5))
        for (evol, v1, v2), r in figs["rs_steps"].items():
            ax.plot(
                r.shear_displacement / RS["dc"],
                r.shear_stress / r.normal_stress,
                label=f"{evol}, {v1:g} → {v2:g} m/s",
            )
        ax.set_xlabel("slip / Dc")
        ax.set_ylabel("friction μ")
        ax.set_title("Rate-and-state velocity steps (σn = 10 MPa)")
        ax.legend()
        save(fig, "rs_velocity_steps.png")
    if "rs_slider" in figs:
        fig, ax = plt.subplots(2, 1, figsize=(7, 7), sharex=True)
        for (evol, f), (vr, r) in figs["rs_slider"].items():
            ax[0].semilogy(
                r.shear_displacement / RS["dc"], np.maximum(vr, 1e-6), label=f"{evol}, k = {f} kc"
            )
            ax[1].plot(r.shear_displacement / RS["dc"], r.shear_stress / SIG_RS)
        ax[0].set_ylabel("V / V_load")
        ax[0].legend()
        ax[0].set_title("Quasi-static spring-slider")
        ax[1].set_xlabel("load-point displacement / Dc")
        ax[1].set_ylabel("friction μ")
        save(fig, "rs_spring_slider.png")
    if "bl" in figs:
        sig, peak, res = figs["bl"]
        fig, ax = plt.subplots(figsize=(6, 4.5))
        ax.plot(sig / MPA, np.array(peak) / MPA, label="peak")
        ax.plot(sig / MPA, np.array(res) / MPA, label="residual")
        ax.set_xlabel("normal stress (MPa)")
        ax.set_ylabel("shear strength (MPa)")
        ax.set_title("Bilinear Mohr–Coulomb envelopes")
        ax.legend()
        save(fig, "bilinear_envelopes.png")
    return written


SECTIONS = (
    ("V6 Barton–Bandis (PHYSICS.md §5 worked example)", "bb"),
    ("V6 Continuously yielding", "cy"),
    ("V6 Rate-and-state friction", "rs"),
    ("Bilinear Mohr–Coulomb", "bl"),
)


def collect(quick: bool = False, figs: dict | None = None) -> dict[str, list[Check]]:
    figs = {} if figs is None else figs
    run = {
        "bb": lambda: barton_bandis(quick, figs),
        "cy": lambda: continuously_yielding(figs),
        "rs": lambda: rate_state(figs),
        "bl": lambda: bilinear(figs),
    }
    return {title: run[key]() for title, key in SECTIONS}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/validation/joint_laws", help="folder for the figures")
    ap.add_argument("--quick", action="store_true", help="shorter DEM shear box run")
    args = ap.parse_args(argv)
    figs: dict = {}
    t0 = time.perf_counter()
    tables = collect(args.quick, figs)
    all_rows = []
    for title, rows in tables.items():
        print_table(title, rows)
        all_rows += rows
    for p in write_figures(Path(args.out), figs):
        print(f"figure: {p}")
    print(f"wall time {time.perf_counter() - t0:.1f} s")
    return print_verdict(all_rows, "joint_laws")


if __name__ == "__main__":
    sys.exit(main())
