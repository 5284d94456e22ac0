"""Wendland C2 kernel (2D), support 2h: an alternative W_ij for Eqs. 3-7 (not the paper's)."""
from __future__ import annotations

import numba as nb
import numpy as np

from sphfoam.interfaces import Kernel, PluginSettings


@nb.njit(cache=True, parallel=True)
def wendland_c2_2d(r, h):
    alpha = 7.0 / (4.0 * np.pi * h * h)
    n = r.shape[0]
    w = np.empty(n)
    dw = np.empty(n)
    for k in nb.prange(n):
        q = r[k] / h
        if q < 2.0:
            t = 1.0 - 0.5 * q
            w[k] = alpha * t ** 4 * (2.0 * q + 1.0)
            dw[k] = -alpha / h * 5.0 * q * t ** 3
        else:
            w[k] = 0.0
            dw[k] = 0.0
    return w, dw


class WendlandSettings(PluginSettings):
    type: str = "wendlandC2"


class WendlandC2(Kernel):
    type_name = "wendlandC2"
    summary = "Wendland C2, W = 7/(4 pi h^2) (1-q/2)^4 (2q+1), support 2h"
    Settings = WendlandSettings

    @property
    def support(self) -> float:
        return 2.0 * self.setup.h

    def evaluate(self, r):
        return wendland_c2_2d(np.ascontiguousarray(r, dtype=np.float64), float(self.setup.h))
