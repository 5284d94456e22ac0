"""Anti-symmetric pressure gradient (Eq. 4)."""
from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True, parallel=True)
def pressure_acceleration(indptr, j, gx, gy, m, rho, p, is_fluid):
    """-(1/rho grad p)_i = -sum_j m_j (p_i/rho_i^2 + p_j/rho_j^2) grad_i W_ij (Eq. 4).

    ``p`` must already hold the dummy pressures (copied from their wall particles)."""
    n = indptr.shape[0] - 1
    acc = np.zeros((n, 2))
    for i in nb.prange(n):
        if not is_fluid[i]:
            continue
        pi = p[i] / (rho[i] * rho[i])
        ax = 0.0
        ay = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            jj = j[k]
            f = m[jj] * (pi + p[jj] / (rho[jj] * rho[jj]))
            ax -= f * gx[k]
            ay -= f * gy[k]
        acc[i, 0] = ax
        acc[i, 1] = ay
    return acc
