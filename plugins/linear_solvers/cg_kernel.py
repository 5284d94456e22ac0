"""Jacobi-preconditioned conjugate gradients compiled with numba.

The same algorithm as ``scipy.sparse.linalg.cg`` with ``M = diag(A)^-1`` and the
same stopping rule (||b - A x|| <= rtol ||b||), but one compiled loop over the
CSR arrays instead of a Python loop of numpy calls (``benchmarks/bench_solvers.py``).

The column indices are passed unsigned (``csr_arrays``): with signed indices
numba guards every ``x[indices[k]]`` against negative (wrap-around) indexing,
which made the sparse product 1.7 times slower than scipy's; unsigned, it is
faster than scipy's."""
from __future__ import annotations

import numba as nb
import numpy as np


def csr_arrays(A):
    """indptr, column indices (both uint32 when they fit) and values of a CSR matrix;
    int32 arrays are read as uint32 without a copy (CSR indices are never negative)."""
    if A.indptr.dtype == np.int32 and A.indices.dtype == np.int32:
        return A.indptr.view(np.uint32), A.indices.view(np.uint32), np.ascontiguousarray(A.data, dtype=np.float64)
    itype = np.uint32 if A.nnz < 2**32 - 1 else np.uint64
    return A.indptr.astype(itype), A.indices.astype(itype), np.ascontiguousarray(A.data, dtype=np.float64)


@nb.njit(cache=True)
def csr_matvec(indptr, indices, data, x, out):
    """out = A x, each row summed from zero in storage order."""
    n = indptr.shape[0] - 1
    for i in range(n):
        s = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            s += data[k] * x[indices[k]]
        out[i] = s


@nb.njit(cache=True, parallel=True)
def csr_matvec_rows(indptr, indices, data, x, out):
    """``csr_matvec`` with the rows shared among numba's threads: the same
    result, whatever the thread count."""
    n = indptr.shape[0] - 1
    for i in nb.prange(n):
        s = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            s += data[k] * x[indices[k]]
        out[i] = s


@nb.njit(cache=True)
def csr_product(indptr, indices, data, x, out, parallel):
    """out = A x: ``csr_matvec_rows`` if ``parallel``, else ``csr_matvec``. Both
    give the same result to the last bit. In ``jacobi_pcg`` on one thread the
    parallel loop was slower (a flume restart's 143 steps: 11.4 against
    10.2 s); ``two_level_bicgstab`` calls ``csr_matvec_rows`` always, which on
    one thread was 2 % faster there (4 mm restarts: 3.04 against 3.11 s)."""
    if parallel:
        csr_matvec_rows(indptr, indices, data, x, out)
    else:
        csr_matvec(indptr, indices, data, x, out)


def csr_true_residual(indptr, indices, data, x, b):
    """||b - A x|| / ||b|| with numba's product (``csr_product``, on the threads
    when there are several): the value of ``sphfoam.interfaces.true_residual``
    to the last bit (scipy's product sums each row from zero in storage order,
    as ``csr_matvec`` does)."""
    ax = np.empty_like(b)
    csr_product(indptr, indices, data, x, ax, nb.get_num_threads() > 1)
    nb_ = float(np.linalg.norm(b))
    r = float(np.linalg.norm(b - ax))
    return r / nb_ if nb_ > 0 else r


@nb.njit(cache=True)
def csr_diagonal(indptr, indices, data):
    n = indptr.shape[0] - 1
    d = np.zeros(n)
    for i in range(n):
        for k in range(indptr[i], indptr[i + 1]):
            if indices[k] == i:
                d[i] += data[k]
    return d


@nb.njit(cache=True)
def jacobi_inverse(indptr, indices, data):
    """1 / a_ii, with 1 where a row has no diagonal: the Jacobi preconditioner."""
    d = csr_diagonal(indptr, indices, data)
    dinv = np.empty(d.shape[0])
    for i in range(d.shape[0]):
        dinv[i] = 1.0 / d[i] if d[i] != 0.0 else 1.0
    return dinv


def jacobi_pcg(indptr, indices, data, b, x0, rtol, maxiter):
    """Solve A x = b from x0; returns (x, iterations, ||b - A x|| / ||b||).

    With more than one numba thread the products run on them (``csr_product``;
    the same result on any thread count); the dot products and updates stay
    serial. Asking for the thread count starts numba's threads before the
    compiled loop calls a parallel kernel (see ``two_level_bicgstab``)."""
    return _jacobi_pcg(indptr, indices, data, b, x0, rtol, maxiter, nb.get_num_threads() > 1)


@nb.njit(cache=True)
def _jacobi_pcg(indptr, indices, data, b, x0, rtol, maxiter, parallel):
    n = b.shape[0]
    x = x0.copy()
    bnorm = np.sqrt(np.dot(b, b))
    if bnorm == 0.0:
        return np.zeros(n), 0, 0.0
    dinv = jacobi_inverse(indptr, indices, data)
    r = np.empty(n)
    csr_product(indptr, indices, data, x, r, parallel)
    for i in range(n):
        r[i] = b[i] - r[i]
    rnorm = np.sqrt(np.dot(r, r))
    if rnorm <= rtol * bnorm:
        return x, 0, rnorm / bnorm
    z = dinv * r
    p = z.copy()
    rz = np.dot(r, z)
    q = np.empty(n)
    it = 0
    while it < maxiter:
        it += 1
        csr_product(indptr, indices, data, p, q, parallel)
        pq = np.dot(p, q)
        if pq == 0.0 or not np.isfinite(pq):
            break
        alpha = rz / pq
        rr = 0.0
        for i in range(n):
            x[i] += alpha * p[i]
            r[i] -= alpha * q[i]
            rr += r[i] * r[i]
        rnorm = np.sqrt(rr)
        if rnorm <= rtol * bnorm:
            break
        rz_new = 0.0
        for i in range(n):
            z[i] = dinv[i] * r[i]
            rz_new += r[i] * z[i]
        beta = rz_new / rz
        rz = rz_new
        for i in range(n):
            p[i] = z[i] + beta * p[i]
    return x, it, rnorm / bnorm
