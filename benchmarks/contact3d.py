"""Cost of 3D contact detection on a stacked wall of boxes, 1e3 to 1e5 blocks.

    python benchmarks/contact3d.py                    # N = 1e3, 1e4, 1e5
    python benchmarks/contact3d.py --sizes 1000 10000 --steps 20

The wall: running-bond courses of 0.4 × 0.2 × 0.2 m bricks, two leaves thick, about twice as
wide as high, on one fixed base slab (a large piece, outside the grid). Each course sinks
0.1 mm into the one below (compressed face–face contacts); bricks of a course and the two
leaves touch with zero gap (contacts within the 2 mm tolerance). Margin 22 mm.

Printed per N, one core, CPU time (process_time: the machine may be shared) in ns per candidate
pair and per sub-contact row, mean of ``--steps``:

* world: world_geometry3d (vertices, planes, edge directions of every piece);
* broad: piece boxes + hash grid + sort (a pair-list rebuild);
* narrow kept: the narrow phase when every pair keeps its last axis (blocks at rest);
* narrow moving: each step every block moves 1 µm and turns 1 µrad at random (the re-search
  rule decides; default axis tolerance 1 % of the contact tolerance);
* narrow full: the full separating-axis search for every pair every step;
* step = world + narrow moving (no rebuild) and step+rebuild = world + broad + narrow full.

The script measures and prints only; it asserts nothing.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from rockdem.contact.broadphase3d import find_pairs3d, piece_boxes3d  # noqa: E402
from rockdem.contact.narrowphase3d import ContactDetector3D, detect_contacts_3d  # noqa: E402
from rockdem.contact.sat3d import world_geometry3d  # noqa: E402
from rockdem.core.codes import FIXED, FREE  # noqa: E402
from rockdem.geometry.blocks3d import assemble_blocks3d  # noqa: E402
from rockdem.geometry.polyhedron import PolyhedronGeometry, box_polyhedron  # noqa: E402

L, W, H = 0.4, 0.2, 0.2
SINK = 1e-4


def wall(n: int):
    """Blocks3D of a two-leaf running-bond wall of about n bricks on a fixed base."""
    rows = max(int(round(np.sqrt(n / 4.0))), 1)
    per_row = max(n // (2 * rows), 1)
    geoms = []
    tags = np.full(6, -1, np.int64)
    for r in range(rows):
        z0 = r * (H - SINK)
        shift = 0.5 * L * (r % 2)
        for leaf in range(2):
            for i in range(per_row):
                x0 = i * L + shift
                v, f = box_polyhedron((x0, leaf * W, z0), (x0 + L, (leaf + 1) * W, z0 + H))
                geoms.append(PolyhedronGeometry(f"b{r}_{leaf}_{i}", [(v, f, tags)]))
    span = per_row * L + L
    v, f = box_polyhedron((-0.4, -0.4, -1.0), (span + 0.4, 2 * W + 0.4, SINK))
    geoms.append(PolyhedronGeometry("base", [(v, f, tags)]))
    nb = len(geoms)
    kind = np.full(nb, FREE, np.int8)
    kind[-1] = FIXED
    return assemble_blocks3d(geoms, np.full(nb, 2500.0), np.zeros(nb, np.int64), kind, 0.0)


def _time(fn, steps):
    fn()
    t = time.process_time()
    for _ in range(steps):
        fn()
    return (time.process_time() - t) / steps


def measure(n: int, steps: int) -> dict:
    t0 = time.process_time()
    b = wall(n)
    build = time.process_time() - t0
    det = ContactDetector3D(b, 2e-3, 22e-3)
    pos = np.hstack([b.centroid, b.orientation])
    nc = det.detect(pos)
    np_, geo, world, pairs = det.n_pairs, det.geo, det.world, det.pairs
    c = det.contacts
    out = (c.cint, c.cgeo)

    def world_step():
        world_geometry3d(pos, geo, world)

    def broad():
        piece_boxes3d(world[0], geo[1], det.pad, det.boxes)
        find_pairs3d(det.boxes, geo[0], det.piece_free, det.is_large, det.cell,
                     pairs.pairs, pairs.codes, det.grid)  # fmt: skip

    def narrow(cfg):
        return detect_contacts_3d(pairs.pairs, np_, pos, geo, world, det.tables, cfg,
                                  pairs.state, out, det.scratch, det.stats)  # fmt: skip

    rng = np.random.default_rng(0)
    free = b.kind == FREE

    def moving():
        pos[free, :3] += rng.normal(size=(free.sum(), 3)) * 1e-6
        pos[free, 4:] += rng.normal(size=(free.sum(), 3)) * 0.5e-6
        pos[free, 3:] /= np.linalg.norm(pos[free, 3:], axis=1)[:, None]
        world_geometry3d(pos, geo, world)
        narrow(det.cfg)

    full_cfg = np.array([det.cfg[0], -1.0])
    r = {"N": len(b.names), "pairs": np_, "rows": nc, "build_s": build}
    r["world"] = _time(world_step, steps)
    r["broad"] = _time(broad, steps)
    r["kept"] = _time(lambda: narrow(det.cfg), steps)
    det.stats[:] = 0
    # The random motion's own cost (numpy) is timed apart and removed.
    r["moving"] = _time(moving, steps) - r["world"] - _time(_noise(pos, free, rng), steps)
    r["full_frac"] = det.stats[0] / max(det.stats[0] + det.stats[1], 1)
    r["full"] = _time(lambda: narrow(full_cfg), steps)
    return r


def _noise(pos, free, rng):
    def f():
        p = pos.copy()
        p[free, :3] += rng.normal(size=(free.sum(), 3)) * 1e-6
        p[free, 4:] += rng.normal(size=(free.sum(), 3)) * 0.5e-6
        p[free, 3:] /= np.linalg.norm(p[free, 3:], axis=1)[:, None]

    return f


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[1000, 10000, 100000])
    ap.add_argument("--steps", type=int, default=10)
    args = ap.parse_args()
    print(
        f"{'N':>7} {'pairs':>7} {'rows':>7} | ns/pair: {'world':>6} {'broad':>6} {'kept':>6} "
        f"{'moving':>6} {'full':>6} | {'step':>6} {'+rebld':>6} | ns/row: {'step':>6} "
        f"{'+rebld':>6} | full-search share"
    )
    for n in args.sizes:
        r = measure(n, args.steps)
        p = r["pairs"]
        ns = {k: 1e9 * r[k] / p for k in ("world", "broad", "kept", "moving", "full")}
        step = ns["world"] + ns["moving"]
        rebuild = ns["world"] + ns["broad"] + ns["full"]
        rows_per_pair = r["rows"] / p
        print(
            f"{r['N']:>7} {p:>7} {r['rows']:>7} | {'':9}{ns['world']:>6.0f} {ns['broad']:>6.0f} "
            f"{ns['kept']:>6.0f} {ns['moving']:>6.0f} {ns['full']:>6.0f} | {step:>6.0f} "
            f"{rebuild:>6.0f} | {'':8}{step / rows_per_pair:>6.0f} {rebuild / rows_per_pair:>6.0f}"
            f" | {r['full_frac']:.2f}   (build {r['build_s']:.1f} s)"
        )


if __name__ == "__main__":
    main()
