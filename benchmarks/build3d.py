"""Build time of 3D block models: cutting a domain by joint sets, then assembling Blocks3D.

Run::

    python benchmarks/build3d.py                     # N ≈ 1e3, 1e4, 1e5 blocks
    python benchmarks/build3d.py --sizes 1000 10000
    python benchmarks/build3d.py --sets 4            # a fourth set, cut piece by piece

A 100 m cube is cut by three oblique persistent joint sets (dip/dip direction 35/120, 80/010,
60/250; a fourth, 20/300, with ``--sets 4``), the spacing chosen so that the cube holds about N
cells: s = (L³ |det(n₁, n₂, n₃)| / N)^(1/3). Printed per size: blocks made, time to cut
(:func:`rockdem.geometry.cutting3d.cut_domain3d`), time to assemble
(:func:`rockdem.geometry.blocks3d.assemble_blocks3d`), their sum, and the relative volume error
Σ V_block / L³ − 1. Nothing is asserted: the script measures and prints (issue target: 1e5
blocks in ≤ 60 s).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from rockdem.core.codes import FREE
from rockdem.geometry.blocks3d import assemble_blocks3d
from rockdem.geometry.cutting3d import JointSet3D, cut_domain3d, joint_plane_normal
from rockdem.geometry.polyhedron import box_polyhedron

L = 100.0
ORIENTATIONS = ((35.0, 120.0), (80.0, 10.0), (60.0, 250.0), (20.0, 300.0))


def build(n_target: int, n_sets: int) -> tuple[int, float, float, float]:
    """Cut and assemble about ``n_target`` blocks; returns (blocks, cut s, assemble s, error)."""
    normals = np.array([joint_plane_normal(*o) for o in ORIENTATIONS[:3]])
    spacing = (L**3 * abs(np.linalg.det(normals)) / n_target) ** (1.0 / 3.0)
    sets = [
        JointSet3D(dip, dd, spacing, (0.1 * k, 0.2 * k, 0.3 * k), k)
        for k, (dip, dd) in enumerate(ORIENTATIONS[:n_sets])
    ]
    if n_sets > 3:  # keep the count near the target: the 4th set is 4× sparser
        sets[3] = JointSet3D(*ORIENTATIONS[3], 4.0 * spacing, (0.0, 0.0, 0.0), 3)
    t0 = time.perf_counter()
    geoms = cut_domain3d(box_polyhedron([0, 0, 0], [L, L, L]), sets)
    t1 = time.perf_counter()
    n = len(geoms)
    blocks = assemble_blocks3d(
        geoms, np.full(n, 2600.0), np.zeros(n, np.int64), np.full(n, FREE, np.int8), 0.0
    )
    t2 = time.perf_counter()
    return n, t1 - t0, t2 - t1, float(blocks.volume.sum() / L**3 - 1.0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[1000, 10_000, 100_000])
    ap.add_argument("--sets", type=int, default=3, choices=(1, 2, 3, 4))
    args = ap.parse_args()
    head = ("target", "blocks", "cut s", "assemble s", "total s", "ΣV/L³-1")
    print(" ".join(f"{h:>{w}}" for h, w in zip(head, (8, 8, 8, 11, 8, 10), strict=True)))
    for n_target in args.sizes:
        n, t_cut, t_asm, err = build(n_target, args.sets)
        print(f"{n_target:8d} {n:8d} {t_cut:8.2f} {t_asm:11.2f} {t_cut + t_asm:8.2f} {err:10.2e}")


if __name__ == "__main__":
    main()
