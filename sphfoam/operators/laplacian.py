"""Pressure Poisson equation: the Eq. 7 Laplacian, assembled as a sparse matrix.

The unknowns are the fluid and wall particles that are not free-surface
particles. Free-surface particles carry the Dirichlet value p = 0 and are
eliminated; a dummy neighbour stands for its wall particle (p_dummy = p_wall).
The assembled system is ``A p = -b`` with ``A = -L``, where ``L`` is the
discrete operator of Eq. 7, so that A has a positive diagonal and non-positive
off-diagonals (an M-matrix, symmetric when all masses are equal and no dummy
links are involved).
"""
from __future__ import annotations

import numba as nb
import numpy as np
import scipy.sparse as sp


@nb.njit(cache=True)
def _row_counts(indptr, unknown, rows):
    nrow = rows.shape[0]
    counts = np.empty(nrow + 1, dtype=np.int64)
    counts[0] = 0
    for r_ in range(nrow):
        i = rows[r_]
        counts[r_ + 1] = counts[r_] + 1 + (indptr[i + 1] - indptr[i])
    return counts


@nb.njit(cache=True, parallel=True)
def _fill(indptr, j, dx, dy, r, gx, gy, m, rho, link, unknown, rows, eta2, rowptr, cols, vals):
    nrow = rows.shape[0]
    for r_ in nb.prange(nrow):
        i = rows[r_]
        p = rowptr[r_]
        cols[p] = r_
        diag_pos = p
        p += 1
        diag = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            jj = j[k]
            kk = link[jj]
            dot = dx[k] * gx[k] + dy[k] * gy[k]
            if kk == i or dot == 0.0:
                cols[p] = r_
                vals[p] = 0.0
                p += 1
                continue
            # Eq. 7: m_j 8/(rho_i+rho_j)^2 (r_ij . grad_i W_ij)/(|r_ij|^2 + eta^2)  (<= 0)
            a = m[jj] * 8.0 / (rho[i] + rho[jj]) ** 2 * dot / (r[k] * r[k] + eta2)
            diag -= a
            col = unknown[kk]
            if col >= 0:
                cols[p] = col
                vals[p] = a
            else:  # Dirichlet neighbour (p = 0): nothing moves to the right-hand side
                cols[p] = r_
                vals[p] = 0.0
            p += 1
        vals[diag_pos] = diag


def assemble_ppe(nbr, m, rho, link, solve_mask, eta2):
    """Build ``A`` (CSR, n_unknown^2) of the PPE over the particles in ``solve_mask``.

    Returns ``(A, rows)`` where ``rows[k]`` is the particle index of unknown k."""
    rows = np.flatnonzero(solve_mask).astype(np.int64)
    unknown = np.full(len(m), -1, dtype=np.int64)
    unknown[rows] = np.arange(len(rows))
    rowptr = _row_counts(nbr.indptr, unknown, rows)
    nnz = int(rowptr[-1])
    cols = np.empty(nnz, dtype=np.int64)
    vals = np.empty(nnz)
    _fill(nbr.indptr, nbr.j, nbr.dx, nbr.dy, nbr.r, nbr.gx, nbr.gy, m, rho, link,
          unknown, rows, float(eta2), rowptr, cols, vals)
    A = sp.csr_matrix((vals, cols, rowptr), shape=(len(rows), len(rows)))
    A.sum_duplicates()
    A.eliminate_zeros()
    return A, rows

