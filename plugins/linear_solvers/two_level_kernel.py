"""numba kernels of the two-level solver (``two_level.py``): strength-based greedy
aggregation, the Galerkin coarse matrix Z^T A Z, sparse triangular solves with
SuperLU's factors, and the preconditioned BiCGStab loop itself.

Z is the piecewise-constant prolongation: Z[i, a] = 1 when unknown i belongs to
aggregate a. The preconditioner is additive,

    M^-1 r = D^-1 r + Z E^-1 Z^T r,   E = Z^T A Z,

Jacobi on the fine level plus an exact solve on the aggregates, which removes
the smooth error components that make Jacobi-CG's iteration count grow with N.
The Krylov method is BiCGStab (``two_level_bicgstab``).
"""
from __future__ import annotations

import numba as nb
import numpy as np

from .cg_kernel import csr_matvec_rows, jacobi_inverse


@nb.njit(cache=True)
def _strongest(indptr, indices, data, i):
    m = 0.0
    for k in range(indptr[i], indptr[i + 1]):
        if indices[k] != i and abs(data[k]) > m:
            m = abs(data[k])
    return m


@nb.njit(cache=True)
def _strongest_aggregate(indptr, indices, data, agg, i):
    """The aggregate of i's most strongly coupled neighbour that has one (-1: none)."""
    best, to = -1.0, -1
    for k in range(indptr[i], indptr[i + 1]):
        j = indices[k]
        if j != i and agg[j] >= 0 and abs(data[k]) > best:
            best, to = abs(data[k]), agg[j]
    return to


@nb.njit(cache=True)
def strong_aggregates(indptr, indices, data, theta):
    """Greedy aggregation over strong links (|a_ij| >= theta max_k |a_ik|, k != i).

    Pass 1 makes every unknown whose strong neighbours are all free the root of a
    new aggregate with them; pass 2 puts each leftover into the aggregate of its
    strongest aggregated neighbour; what is still left (no strong link at all)
    becomes an aggregate of its own. Returns (agg, number of aggregates)."""
    n = indptr.shape[0] - 1
    agg = np.full(n, -1, dtype=np.int64)
    nc = 0
    for i in range(n):
        if agg[i] >= 0:
            continue
        cut = theta * _strongest(indptr, indices, data, i)
        free = True
        for k in range(indptr[i], indptr[i + 1]):
            j = indices[k]
            if j != i and abs(data[k]) >= cut and agg[j] >= 0:
                free = False
                break
        if not free:
            continue
        agg[i] = nc
        for k in range(indptr[i], indptr[i + 1]):
            j = indices[k]
            if j != i and abs(data[k]) >= cut:
                agg[j] = nc
        nc += 1
    for i in range(n):
        if agg[i] < 0:
            agg[i] = _strongest_aggregate(indptr, indices, data, agg, i)
    for i in range(n):
        if agg[i] < 0:
            agg[i] = nc
            nc += 1
    return agg, nc


@nb.njit(cache=True)
def _follow(indptr, indices, data, by_particle, particles, agg):
    n = particles.shape[0]
    old = np.empty(n, dtype=np.int64)
    missing = 0
    for i in range(n):
        q = particles[i]
        old[i] = by_particle[q] if q < by_particle.shape[0] else -1
    for i in range(n):   # a new unknown: its strongest neighbour's, among those aggregated then
        agg[i] = old[i] if old[i] >= 0 else _strongest_aggregate(indptr, indices, data, old, i)
        missing += agg[i] < 0
    return missing


def follow_aggregates(indptr, indices, data, by_particle, particles):
    """The aggregate of each unknown from an earlier aggregation (``by_particle``:
    the aggregate of each particle index, -1 where it had none): its own, or,
    for an unknown that was not in that PPE, that of its strongest neighbour
    which was (as the second pass of ``strong_aggregates``; never through
    another new unknown, so aggregates cannot grow in chains). None if an
    unknown has neither: then a new aggregation is due."""
    agg = np.empty(particles.shape[0], dtype=np.int64)
    return None if _follow(indptr, indices, data, by_particle, particles, agg) else agg


@nb.njit(cache=True)
def galerkin_coarse(indptr, indices, data, agg, nc):
    """E = Z^T A Z as CSR arrays (indptr, indices, data): entry (a, b) is the sum
    of a_ij over i in aggregate a and j in aggregate b."""
    n = agg.shape[0]
    start = np.zeros(nc + 1, dtype=np.int64)
    for i in range(n):
        start[agg[i] + 1] += 1
    for a in range(nc):
        start[a + 1] += start[a]
    members = np.empty(n, dtype=np.int64)
    fill = start[:-1].copy()
    for i in range(n):
        members[fill[agg[i]]] = i
        fill[agg[i]] += 1
    e_ptr = np.zeros(nc + 1, dtype=np.int64)
    e_ind = np.empty(indices.shape[0], dtype=np.int64)
    e_val = np.empty(indices.shape[0])
    where = np.full(nc, -1, dtype=np.int64)   # position of column b in the current row
    p = 0
    for a in range(nc):
        row0 = p
        for m in range(start[a], start[a + 1]):
            i = members[m]
            for k in range(indptr[i], indptr[i + 1]):
                b = agg[indices[k]]
                if where[b] < row0:
                    where[b] = p
                    e_ind[p] = b
                    e_val[p] = data[k]
                    p += 1
                else:
                    e_val[where[b]] += data[k]
        e_ptr[a + 1] = p
    return e_ptr, e_ind[:p].copy(), e_val[:p].copy()


@nb.njit(cache=True)
def u_diagonal(u_ptr, u_ind, u_val):
    """The diagonal of SuperLU's U (CSC), summed over a column's diagonal entries
    in storage order, as ``lu_solve`` needs it."""
    nc = u_ptr.shape[0] - 1
    diag = np.zeros(nc)
    for j in range(nc):
        d = 0.0
        for k in range(u_ptr[j], u_ptr[j + 1]):
            if u_ind[k] == j:
                d += u_val[k]
        diag[j] = d
    return diag


@nb.njit(cache=True)
def lu_solve(l_ptr, l_ind, l_val, u_ptr, u_ind, u_val, perm_r, perm_c, rhs, out):
    """Solve E y = rhs with SuperLU's factors Pr E Pc = L U (L, U in CSC, L unit
    lower triangular): w = U^-1 L^-1 Pr rhs, y = Pc w."""
    lu_solve_diag(l_ptr, l_ind, l_val, u_ptr, u_ind, u_val, perm_r, perm_c,
                  u_diagonal(u_ptr, u_ind, u_val), rhs, out)


@nb.njit(cache=True)
def lu_solve_diag(l_ptr, l_ind, l_val, u_ptr, u_ind, u_val, perm_r, perm_c, u_diag, rhs, out):
    """``lu_solve`` with U's diagonal given (``u_diagonal``, once per PPE solve)."""
    nc = rhs.shape[0]
    w = np.empty(nc)
    for i in range(nc):
        w[perm_r[i]] = rhs[i]
    for j in range(nc):                      # L w' = w, column by column
        wj = w[j]
        if wj != 0.0:
            for k in range(l_ptr[j], l_ptr[j + 1]):
                r = l_ind[k]
                if r > j:
                    w[r] -= l_val[k] * wj
    for j in range(nc - 1, -1, -1):          # U w'' = w'
        w[j] /= u_diag[j]
        wj = w[j]
        if wj != 0.0:
            for k in range(u_ptr[j], u_ptr[j + 1]):
                r = u_ind[k]
                if r < j:
                    w[r] -= u_val[k] * wj
    for i in range(nc):
        out[i] = w[perm_c[i]]


@nb.njit(cache=True)
def _precondition(r, dinv, agg, rc, ec, factors, u_diag, z):
    rc[:] = 0.0
    for i in range(r.shape[0]):
        rc[agg[i]] += r[i]
    l_ptr, l_ind, l_val, u_ptr, u_ind, u_val, perm_r, perm_c = factors
    lu_solve_diag(l_ptr, l_ind, l_val, u_ptr, u_ind, u_val, perm_r, perm_c, u_diag, rc, ec)
    for i in range(r.shape[0]):
        z[i] = dinv[i] * r[i] + ec[agg[i]]


@nb.njit(cache=True)
def _norm(v):
    return np.sqrt(np.dot(v, v))


def two_level_bicgstab(indptr, indices, data, b, x0, agg, factors, rtol, maxiter):
    """``_two_level_bicgstab`` once numba's threads are running.

    The compiled loop calls a parallel kernel (``csr_matvec_rows``) from compiled
    code. When it was loaded from numba's cache and is the first parallel work of
    the process, numba has not started its threading layer, and the process dies
    with a segmentation fault (a fresh ``python -c`` calling
    ``TwoLevelBiCGStab.solve``; a run never got here first). ``get_num_threads``
    starts the threads, and costs nothing once they run."""
    nb.get_num_threads()
    return _two_level_bicgstab(indptr, indices, data, b, x0, agg, factors, rtol, maxiter)


@nb.njit(cache=True)
def _two_level_bicgstab(indptr, indices, data, b, x0, agg, factors, rtol, maxiter):
    """BiCGStab (van der Vorst 1992, right-preconditioned as scipy's) on A x = b
    from x0 with M^-1 = D^-1 + Z E^-1 Z^T; stops when ||b - A x|| <= rtol ||b||.
    Returns (x, iterations, ||b - A x|| / ||b||), two products per iteration.

    Not CG: the PPE matrix is not symmetric where dummies stand for their wall
    particle (|a_ij - a_ji| up to 0.5 a_ii beside the flume's paddle), and CG with
    this preconditioner stalled there at a residual of 4e-3 while BiCGStab took 19
    iterations."""
    n = b.shape[0]
    x = x0.copy()
    bnorm = _norm(b)
    if bnorm == 0.0:
        return np.zeros(n), 0, 0.0
    dinv = jacobi_inverse(indptr, indices, data)
    nc = factors[6].shape[0]
    u_diag = u_diagonal(factors[3], factors[4], factors[5])
    rc = np.empty(nc)
    ec = np.empty(nc)
    r = np.empty(n)
    csr_matvec_rows(indptr, indices, data, x, r)
    for i in range(n):
        r[i] = b[i] - r[i]
    rnorm = _norm(r)
    if rnorm <= rtol * bnorm:
        return x, 0, rnorm / bnorm
    rhat = r.copy()
    p = np.zeros(n)
    v = np.zeros(n)
    phat = np.empty(n)
    shat = np.empty(n)
    s = np.empty(n)
    t = np.empty(n)
    rho = alpha = omega = 1.0
    it = 0
    while it < maxiter:
        it += 1
        rho_new = np.dot(rhat, r)
        if rho_new == 0.0 or not np.isfinite(rho_new):
            break
        beta = (rho_new / rho) * (alpha / omega)
        for i in range(n):
            p[i] = r[i] + beta * (p[i] - omega * v[i])
        _precondition(p, dinv, agg, rc, ec, factors, u_diag, phat)
        csr_matvec_rows(indptr, indices, data, phat, v)
        rv = np.dot(rhat, v)
        if rv == 0.0 or not np.isfinite(rv):
            break
        alpha = rho_new / rv
        for i in range(n):
            s[i] = r[i] - alpha * v[i]
        if _norm(s) <= rtol * bnorm:
            for i in range(n):
                x[i] += alpha * phat[i]
            r[:] = s
            rnorm = _norm(r)
            break
        _precondition(s, dinv, agg, rc, ec, factors, u_diag, shat)
        csr_matvec_rows(indptr, indices, data, shat, t)
        tt = np.dot(t, t)
        omega = np.dot(t, s) / tt if tt > 0.0 else 0.0
        for i in range(n):
            x[i] += alpha * phat[i] + omega * shat[i]
            r[i] = s[i] - omega * t[i]
        rnorm = _norm(r)
        if rnorm <= rtol * bnorm or omega == 0.0:
            break
        rho = rho_new
    return x, it, rnorm / bnorm
