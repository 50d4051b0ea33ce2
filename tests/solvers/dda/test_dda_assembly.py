"""DDA submatrices and solvers: mass matrix, moments, contact gradients, the three linear
solvers, the assembled system's symmetry and the fixed-point penalty."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[3] / "validation"))

from dda_common import block, incline_blocks, rect, scene, stack_blocks  # noqa: E402

from rockdem.model.model import build_model  # noqa: E402
from rockdem.solvers.dda import blocks as B  # noqa: E402
from rockdem.solvers.dda import contact_gaps as CG  # noqa: E402
from rockdem.solvers.dda import contacts as C  # noqa: E402
from rockdem.solvers.dda import linalg as LA  # noqa: E402
from rockdem.solvers.dda import state as S  # noqa: E402
from rockdem.solvers.dda.driver import DdaSolver  # noqa: E402

RNG = np.random.default_rng(7)


def _t_matrix(x, y):
    return np.array([[1, 0, -y, x, 0, y / 2], [0, 1, x, 0, y, x / 2]], float)


def _integrate_ttt(poly):
    """∫ TᵀT dA over a polygon (centroid origin) by 7-point triangle quadrature (exact)."""
    pts = np.array([[1 / 3, 1 / 3], [0.0597159, 0.4701421], [0.4701421, 0.0597159],
                    [0.4701421, 0.4701421], [0.7974270, 0.1012865], [0.1012865, 0.7974270],
                    [0.1012865, 0.1012865]])  # fmt: skip
    w = np.array([0.225, 0.1323941527, 0.1323941527, 0.1323941527, 0.1259391805,
                  0.1259391805, 0.1259391805])  # fmt: skip
    out = np.zeros((6, 6))
    for k in range(1, len(poly) - 1):
        a, b, c = poly[0], poly[k], poly[k + 1]
        area = 0.5 * abs((b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]))
        for (u, v), wi in zip(pts, w, strict=True):
            p = a + u * (b - a) + v * (c - a)
            t = _t_matrix(*p)
            out += wi * area * t.T @ t
    return out


def test_mass_matrix_is_rho_integral_of_ttt():
    sc = scene([block("b", [[0, 0], [3, 0], [3.5, 1.2], [1, 2], [-0.4, 1]])], gravity=None)
    s = DdaSolver(build_model(sc))
    sa, sxx, syy, sxy = B.current_moments(s.bs, s.bc, 0)
    m36 = np.zeros(36)
    B.mass_matrix(s.bc[0, B.BC_MASS], sa, sxx, syy, sxy, m36)
    poly = s.model.blocks.outline_vertices
    ref = 2500.0 * _integrate_ttt(poly)
    np.testing.assert_allclose(m36.reshape(6, 6), ref, rtol=1e-6, atol=1e-6 * ref.max())


def test_current_moments_follow_the_deformation_gradient():
    sc = scene([block("b", rect(0, 0, 2, 1, angle_deg=10))], gravity=None)
    s = DdaSolver(build_model(sc))
    f = np.array([[1.01, 0.2], [-0.3, 0.97]])
    s.bs[0, B.BS_F11 : B.BS_F22 + 1] = f.ravel()
    sa, sxx, syy, sxy = B.current_moments(s.bs, s.bc, 0)
    poly = s.model.blocks.outline_vertices @ f.T
    ttt = _integrate_ttt(poly)
    assert sa == pytest.approx(ttt[0, 0], rel=1e-9)
    assert (sxx, syy, sxy) == pytest.approx((ttt[3, 3], ttt[4, 4], ttt[3, 5] * 2), rel=1e-6)


@pytest.mark.parametrize("kind", [0, 1])
@pytest.mark.parametrize("exact", [True, False])
def test_gap_gradient_matches_finite_differences(kind, exact):
    cw = np.zeros((1, C.N_CW))
    cw[0, C.CW_XA : C.CW_YBS + 1] = [0.2, -0.45, 0.21, -0.46, -0.5, 0.3, -0.49, 0.31]
    cw[0, C.CW_EX], cw[0, C.CW_EY] = 1.4, 0.05
    cw[0, C.CW_UX0], cw[0, C.CW_UY0] = 0.3, 0.02
    cw[0, C.CW_KIND], cw[0, C.CW_RSUM] = kind, 0.01
    da, db = RNG.normal(size=6) * 1e-2, RNG.normal(size=6) * 1e-2
    ga, gb, jac = np.zeros(6), np.zeros(6), np.zeros(12)
    CG.exact_gap(0, cw, da, db, exact, ga, gb, jac)
    h = 1e-7
    for k in range(6):
        e = np.zeros(6)
        e[k] = h
        z = (np.zeros(6), np.zeros(6), jac)
        fa = (CG.exact_gap(0, cw, da + e, db, exact, *z)
              - CG.exact_gap(0, cw, da - e, db, exact, *z)) / (2 * h)  # fmt: skip
        fb = (CG.exact_gap(0, cw, da, db + e, exact, *z)
              - CG.exact_gap(0, cw, da, db - e, exact, *z)) / (2 * h)  # fmt: skip
        assert ga[k] == pytest.approx(fa, abs=1e-8) and gb[k] == pytest.approx(fb, abs=1e-8)


def test_exact_gap_is_the_moved_geometry():
    """A finite rotation of A about its centroid with exact rotation: the gap is the distance
    of the turned arc centre from B's (unmoved) surface line."""
    cw = np.zeros((1, C.N_CW))
    xa, ya = 0.3, -0.4  # A's arc centre from A's centroid
    cw[0, C.CW_XA : C.CW_YAS + 1] = [xa, ya, xa, ya - 0.01]
    cw[0, C.CW_EX], cw[0, C.CW_EY] = -2.0, 0.0  # B's top surface edge (CCW: along −x)
    cw[0, C.CW_UX0], cw[0, C.CW_UY0] = 0.5, 0.05  # A's arc centre 0.05 above the line
    cw[0, C.CW_RSUM] = 0.01
    r0 = 0.3
    da = np.array([0.0, 0.0, r0, 0.0, 0.0, 0.0])
    z = (np.zeros(6), np.zeros(6), np.zeros(12))
    y_new = 0.05 + (math.sin(r0) * xa + math.cos(r0) * ya) - ya
    assert CG.exact_gap(0, cw, da, np.zeros(6), True, *z) == pytest.approx(y_new - 0.01, rel=1e-13)


def test_start_gradient_translation_moves_each_gap_along_its_normal():
    """At D = 0, translating the block that owns a contact's corner by δ n changes the gap by δ
    (by −δ when it owns the contacted edge)."""
    s = DdaSolver(build_model(scene(list(incline_blocks(30)), friction=20, duration=0.01)))
    s.advance(0.01)
    nc = int(s.isim[S.I_NCONT])
    assert nc >= 2
    n = s.buf.cgeo[:nc, 2:4]
    for c in range(nc):
        ga = s.cw[c, C.CW_GA0 : C.CW_GA0 + 6]
        gb = s.cw[c, C.CW_GB0 : C.CW_GB0 + 6]
        assert ga[0] * n[c, 0] + ga[1] * n[c, 1] == pytest.approx(1.0, rel=1e-9)
        assert gb[0] * n[c, 0] + gb[1] * n[c, 1] == pytest.approx(-1.0, rel=1e-9)


def _random_system(nu, n_pairs):
    """A random SPD block system in element form (diagonal blocks + coupling blocks)."""
    kd = np.zeros((nu, 36))
    cs = np.zeros((n_pairs, C.N_CS), np.int64)
    kx = np.zeros((n_pairs, 36))
    xact = np.ones(n_pairs, np.int64)
    dense = np.zeros((6 * nu, 6 * nu))
    for c in range(n_pairs):
        a, b = RNG.choice(nu, 2, replace=False)
        g = RNG.normal(size=(12, 2))
        k = g @ g.T  # PSD 12 × 12 coupling of blocks a and b
        cs[c, C.CS_UA], cs[c, C.CS_UB] = a, b
        kx[c] = k[:6, 6:].ravel()
        kd[a] += k[:6, :6].ravel()
        kd[b] += k[6:, 6:].ravel()
        dense[6 * a : 6 * a + 6, 6 * b : 6 * b + 6] += k[:6, 6:]
        dense[6 * b : 6 * b + 6, 6 * a : 6 * a + 6] += k[6:, :6]
    for u in range(nu):
        kd[u] += (np.eye(6) * (1.0 + u)).ravel()
        dense[6 * u : 6 * u + 6, 6 * u : 6 * u + 6] += kd[u].reshape(6, 6)
    rhs = RNG.normal(size=(nu, 6))
    return kd, cs, kx, xact, dense, rhs


def test_direct_cg_and_coo_solve_the_same_system():
    nu, n_pairs = 30, 70
    kd, cs, kx, xact, dense, rhs = _random_system(nu, n_pairs)
    ref = np.linalg.solve(dense, rhs.ravel()).reshape(nu, 6)
    # Skyline Cholesky in an RCM order of the coupling graph.
    pos = np.zeros(nu, np.int64)
    LA.rcm_order(nu, cs[:, 0].copy(), cs[:, 1].copy(), n_pairs, pos)
    assert sorted(pos) == list(range(nu))
    first, off = np.zeros(6 * nu, np.int64), np.zeros(6 * nu + 1, np.int64)
    prof, work, x = np.zeros(200000), np.zeros(6 * nu), np.zeros((nu, 6))
    st = LA.direct_solve(nu, kd, rhs, pos, n_pairs, cs, kx, xact, first, off, prof, work, x)
    assert st == -1
    np.testing.assert_allclose(x, ref, rtol=1e-9, atol=1e-12)
    # CG on the merged block-CSR, both preconditioners.
    ptr, col, val = np.zeros(nu + 1, np.int64), np.zeros(400, np.int64), np.zeros((400, 36))
    assert LA.build_bcsr(nu, kd, n_pairs, cs, kx, xact, ptr, col, val) > nu
    for sgs in (False, True):
        x = np.zeros((nu, 6))
        vecs = [np.zeros((nu, 6)) for _ in range(4)]
        it = LA.pcg(nu, kd, rhs, ptr, col, val, x, 1e-12, 2000, *vecs, np.zeros((nu, 36)), sgs)
        assert it > 0
        np.testing.assert_allclose(x, ref, rtol=1e-8, atol=1e-10)
    # COO triplets sum to the dense matrix (scipy's path).
    n = 36 * nu + 72 * n_pairs
    rows, cols, vals = np.zeros(n, np.int64), np.zeros(n, np.int64), np.zeros(n)
    assert LA.to_coo(nu, kd, n_pairs, cs, kx, xact, rows, cols, vals) == n
    m = np.zeros_like(dense)
    np.add.at(m, (rows, cols), vals)
    np.testing.assert_allclose(m, dense, rtol=1e-14, atol=1e-12)


def test_skyline_refuses_an_indefinite_matrix():
    a = np.array([[1.0, 2.0], [2.0, 1.0]])
    first, off = np.array([0, 0]), np.array([0, 1, 3])
    prof = np.array([a[0, 0], a[1, 0], a[1, 1]])
    assert LA.skyline_cholesky(2, first, off, prof) == 1


@pytest.mark.parametrize("solver", ["direct", "cg", "splu"])
def test_assembled_system_is_symmetric_and_solvers_agree(solver):
    sc = scene(stack_blocks(6), duration=0.05, dt=0.01, linear_solver=solver)
    s = DdaSolver(build_model(sc))
    s.advance(0.05)
    # Rebuild the last assembly's dense matrix from the element blocks.
    nu, nc = s.nu, int(s.isim[S.I_NCONT])
    n = 36 * nu + 72 * nc
    rows, cols, vals = np.zeros(n, np.int64), np.zeros(n, np.int64), np.zeros(n)
    k = LA.to_coo(nu, s.kd, nc, s.cs, s.kx, s.xact, rows, cols, vals)
    m = np.zeros((6 * nu, 6 * nu))
    np.add.at(m, (rows[:k], cols[:k]), vals[:k])
    np.testing.assert_allclose(m, m.T, rtol=0, atol=1e-12 * np.abs(m).max())
    assert np.all(np.linalg.eigvalsh(m) > 0)
    test_assembled_system_is_symmetric_and_solvers_agree.results[solver] = s.pos.copy()
    if len(test_assembled_system_is_symmetric_and_solvers_agree.results) == 3:
        res = test_assembled_system_is_symmetric_and_solvers_agree.results
        np.testing.assert_allclose(res["cg"], res["direct"], rtol=0, atol=1e-9)
        np.testing.assert_allclose(res["splu"], res["direct"], rtol=0, atol=1e-11)


test_assembled_system_is_symmetric_and_solvers_agree.results = {}


def test_fixed_points_hold_a_block_by_penalty():
    """fixed_blocks = "points": a fixed block is deformable, held at its vertices by springs
    p_f = 100 p; under its own weight (and the block's) it sinks by about the weight /
    (p_f × vertices)."""
    base, blk = incline_blocks(30)
    res = DdaSolver(build_model(scene([base, blk], friction=20, duration=0.2,
                                      fixed_blocks="points")))  # fmt: skip
    res.advance(0.2)
    moved = np.hypot(*(res.pos[0, :2] - res.pos0[0]))
    weight = 9.81 * (res.model.blocks.mass[0] + res.model.blocks.mass[1])
    estimate = weight / (3 * 100 * res.settings["penalty"])
    assert 0.5 * estimate < moved < 2.0 * estimate
    assert len(res.fp_block) == 3 and res.nu == 2
    energy = res.energy()
    assert abs(energy["relative_residual"]) < 1e-5
