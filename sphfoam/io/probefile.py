"""Probe time series in the format of OpenFOAM's ``probes`` function object.

OpenFOAM writes ``postProcessing/<name>/<startTime>/<field>`` as::

    # Probe 0 (0.5 0 0)
    # Probe 1 (0.5 0.1 0)
    #       Probe             0             1
    #        Time
            0.001          101.5          98.2

i.e. one ``# Probe i (x y z)`` line per location, then the ``Probe`` and
``Time`` header lines, then one whitespace-separated row per sample time.
Columns are 13 characters wide as in OpenFOAM; vector values are written as
``(ux uy uz)``. Every row is flushed as soon as it is written.
"""

from __future__ import annotations

import os
import re

import numpy as np

__all__ = ["ProbeFileWriter", "read_probe_file"]

_W = 13  # OpenFOAM: IOstream::defaultPrecision() + 7


def _g(x) -> str:
    return "%.10g" % float(x)


def _pad3(a: np.ndarray) -> np.ndarray:
    if a.shape[-1] == 2:
        a = np.concatenate([a, np.zeros(a.shape[:-1] + (1,))], axis=-1)
    return a


class ProbeFileWriter:
    """Write one probe file (one field) row by row.

    ``locations`` is an (M, 2) or (M, 3) array; 2-D locations get ``z = 0``.
    With ``fsync=True`` each row is also forced to the storage device.
    """

    def __init__(self, path, locations, fsync: bool = False, header: tuple[str, ...] = ()):
        """``header``: lines written first, each as a ``# `` comment (what the
        columns are, units); readers skip them as OpenFOAM's do."""
        loc = np.asarray(locations, dtype=np.float64)
        if loc.ndim != 2 or loc.shape[1] not in (2, 3):
            raise ValueError(f"locations must have shape (M, 2) or (M, 3), got {loc.shape}")
        self.locations = _pad3(loc)
        self.path = os.fspath(path)
        self._fsync = fsync
        parent = os.path.dirname(self.path)
        if parent:
            os.makedirs(parent, exist_ok=True)
        m = len(self.locations)
        lines = [f"# {h}" for h in header]
        lines += [f"# Probe {i} ({_g(x)} {_g(y)} {_g(z)})"
                  for i, (x, y, z) in enumerate(self.locations)]
        lines.append("#" + "Probe".rjust(_W - 1) + "".join(" " + str(i).rjust(_W) for i in range(m)))
        lines.append("#" + "Time".rjust(_W - 1))
        self._f = open(self.path, "w", encoding="utf-8")
        self._put("\n".join(lines) + "\n")

    def _put(self, text: str) -> None:
        self._f.write(text)
        self._f.flush()
        if self._fsync:
            os.fsync(self._f.fileno())

    def write(self, time: float, values) -> None:
        """Append the row for ``time``; ``values`` is (M,) or, for vectors, (M, 2|3)."""
        v = np.asarray(values, dtype=np.float64)
        m = len(self.locations)
        if v.ndim == 1 and v.shape == (m,):
            cols = [_g(x) for x in v]
        elif v.ndim == 2 and v.shape[0] == m and v.shape[1] in (2, 3):
            cols = ["(" + " ".join(_g(c) for c in row) + ")" for row in _pad3(v)]
        else:
            raise ValueError(f"values must have shape ({m},) or ({m}, 2|3), got {v.shape}")
        self._put(_g(time).rjust(_W) + "".join(" " + c.rjust(_W) for c in cols) + "\n")

    def close(self) -> None:
        if not self._f.closed:
            self._f.close()

    def __enter__(self) -> "ProbeFileWriter":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


_PROBE_RE = re.compile(r"#\s*Probe\s+(\d+)\s*\(\s*(\S+)\s+(\S+)\s+(\S+)\s*\)")


def read_probe_file(path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Read a probe file: ``(locations (M, 3), times (K,), values (K, M))``.

    For vector fields ``values`` has shape (K, M, 3).
    """
    locs: dict[int, tuple[float, float, float]] = {}
    rows: list[list[float]] = []
    vector = False
    with open(os.fspath(path), encoding="utf-8") as f:
        for line in f:
            if line.startswith("#"):
                m = _PROBE_RE.match(line)
                if m:
                    locs[int(m.group(1))] = tuple(float(m.group(k)) for k in (2, 3, 4))
                continue
            if not line.strip():
                continue
            vector = vector or "(" in line
            rows.append([float(t) for t in line.replace("(", " ").replace(")", " ").split()])
    locations = np.array([locs[i] for i in sorted(locs)], dtype=np.float64).reshape(-1, 3)
    shape = (len(rows), len(locations)) + ((3,) if vector else ())
    data = np.array(rows, dtype=np.float64).reshape(len(rows), 1 + int(np.prod(shape[1:])))
    return locations, data[:, 0].copy(), data[:, 1:].reshape(shape)
