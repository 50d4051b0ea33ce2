"""The direct shear test of :func:`rockdem.lab.direct_shear` run as a DEM scene.

A fixed base, a free slab of length L and height h on it (the joint under test between them,
constant normal load from the slab's weight: ρ = σn/(g h)), and a driven, frictionless pusher
acting on the slab's side just above the joint (so its moment, which tilts the slab and makes
the joint's normal stress uneven, stays small). The pusher waits for the slab to settle, ramps
up to its velocity, and pushes; the slab's joint contacts are sampled at each output interval.

The joint's shear displacement and stresses are read from the contacts themselves (length-
weighted means over the base–slab contacts), so the result can be compared with the laboratory
driver point by point in shear displacement.

Dilating joints open geometrically (the slab rises by the dilation): the DEM narrow phase keeps
a dilating joint's contact while its gap is below the tolerance plus its dilation, so the
default ``[contact] tolerance`` (= rounding) is enough (``tolerance`` may still be given).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

G = 9.81  # m/s²


@dataclass
class DemShearTest:
    """Samples of a DEM direct shear run (one row per output interval).

    time (s), shear_displacement (m, ≥ 0 in the pushing direction), shear_stress (Pa, ≥ 0 when
    resisting the push), normal_stress (Pa), normal_displacement (m, slab rise since the start of
    pushing), rotation (rad), slab_displacement (m, the slab centroid's horizontal displacement:
    the geometric shear displacement the contacts' accumulated one must equal), plus the
    solver's energy ledger, its own ledger (``solver.ledger()``: steps, cuts, iterations) and
    cost at the end.
    """

    time: np.ndarray
    shear_displacement: np.ndarray
    shear_stress: np.ndarray
    normal_stress: np.ndarray
    normal_displacement: np.ndarray
    rotation: np.ndarray
    pushing: np.ndarray
    slab_displacement: np.ndarray
    energy: dict
    ledger: dict
    steps: int
    dt: float
    wall_seconds: float

    def __getitem__(self, key: str):
        return getattr(self, key)


def dem_scene(
    law: str,
    params: dict,
    *,
    normal_stress: float = 1e6,
    shear_displacement: float = 0.01,
    velocity: float = 2e-3,
    length: float = 1.0,
    height: float = 0.5,
    pusher_stiffness: float = 1e11,
    settle: float = 0.2,
    ramp: float = 0.2,
    interval: float = 0.01,
    damping: float = 0.3,
    tolerance: float | None = None,
    rounding: float = 1e-4,
    method: str = "dem",
    solver_options: dict | None = None,
):
    """The rockdem.Scene of the DEM direct shear box (see the module docstring).

    ``method`` and ``solver_options`` (extra ``[solver]`` keys) run the same box with another
    solver; the materials carry ``young``/``poisson`` (50 GPa, 0.25) for solvers with deformable
    blocks (the rigid-block DEM ignores them).
    """
    import rockdem

    rho = normal_stress / (G * height)
    gap = 1e-4
    y0, y1 = 0.005, 0.02  # pusher face above the joint (m)
    base = [[-0.5, -0.3], [length + 0.8, -0.3], [length + 0.8, 0.0], [-0.5, 0.0]]
    slab = [[0.0, 0.0], [length, 0.0], [length, height], [0.0, height]]
    pusher = [[-0.2 - gap, y0], [-gap, y0], [-gap, y1], [-0.2 - gap, y1]]
    motion = rockdem.Motion(
        velocity=[[0.0, 0.0, 0.0], [settle, 0.0, 0.0], [settle + ramp, velocity, 0.0]]
    )
    duration = settle + ramp + (shear_displacement + gap) / velocity
    return rockdem.Scene(
        scene=rockdem.SceneInfo(name="dem_direct_shear", gravity=[0.0, -G]),
        materials=[
            rockdem.Material(name="rock", density=2500.0, young=50e9, poisson=0.25),
            rockdem.Material(name="slab", density=rho, young=50e9, poisson=0.25),
            rockdem.Material(name="steel", density=7800.0, young=200e9, poisson=0.3),
        ],
        joints=[
            rockdem.Joint(name="joint", law=law, params=dict(params), between=("rock", "slab")),
            rockdem.Joint(
                name="pusher",
                law="coulomb",
                params=dict(kn=pusher_stiffness, ks=pusher_stiffness, friction=0.0),
                between=("steel", "slab"),
            ),
        ],
        blocks=[
            rockdem.Block(name="base", material="rock", vertices=base, fixed=True),
            rockdem.Block(name="slab", material="slab", vertices=slab),
            rockdem.Block(name="pusher", material="steel", vertices=pusher, motion=motion),
        ],
        solver=rockdem.Solver(
            method=method,
            duration=duration,
            damping=rockdem.Damping(kind="local", factor=damping),
            **(solver_options or {}),
        ),
        output=rockdem.Output(interval=interval, figure=False, contacts=False),
        contact=rockdem.Contact(rounding=rounding, tolerance=tolerance),
    )


def dem_direct_shear(law: str, params: dict, **kw) -> DemShearTest:
    """Run :func:`dem_scene` (with the DEM solver unless ``method`` says otherwise: any solver
    of :mod:`rockdem.solvers` with the solver interface); sample the joint at each interval."""
    import time as wallclock

    from rockdem.core.errors import SolverError
    from rockdem.model.model import build_model
    from rockdem.solvers import make_solver

    scene = dem_scene(law, params, **kw)
    settle = kw.get("settle", 0.2)
    model = build_model(scene)
    solver = make_solver(model)
    base = model.blocks.index("base")
    slab = model.blocks.index("slab")
    pair = {base, slab}
    duration = scene.solver.duration
    interval = scene.output.interval
    rows = []
    t = 0.0
    t0 = wallclock.perf_counter()
    y_push = None
    while t < duration - 1e-12:
        t = min(duration, t + interval)
        status = solver.advance(t)
        if status != 0:
            raise SolverError(solver.failure_message(status))
        c = solver.contacts()
        sel = np.array(
            [{int(a), int(b)} == pair for a, b in zip(c["block_a"], c["block_b"], strict=True)],
            dtype=bool,
        )
        lengths = c["length"][sel]
        total = float(np.sum(lengths))
        if total <= 0.0:
            raise SolverError("the slab lost contact with the base")

        y = solver.pos[slab, 1] - solver.pos0[slab, 1]
        if y_push is None and t >= settle - 1e-12:
            y_push = y
        rows.append(
            (
                t,
                float(np.sum(c["shear_displacement"][sel] * lengths)) / total,
                float(np.sum(c["shear_stress"][sel] * lengths)) / total,
                float(np.sum(c["normal_stress"][sel] * lengths)) / total,
                y,
                solver.pos[slab, 2],
                solver.pos[slab, 0] - solver.pos0[slab, 0],
            )
        )
    wall = wallclock.perf_counter() - t0
    a = np.array(rows)
    us, tau = a[:, 1], a[:, 2]
    # Orient: positive in the pushing direction (the contact tangent may point either way).
    sign = -1.0 if us[-1] < 0.0 else 1.0
    return DemShearTest(
        time=a[:, 0],
        shear_displacement=sign * us,
        shear_stress=sign * tau,
        normal_stress=a[:, 3],
        normal_displacement=a[:, 4] - (y_push if y_push is not None else 0.0),
        rotation=a[:, 5],
        pushing=a[:, 0] >= settle,
        slab_displacement=a[:, 6],
        energy=solver.energy(),
        ledger=solver.ledger(),
        steps=solver.steps,
        dt=float(getattr(solver, "dt", math.nan)),
        wall_seconds=wall,
    )
