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
def _row_counts(indptr, rows):
    """An upper bound of each row's length: the diagonal plus one per pair."""
    nrow = rows.shape[0]
    counts = np.empty(nrow + 1, dtype=np.int64)
    counts[0] = 0
    for r_ in range(nrow):
        i = rows[r_]
        counts[r_ + 1] = counts[r_] + 1 + (indptr[i + 1] - indptr[i])
    return counts


@nb.njit(cache=True, parallel=True)
def _fill(indptr, j, dx, dy, r, gx, gy, m, rho, link, unknown, rows, eta2, rowptr, cols, vals, lengths):
    """Row r_ into cols/vals[rowptr[r_]:]: the diagonal first, then one entry per
    unknown neighbour column, links to the same column summed (a wall particle
    and its dummies), columns sorted; the row's length goes to lengths[r_]."""
    nrow = rows.shape[0]
    for r_ in nb.prange(nrow):
        i = rows[r_]
        p0 = rowptr[r_]
        cols[p0] = r_
        p = p0 + 1
        diag = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            jj = j[k]
            kk = link[jj]
            dot = dx[k] * gx[k] + dy[k] * gy[k]
            if kk == i or dot == 0.0:
                continue
            # Eq. 7: m_j 8/(rho_i+rho_j)^2 (r_ij . grad_i W_ij)/(|r_ij|^2 + eta^2)  (<= 0)
            a = m[jj] * 8.0 / (rho[i] + rho[jj]) ** 2 * dot / (r[k] * r[k] + eta2)
            diag -= a
            col = unknown[kk]
            if col < 0:   # Dirichlet neighbour (p = 0): nothing moves to the right-hand side
                continue
            q = p
            if kk != jj:   # a dummy: its wall particle's column may be in the row already
                q = p0 + 1
                while q < p and cols[q] != col:
                    q += 1
            if q < p:
                vals[q] += a
            else:
                cols[p] = col
                vals[p] = a
                p += 1
        vals[p0] = diag
        # insertion sort of the row by column (about 20 entries)
        for q in range(p0 + 1, p):
            c, v = cols[q], vals[q]
            t = q - 1
            while t >= p0 and cols[t] > c:
                cols[t + 1] = cols[t]
                vals[t + 1] = vals[t]
                t -= 1
            cols[t + 1] = c
            vals[t + 1] = v
        lengths[r_] = p - p0


@nb.njit(cache=True)
def _compact(rowptr, cols, vals, lengths):
    nrow = lengths.shape[0]
    ptr = np.empty(nrow + 1, dtype=np.int64)
    ptr[0] = 0
    for r_ in range(nrow):
        ptr[r_ + 1] = ptr[r_] + lengths[r_]
    c = np.empty(ptr[nrow], dtype=cols.dtype)
    v = np.empty(ptr[nrow])
    for r_ in range(nrow):
        for q in range(lengths[r_]):
            c[ptr[r_] + q] = cols[rowptr[r_] + q]
            v[ptr[r_] + q] = vals[rowptr[r_] + q]
    return ptr, c, v


def assemble_ppe(nbr, m, rho, link, solve_mask, eta2):
    """Build ``A`` (CSR, n_unknown^2, canonical: sorted columns, no duplicates) of
    the PPE over the particles in ``solve_mask``.

    Returns ``(A, rows)`` where ``rows[k]`` is the particle index of unknown k."""
    rows = np.flatnonzero(solve_mask).astype(np.int64)
    unknown = np.full(len(m), -1, dtype=np.int64)
    unknown[rows] = np.arange(len(rows))
    rowptr = _row_counts(nbr.indptr, rows)
    nnz = int(rowptr[-1])
    itype = np.int32 if nnz < 2**31 - 1 else np.int64
    cols = np.empty(nnz, dtype=itype)
    vals = np.empty(nnz)
    lengths = np.empty(len(rows), dtype=np.int64)
    _fill(nbr.indptr, nbr.j, nbr.dx, nbr.dy, nbr.r, nbr.gx, nbr.gy, m, rho, link,
          unknown, rows, float(eta2), rowptr, cols, vals, lengths)
    ptr, cols, vals = _compact(rowptr, cols, vals, lengths)
    A = sp.csr_matrix((vals, cols, ptr.astype(itype)), shape=(len(rows), len(rows)))
    A.has_sorted_indices = True
    A.has_canonical_format = True
    return A, rows


def laplacian_of(nbr, m, rho, field, eta2):
    """Eq. 7 applied to a given field at every particle (for tests and diagnostics)."""
    i = nbr.row_of_pairs()
    jj = nbr.j
    dot = nbr.dx * nbr.gx + nbr.dy * nbr.gy
    a = m[jj] * 8.0 / (rho[i] + rho[jj]) ** 2 * dot / (nbr.r ** 2 + eta2)
    return np.bincount(i, weights=a * (field[i] - field[jj]), minlength=len(m))
