"""Scene files of the V4 toppling cases (Goodman & Bray 1976; single blocks T1–T3).

    python validation/v4_cases.py          # (re)writes cases/v4_goodman_bray.toml

Goodman–Bray (VALIDATION.md V4): 16 blocks on a stepped base, bases dipping 30°, Δx = 10 m,
block n the rectangle P, P + 10 e1, P + 10 e1 + y_n e2, P + y_n e2 with
P = 10 (n − 1) e1 + (n − 1) e2, e1 = (cos 30°, sin 30°), e2 = (−sin 30°, cos 30°), heights
y_n = 4 n (n ≤ 10) then 33.8, 27.6, 21.4, 15.2, 9.0, 2.8 m; one fixed base below whose top is the
staircase of the block bases with 1 m risers along e2. γ = 25 kN/m³, the same friction on bases
and sides (one default Coulomb joint). Limit equilibrium: φ_crit = 38.15° (38.134° by
rockdem.analysis.toppling), so strength reduction at φ gives F = tan φ / tan φ_crit.

Single blocks (V4 chart): a b × h block on a plane dipping ψ with friction φ (the plane is a
fixed block, gravity vertical).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import rockdem  # noqa: E402

G = 9.81
GAMMA = 25e3  # N/m³
RHO = GAMMA / G  # kg/m³
YOUNG = 1e10  # Pa, DDA only
POISSON = 0.25
GB_HEIGHTS = [4.0 * n for n in range(1, 11)] + [33.8, 27.6, 21.4, 15.2, 9.0, 2.8]
GB_CASE = ROOT / "cases" / "v4_goodman_bray.toml"
GB_FRICTION = 45.0  # deg, friction of the case file
PHI_CRIT = 38.15  # deg, VALIDATION.md


def goodman_bray_geometry() -> tuple[list, list]:
    """(blocks, base): 16 block rectangles and the base polygon, as lists of [x, y] (m)."""
    a = math.radians(30.0)
    e1 = np.array([math.cos(a), math.sin(a)])
    e2 = np.array([-math.sin(a), math.cos(a)])
    blocks = []
    stairs = []
    for n, y in enumerate(GB_HEIGHTS, start=1):
        p = 10.0 * (n - 1) * e1 + (n - 1) * e2
        blocks.append([p, p + 10 * e1, p + 10 * e1 + y * e2, p + y * e2])
        stairs += [p, p + 10 * e1]
    x_end = stairs[-1][0]
    base = [np.array([0.0, -10.0]), np.array([x_end, -10.0])] + stairs[::-1]
    as_list = lambda pts: [[float(round(v, 12)) for v in q] for q in pts]  # noqa: E731
    return [as_list(b) for b in blocks], as_list(base)


def _fmt(points) -> str:
    return "[" + ", ".join(f"[{x:.12g}, {y:.12g}]" for x, y in points) + "]"


def goodman_bray_toml(friction: float = GB_FRICTION) -> str:
    blocks, base = goodman_bray_geometry()
    lines = [
        "# V4: Goodman & Bray (1976) multi-block toppling (Hoek & Bray; Wyllie & Mah ch. 9).",
        "# Written by validation/v4_cases.py. Face 56.6°, block bases dip 30°, Δx = 10 m, 16",
        "# blocks (block 10 at the crest), γ = 25 kN/m³, the same friction on bases and sides.",
        "# Limit equilibrium: φ_crit = 38.15° (blocks 1–3 slide, 4–13 topple, 14–16 stable).",
        f"# With φ = {friction:g}° here, strength reduction gives F = tan φ / tan φ_crit "
        f"= {math.tan(math.radians(friction)) / math.tan(math.radians(PHI_CRIT)):.4f}, i.e.",
        "# φ_crit = atan(tan φ / F).",
        "#",
        "#   rockdem run cases/v4_goodman_bray.toml       (stands at φ = 45°)",
        "#   rockdem fos cases/v4_goodman_bray.toml [--solver dda]",
        "",
        "[scene]",
        'name = "v4_goodman_bray"',
        "gravity = [0.0, -9.81]",
        "",
        "[[material]]",
        'name = "rock"',
        f"density = {RHO!r}     # 25 kN/m³ / g",
        f"young = {YOUNG:g}              # DDA only (DEM blocks are rigid)",
        f"poisson = {POISSON:g}",
        "",
        "[[joint]]",
        'name = "joints"           # default: bases and sides alike',
        'law = "coulomb"',
        "kn = 1e10",
        "ks = 1e10",
        f"friction = {friction:g}",
        "",
        "[[block]]",
        'name = "base"',
        'material = "rock"',
        "fixed = true",
        f"vertices = {_fmt(base)}",
    ]
    for n, v in enumerate(blocks, start=1):
        lines += ["", "[[block]]", f'name = "b{n}"', 'material = "rock"', f"vertices = {_fmt(v)}"]
    lines += [
        "",
        "[solver]",
        'method = "dem"',
        "duration = 4.0",
        'damping = { kind = "local", factor = 0.8 }',
        "",
        "[output]",
        "interval = 0.1",
        "",
    ]
    return "\n".join(lines)


def single_block_scene(psi: float, phi: float, b: float, h: float, method: str = "dem"):
    """A b × h block (m) on a fixed plane dipping ψ (deg) with friction φ (deg)."""
    a = math.radians(psi)
    e1 = np.array([math.cos(a), -math.sin(a)])  # down the plane, to the right
    e2 = np.array([math.sin(a), math.cos(a)])  # out of the plane
    origin = np.zeros(2)
    length = 4.0 * max(b, h) + 4.0
    plane = [origin, origin + length * e1, origin + length * e1 - 2.0 * e2, origin - 2.0 * e2]
    p = origin + 2.0 * e1
    blk = [p, p + b * e1, p + b * e1 + h * e2, p + h * e2]
    lst = lambda pts: [[float(x) for x in q] for q in pts]  # noqa: E731
    return rockdem.Scene(
        scene=rockdem.SceneInfo(name=f"block_{psi:g}_{phi:g}_{b:g}x{h:g}", gravity=(0.0, -G)),
        materials=[rockdem.Material(name="rock", density=2500.0, young=YOUNG, poisson=POISSON)],
        joints=[
            rockdem.Joint(name="j", law="coulomb", params={"kn": 1e10, "ks": 1e10, "friction": phi})
        ],
        blocks=[
            rockdem.Block(name="plane", material="rock", vertices=lst(plane), fixed=True),
            rockdem.Block(name="block", material="rock", vertices=lst(blk)),
        ],
        solver=rockdem.Solver(method=method, duration=1.0),
        output=rockdem.Output(interval=0.05, figure=False, contacts=False, checkpoint="none"),
    )


def main() -> int:
    GB_CASE.write_text(goodman_bray_toml())
    print(f"wrote {GB_CASE}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
