"""Bonet & Lok (1999) corrective matrix, as in CISPH (Eqs. 10-11).

L_i = ( sum_j V_j grad_i W_ij (x) (r_j - r_i) )^-1,   corrected grad = L_i grad_i W_ij.

Near the free surface the moment matrix M_i loses rank (half a support). Where
``det(M_i) < minDeterminant`` (M = I on a full regular lattice) or its estimated
condition number exceeds ``maxCondition``, the correction falls back to L_i = I
(the plain gradient) for that particle, which is always stable.
"""
from __future__ import annotations

import numba as nb
import numpy as np
from pydantic import Field

from sphfoam.interfaces import GradientCorrection, PluginSettings


@nb.njit(cache=True, parallel=True)
def correction_matrices(indptr, j, dx, dy, gx, gy, m, rho, min_det, max_cond):
    n = indptr.shape[0] - 1
    L = np.zeros((n, 2, 2))
    for i in nb.prange(n):
        a = 0.0
        b = 0.0
        c = 0.0
        d = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            v = m[j[k]] / rho[j[k]]
            # (r_j - r_i) = -x_ij
            a -= v * gx[k] * dx[k]
            b -= v * gx[k] * dy[k]
            c -= v * gy[k] * dx[k]
            d -= v * gy[k] * dy[k]
        det = a * d - b * c
        fro2 = a * a + b * b + c * c + d * d
        ok = det > min_det and fro2 < max_cond * abs(det)
        if ok:
            L[i, 0, 0] = d / det
            L[i, 0, 1] = -b / det
            L[i, 1, 0] = -c / det
            L[i, 1, 1] = a / det
        else:
            L[i, 0, 0] = 1.0
            L[i, 1, 1] = 1.0
    return L


@nb.njit(cache=True, parallel=True)
def apply_correction(indptr, L, gx, gy):
    n = indptr.shape[0] - 1
    cx = np.empty_like(gx)
    cy = np.empty_like(gy)
    for i in nb.prange(n):
        for k in range(indptr[i], indptr[i + 1]):
            cx[k] = L[i, 0, 0] * gx[k] + L[i, 0, 1] * gy[k]
            cy[k] = L[i, 1, 0] * gx[k] + L[i, 1, 1] * gy[k]
    return cx, cy


class BonetLokSettings(PluginSettings):
    type: str = "bonetLok"
    minDeterminant: float = Field(
        0.2, gt=0, description="below this det(M_i) the plain gradient is used (M = I in the bulk)",
        json_schema_extra={"units": "-"})
    maxCondition: float = Field(
        20.0, gt=1, description="fall back to the plain gradient above this ||M||_F^2/det(M)",
        json_schema_extra={"units": "-"})


class BonetLokCorrection(GradientCorrection):
    type_name = "bonetLok"
    summary = "corrected grad W = L_i grad W (Eqs. 10-11), viscous term only"
    Settings = BonetLokSettings

    def matrices(self, state):
        n = state.nbr
        return correction_matrices(n.indptr, n.j, n.dx, n.dy, n.gx, n.gy, state.m, state.rho,
                                   self.settings.minDeterminant, self.settings.maxCondition)

    def corrected_gradients(self, state):
        L = self.matrices(state)
        return apply_correction(state.nbr.indptr, L, state.nbr.gx, state.nbr.gy)
