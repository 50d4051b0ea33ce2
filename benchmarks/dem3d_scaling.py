"""Scaling of the 3D explicit DEM on a stacked-box wall, 1e3 to 1e5 blocks (issue 13).

Run::

    python benchmarks/dem3d_scaling.py                   # N = 1e3, 1e4, 1e5
    python benchmarks/dem3d_scaling.py --sizes 1000 --steps 200

The wall: nx × 2 × nz unit-aspect boxes 0.4 × 0.4 × 0.4 m stacked in columns (every box face
touching its neighbours exactly, coordinates integer multiples of 0.4 m) on one fixed base slab,
written as a scene file the way a user writes one (`[scene] dim = 3`, corners only, one Coulomb
joint kn = ks = 1e10 Pa/m, φ 30°, local damping 0.8, `start = "as-placed"`, so the timed steps
are ordinary steps of a settling wall, not the equilibrium start). Printed per N: the build
time (load_scene + build_model + solver), steps per second over a fixed number of steps after
a warm-up, sub-contacts (mean), sub-contact updates per second and ns per update, and the ratio
of the per-update cost to the smallest N (the issue asks ≤ 1.5× from 1e3 to 1e5 and ≥ 1e6
updates/s on one core at 1e4). Nothing is asserted.
"""

from __future__ import annotations

import os

for _v in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import rockdem  # noqa: E402
from rockdem.model.model import build_model  # noqa: E402
from rockdem.solvers import make_solver  # noqa: E402

SIZE = 0.4  # m, box edge


def wall_toml(n: int) -> str:
    """Scene text of a wall of about ``n`` boxes, twice as long as high, two boxes thick."""
    nz = max(1, round(math.sqrt(n / 4.0)))
    nx = max(1, round(n / (2 * nz)))
    lines = [
        '[scene]\nname = "wall3d"\ndim = 3\ngravity = [0.0, 0.0, -9.81]\n',
        '[[material]]\nname = "rock"\ndensity = 2500.0\n',
        '[[joint]]\nname = "j"\nlaw = "coulomb"\nkn = 1e10\nks = 1e10\nfriction = 30.0\n',
    ]

    def corners(i0, i1, j0, j1, k0, k1):
        return [
            [i * SIZE, j * SIZE, k * SIZE] for i in (i0, i1) for j in (j0, j1) for k in (k0, k1)
        ]

    lines.append(
        '[[block]]\nname = "base"\nmaterial = "rock"\nfixed = true\n'
        f"vertices = {corners(-1, nx + 1, -1, 3, -1, 0)}\n"
    )
    for i in range(nx):
        for j in range(2):
            for k in range(nz):
                lines.append(
                    f'[[block]]\nname = "b{i}_{j}_{k}"\nmaterial = "rock"\n'
                    f"vertices = {corners(i, i + 1, j, j + 1, k, k + 1)}\n"
                )
    lines.append(
        '[solver]\nmethod = "dem"\nduration = 1.0\nstart = "as-placed"\n'
        'damping = { kind = "local", factor = 0.8 }\n[output]\ninterval = 1.0\n'
    )
    return "\n".join(lines)


def measure(n: int, steps: int, folder: Path) -> dict:
    path = folder / f"wall{n}.toml"
    path.write_text(wall_toml(n))
    t0 = time.perf_counter()
    scene = rockdem.load_scene(path)
    model = build_model(scene)
    solver = make_solver(model)
    build = time.perf_counter() - t0
    dt = solver.dt
    solver.advance(20 * dt)  # warm-up: pair list, buffers
    s0, c0, t0 = solver.steps, 0, time.perf_counter()
    contacts = []
    while solver.steps - s0 < steps:
        solver.advance(solver.time + 20 * dt)
        contacts.append(len(solver.contacts()["block_a"]))
        c0 += 1
    wall = time.perf_counter() - t0
    done = solver.steps - s0
    mean_contacts = sum(contacts) / len(contacts)
    updates = mean_contacts * done / wall
    return dict(
        blocks=model.blocks.n_blocks,
        build_s=build,
        steps_per_s=done / wall,
        contacts=mean_contacts,
        updates_per_s=updates,
        ns_per_update=1e9 / updates,
    )


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sizes", type=int, nargs="+", default=[1000, 10000, 100000])
    p.add_argument("--steps", type=int, default=400)
    args = p.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        measure(20, 40, Path(tmp))  # compile / load the kernels outside the timings
        rows = [measure(n, args.steps, Path(tmp)) for n in args.sizes]
    base = rows[0]["ns_per_update"]
    print(f"{'blocks':>8} {'build s':>8} {'steps/s':>9} {'sub-contacts':>13} "
          f"{'updates/s':>11} {'ns/update':>10} {'× smallest':>10}")  # fmt: skip
    for r in rows:
        print(
            f"{r['blocks']:8d} {r['build_s']:8.2f} {r['steps_per_s']:9.1f} {r['contacts']:13.0f} "
            f"{r['updates_per_s']:11.3e} {r['ns_per_update']:10.0f} "
            f"{r['ns_per_update'] / base:10.2f}"
        )
    print("targets: ≥ 1e6 updates/s at 1e4 blocks; ns/update within 1.5× from 1e3 to 1e5; "
          "build ≤ 60 s at 1e5")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
