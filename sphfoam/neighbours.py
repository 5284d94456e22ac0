"""Neighbour search: a cell-linked list in numba, producing one CSR neighbour
structure per time step that every operator and plugin shares (plugins never
search neighbours themselves).

The list is built at the step's start positions with a cut-off of the kernel
support plus a *skin* that covers the largest relative displacement allowed by the
time-step bound, so the same pair list also serves the predicted positions r*
(``rho*`` in Eq. 8) without a second search.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numba as nb
import numpy as np


@dataclass
class Neighbours:
    """CSR pair list: the neighbours of particle i are ``j[indptr[i]:indptr[i+1]]``.

    Pair quantities follow PySPH's naming: ``xij = x_i - x_j`` (dx, dy), ``rij``,
    ``w`` = W_ij, ``dwdr`` = dW/dr, ``gx, gy`` = grad_i W_ij. Self pairs are excluded.
    Pairs beyond the kernel support (inside the skin) carry w = grad W = 0.
    """
    indptr: np.ndarray
    j: np.ndarray
    dx: np.ndarray
    dy: np.ndarray
    r: np.ndarray
    w: np.ndarray = None
    dwdr: np.ndarray = None
    gx: np.ndarray = None
    gy: np.ndarray = None
    w0: float = 0.0  # W(0), the self contribution to density sums
    cache: dict = field(default_factory=dict, repr=False)  # per-step results shared by readers


    @property
    def n_pairs(self) -> int:
        return len(self.j)

    def row_of_pairs(self) -> np.ndarray:
        """Particle index i of each pair (length n_pairs)."""
        return np.repeat(np.arange(len(self.indptr) - 1), np.diff(self.indptr))

    def count_within_support(self, mask: np.ndarray) -> np.ndarray:
        """Per particle: how many neighbours j with ``mask[j]`` lie inside the kernel support."""
        return _count_inside(self.indptr, self.j, self.w, np.ascontiguousarray(mask, dtype=np.bool_))

    def fluid_neighbour_count(self, kind: np.ndarray, fluid_kind: int) -> np.ndarray:
        """``count_within_support(kind == fluid_kind)``, computed once per pair list
        (every function object that asks in a step shares it)."""
        c = self.cache.get("fluidNeighbours")
        if c is None:
            c = self.cache["fluidNeighbours"] = self.count_within_support(kind == fluid_kind)
        return c


@nb.njit(cache=True)
def _count_inside(indptr, j, w, mask):
    n = indptr.shape[0] - 1
    out = np.zeros(n, dtype=np.int64)
    for i in range(n):
        c = 0
        for k in range(indptr[i], indptr[i + 1]):
            if w[k] > 0.0 and mask[j[k]]:
                c += 1
        out[i] = c
    return out


@nb.njit(cache=True)
def _cell_sort(x, cell, x0, y0, nx, ny):
    n = x.shape[0]
    cid = np.empty(n, dtype=np.int64)
    for i in range(n):
        cx = int((x[i, 0] - x0) / cell)
        cy = int((x[i, 1] - y0) / cell)
        cx = min(max(cx, 0), nx - 1)
        cy = min(max(cy, 0), ny - 1)
        cid[i] = cx + nx * cy
    order = np.argsort(cid, kind="mergesort")
    start = np.zeros(nx * ny + 1, dtype=np.int64)
    for i in range(n):
        start[cid[i] + 1] += 1
    for c in range(nx * ny):
        start[c + 1] += start[c]
    return cid, order, start


@nb.njit(cache=True, parallel=True)
def _count(x, xs, cid, order, start, nx, ny, cut2):
    n = x.shape[0]
    counts = np.zeros(n, dtype=np.int64)
    for i in nb.prange(n):
        cx = cid[i] % nx
        cy = cid[i] // nx
        xi = x[i, 0]
        yi = x[i, 1]
        c = 0
        for ddy in range(-1, 2):
            yy = cy + ddy
            if yy < 0 or yy >= ny:
                continue
            for ddx in range(-1, 2):
                xx = cx + ddx
                if xx < 0 or xx >= nx:
                    continue
                cc = xx + nx * yy
                for k in range(start[cc], start[cc + 1]):
                    ex = xi - xs[k, 0]
                    ey = yi - xs[k, 1]
                    if ex * ex + ey * ey < cut2 and order[k] != i:
                        c += 1
        counts[i] = c
    return counts


@nb.njit(cache=True, parallel=True)
def _fill(x, xs, cid, order, start, nx, ny, cut2, indptr, jout, dxo, dyo, ro):
    n = x.shape[0]
    for i in nb.prange(n):
        cx = cid[i] % nx
        cy = cid[i] // nx
        p = indptr[i]
        xi = x[i, 0]
        yi = x[i, 1]
        for ddy in range(-1, 2):
            yy = cy + ddy
            if yy < 0 or yy >= ny:
                continue
            for ddx in range(-1, 2):
                xx = cx + ddx
                if xx < 0 or xx >= nx:
                    continue
                cc = xx + nx * yy
                for k in range(start[cc], start[cc + 1]):
                    ex = xi - xs[k, 0]
                    ey = yi - xs[k, 1]
                    d2 = ex * ex + ey * ey
                    jj = order[k]
                    if d2 < cut2 and jj != i:
                        jout[p] = jj
                        dxo[p] = ex
                        dyo[p] = ey
                        ro[p] = np.sqrt(d2)
                        p += 1


def find_neighbours(x: np.ndarray, cutoff: float) -> Neighbours:
    """All pairs (i, j != i) with |x_i - x_j| < cutoff, as CSR (cell-linked list)."""
    x = np.ascontiguousarray(x, dtype=np.float64)
    lo = x.min(axis=0) - 1e-9
    hi = x.max(axis=0) + 1e-9
    nx = max(1, int(np.ceil((hi[0] - lo[0]) / cutoff)))
    ny = max(1, int(np.ceil((hi[1] - lo[1]) / cutoff)))
    if nx * ny > 4 * len(x) + 1024:
        raise ValueError(
            f"particles spread over {nx}x{ny} cells of {cutoff:g} m: the domain has blown up"
        )
    cid, order, start = _cell_sort(x, float(cutoff), lo[0], lo[1], nx, ny)
    cut2 = float(cutoff) ** 2
    xs = np.ascontiguousarray(x[order])  # candidates in cell order: contiguous reads
    counts = _count(x, xs, cid, order, start, nx, ny, cut2)
    indptr = np.zeros(len(x) + 1, dtype=np.int64)
    np.cumsum(counts, out=indptr[1:])
    npairs = int(indptr[-1])
    j = np.empty(npairs, dtype=np.int64)
    dx = np.empty(npairs)
    dy = np.empty(npairs)
    r = np.empty(npairs)
    _fill(x, xs, cid, order, start, nx, ny, cut2, indptr, j, dx, dy, r)
    return Neighbours(indptr=indptr, j=j, dx=dx, dy=dy, r=r)


@nb.njit(cache=True, parallel=True)
def pair_gradients(dx, dy, r, dwdr):
    """grad_i W_ij = dW/dr * x_ij / r_ij."""
    n = r.shape[0]
    gx = np.empty(n)
    gy = np.empty(n)
    for k in nb.prange(n):
        if r[k] > 0.0:
            f = dwdr[k] / r[k]
        else:
            f = 0.0
        gx[k] = f * dx[k]
        gy[k] = f * dy[k]
    return gx, gy


def attach_kernel(nbr: Neighbours, kernel) -> Neighbours:
    """Evaluate the selected kernel on every pair (W_ij, dW/dr, grad_i W_ij)."""
    nbr.w, nbr.dwdr = kernel.evaluate(nbr.r)
    nbr.gx, nbr.gy = pair_gradients(nbr.dx, nbr.dy, nbr.r, nbr.dwdr)
    nbr.w0 = kernel.w_at_zero()
    return nbr
