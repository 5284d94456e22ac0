"""The particle set: flat float64/int64 arrays, one entry per particle.

Three kinds of particle (docs/cases.md §0, the Gotoh-group wall layout):

* ``FLUID``  - moves, carries mass, solved in the PPE.
* ``WALL``   - one layer on the wall line; fixed, solved in the PPE (it gets a
  pressure, and wall pressure sensors read it), takes part in density sums and in
  the free-surface test (the origin of the paper's "false zero-pressure points").
* ``DUMMY``  - outer layers that complete the kernel support behind a wall. A dummy
  particle is not solved: its pressure is copied from the nearest wall particle
  (``dummy_wall``, fixed at set-up), i.e. a zero normal pressure gradient across the
  wall layer. Its velocity is zero (no-slip in the viscous term).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

FLUID = 0
WALL = 1
DUMMY = 2


@dataclass
class ParticleSet:
    x: np.ndarray          # (N, 2) positions [m]
    u: np.ndarray          # (N, 2) velocities [m/s]
    p: np.ndarray          # (N,) pressure [Pa]
    rho: np.ndarray        # (N,) density [kg/m^3]
    m: np.ndarray          # (N,) mass [kg]
    kind: np.ndarray       # (N,) int64 FLUID/WALL/DUMMY
    id: np.ndarray         # (N,) int64 stable particle id
    free_surface: np.ndarray = field(default=None)  # (N,) bool
    dummy_wall: np.ndarray = field(default=None)    # (N,) int64: own index, or nearest wall particle for dummies
    body: np.ndarray = field(default=None)          # (N,) int64: moving wall it belongs to, -1 for none

    def __post_init__(self):
        n = len(self.x)
        if self.free_surface is None:
            self.free_surface = np.zeros(n, dtype=np.bool_)
        if self.body is None:
            self.body = np.full(n, -1, dtype=np.int64)
        if self.dummy_wall is None:
            self.dummy_wall = link_dummies_to_walls(self.x, self.kind, self.body)

    @property
    def n(self) -> int:
        return len(self.x)

    def copy(self) -> "ParticleSet":
        return ParticleSet(**{k: v.copy() for k, v in self.__dict__.items()})


def link_dummies_to_walls(x: np.ndarray, kind: np.ndarray, body: np.ndarray | None = None) -> np.ndarray:
    """Index map: a particle's own index, or for a dummy the nearest wall particle
    of the same body (static walls, or one moving wall)."""
    from scipy.spatial import cKDTree

    link = np.arange(len(x), dtype=np.int64)
    if body is None:
        body = np.full(len(x), -1, dtype=np.int64)
    for b in np.unique(body[kind == DUMMY]):
        walls = np.flatnonzero((kind == WALL) & (body == b))
        dummies = np.flatnonzero((kind == DUMMY) & (body == b))
        if len(walls) == 0:
            walls = np.flatnonzero(kind == WALL)
        if len(dummies) and len(walls):
            _, k = cKDTree(x[walls]).query(x[dummies])
            link[dummies] = walls[k]
    return link
