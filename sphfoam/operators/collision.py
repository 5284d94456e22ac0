"""Particle collision (Koshizuka & Oka 1996, MPS): a short-range correction of
the normal relative velocity of pairs that are closer than ``distance`` and
still approaching.

The paper does not use it; sphfoam offers it (``collision {}`` in sphSchemes,
off by default) because a p = 0 particle has no pressure to resist compression:
at a dam-break front the free-surface fluid particles and the dry wall particles
ahead of it (p = 0 by Eq. 9) let fluid particles overlap until the density sum
and the PPE blow up. Fluid-fluid pairs exchange the normal impulse (momentum is
conserved); against a wall or dummy particle (``wall_distance``, larger, since a
particle passing between two wall particles d0 apart is d0/2 from both) the fluid
particle takes all of it.
"""
from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True, parallel=True)
def collision_velocity(indptr, j, x, u, is_fluid, distance, wall_distance, restitution):
    n = indptr.shape[0] - 1
    du = np.zeros((n, 2))
    d2f = distance * distance
    d2w = wall_distance * wall_distance
    for i in nb.prange(n):
        if not is_fluid[i]:
            continue
        ax = 0.0
        ay = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            jj = j[k]
            ex = x[i, 0] - x[jj, 0]
            ey = x[i, 1] - x[jj, 1]
            r2 = ex * ex + ey * ey
            d2 = d2f if is_fluid[jj] else d2w
            if r2 >= d2 or r2 == 0.0:
                continue
            r = np.sqrt(r2)
            nx = ex / r
            ny = ey / r
            vn = (u[i, 0] - u[jj, 0]) * nx + (u[i, 1] - u[jj, 1]) * ny
            if vn >= 0.0:  # separating
                continue
            share = 0.5 if is_fluid[jj] else 1.0
            f = -(1.0 + restitution) * share * vn
            ax += f * nx
            ay += f * ny
        du[i, 0] = ax
        du[i, 1] = ay
    return du
