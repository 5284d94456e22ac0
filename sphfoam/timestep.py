"""Time-step selection (paper §3.2 end; cases.md §0).

* Courant/displacement bound: no particle moves more than ``maxCo * d0`` in the
  prediction step, |u| dt + |a| dt^2 <= maxCo d0, with a = g + viscous
  acceleration (the paper's "time resolution 0.1 d0").
* Viscous bound: dt <= 0.125 h^2 / nu.
* User caps: ``maxDeltaT``, and the step is shortened to land on the next
  write time (``writeControl adjustableRunTime``).
"""
from __future__ import annotations

import math

import numpy as np


def displacement_bound(umax: float, amax: float, max_co: float, d0: float) -> float:
    s = max_co * d0
    if amax <= 0.0:
        return math.inf if umax <= 0.0 else s / umax
    # positive root of amax dt^2 + umax dt - s = 0, written without cancellation
    return 2.0 * s / (umax + math.sqrt(umax * umax + 4.0 * amax * s))


def viscous_bound(h: float, nu: float) -> float:
    return math.inf if nu <= 0 else 0.125 * h * h / nu


def choose_dt(u: np.ndarray, a: np.ndarray, *, max_co, d0, h, nu, max_dt) -> float:
    umax = float(np.sqrt((u * u).sum(axis=1).max())) if len(u) else 0.0
    amax = float(np.sqrt((a * a).sum(axis=1).max())) if len(a) else 0.0
    return min(displacement_bound(umax, amax, max_co, d0), viscous_bound(h, nu), max_dt)
