"""The fluid particles that belong to the bulk: at least ``min_neighbours`` fluid
particles within their kernel support, from the step's own pair list (so spray
and lone droplets do not count as the front or the surface)."""
from __future__ import annotations

import numpy as np

from sphfoam.particles import FLUID


def connected_fluid(run, min_neighbours: int) -> np.ndarray:
    fluid = run.ps.kind == FLUID
    if not min_neighbours or run.report is None:
        return fluid
    return fluid & (run.report.state.nbr.fluid_neighbour_count(run.ps.kind, FLUID) >= min_neighbours)
