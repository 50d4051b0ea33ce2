"""Cell meshes of a region (rockdem.geometry.mesh): coverage, sites, spacing, faces, slivers."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree
from shapely.geometry import Polygon

from rockdem.core.errors import SceneError
from rockdem.geometry.mesh import mesh_region, shared_faces

RECT = [[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]]
L_SHAPE = [[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [1.0, 1.0], [1.0, 2.0], [0.0, 2.0]]


def _faces(mesh):
    offsets = np.concatenate([[0], np.cumsum([len(p) for p in mesh.polygons])])
    return shared_faces(np.concatenate(mesh.polygons), offsets, 1e-9)


def _area(mesh):
    return sum(Polygon(p).area for p in mesh.polygons)


@pytest.mark.parametrize("kind", ["voronoi", "quad", "triangle"])
@pytest.mark.parametrize("region", [RECT, L_SHAPE])
def test_cells_cover_the_region_exactly(kind, region):
    m = mesh_region(region, kind, 0.15, seed=3)
    assert _area(m) == pytest.approx(Polygon(region).area, rel=1e-12)
    for p in m.polygons:  # counter-clockwise, positive area
        x, y = p[:, 0] - p[0, 0], p[:, 1] - p[0, 1]
        assert 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y) > 0.0
    # Every site lies in its own cell.
    for p, s in zip(m.polygons, m.sites, strict=True):
        assert Polygon(p).buffer(1e-12).contains(Polygon([s, s + 1e-15, s + [0, 1e-15]]).centroid)


def test_structured_rectangle_counts_and_faces():
    q = mesh_region(RECT, "quad", 0.1)
    assert q.n_cells == 200
    f = _faces(q)
    assert f.n == 19 * 10 + 20 * 9
    assert np.allclose(f.length, 0.1)
    # Connector of neighbouring sites is along the face normal, bisected by the face.
    d = q.sites[f.block[:, 1]] - q.sites[f.block[:, 0]]
    assert np.allclose(np.abs(np.einsum("ij,ij->i", d, f.normal)), 0.1)
    t = mesh_region(RECT, "triangle", 0.1)
    assert t.n_cells == 400 and _faces(t).n == 370 + 200


def test_voronoi_is_reproducible_with_min_spacing_and_perpendicular_connectors():
    a = mesh_region(RECT, "voronoi", 0.1, seed=7, min_spacing=0.6)
    b = mesh_region(RECT, "voronoi", 0.1, seed=7, min_spacing=0.6)
    c = mesh_region(RECT, "voronoi", 0.1, seed=8, min_spacing=0.6)
    assert a.n_cells == 200 and np.array_equal(a.sites, b.sites)
    assert not np.array_equal(a.sites, c.sites)
    dist = cKDTree(a.sites).query(a.sites, 2)[0][:, 1]
    assert dist.min() >= 0.06
    f = _faces(a)
    d = a.sites[f.block[:, 1]] - a.sites[f.block[:, 0]]
    # The site connector is parallel to the face normal and the face bisects it.
    cross = d[:, 0] * f.normal[:, 1] - d[:, 1] * f.normal[:, 0]
    assert np.max(np.abs(cross) / np.hypot(*d.T)) < 1e-9
    h1 = np.einsum("ij,ij->i", f.p0 - a.sites[f.block[:, 0]], f.normal)
    h2 = np.einsum("ij,ij->i", a.sites[f.block[:, 1]] - f.p0, f.normal)
    assert np.allclose(h1, h2, rtol=1e-9) and np.all(h1 > 0)


def test_too_large_spacing_and_bad_kind_are_refused():
    with pytest.raises(SceneError, match="sites fit"):
        mesh_region(RECT, "voronoi", 0.1, min_spacing=1.5)
    with pytest.raises(SceneError, match="expected one of voronoi, quad, triangle"):
        mesh_region(RECT, "hexagon", 0.1)
    with pytest.raises(SceneError, match="cells"):
        mesh_region(RECT, "quad", 1e-6)


def test_slivers_are_merged_or_kept():
    # The grid of 0.1 m over a region 1.0 x 1.003 m (rows of 0.1003) cut by a slanted top edge
    # leaves thin cut cells along the top.
    region = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0 + 0.0995]]
    kept = mesh_region(region, "quad", 0.1, merge_fraction=0.0)
    merged = mesh_region(region, "quad", 0.1, merge_fraction=0.1)
    areas_k = np.array([Polygon(p).area for p in kept.polygons])
    areas_m = np.array([Polygon(p).area for p in merged.polygons])
    assert areas_k.min() < 0.06 * kept.nominal_area  # real slivers exist without merging
    assert merged.merged > 0 and areas_m.min() >= 0.1 * merged.nominal_area * (1 - 1e-9)
    assert areas_m.sum() == pytest.approx(areas_k.sum(), rel=1e-12)


def test_shared_faces_partial_overlap_and_orientation():
    big = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]])
    small = np.array([[0.5, 1.0], [1.5, 1.0], [1.5, 2.0], [0.5, 2.0]])
    f = shared_faces(np.vstack([big, small]), np.array([0, 4, 8]), 1e-9)
    assert f.n == 1
    assert f.block.tolist() == [[0, 1]]
    assert f.length[0] == pytest.approx(1.0)
    assert np.allclose(f.normal[0], [0.0, 1.0])  # from block 0 to block 1
    assert np.allclose(sorted([f.p0[0, 0], f.p1[0, 0]]), [0.5, 1.5])
