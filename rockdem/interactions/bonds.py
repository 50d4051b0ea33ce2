"""Bonds of the rigid-body–spring model (Kawai 1978): the bond table built once per model.

A *bond* is a face shared by two blocks whose materials are joined by a ``[[bond]]``: it
carries distributed normal and shear springs per unit length and a strength. The springs are
integrated by 2-point Gauss quadrature along the face (exact for the linear relative
displacement of two rigid bodies, so a bond also carries the right bending moment); each Gauss
point carries half the face length and fails on its own.

Stiffness per unit face length (PHYSICS.md §6), with h1, h2 the distances of the two blocks'
reference points (Voronoi sites, grid-cell centres, centroids otherwise) to the face line::

    plane stress:  E_n = E / (1 − ν²)                  E_s = E / (1 + ν)
    plane strain:  E_n = E (1 − ν) / ((1 + ν)(1 − 2ν))   E_s = E / (1 + ν)
    kn = 1 / (h1 / E_n,a + h2 / E_n,b),   ks = 1 / (h1 / E_s,a + h2 / E_s,b)

i.e. the two halves of the spring in series, each with its own material (kn = E_n / h for one
material). A material without ``young`` is rigid: its half contributes no compliance (platens,
clamps). Strength per Gauss point: tension cut-off σn ≥ −ft and Mohr–Coulomb |τ| ≤ c + σn tan φ
(compression positive); a broken point is a frictional contact: compression-only normal spring,
|τ| ≤ c_r + σn tan φ_r (c_r = residual_cohesion, default 0; φ_r default φ).

This module imports numpy and the geometry package only (no compiled code).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rockdem.core.errors import SceneError
from rockdem.geometry.mesh import shared_faces

#: Gauss abscissa of the 2-point rule on [−1, 1].
GAUSS_2 = 1.0 / math.sqrt(3.0)

# Columns of BondTable.strength.
ST_FT, ST_C, ST_TAN_PHI, ST_TAN_PHI_R, ST_C_R = range(5)
N_STRENGTH = 5


def kawai_moduli(young: float, poisson: float, plane: str, where: str = "") -> tuple[float, float]:
    """Normal and shear spring moduli E_n, E_s (Pa) of Kawai's RBSM: kn = E_n / h, ks = E_s / h.

    Raises
    ------
    SceneError
        ν ≥ 0.5 in plane strain (E_n = E(1 − ν)/((1 + ν)(1 − 2ν)) is infinite or negative: an
        incompressible material cannot be a spring network), ν ≤ −1, E ≤ 0 or an unknown plane.
    """
    if not (math.isfinite(young) and young > 0.0):
        raise SceneError(f"Young's modulus {young!r} Pa; expected a finite value > 0", where)
    if not (math.isfinite(poisson) and poisson > -1.0):
        raise SceneError(f"Poisson ratio {poisson!r}; expected ν > −1", where)
    if plane == "stress":
        if poisson >= 1.0:
            raise SceneError(f"Poisson ratio {poisson:g} in plane stress; expected ν < 1", where)
        return young / (1.0 - poisson * poisson), young / (1.0 + poisson)
    if plane == "strain":
        if poisson >= 0.5:
            raise SceneError(
                f"Poisson ratio {poisson:g} in plane strain: the normal spring modulus "
                "E(1 − ν)/((1 + ν)(1 − 2ν)) is infinite or negative for ν ≥ 0.5 (an "
                "incompressible material is not a spring network); expected ν < 0.5",
                where,
            )
        return (
            young * (1.0 - poisson) / ((1.0 + poisson) * (1.0 - 2.0 * poisson)),
            young / (1.0 + poisson),
        )
    raise SceneError(f"plane {plane!r}; expected 'strain' or 'stress'", where)


@dataclass
class BondTable:
    """All bonds of a model and their Gauss points (reference configuration, SI units).

    Bonds (one per shared face)
        block (nb, 2) int64 — blocks a < b; p0, p1 (nb, 2) — face ends (m); length (nb,) m;
        normal (nb, 2) — unit normal from a to b; h (nb, 2) — h1, h2 (m); law (nb,) int64 —
        index of the ``[[bond]]``; kn, ks (nb,) — Pa/m (per unit face length).
    Laws
        names (list of str); strength (n_laws, N_STRENGTH) — ft, c (Pa), tan φ, tan φ_r, c_r
        (Pa); ``inf`` means "never fails" for ft and c.
    Gauss points (2 per bond, bond k owns points 2k and 2k + 1)
        pt_bond (np,) int64; pt_xy (np, 2) m; pt_w (np,) m — length share (half the face).
    """

    block: np.ndarray
    p0: np.ndarray
    p1: np.ndarray
    length: np.ndarray
    normal: np.ndarray
    h: np.ndarray
    law: np.ndarray
    kn: np.ndarray
    ks: np.ndarray
    names: list
    strength: np.ndarray
    pt_bond: np.ndarray
    pt_xy: np.ndarray
    pt_w: np.ndarray

    @property
    def n_bonds(self) -> int:
        return len(self.length)

    @property
    def n_points(self) -> int:
        return len(self.pt_w)

    def point_arrays(self, centroid: np.ndarray) -> dict:
        """Per-point arrays for the kernels: blocks, offsets from both centroids, normal, weight,
        stiffness and strength (all contiguous)."""
        k = self.pt_bond
        a = self.block[k, 0]
        b = self.block[k, 1]
        s = self.strength[self.law[k]]
        return {
            "a": np.ascontiguousarray(a),
            "b": np.ascontiguousarray(b),
            "ra": np.ascontiguousarray(self.pt_xy - centroid[a]),
            "rb": np.ascontiguousarray(self.pt_xy - centroid[b]),
            "normal": np.ascontiguousarray(self.normal[k]),
            "w": np.ascontiguousarray(self.pt_w),
            "kn": np.ascontiguousarray(self.kn[k]),
            "ks": np.ascontiguousarray(self.ks[k]),
            "strength": np.ascontiguousarray(s),
        }


def _strength_row(bond) -> np.ndarray:
    phi_r = bond.friction if bond.residual_friction is None else bond.residual_friction
    row = np.zeros(N_STRENGTH)
    row[ST_FT] = bond.tensile_strength
    row[ST_C] = bond.cohesion
    row[ST_TAN_PHI] = math.tan(math.radians(bond.friction))
    row[ST_TAN_PHI_R] = math.tan(math.radians(phi_r))
    row[ST_C_R] = bond.residual_cohesion
    return row


def empty_bond_table() -> BondTable:
    z2 = np.zeros((0, 2))
    z = np.zeros(0)
    zi = np.zeros(0, np.int64)
    return BondTable(
        np.zeros((0, 2), np.int64), z2, z2, z, z2, z2, zi, z, z, [], np.zeros((0, 5)), zi, z2, z
    )


def build_bonds(scene, blocks, sites: np.ndarray, material_names: list) -> BondTable:
    """Bond table of a scene: every shared face between two blocks whose materials have a
    ``[[bond]]``.

    Parameters
    ----------
    scene : Scene
        For its ``bonds`` and ``materials``.
    blocks : Blocks
    sites : (n_blocks, 2) float64
        Reference point of every block (m).
    material_names : list of str
        Material order of ``blocks.material``.
    """
    if not scene.bonds:
        return empty_bond_table()
    mats = {m.name: m for m in scene.materials}
    n_mat = len(material_names)
    index = {m: k for k, m in enumerate(material_names)}
    pair = np.full((n_mat, n_mat), -1, np.int64)
    # Moduli per (bond, material): E_n, E_s, or 0 compliance for a rigid material.
    inv_n = np.zeros((len(scene.bonds), n_mat))
    inv_s = np.zeros((len(scene.bonds), n_mat))
    for k, bond in enumerate(scene.bonds):
        where = f"[[bond]] '{bond.name}'"
        a, b = index[bond.between[0]], index[bond.between[1]]
        pair[a, b] = pair[b, a] = k
        for name in set(bond.between):
            m = mats[name]
            if m.young is None:
                continue  # rigid
            en, es = kawai_moduli(m.young, m.poisson, bond.plane, f"{where}, material '{name}'")
            inv_n[k, index[name]] = 1.0 / en
            inv_s[k, index[name]] = 1.0 / es
    centroid = blocks.centroid
    world = blocks.outline_vertices + np.repeat(centroid, np.diff(blocks.outline_offsets), axis=0)
    ext = world.max(axis=0) - world.min(axis=0)
    tol = 1e-9 * float(np.hypot(*ext))
    faces = shared_faces(world, blocks.outline_offsets, tol)
    ma = blocks.material[faces.block[:, 0]]
    mb = blocks.material[faces.block[:, 1]]
    law = pair[ma, mb]
    keep = law >= 0
    blk = faces.block[keep]
    law = law[keep]
    p0, p1, length, normal = faces.p0[keep], faces.p1[keep], faces.length[keep], faces.normal[keep]
    ma, mb = ma[keep], mb[keep]
    h = np.column_stack(
        [
            np.abs(np.einsum("ij,ij->i", sites[blk[:, 0]] - p0, normal)),
            np.abs(np.einsum("ij,ij->i", sites[blk[:, 1]] - p0, normal)),
        ]
    )
    cn = h[:, 0] * inv_n[law, ma] + h[:, 1] * inv_n[law, mb]
    cs = h[:, 0] * inv_s[law, ma] + h[:, 1] * inv_s[law, mb]
    bad = np.flatnonzero(~(cn > 0.0) | ~(cs > 0.0))
    if len(bad):
        k = bad[0]
        ia, ib = blk[k]
        raise SceneError(
            f"the bond between blocks '{blocks.names[ia]}' and '{blocks.names[ib]}' has no "
            f"compliance (h1 = {h[k, 0]:.3g} m, h2 = {h[k, 1]:.3g} m): a reference point lies "
            "on the face, or both materials are rigid",
            f"[[bond]] '{scene.bonds[law[k]].name}'",
        )
    kn = 1.0 / cn
    ks = 1.0 / cs
    u = (p1 - p0) / length[:, None]
    mid = 0.5 * (p0 + p1)
    off = (0.5 * GAUSS_2 * length)[:, None] * u
    nb = len(length)
    pt_xy = np.empty((2 * nb, 2))
    pt_xy[0::2] = mid - off
    pt_xy[1::2] = mid + off
    return BondTable(
        block=blk,
        p0=p0,
        p1=p1,
        length=length,
        normal=normal,
        h=h,
        law=law,
        kn=kn,
        ks=ks,
        names=[b.name for b in scene.bonds],
        strength=np.array([_strength_row(b) for b in scene.bonds]),
        pt_bond=np.repeat(np.arange(nb, dtype=np.int64), 2),
        pt_xy=pt_xy,
        pt_w=np.repeat(0.5 * length, 2),
    )


@dataclass
class LoadTables:
    """``[[load]]`` forces in CSR form: load k acts on blocks block[offsets[k]:offsets[k+1]] with
    weights share (summing to 1) at points arm (offsets from the centroids, m); its total force
    at time t is interpolated in rows table[row_offsets[k]:row_offsets[k+1]] = [t, fx, fy]
    (N/m)."""

    offsets: np.ndarray
    block: np.ndarray
    share: np.ndarray
    arm: np.ndarray
    row_offsets: np.ndarray
    table: np.ndarray

    def forces(self, t: float, n_blocks: int) -> np.ndarray:
        """Force on every block at time ``t``, (n_blocks, 3) [Fx, Fy, M = 0]."""
        out = np.zeros((n_blocks, 3))
        for k in range(len(self.offsets) - 1):
            rows = self.table[self.row_offsets[k] : self.row_offsets[k + 1]]
            fx = np.interp(t, rows[:, 0], rows[:, 1])
            fy = np.interp(t, rows[:, 0], rows[:, 2])
            s, e = self.offsets[k], self.offsets[k + 1]
            blk, w, r = self.block[s:e], self.share[s:e], self.arm[s:e]
            np.add.at(out[:, 0], blk, fx * w)
            np.add.at(out[:, 1], blk, fy * w)
            np.add.at(out[:, 2], blk, (r[:, 0] * fy - r[:, 1] * fx) * w)
        return out


def build_loads(scene, blocks) -> LoadTables:
    """Resolve every ``[[load]]`` to its blocks (by name, or centroid inside its region)."""
    import shapely
    from shapely.geometry import Polygon

    offsets, block, share, arm, row_offsets, rows = [0], [], [], [], [0], []
    index = {n: k for k, n in enumerate(blocks.names)}
    world = blocks.outline_vertices + np.repeat(
        blocks.centroid, np.diff(blocks.outline_offsets), axis=0
    )
    ext = world.max(axis=0) - world.min(axis=0)
    tol = 1e-9 * float(np.hypot(*ext))
    for k, load in enumerate(scene.loads):
        where = f"[[load]] '{load.name}'" if load.name else f"[[load]] #{k + 1}"
        if load.blocks is not None:
            missing = [b for b in load.blocks if b not in index]
            if missing:
                raise SceneError(
                    f"key 'blocks' names {missing[0]!r}, which is not a block of the model", where
                )
            sel = np.array([index[b] for b in load.blocks], np.int64)
        elif load.on == "edges":
            region = Polygon(load.region).buffer(tol)
            owner = np.repeat(np.arange(blocks.n_blocks), np.diff(blocks.outline_offsets))
            nxt = np.arange(len(world)) + 1
            nxt[blocks.outline_offsets[1:] - 1] = blocks.outline_offsets[:-1]
            ok = shapely.contains_xy(region, world[:, 0], world[:, 1])
            edges = np.flatnonzero(ok & ok[nxt])
            if len(edges) == 0:
                raise SceneError("key 'region' contains no block edge (on = 'edges')", where)
            sel = owner[edges]
            mid = 0.5 * (world[edges] + world[nxt[edges]])
            length = np.hypot(*(world[nxt[edges]] - world[edges]).T)
            block.append(sel)
            share.append(length / length.sum())
            arm.append(mid - blocks.centroid[sel])
        else:
            region = Polygon(load.region)
            inside = shapely.contains_xy(region, blocks.centroid[:, 0], blocks.centroid[:, 1])
            sel = np.flatnonzero(inside)
            if len(sel) == 0:
                raise SceneError("key 'region' contains no block centroid", where)
        if load.on == "area":
            area = blocks.area[sel]
            block.append(sel)
            share.append(area / area.sum())
            arm.append(np.zeros((len(sel), 2)))
        offsets.append(offsets[-1] + len(sel))
        tab = np.asarray(load.force, float)
        rows.append(tab)
        row_offsets.append(row_offsets[-1] + len(tab))
    return LoadTables(
        offsets=np.asarray(offsets, np.int64),
        block=np.concatenate(block) if block else np.zeros(0, np.int64),
        share=np.concatenate(share) if share else np.zeros(0),
        arm=np.concatenate(arm) if arm else np.zeros((0, 2)),
        row_offsets=np.asarray(row_offsets, np.int64),
        table=np.concatenate(rows) if rows else np.zeros((0, 3)),
    )
