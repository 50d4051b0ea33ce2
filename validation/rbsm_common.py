"""Scene builders shared by the RBSM validation scripts, benchmarks and tests (Python API)."""

from __future__ import annotations

import math

import numpy as np

import rockdem
from rockdem.scene import Bond, Load, Mesh

ROCK = "rock"
STEEL = "steel"  # no 'young': rigid platens and clamps


def materials(young=1e9, poisson=0.0, extra=()):
    return [
        rockdem.Material(name=ROCK, density=2500.0, young=young, poisson=poisson),
        rockdem.Material(name=STEEL, density=7800.0),
        *extra,
    ]


def rbsm_solver(duration=1.0):
    return rockdem.Solver(method="rbsm", duration=duration)


def quiet_output():
    return rockdem.Output(figure=False, contacts=False, checkpoint="none")


def uniaxial_scene(cells, size, *, W=1.0, H=2.0, E=1e9, nu=0.0, plane="stress", seed=1, d=1e-4):
    """A W × H specimen between a fixed rigid base and a rigid platen pushed down by d (m)."""
    return rockdem.Scene(
        scene=rockdem.SceneInfo(name=f"uniaxial {cells}"),
        materials=materials(E, nu),
        blocks=[
            rockdem.Block(
                name="base",
                material=STEEL,
                vertices=[[-0.2, -0.2], [W + 0.2, -0.2], [W + 0.2, 0.0], [-0.2, 0.0]],
                fixed=True,
            ),
            rockdem.Block(
                name="platen",
                material=STEEL,
                vertices=[[-0.2, H], [W + 0.2, H], [W + 0.2, H + 0.2], [-0.2, H + 0.2]],
                motion=rockdem.Motion(velocity=[[0.0, 0.0, -d]]),
            ),
        ],
        meshes=[
            Mesh(
                material=ROCK,
                region=[[0.0, 0.0], [W, 0.0], [W, H], [0.0, H]],
                cells=cells,
                size=size,
                seed=seed,
            )
        ],
        bonds=[
            Bond(name="rock", between=[ROCK, ROCK], plane=plane),
            Bond(name="platens", between=[ROCK, STEEL], plane=plane),
        ],
        solver=rbsm_solver(),
        output=quiet_output(),
    )


def site_strain(model, u, select):
    """Least-squares uniform strain (exx, eyy, exy) of the site displacements of ``select``."""
    s = model.sites[select]
    r = s - model.blocks.centroid[select]
    us = u[select, :2] + u[select, 2:3] * np.column_stack([-r[:, 1], r[:, 0]])
    X = np.column_stack([s, np.ones(len(s))])
    cx = np.linalg.lstsq(X, us[:, 0], rcond=None)[0]
    cy = np.linalg.lstsq(X, us[:, 1], rcond=None)[0]
    return cx[0], cy[1], 0.5 * (cx[1] + cy[0])


def network_moduli(E, nu, plane="stress"):
    """Isotropic random-network prediction (uniform strain, exact for Voronoi with ks/kn = α):
    E_net = 2 E_n (1 + α)/(3 + α), ν_net = (1 − α)/(3 + α), from Kawai's E_n, E_s."""
    from rockdem.interactions.bonds import kawai_moduli

    en, es = kawai_moduli(E, nu, plane)
    a = es / en
    return 2.0 * en * (1.0 + a) / (3.0 + a), (1.0 - a) / (3.0 + a)


def cantilever_scene(m, *, L=10.0, H=1.0, E=1e9, nu=0.0, P=1e3, cells="quad"):
    """Cantilever L × H, m cells through the depth, clamped in a rigid block at x = 0, tip
    shear P (N/m) as a uniform traction on the end face x = L (plane stress)."""
    h = H / m
    return rockdem.Scene(
        scene=rockdem.SceneInfo(name=f"cantilever m={m}"),
        materials=materials(E, nu),
        blocks=[
            rockdem.Block(
                name="clamp",
                material=STEEL,
                vertices=[[-1.0, -0.5], [0.0, -0.5], [0.0, H + 0.5], [-1.0, H + 0.5]],
                fixed=True,
            )
        ],
        meshes=[Mesh(material=ROCK, region=[[0, 0], [L, 0], [L, H], [0, H]], cells=cells, size=h)],
        bonds=[
            Bond(name="rock", between=[ROCK, ROCK], plane="stress"),
            Bond(name="clamp", between=[ROCK, STEEL], plane="stress"),
        ],
        loads=[
            Load(
                name="tip",
                force=[[0.0, 0.0, -P]],
                on="edges",
                region=[
                    [L - 0.01 * h, -0.1],
                    [L + 0.1, -0.1],
                    [L + 0.1, H + 0.1],
                    [L - 0.01 * h, H + 0.1],
                ],
            )
        ],
        solver=rbsm_solver(),
        output=quiet_output(),
    )


def timoshenko_tip(P, L, H, E, nu, kappa=5.0 / 6.0):
    I = H**3 / 12.0
    G = E / (2.0 * (1.0 + nu))
    return P * L**3 / (3.0 * E * I) + P * L / (kappa * G * H)


def tip_deflection(model, u, L):
    c = model.blocks.centroid
    h = np.max(c[:, 0])
    tip = (model.blocks.kind == 0) & (c[:, 0] >= h - 1e-9)
    return -float(np.mean(u[tip, 1] + u[tip, 2] * (L - c[tip, 0])))


def disc_region(R, alpha_deg, n=48):
    """Disc of radius R with flats at the top and bottom (half-angle alpha of the loading arc)."""
    a = math.radians(alpha_deg)
    th = np.linspace(-math.pi / 2 + a, math.pi / 2 - a, n)
    right = np.column_stack([R * np.cos(th), R * np.sin(th)])
    left = np.column_stack([-R * np.cos(th[::-1]), R * np.sin(th[::-1])])
    return np.vstack([right, left]), R * math.cos(a)


def brazilian_scene(
    size, *, D=1.0, E=1e10, nu=0.2, ft=5e6, coh=10e6, phi=30.0, alpha=6.0, cap=0.1, seed=1,
    dmax=3e-3, steps=60,
):  # fmt: skip
    """Brazilian disc of diameter D between rigid platens (bottom fixed, top driven down by dmax
    over the duration); Voronoi cells; the cells within ``cap`` × D of the platens are elastic
    ("cap" material: unbreakable bonds), so that the failure is not local crushing at the flat
    edges."""
    from shapely.geometry import Polygon, box

    R = 0.5 * D
    ring, yf = disc_region(R, alpha)
    disc = Polygon(ring)
    yc = yf - cap * D
    body = disc.intersection(box(-D, -yc, D, yc))
    caps = [disc.intersection(box(-D, yc, D, D)), disc.intersection(box(-D, -D, D, -yc))]
    w = 0.3 * D
    cap_mat = rockdem.Material(name="cap", density=2500.0, young=E, poisson=nu)

    def ring_of(p):
        return np.asarray(p.exterior.coords)[:-1].tolist()

    meshes = [Mesh(name="disc", material=ROCK, region=ring_of(body), cells="voronoi", size=size,
                   seed=seed)]  # fmt: skip
    meshes += [
        Mesh(
            name=f"cap{k}_",
            material="cap",
            region=ring_of(c),
            cells="voronoi",
            size=size,
            seed=seed + k + 1,
        )  # fmt: skip
        for k, c in enumerate(caps)
    ]
    strong = dict(plane="stress")
    return rockdem.Scene(
        scene=rockdem.SceneInfo(name="brazilian"),
        materials=materials(E, nu, extra=[cap_mat]),
        blocks=[
            rockdem.Block(
                name="base",
                material=STEEL,
                fixed=True,
                vertices=[[-w, -yf - 0.1], [w, -yf - 0.1], [w, -yf], [-w, -yf]],
            ),  # fmt: skip
            rockdem.Block(
                name="platen",
                material=STEEL,
                vertices=[[-w, yf], [w, yf], [w, yf + 0.1], [-w, yf + 0.1]],
                motion=rockdem.Motion(velocity=[[0.0, 0.0, -dmax]]),
            ),  # fmt: skip
        ],
        meshes=meshes,
        bonds=[
            Bond(
                name="rock",
                between=[ROCK, ROCK],
                plane="stress",
                tensile_strength=ft,
                cohesion=coh,
                friction=phi,
            ),  # fmt: skip
            Bond(name="cap", between=["cap", "cap"], **strong),
            Bond(name="cap-rock", between=["cap", ROCK], **strong),
            Bond(name="platen", between=["cap", STEEL], **strong),
        ],
        solver=rockdem.Solver(method="rbsm", duration=1.0, dt=1.0 / steps),
        output=quiet_output(),
    )


def bar_scene(n_cells, *, E=1e9, rho=2500.0, h=1.0):
    """A row of n square cells of side h between two fixed rigid blocks (ν = 0)."""
    L = n_cells * h
    return rockdem.Scene(
        scene=rockdem.SceneInfo(name="bar"),
        materials=[
            rockdem.Material(name=ROCK, density=rho, young=E, poisson=0.0),
            rockdem.Material(name=STEEL, density=7800.0),
        ],
        blocks=[
            rockdem.Block(
                name="left",
                material=STEEL,
                fixed=True,
                vertices=[[-h, 0.0], [0.0, 0.0], [0.0, h], [-h, h]],
            ),  # fmt: skip
            rockdem.Block(
                name="right",
                material=STEEL,
                fixed=True,
                vertices=[[L, 0.0], [L + h, 0.0], [L + h, h], [L, h]],
            ),  # fmt: skip
        ],
        meshes=[Mesh(material=ROCK, region=[[0, 0], [L, 0], [L, h], [0, h]], cells="quad", size=h)],
        bonds=[
            Bond(name="rock", between=[ROCK, ROCK], plane="stress"),
            Bond(name="ends", between=[ROCK, STEEL], plane="stress"),
        ],
        solver=rbsm_solver(),
        output=quiet_output(),
    )


def bar_model(n_cells, **kw):
    from rockdem.model.model import build_model

    return build_model(bar_scene(n_cells, **kw))
