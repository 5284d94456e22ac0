"""The fluid particles that belong to the bulk: at least ``min_neighbours`` fluid
particles within their kernel support (w_ij > 0 in the step's own pair list), so
spray and lone droplets do not count as the front or the surface.

The function objects want one extreme of the bulk (the surge front, the highest
particle in a column), so ``bulk_maximum`` tests only the candidates that could
be it, in decreasing order, instead of counting the neighbours of every
particle: one pass over the candidates and a few rows of the pair list per step.
"""
from __future__ import annotations

import numba as nb
import numpy as np

from sphfoam.neighbours import count_in_row
from sphfoam.particles import FLUID

_FULL_PASS_AFTER = 32   # rejected candidates (spray) before testing all of them in one pass


@nb.njit(cache=True)
def _bulk_maximum(values, keep, indptr, j, w, fluid, min_neighbours):
    """``fluid``: the fluid particles (a mask); ``keep`` is a subset of them."""
    n = values.shape[0]
    rejected = np.zeros(n, dtype=np.bool_)
    for _ in range(_FULL_PASS_AFTER):
        at = -1
        best = -np.inf
        for i in range(n):
            if keep[i] and not rejected[i] and (at < 0 or values[i] > best):
                best = values[i]
                at = i
        if at < 0:
            return np.nan
        if count_in_row(indptr, j, w, fluid, at) >= min_neighbours:
            return best
        rejected[at] = True
    at = -1
    best = -np.inf
    for i in range(n):
        if keep[i] and not rejected[i] and (at < 0 or values[i] > best) \
                and count_in_row(indptr, j, w, fluid, i) >= min_neighbours:
            best = values[i]
            at = i
    return best if at >= 0 else np.nan


def bulk_maximum(run, values: np.ndarray, keep: np.ndarray, min_neighbours: int) -> float:
    """max of ``values`` over the particles with ``keep`` that are fluid particles
    of the bulk; nan if there is none. Before the first step (no pair list yet)
    or with ``min_neighbours`` 0 every fluid particle counts."""
    fluid = run.ps.kind == FLUID
    keep = keep & fluid
    if not min_neighbours or run.report is None:
        return float(values[keep].max()) if keep.any() else np.nan
    n = run.report.state.nbr
    return float(_bulk_maximum(values, keep, n.indptr, n.j, n.w, fluid, min_neighbours))
