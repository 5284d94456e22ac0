"""Pressure-signal measures used by the validation studies."""
from __future__ import annotations

import numpy as np


def peak(t: np.ndarray, p: np.ndarray, t0: float, t1: float) -> tuple[float, float]:
    """Time and value of the largest sample in [t0, t1]."""
    sel = np.flatnonzero((t >= t0) & (t <= t1))
    if len(sel) == 0:
        return float("nan"), float("nan")
    k = sel[np.argmax(p[sel])]
    return float(t[k]), float(p[k])


def false_zeros(p: np.ndarray, wet: np.ndarray, min_neighbours: float = 5) -> int:
    """Samples with p = 0 exactly while the sensor is submerged (at least
    ``min_neighbours`` fluid particles within the kernel support of the sensor)."""
    return int(np.sum((p == 0.0) & (wet >= min_neighbours)))


def false_zeros_under_water(p: np.ndarray, y_sensor: float, surface: np.ndarray, depth: float) -> int:
    """Samples with p = 0 exactly while the water surface next to the wall
    (``surface``: its y at each sample; nan when dry) stands at least ``depth``
    above the sensor. With ``depth`` = the kernel support the sensor's whole
    support is under water, so a free-surface flag there (Eq. 9) is a mistake:
    the paper's false zero-pressure point. Within ``depth`` of the surface the
    sensor may be at the surface, where p = 0 is the boundary condition."""
    under = np.nan_to_num(surface - y_sensor, nan=-np.inf) >= depth
    return int(np.sum((p == 0.0) & under))


def still_water_cover(x: np.ndarray, kind: np.ndarray, walls: np.ndarray, support: float) -> int:
    """The fluid-neighbour count of a wall particle under still water: the
    smallest count among the wall particles ``walls`` (indices into the initial
    state ``x``, ``kind``, chosen at least a support below the surface). A sensor
    with at least this many fluid neighbours is fully covered."""
    from scipy.spatial import cKDTree

    from sphfoam.particles import FLUID

    tree = cKDTree(x[kind == FLUID])
    return int(min(len(h) for h in tree.query_ball_point(x[walls], support)))


def submerged_samples(wet: np.ndarray, min_neighbours: float = 5) -> int:
    return int(np.sum(wet >= min_neighbours))


def noise(t: np.ndarray, p: np.ndarray, window: float) -> float:
    """Pressure noise: rms of p minus its moving average over ``window`` seconds."""
    if len(t) < 3:
        return float("nan")
    k = max(1, int(round(window / np.median(np.diff(t)))))
    smooth = moving_average(t, p, window)
    core = slice(k, len(p) - k) if len(p) > 2 * k else slice(None)
    return float(np.sqrt(np.mean((p[core] - smooth[core]) ** 2)))


def moving_average(t: np.ndarray, p: np.ndarray, window: float) -> np.ndarray:
    """Centred moving average over ``window`` seconds (samples need not be uniform:
    the window is taken in samples at the median spacing)."""
    if len(t) < 2:
        return p.copy()
    k = max(1, int(round(window / np.median(np.diff(t)))))
    return np.convolve(p, np.ones(k) / k, mode="same")


def ensemble_traces(traces, step: float = 1e-4) -> tuple[np.ndarray, np.ndarray]:
    """The members' traces ``[(t, p), ...]`` (each on its own time steps)
    interpolated onto a common grid of ``step`` seconds up to the shortest
    member's end: returns (grid, array of shape (members, len(grid)))."""
    grid = np.arange(0.0, min(t[-1] for t, _ in traces), step)
    return grid, np.array([np.interp(grid, t, p) for t, p in traces])
