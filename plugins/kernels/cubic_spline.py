"""Monaghan's cubic B-spline (2D), support 2h; the usual Shao & Lo / CISPH choice:
the W_ij of Eqs. 3-7 (h = 1.2 d0 in the paper)."""
from __future__ import annotations

import numba as nb
import numpy as np

from sphfoam.interfaces import Kernel, PluginSettings


@nb.njit(cache=True, parallel=True)
def cubic_spline_2d(r, h):
    sigma = 10.0 / (7.0 * np.pi * h * h)
    n = r.shape[0]
    w = np.empty(n)
    dw = np.empty(n)
    for k in nb.prange(n):
        q = r[k] / h
        if q < 1.0:
            w[k] = sigma * (1.0 - 1.5 * q * q + 0.75 * q * q * q)
            dw[k] = sigma / h * (-3.0 * q + 2.25 * q * q)
        elif q < 2.0:
            t = 2.0 - q
            w[k] = sigma * 0.25 * t * t * t
            dw[k] = -sigma / h * 0.75 * t * t
        else:
            w[k] = 0.0
            dw[k] = 0.0
    return w, dw


class CubicSplineSettings(PluginSettings):
    type: str = "cubicSpline"


class CubicSpline(Kernel):
    type_name = "cubicSpline"
    summary = "cubic B-spline, W = 10/(7 pi h^2) f(r/h), support 2h"
    Settings = CubicSplineSettings

    @property
    def support(self) -> float:
        return 2.0 * self.setup.h

    def evaluate(self, r):
        return cubic_spline_2d(np.ascontiguousarray(r, dtype=np.float64), float(self.setup.h))
