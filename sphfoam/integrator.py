"""The explicit updates of the projection step (``projection.py``, steps 3, 5,
11 and 13), each one numba pass over the particles instead of several numpy
temporaries. Each gives the result of the numpy expression in its docstring
to the last bit: the same operations in the same order (a boolean mask acts
as a factor 1.0 or 0.0, as numpy's broadcasting makes it)."""
from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True)
def predictor_acceleration(a_visc, gravity, fluid):
    """``a_visc + gravity * fluid[:, None]``: g + nu lap u on the fluid (step 3)."""
    out = np.empty_like(a_visc)
    for i in range(a_visc.shape[0]):
        f = 1.0 if fluid[i] else 0.0
        out[i, 0] = a_visc[i, 0] + gravity[0] * f
        out[i, 1] = a_visc[i, 1] + gravity[1] * f
    return out


@nb.njit(cache=True)
def predict(u, x, a, dt, fluid):
    """``u* = u + dt * a`` and ``r* = x + dt * u* * fluid[:, None]`` (step 5):
    only fluid particles move."""
    u_star = np.empty_like(u)
    x_star = np.empty_like(x)
    for i in range(u.shape[0]):
        f = 1.0 if fluid[i] else 0.0
        for d in range(2):
            us = u[i, d] + dt * a[i, d]
            u_star[i, d] = us
            x_star[i, d] = x[i, d] + dt * us * f
    return u_star, x_star


@nb.njit(cache=True)
def correct(u_star, a_p, dt, fluid):
    """``u^{n+1} = u* + dt * a_p`` on the fluid, 0 elsewhere (Eq. 4, step 11)."""
    out = np.empty_like(u_star)
    for i in range(u_star.shape[0]):
        for d in range(2):
            out[i, d] = u_star[i, d] + dt * a_p[i, d] if fluid[i] else 0.0
    return out


@nb.njit(cache=True)
def move(x, u, u_new, dt, fluid):
    """``x + dt * 0.5 * (u + u_new) * fluid[:, None]``: r^{n+1} of the fluid by
    the mean of the two velocities (step 13)."""
    out = np.empty_like(x)
    half = dt * 0.5
    for i in range(x.shape[0]):
        f = 1.0 if fluid[i] else 0.0
        for d in range(2):
            out[i, d] = x[i, d] + half * (u[i, d] + u_new[i, d]) * f
    return out
