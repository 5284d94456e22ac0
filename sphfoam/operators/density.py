"""Density operators: summation density (Eq. 3) and its time rate (Eq. 14)."""
from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True, parallel=True)
def summation_density(indptr, j, w, m, w0):
    """rho_i = sum_j m_j W_ij, self term included (Eq. 3)."""
    n = indptr.shape[0] - 1
    rho = np.empty(n)
    for i in nb.prange(n):
        s = m[i] * w0
        for k in range(indptr[i], indptr[i + 1]):
            s += m[j[k]] * w[k]
        rho[i] = s
    return rho


@nb.njit(cache=True, parallel=True)
def pair_distances(indptr, j, x):
    """|x_i - x_j| for every pair of the list, at positions ``x``."""
    n = indptr.shape[0] - 1
    r = np.empty(j.shape[0])
    for i in nb.prange(n):
        for k in range(indptr[i], indptr[i + 1]):
            ex = x[i, 0] - x[j[k], 0]
            ey = x[i, 1] - x[j[k], 1]
            r[k] = np.sqrt(ex * ex + ey * ey)
    return r


def density_at(nbr, x, m, kernel):
    """Eq. 3 evaluated at other positions ``x`` (e.g. the predicted r*) over the
    same pair list; valid while no pair moved into the support from beyond the skin."""
    r = pair_distances(nbr.indptr, nbr.j, x)
    w, _ = kernel.evaluate(r)
    return summation_density(nbr.indptr, nbr.j, w, m, nbr.w0)


@nb.njit(cache=True, parallel=True)
def density_rate(indptr, j, gx, gy, m, u):
    """(D rho / Dt)_i = sum_j m_j u_ij . grad_i W_ij with u_ij = u_i - u_j (Eq. 14).

    Positive under compression."""
    n = indptr.shape[0] - 1
    out = np.empty(n)
    for i in nb.prange(n):
        s = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            jj = j[k]
            s += m[jj] * ((u[i, 0] - u[jj, 0]) * gx[k] + (u[i, 1] - u[jj, 1]) * gy[k])
        out[i] = s
    return out
