"""ASA: assessment of the free surface on the basis of a nearly symmetric
arrangement of neighbours (paper §5.2, Eq. 9 with Eq. 19).

* rho*_i < lowerBound rho0 (0.9): free surface.
* lowerBound rho0 <= rho*_i < beta rho0: free surface only if the neighbours are
  arranged asymmetrically, |sum_j x_ij| > alpha or |sum_j y_ij| > alpha (Eq. 19),
  alpha = d0, the sums over every neighbour within the kernel support (fluid,
  wall and dummy particles).
* otherwise: not free surface.

Applied to wall particles too, as the density test is.
"""
from __future__ import annotations

import numba as nb
import numpy as np
from pydantic import Field

from sphfoam.interfaces import FreeSurfaceDetector, PluginSettings
from sphfoam.particles import DUMMY


@nb.njit(cache=True, parallel=True)
def neighbour_offset_sums(indptr, dx, dy, w):
    """sum_j x_ij and sum_j y_ij over the neighbours inside the support (w > 0)."""
    n = indptr.shape[0] - 1
    sx = np.zeros(n)
    sy = np.zeros(n)
    for i in nb.prange(n):
        a = 0.0
        b = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            if w[k] > 0.0:
                a += dx[k]
                b += dy[k]
        sx[i] = a
        sy[i] = b
    return sx, sy


class ASASettings(PluginSettings):
    type: str = "asa"
    beta: float = Field(0.99, gt=0, lt=1, description="density threshold of Eq. 9", json_schema_extra={"units": "-"})
    lowerBound: float = Field(0.9, gt=0, lt=1, description="below lowerBound rho0 always free surface",
                              json_schema_extra={"units": "-"})
    alphaByD0: float = Field(1.0, gt=0, description="alpha / d0 in Eq. 19", json_schema_extra={"units": "-"})


class AsymmetryDetector(FreeSurfaceDetector):
    type_name = "asa"
    summary = "Eq. 9 + neighbour asymmetry |sum x_ij| or |sum y_ij| > alpha (Eq. 19)"
    Settings = ASASettings

    def detect(self, state):
        s = self.settings
        rho = state.rho_star
        low = rho < s.lowerBound * state.rho0
        band = (~low) & (rho < s.beta * state.rho0)
        sx, sy = neighbour_offset_sums(state.nbr.indptr, state.nbr.dx, state.nbr.dy, state.nbr.w)
        alpha = s.alphaByD0 * state.d0
        asym = (np.abs(sx) > alpha) | (np.abs(sy) > alpha)
        return (low | (band & asym)) & (state.kind != DUMMY)
