"""V7 — RBSM elasticity: uniaxial stress (E, ν), cantilever vs Timoshenko, 1D bar p-wave speed.

    python validation/rbsm_elasticity.py [--quick]

Prints three tables and exits 1 if a gating row is outside its tolerance.

1. Uniaxial stress, plane stress, on a quad grid and on a Voronoi assembly (1 m × 2 m, between a
   fixed rigid base and a rigid platen pushed down by 0.1 mm). E = σ / ε_yy and ν = −ε_xx / ε_yy
   from a least-squares uniform strain of the cell sites in the middle half of the specimen
   (away from the platens), σ = platen reaction / width. Gating: ν_input = 0, E within 2 %.
   Other ν_input: the spring network cannot carry Poisson's effect as a continuum does
   (docs/rbsm.md): expected values are the network's own E_net, ν_net (random isotropic
   network, uniform strain) for Voronoi, and E_n = E/(1 − ν²), ν = 0 for the square grid.
2. Cantilever L/H = 10, plane stress, ν = 0, m = 2 … 32 square cells through the depth, tip
   shear traction on the end face, clamped in a rigid block. Tip deflection (mean over the end
   face) vs Timoshenko beam theory δ = PL³/3EI + PL/(κGA), κ = 5/6. Gating: m ≥ 8 within 1 %.
   The observed order is log2 of the ratio of successive differences δ(m) − δ(2m).
3. 1D bar of n square cells (E/ρ = 1e9/2500), fixed ends, standing wave of 10 cells per
   wavelength: phase speed ω/k from the explicit bond kernel (central differences) vs √(E/ρ):
   the spatial dispersion of a rigid-body chain is sin(kh/2)/(kh/2) − 1 = −1.64 % (VALIDATION.md:
   ≈ 1.6 %), plus the time-integration error of the step used.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from common import Check, print_table  # noqa: E402
from rbsm_common import (  # noqa: E402
    cantilever_scene,
    network_moduli,
    site_strain,
    timoshenko_tip,
    tip_deflection,
    uniaxial_scene,
)

import rockdem  # noqa: E402
from rockdem.model.model import build_model  # noqa: E402
from rockdem.solvers.rbsm.driver import RbsmSolver  # noqa: E402


def uniaxial(cells, nu, size=0.1, seed=1, E=1e9, W=1.0, H=2.0):
    t0 = time.perf_counter()
    model = build_model(uniaxial_scene(cells, size, W=W, H=H, E=E, nu=nu, seed=seed))
    s = RbsmSolver(model)
    s.advance(1.0)
    sigma = -s.reactions()[model.blocks.index("platen"), 1] / W
    sel = (model.blocks.kind == 0) & (np.abs(model.sites[:, 1] - 0.5 * H) < 0.25 * H)
    exx, eyy, _ = site_strain(model, s.u, sel)
    return sigma / -eyy, -exx / eyy, model.blocks.n_blocks, time.perf_counter() - t0


def uniaxial_rows(quick: bool) -> list[Check]:
    rows = []
    E = 1e9
    nus = (0.0, 0.2) if quick else (0.0, 0.1, 0.2, 0.3)
    for cells in ("quad", "voronoi"):
        for nu in nus:
            e, v, n, wall = uniaxial(cells, nu)
            if cells == "quad":
                e_exp, v_exp = E / (1 - nu * nu), 0.0
            else:
                e_exp, v_exp = network_moduli(E, nu)
            extra = {"cells": n, "ν obtained": v, "ν expected": v_exp, "wall s": wall}
            if nu == 0.0:
                rows.append(Check(f"{cells} ν=0: E", E, e, 0.02, unit="Pa", extra=extra))
            else:
                rows.append(
                    Check(
                        f"{cells} ν={nu:g}: E vs E_input",
                        E,
                        e,
                        0.02,
                        unit="Pa",
                        gate=False,
                        extra=extra,
                    )  # fmt: skip
                )
                rows.append(
                    Check(
                        f"{cells} ν={nu:g}: E vs network theory",
                        e_exp,
                        e,
                        0.02,
                        unit="Pa",
                        gate=False,
                        extra=extra,
                    )  # fmt: skip
                )
    if not quick:
        for seed in (2, 3):
            e, v, n, wall = uniaxial("voronoi", 0.0, seed=seed)
            rows.append(
                Check(f"voronoi ν=0 seed {seed}: E", E, e, 0.02, unit="Pa",
                      extra={"cells": n, "ν obtained": v, "ν expected": 0.0, "wall s": wall})
            )  # fmt: skip
    return rows


def cantilever(m, nu=0.0, L=10.0, H=1.0, E=1e9, P=1e3):
    t0 = time.perf_counter()
    model = build_model(cantilever_scene(m, L=L, H=H, E=E, nu=nu, P=P))
    s = RbsmSolver(model)
    s.advance(1.0)
    return tip_deflection(model, s.u, L), model.blocks.n_blocks, time.perf_counter() - t0


def cantilever_rows(quick: bool) -> list[Check]:
    ms = (2, 4, 8, 16) if quick else (2, 4, 8, 16, 32)
    L, H, E, P = 10.0, 1.0, 1e9, 1e3
    ref = timoshenko_tip(P, L, H, E, 0.0)
    res = [cantilever(m) for m in ms]
    rows = []
    for k, (m, (d, n, wall)) in enumerate(zip(ms, res, strict=True)):
        extra = {"cells": n, "wall s": wall}
        if 0 < k < len(ms) - 1:
            d0, d1, d2 = res[k - 1][0], d, res[k + 1][0]
            extra["order"] = math.log2(abs(d0 - d1) / abs(d1 - d2)) if d1 != d2 else math.inf
        rows.append(Check(f"m = {m:2d} (h = H/{m})", ref, d, 0.01, unit="m", gate=m >= 8,
                          extra=extra))  # fmt: skip
    d, n, wall = cantilever(8, nu=0.25)
    rows.append(
        Check("m = 8, ν = 0.25 (Kawai E_n = E/(1−ν²))", timoshenko_tip(P, L, H, E, 0.25), d, 0.01,
              unit="m", gate=False, extra={"cells": n, "wall s": wall},
              note="bending stiffness uses E_n = E/(1−ν²) (no Poisson coupling in the network): "
              "the beam is stiffer by about 1−ν² = 6 %")
    )  # fmt: skip
    return rows


def bar_wave(n_wave=10, n_cells=100, E=1e9, rho=2500.0, courant=0.1):
    """Standing wave in a fixed–fixed chain of square cells through rbsm.kernels.bond_forces."""
    from rbsm_common import bar_model

    from rockdem.solvers.rbsm import kernels as RK

    model = bar_model(n_cells, E=E, rho=rho)
    b = model.blocks
    p = model.bonds.point_arrays(b.centroid)
    h = 1.0
    k = 2.0 * math.pi / (n_wave * h)
    free = b.kind == 0
    x0 = b.centroid[:, 0]
    pos = np.zeros((b.n_blocks, 3))
    pos[:, :2] = b.centroid
    amp = 1e-6
    pos[free, 0] += amp * np.sin(k * x0[free])
    vel = np.zeros((b.n_blocks, 3))
    m3 = np.column_stack([b.mass, b.mass, b.inertia])
    c = math.sqrt(E / rho)
    dt = courant * h / c
    pstate = np.zeros(model.bonds.n_points, np.int8)
    phist = np.zeros((model.bonds.n_points, RK.N_PHIST))
    retire = np.array([np.inf, np.inf])
    frc = np.zeros_like(pos)
    probe = int(np.argmax(np.where(free, np.abs(np.sin(k * x0)), 0.0)))
    omega0 = c * k * math.sin(k * h / 2) / (k * h / 2)
    n_steps = int(3.0 * 2 * math.pi / omega0 / dt)
    trace = np.zeros(n_steps)
    npt = model.bonds.n_points
    for s in range(n_steps):
        frc[:] = 0.0
        RK.bond_forces(npt, pos, p["a"], p["b"], p["ra"], p["rb"], p["normal"], p["w"], p["kn"],
                       p["ks"], p["strength"], pstate, phist, retire, frc)  # fmt: skip
        vel[free] += frc[free] / m3[free] * dt
        pos[free] += vel[free] * dt
        trace[s] = pos[probe, 0] - b.centroid[probe, 0]
    # Period from the zero crossings (linear interpolation).
    sgn = np.sign(trace)
    idx = np.flatnonzero(sgn[:-1] * sgn[1:] < 0)
    tz = (idx + trace[idx] / (trace[idx] - trace[idx + 1])) * dt
    period = 2.0 * np.mean(np.diff(tz))
    return (2.0 * math.pi / period) / k, c, dt * c / h


def bar_wave_dem(n_wave=10, n_cells=100, E=1e9, rho=2500.0, courant=0.1, residual=False):
    """The same standing wave through the explicit DEM solver (method = "dem", bonds as one
    more interaction of the step): initial velocity v0 sin(kx), displacement trace of the cell
    at an antinode; returns (phase speed, √(E/ρ), c Δt/h) and, with ``residual``, the largest
    relative energy residual over the run."""
    from rbsm_common import bar_scene

    from rockdem.model.model import build_model
    from rockdem.solvers.dem.driver import DemSolver

    h = 1.0
    c = math.sqrt(E / rho)
    dt = courant * h / c
    scene = bar_scene(n_cells, E=E, rho=rho, h=h)
    # Bonded faces need a joint law for when they break (never here): soft, so that the
    # contact Δt bound does not constrain the step.
    scene.joints = [
        rockdem.Joint(name="j", law="coulomb", params={"kn": 1e3, "ks": 1e3, "friction": 30.0})
    ]
    scene.solver = rockdem.Solver(method="dem", duration=1.0, dt=dt)
    model = build_model(scene)
    b = model.blocks
    k = 2.0 * math.pi / (n_wave * h)
    free = b.kind == 0
    x0 = b.centroid[:, 0]
    model.velocity0[free, 0] = 1e-3 * np.sin(k * x0[free])
    solver = DemSolver(model)
    probe = int(np.argmax(np.where(free, np.abs(np.sin(k * x0)), 0.0)))
    omega0 = c * k * math.sin(k * h / 2) / (k * h / 2)
    n_steps = int(3.0 * 2 * math.pi / omega0 / dt)
    trace = np.zeros(n_steps)
    worst = 0.0
    for s in range(n_steps):
        if solver.advance((s + 1) * dt) != 0:
            raise RuntimeError(solver.failure_message(solver.advance((s + 1) * dt)))
        trace[s] = solver.pos[probe, 0] - b.centroid[probe, 0]
        if residual:
            worst = max(worst, abs(solver.energy()["relative_residual"]))
    sgn = np.sign(trace)
    idx = np.flatnonzero(sgn[:-1] * sgn[1:] < 0)
    tz = (idx + trace[idx] / (trace[idx] - trace[idx + 1])) * dt
    period = 2.0 * np.mean(np.diff(tz))
    out = (2.0 * math.pi / period) / k, c, dt * c / h
    return (*out, worst) if residual else out


def wave_rows(quick: bool) -> list[Check]:
    rows = []
    for courant in (0.1,) if quick else (0.1, 0.5):
        cph, c, cr = bar_wave(courant=courant)
        kh = 2 * math.pi / 10
        disp = math.sin(kh / 2) / (kh / 2)
        rows.append(
            Check(f"10 cells/λ, c Δt/h = {cr:.2g}: phase speed", c, cph, 0.02, unit="m/s",
                  extra={"expected error %": 100 * (disp - 1)},
                  note="gating: within 2 % of √(E/ρ); the chain's own dispersion is −1.64 %")
        )  # fmt: skip
        cph, c, cr = bar_wave_dem(courant=courant)
        rows.append(
            Check(f"10 cells/λ, c Δt/h = {cr:.2g}: phase speed, DEM solver", c, cph, 0.02,
                  unit="m/s", extra={"expected error %": 100 * (disp - 1)},
                  note="method = 'dem' with bonds in the explicit step (dynamic RBSM)")
        )  # fmt: skip
    return rows


def collect(quick: bool = False) -> dict:
    return {
        "uniaxial": uniaxial_rows(quick),
        "cantilever": cantilever_rows(quick),
        "wave": wave_rows(quick),
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args(argv)
    tables = collect(args.quick)
    print_table("V7.1 uniaxial stress (plane stress, E = 1 GPa)", tables["uniaxial"])
    print_table("V7.2 cantilever L/H = 10 vs Timoshenko (plane stress)", tables["cantilever"])
    print_table("V7.3 1D bar p-wave speed (explicit bond kernel)", tables["wave"])
    bad = [c for t in tables.values() for c in t if c.gate and not c.passed]
    print("V7 RBSM elasticity:", "FAIL" if bad else "pass")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
