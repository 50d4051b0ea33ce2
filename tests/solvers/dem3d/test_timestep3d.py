"""Gerschgorin Δt bound of the 3D DEM against the exact eigenvalues of hand-made contact sets."""

import math

import numpy as np

from rockdem.solvers.dem3d.timestep import block_stiffness, gerschgorin_eigen_bound


def _exact(points, normals, areas, kn, ks, mass, inertia):
    """Largest eigenvalue of M^(-1/2) K M^(-1/2), K assembled independently (dense)."""
    k = np.zeros((6, 6))
    for r, n, a in zip(points, normals, areas, strict=True):
        d = a * (kn * np.outer(n, n) + ks * (np.eye(3) - np.outer(n, n)))
        cross = np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]])
        b = np.hstack([np.eye(3), -cross])
        k += b.T @ d @ b
    s = 1.0 / np.sqrt(np.r_[mass, mass, mass, inertia])
    return float(np.linalg.eigvalsh(k * s[:, None] * s[None, :]).max()), k


def test_bound_is_above_the_exact_eigenvalue_and_stiffness_is_exact():
    rng = np.random.default_rng(11)
    for trial in range(20):
        n_pts = rng.integers(1, 9)
        points = rng.normal(size=(n_pts, 3))
        normals = rng.normal(size=(n_pts, 3))
        normals /= np.linalg.norm(normals, axis=1)[:, None]
        areas = rng.random(n_pts) + 0.1
        mass = 1.0 + 5 * rng.random()
        inertia = 0.2 + rng.random(3)
        kn, ks = 1e9, 1e9 * rng.random()
        out = np.zeros((1, 6, 6))
        block_stiffness(points, normals, areas, np.zeros(n_pts, np.int64), kn, ks, out)
        lam, k = _exact(points, normals, areas, kn, ks, mass, inertia)
        np.testing.assert_allclose(out[0], k, rtol=1e-12, atol=1e-12 * np.abs(k).max())
        bound = gerschgorin_eigen_bound(out, np.array([mass]), inertia[None, :])[0]
        assert bound >= lam * (1 - 1e-12), trial
    # The coupling matters: one spring kn = 1 along y at r = (1, 0, 0), m = I = 1, has λ = 2,
    # twice the largest diagonal term (a bound from the diagonal alone would be unsafe).
    points = np.array([[1.0, 0.0, 0.0]])
    normals = np.array([[0.0, 1.0, 0.0]])
    out = np.zeros((1, 6, 6))
    block_stiffness(points, normals, np.ones(1), np.zeros(1, np.int64), 1.0, 0.0, out)
    lam, _ = _exact(points, normals, np.ones(1), 1.0, 0.0, 1.0, np.ones(3) * 1.0)
    diag_only = max(out[0, 1, 1], out[0, 5, 5])
    assert lam > diag_only * 1.5 and math.isclose(lam, 2.0, rel_tol=1e-12)
