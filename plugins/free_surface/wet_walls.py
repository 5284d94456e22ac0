"""Two wall tests that are not in the paper.

* ``fluidNeighbours``: a wall particle is free surface only where no interior
  fluid particle lies inside its kernel support.
* ``hysteresis``: a wall particle joins the PPE by the method's own test (Eq. 9
  or Eq. 19, as in the paper) and leaves it only as ``fluidNeighbours`` would,
  when no interior fluid particle is left in its support. Under
  ``fluidNeighbours`` a wall particle joins the PPE as soon as one fluid
  particle reaches it, and in the dam break's up-rush such a particle, with 3-4
  fluid neighbours, took single-step pressures of 16.5 and 23.8 kPa at d0 = 4 mm.

Eq. 9 and Eq. 19 read a wall particle's density. That density sums a fixed wall
and dummy lattice and the fluid beside it, so a gap of a few tenths of d0
between the wall and the first fluid layer takes it below 0.99 rho0 (and below
ASA's lower bound 0.9 rho0) while the wall is under water. In the dam break's
up-rush at d0 = 4 mm, when the sensor's wall particle was given p = 0 with 8-9
fluid neighbours, its nearest fluid particle was 0.98-1.43 d0 away (median
0.94-0.96 d0 when p > 0); at y = 0.03 m those neighbours averaged 1.07 rho0
(median), not stretched, while the wall particle read 0.94 rho0
(tutorials/damBreakHu/README.md).
The paper does not fix the wall particles' treatment (docs/cases.md, open point 6).
"""
from __future__ import annotations

import numba as nb
import numpy as np

from sphfoam.particles import FLUID, WALL


@nb.njit(cache=True, parallel=True)
def _dry_walls(indptr, j, w, kind, fs, out, fluid, wall, wet_before, hysteresis):
    n = indptr.shape[0] - 1
    for i in nb.prange(n):
        if kind[i] != wall or (hysteresis and not (fs[i] and wet_before[i])):
            continue
        dry = True
        for k in range(indptr[i], indptr[i + 1]):
            jj = j[k]
            if w[k] > 0.0 and kind[jj] == fluid and not fs[jj]:
                dry = False
                break
        out[i] = dry


def wet_wall_test(state, fs: np.ndarray) -> np.ndarray:
    """``fluidNeighbours``: ``fs`` with each wall particle's flag replaced: free
    surface where no fluid particle that ``fs`` keeps in the PPE lies inside its
    support (w_ij > 0 at r^n). Fluid and dummy flags are returned unchanged."""
    n = state.nbr
    out = fs.copy()
    _dry_walls(n.indptr, n.j, n.w, state.kind, fs, out, FLUID, WALL, fs, False)
    return out


def wet_wall_hysteresis(state, fs: np.ndarray) -> np.ndarray:
    """``hysteresis``: ``fs`` (the method's test) except at wall particles that
    were in the PPE in the previous step (``state.free_surface_before`` False)
    and still have a fluid particle that ``fs`` keeps in the PPE inside their
    support: those stay in the PPE. Without a previous step's flags (none
    given) every wall particle counts as having been in the PPE."""
    n = state.nbr
    before = state.free_surface_before
    if before is not None and len(before) != len(fs):
        raise ValueError(f"free_surface_before has {len(before)} flags for {len(fs)} particles")
    wet_before = np.ones(len(fs), dtype=np.bool_) if before is None else ~np.asarray(before, dtype=np.bool_)
    out = fs.copy()
    _dry_walls(n.indptr, n.j, n.w, state.kind, fs, out, FLUID, WALL, wet_before, True)
    return out


def apply_wall_test(state, fs: np.ndarray, name: str) -> np.ndarray:
    """A detector's ``wallTest`` on its flags ``fs``: ``fluidNeighbours`` or
    ``hysteresis``; any other name (the detector's own test) leaves ``fs``."""
    if name == "fluidNeighbours":
        return wet_wall_test(state, fs)
    if name == "hysteresis":
        return wet_wall_hysteresis(state, fs)
    return fs
