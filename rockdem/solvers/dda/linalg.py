"""Linear solvers for the DDA system K D = F (6 × 6 blocks, symmetric positive definite).

The matrix is kept in *element* form, as assembled: one 6 × 6 diagonal block per unknown block
(``kd``, block terms plus the contacts' diagonal parts) and one 6 × 6 coupling block per contact
between two unknown blocks (``kx``, row block A, column block B; its transpose is the B–A block).
From that form:

* ``direct``: the blocks are scattered into a variable-band (skyline) lower triangle in a reverse
  Cuthill–McKee block order and factorised by a compiled row-oriented Cholesky (inner loops are
  dot products of contiguous row segments). Cost ~ n b² for n unknowns and profile width b: a
  2-block model takes microseconds; a 30 × 30 block grid (b ≈ 200 unknowns) ~0.1 s.
* ``cg``: conjugate gradients preconditioned by the inverse 6 × 6 diagonal blocks (block
  Jacobi), warm-started from the previous iterate; the element blocks are merged once per
  solve into a block-CSR (one 6 × 6 block per pair of touching blocks). Cost per CG iteration
  ~ 72 (n + 2 n_pairs) flops.
* ``splu``: the blocks are expanded to COO triplets (:func:`to_coo`), which the Python driver turns
  into a scipy CSC matrix and factorises with SuperLU (fill-reducing ordering) each iteration.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from rockdem.solvers.dda.contacts import CS_UA, CS_UB


# ------------------------------------------------------------------ 6 x 6 helpers
@njit(cache=True)
def chol6(a, low):
    """Cholesky factor of the SPD 6 × 6 matrix ``a`` (36,) into ``low`` (36,); False if not SPD."""
    for i in range(6):
        for j in range(i + 1):
            s = a[6 * i + j]
            for k in range(j):
                s -= low[6 * i + k] * low[6 * j + k]
            if i == j:
                if not s > 0.0:
                    return False
                low[6 * i + i] = math.sqrt(s)
            else:
                low[6 * i + j] = s / low[6 * j + j]
        for j in range(i + 1, 6):
            low[6 * i + j] = 0.0
    return True


@njit(cache=True)
def solve6(low, b, out):
    """Solve L Lᵀ x = b with ``low`` from :func:`chol6`."""
    for i in range(6):
        s = b[i]
        for k in range(i):
            s -= low[6 * i + k] * out[k]
        out[i] = s / low[6 * i + i]
    for i in range(5, -1, -1):
        s = out[i]
        for k in range(i + 1, 6):
            s -= low[6 * k + i] * out[k]
        out[i] = s / low[6 * i + i]


@njit(cache=True)
def solve6_rows(low, u, src, su, dst, du):
    """dst[du] = (L Lᵀ)⁻¹ src[su] with L = low[u] (row indices instead of row views, which
    numba would create per call in the preconditioner's inner loop)."""
    for i in range(6):
        acc = src[su, i]
        for k in range(i):
            acc -= low[u, 6 * i + k] * dst[du, k]
        dst[du, i] = acc / low[u, 7 * i]
    for i in range(5, -1, -1):
        acc = dst[du, i]
        for k in range(i + 1, 6):
            acc -= low[u, 6 * k + i] * dst[du, k]
        dst[du, i] = acc / low[u, 7 * i]


# ------------------------------------------------------------------ ordering
@njit(cache=True)
def _bfs_levels(start, adj_off, adj, done, mark, stamp, queue, level):
    """BFS over nodes not ``done`` from ``start``; returns (number reached, last level)."""
    head = 0
    tail = 1
    queue[0] = start
    mark[start] = stamp
    level[start] = 0
    last = 0
    while head < tail:
        u = queue[head]
        head += 1
        for k in range(adj_off[u], adj_off[u + 1]):
            w = adj[k]
            if done[w] or mark[w] == stamp:
                continue
            mark[w] = stamp
            level[w] = level[u] + 1
            if level[w] > last:
                last = level[w]
            queue[tail] = w
            tail += 1
    return tail, last


@njit(cache=True)
def rcm_order(nu, eu, ev, ne, pos):
    """Reverse Cuthill–McKee order of the graph with ``nu`` nodes and edges (eu[k], ev[k]).

    ``pos`` (nu,) receives each node's position. Each component starts from a pseudo-peripheral
    node (two BFS sweeps from its lowest-degree node); neighbours enter by increasing degree.
    """
    deg = np.zeros(nu, np.int64)
    for k in range(ne):
        deg[eu[k]] += 1
        deg[ev[k]] += 1
    adj_off = np.zeros(nu + 1, np.int64)
    for i in range(nu):
        adj_off[i + 1] = adj_off[i] + deg[i]
    fill = adj_off[:-1].copy()
    adj = np.empty(max(adj_off[nu], 1), np.int64)
    for k in range(ne):
        adj[fill[eu[k]]] = ev[k]
        fill[eu[k]] += 1
        adj[fill[ev[k]]] = eu[k]
        fill[ev[k]] += 1
    by_degree = np.argsort(deg)
    done = np.zeros(nu, np.bool_)
    mark = np.zeros(nu, np.int64)
    level = np.zeros(nu, np.int64)
    queue = np.empty(nu, np.int64)
    order = np.empty(nu, np.int64)
    stamp = 0
    tail = 0
    scan = 0
    while tail < nu:
        while done[by_degree[scan]]:
            scan += 1
        s = by_degree[scan]
        for _ in range(2):
            stamp += 1
            n, last = _bfs_levels(s, adj_off, adj, done, mark, stamp, queue, level)
            if last == 0:
                break
            best = -1
            for q in range(n):
                w = queue[q]
                if level[w] == last and (best < 0 or deg[w] < deg[best]):
                    best = w
            s = best
        head = tail
        order[tail] = s
        done[s] = True
        tail += 1
        while head < tail:
            u = order[head]
            head += 1
            start = tail
            for k in range(adj_off[u], adj_off[u + 1]):
                w = adj[k]
                if not done[w]:
                    done[w] = True
                    order[tail] = w
                    tail += 1
            for i in range(start + 1, tail):  # insertion sort by degree (short lists)
                w = order[i]
                j = i - 1
                while j >= start and deg[order[j]] > deg[w]:
                    order[j + 1] = order[j]
                    j -= 1
                order[j + 1] = w
    for i in range(nu):
        pos[order[i]] = nu - 1 - i


# ------------------------------------------------------------------ skyline Cholesky
@njit(cache=True)
def profile_layout(nu, nc, cs, xact, pos, first, off):
    """Row starts (``first``) and offsets (``off``) of the skyline of the current matrix.

    Returns the number of stored entries (the caller checks it against the buffer size).
    """
    fb = np.empty(nu, np.int64)
    for p in range(nu):
        fb[p] = p
    for c in range(nc):
        if xact[c] == 0:
            continue
        pa = pos[cs[c, CS_UA]]
        pb = pos[cs[c, CS_UB]]
        hi = max(pa, pb)
        lo = min(pa, pb)
        if lo < fb[hi]:
            fb[hi] = lo
    off[0] = 0
    for p in range(nu):
        f = 6 * fb[p]
        for k in range(6):
            r = 6 * p + k
            first[r] = f
            off[r + 1] = off[r] + r - f + 1
    return off[6 * nu]


@njit(cache=True)
def scatter_profile(nu, kd, ublk_pos, nc, cs, kx, xact, first, off, prof):
    """Lower triangle of K into the skyline ``prof`` (``ublk_pos`` = position of each unknown)."""
    n = 6 * nu
    prof[: off[n]] = 0.0
    for u in range(nu):
        p = ublk_pos[u]
        for i in range(6):
            r = 6 * p + i
            base = off[r] - first[r]
            for j in range(i + 1):
                prof[base + 6 * p + j] += kd[u, 6 * i + j]
    for c in range(nc):
        if xact[c] == 0:
            continue
        pa = ublk_pos[cs[c, CS_UA]]
        pb = ublk_pos[cs[c, CS_UB]]
        if pa > pb:
            for i in range(6):
                r = 6 * pa + i
                base = off[r] - first[r] + 6 * pb
                for j in range(6):
                    prof[base + j] += kx[c, 6 * i + j]
        else:
            for j in range(6):
                r = 6 * pb + j
                base = off[r] - first[r] + 6 * pa
                for i in range(6):
                    prof[base + i] += kx[c, 6 * i + j]


@njit(cache=True)
def skyline_cholesky(n, first, off, prof):
    """In-place Cholesky L Lᵀ of the skyline matrix; returns -1, or the row of a non-positive
    pivot (the matrix is not positive definite)."""
    for i in range(n):
        fi = first[i]
        oi = off[i] - fi
        for j in range(fi, i):
            fj = first[j]
            oj = off[j] - fj
            k0 = fi if fi > fj else fj
            s = prof[oi + j]
            for k in range(k0, j):
                s -= prof[oi + k] * prof[oj + k]
            prof[oi + j] = s / prof[oj + j]
        s = prof[oi + i]
        for k in range(fi, i):
            s -= prof[oi + k] * prof[oi + k]
        if not s > 0.0:
            return i
        prof[oi + i] = math.sqrt(s)
    return -1


@njit(cache=True)
def skyline_solve(n, first, off, prof, b):
    """Solve L Lᵀ x = b in place (``b`` becomes x)."""
    for i in range(n):
        fi = first[i]
        oi = off[i] - fi
        s = b[i]
        for k in range(fi, i):
            s -= prof[oi + k] * b[k]
        b[i] = s / prof[oi + i]
    for i in range(n - 1, -1, -1):
        fi = first[i]
        oi = off[i] - fi
        x = b[i] / prof[oi + i]
        b[i] = x
        for k in range(fi, i):
            b[k] -= prof[oi + k] * x


@njit(cache=True)
def direct_solve(nu, kd, rhs, pos, nc, cs, kx, xact, first, off, prof, work, dsol):
    """Factorise and solve with the skyline Cholesky. Returns -1 on success, -2 when ``prof`` is
    too small (needed size in ``work[0]``), or the row of a non-positive pivot."""
    need = profile_layout(nu, nc, cs, xact, pos, first, off)
    if need > prof.shape[0]:
        work[0] = need
        return -2
    scatter_profile(nu, kd, pos, nc, cs, kx, xact, first, off, prof)
    bad = skyline_cholesky(6 * nu, first, off, prof)
    if bad >= 0:
        return bad
    for u in range(nu):
        for k in range(6):
            work[6 * pos[u] + k] = rhs[u, k]
    skyline_solve(6 * nu, first, off, prof, work)
    for u in range(nu):
        for k in range(6):
            dsol[u, k] = work[6 * pos[u] + k]
    return -1


# ------------------------------------------------------------------ conjugate gradients
@njit(cache=True)
def build_bcsr(nu, kd, nc, cs, kx, xact, row_ptr, col, val):
    """Merged block-CSR copy of K: row u holds its diagonal block, then one 6 × 6 block per
    neighbouring unknown (the contacts between one pair of blocks summed). Returns the number
    of blocks, or minus the number needed when ``col``/``val`` are too small."""
    deg = np.zeros(nu + 1, np.int64)
    n_act = 0
    for c in range(nc):
        if xact[c] != 0:
            deg[cs[c, CS_UA] + 1] += 1
            deg[cs[c, CS_UB] + 1] += 1
            n_act += 1
    if nu + 2 * n_act > col.shape[0]:
        return -(nu + 2 * n_act)
    for u in range(nu):
        deg[u + 1] += deg[u]
    fill = deg[:-1].copy()
    rc = np.empty(max(2 * n_act, 1), np.int64)
    for c in range(nc):
        if xact[c] != 0:
            rc[fill[cs[c, CS_UA]]] = c
            fill[cs[c, CS_UA]] += 1
            rc[fill[cs[c, CS_UB]]] = c
            fill[cs[c, CS_UB]] += 1
    mark = np.full(nu, -1, np.int64)
    slot = np.zeros(nu, np.int64)
    n = 0
    for u in range(nu):
        row_ptr[u] = n
        col[n] = u
        for k in range(36):
            val[n, k] = kd[u, k]
        n += 1
        for q in range(deg[u], deg[u + 1]):
            c = rc[q]
            a = cs[c, CS_UA]
            v = cs[c, CS_UB] if a == u else a
            if mark[v] != u:
                mark[v] = u
                slot[v] = n
                col[n] = v
                for k in range(36):
                    val[n, k] = 0.0
                n += 1
            e = slot[v]
            if a == u:
                for k in range(36):
                    val[e, k] += kx[c, k]
            else:
                for i in range(6):
                    for j in range(6):
                        val[e, 6 * i + j] += kx[c, 6 * j + i]
    row_ptr[nu] = n
    return n


@njit(cache=True)
def matvec_bcsr(nu, row_ptr, col, val, x, y):
    """y = K x over the merged block rows."""
    for u in range(nu):
        for i in range(6):
            y[u, i] = 0.0
        for k in range(row_ptr[u], row_ptr[u + 1]):
            v = col[k]
            x0 = x[v, 0]
            x1 = x[v, 1]
            x2 = x[v, 2]
            x3 = x[v, 3]
            x4 = x[v, 4]
            x5 = x[v, 5]
            for i in range(6):
                y[u, i] += (
                    val[k, 6 * i] * x0
                    + val[k, 6 * i + 1] * x1
                    + val[k, 6 * i + 2] * x2
                    + val[k, 6 * i + 3] * x3
                    + val[k, 6 * i + 4] * x4
                    + val[k, 6 * i + 5] * x5
                )


@njit(cache=True)
def _block_mul_acc(val, k, x, v, sign, w):
    """w[0] += sign · val[k] x[v] for the row-major 6 × 6 block val[k]; ``w`` is (1, 6)."""
    x0 = x[v, 0]
    x1 = x[v, 1]
    x2 = x[v, 2]
    x3 = x[v, 3]
    x4 = x[v, 4]
    x5 = x[v, 5]
    for i in range(6):
        w[0, i] += sign * (
            val[k, 6 * i] * x0
            + val[k, 6 * i + 1] * x1
            + val[k, 6 * i + 2] * x2
            + val[k, 6 * i + 3] * x3
            + val[k, 6 * i + 4] * x4
            + val[k, 6 * i + 5] * x5
        )


@njit(cache=True)
def _precondition(nu, row_ptr, col, val, low, sgs, r, z, work):
    """z = M⁻¹ r: block Jacobi (M = D), or block symmetric Gauss–Seidel (M = (D + L) D⁻¹
    (D + U), a forward and a backward sweep over the block rows). ``work`` is (1, 6)."""
    if not sgs:
        for u in range(nu):
            solve6_rows(low, u, r, u, z, u)
        return
    for u in range(nu):
        for i in range(6):
            work[0, i] = r[u, i]
        for k in range(row_ptr[u] + 1, row_ptr[u + 1]):
            v = col[k]
            if v < u:
                _block_mul_acc(val, k, z, v, -1.0, work)
        solve6_rows(low, u, work, 0, z, u)
    for u in range(nu - 1, -1, -1):
        for i in range(6):
            work[0, i] = 0.0
        upper = False
        for k in range(row_ptr[u] + 1, row_ptr[u + 1]):
            v = col[k]
            if v > u:
                upper = True
                _block_mul_acc(val, k, z, v, 1.0, work)
        if upper:
            solve6_rows(low, u, work, 0, work, 0)
            for i in range(6):
                z[u, i] -= work[0, i]


@njit(cache=True)
def pcg(nu, kd, rhs, row_ptr, col, val, x, tol, max_it, r, z, p, q, low, sgs=True):
    """Preconditioned CG on the block-CSR matrix (:func:`build_bcsr`), block symmetric
    Gauss–Seidel (``sgs``) or block Jacobi; ``x`` holds the warm start and returns the
    solution.

    Returns the number of iterations, -1 if ``max_it`` was reached, -2 if a diagonal block is
    not positive definite. Converged when ‖r‖₂ ≤ tol ‖b‖₂.
    """
    for u in range(nu):
        if not chol6(kd[u], low[u]):
            return -2
    bnorm = 0.0
    for u in range(nu):
        for i in range(6):
            bnorm += rhs[u, i] * rhs[u, i]
    bnorm = math.sqrt(bnorm)
    if bnorm == 0.0:
        x[:nu] = 0.0
        return 0
    matvec_bcsr(nu, row_ptr, col, val, x, q)
    rnorm = 0.0
    for u in range(nu):
        for i in range(6):
            r[u, i] = rhs[u, i] - q[u, i]
            rnorm += r[u, i] * r[u, i]
    if math.sqrt(rnorm) <= tol * bnorm:
        return 0
    work6 = np.empty((1, 6))
    _precondition(nu, row_ptr, col, val, low, sgs, r, z, work6)
    rz = 0.0
    for u in range(nu):
        for i in range(6):
            p[u, i] = z[u, i]
            rz += r[u, i] * z[u, i]
    for it in range(1, max_it + 1):
        matvec_bcsr(nu, row_ptr, col, val, p, q)
        pq = 0.0
        for u in range(nu):
            for i in range(6):
                pq += p[u, i] * q[u, i]
        if not pq > 0.0:
            return -2
        alpha = rz / pq
        rnorm = 0.0
        for u in range(nu):
            for i in range(6):
                x[u, i] += alpha * p[u, i]
                r[u, i] -= alpha * q[u, i]
                rnorm += r[u, i] * r[u, i]
        if math.sqrt(rnorm) <= tol * bnorm:
            return it
        _precondition(nu, row_ptr, col, val, low, sgs, r, z, work6)
        rz_new = 0.0
        for u in range(nu):
            for i in range(6):
                rz_new += r[u, i] * z[u, i]
        beta = rz_new / rz
        rz = rz_new
        for u in range(nu):
            for i in range(6):
                p[u, i] = z[u, i] + beta * p[u, i]
    return -1


# ------------------------------------------------------------------ COO for scipy
@njit(cache=True)
def to_coo(nu, kd, nc, cs, kx, xact, rows, cols, vals):
    """Expand the element blocks into COO triplets (duplicates are summed by scipy).

    Returns the number of triplets, or minus the number needed when the buffers are too small.
    """
    need = 36 * nu
    for c in range(nc):
        if xact[c] != 0:
            need += 72
    if need > rows.shape[0]:
        return -need
    n = 0
    for u in range(nu):
        for i in range(6):
            for j in range(6):
                rows[n] = 6 * u + i
                cols[n] = 6 * u + j
                vals[n] = kd[u, 6 * i + j]
                n += 1
    for c in range(nc):
        if xact[c] == 0:
            continue
        a = cs[c, CS_UA]
        b = cs[c, CS_UB]
        for i in range(6):
            for j in range(6):
                v = kx[c, 6 * i + j]
                rows[n] = 6 * a + i
                cols[n] = 6 * b + j
                vals[n] = v
                rows[n + 1] = 6 * b + j
                cols[n + 1] = 6 * a + i
                vals[n + 1] = v
                n += 2
    return n
