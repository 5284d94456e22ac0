"""Particle snapshots as VTK XML UnstructuredGrid (``.vtu``) files.

The files are written and read with plain numpy (VTK itself is not needed)
and open directly in ParaView:

* ``byte_order="LittleEndian"``, ``header_type="UInt64"``;
* a single ``<AppendedData encoding="raw">`` block in which every array is
  stored as raw binary preceded by its UInt64 byte count;
* points as Float64 3-vectors (2-D points get ``z = 0``);
* one ``VTK_VERTEX`` cell (type 1) per particle;
* point arrays keep their dtype (bool is stored as UInt8 0/1); two-column
  arrays such as a 2-D velocity become 3-component vectors (``z = 0``);
* optional ``<FieldData>`` (e.g. ``TimeValue``, ``step``).

Files are written to ``path + ".tmp"`` and then moved into place with
:func:`os.replace`, so a crash never leaves a half-written file.
:func:`read_vtu` reads back exactly what :func:`write_vtu` writes, bit-exact,
so the files double as restart files.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from xml.sax.saxutils import quoteattr

import numpy as np

__all__ = ["write_vtu", "read_vtu"]

VTK_VERTEX = 1

_VTK_TYPES = {
    "f8": "Float64", "f4": "Float32",
    "i8": "Int64", "i4": "Int32", "i2": "Int16", "i1": "Int8",
    "u8": "UInt64", "u4": "UInt32", "u2": "UInt16", "u1": "UInt8",
}
_NP_TYPES = {v: "<" + k for k, v in _VTK_TYPES.items()}


def _as_le(a: np.ndarray) -> tuple[np.ndarray, str]:
    """Return a contiguous little-endian copy/view of ``a`` and its VTK type name."""
    a = np.asarray(a)
    if a.dtype == np.bool_:
        a = a.astype(np.uint8)
    key = f"{a.dtype.kind}{a.dtype.itemsize}"
    if key not in _VTK_TYPES:
        raise TypeError(f"unsupported dtype for VTU output: {a.dtype}")
    return np.ascontiguousarray(a, dtype="<" + key), _VTK_TYPES[key]


def _point_array(name: str, a, n: int) -> np.ndarray:
    a = np.asarray(a)
    if a.ndim == 0 or a.shape[0] != n or a.ndim > 2:
        raise ValueError(f"point array {name!r} has shape {a.shape}, expected ({n},) or ({n}, k)")
    if a.ndim == 2 and a.shape[1] == 2:  # 2-D vector -> 3-D vector with z = 0
        a = np.concatenate([a, np.zeros((n, 1), dtype=a.dtype)], axis=1)
    return a


def write_vtu(path, points: np.ndarray, point_data: dict, field_data: dict | None = None) -> None:
    """Write particles ``points`` (N, 2|3) with ``point_data`` arrays to a ``.vtu`` file.

    ``field_data`` values (scalars or arrays) go to ``<FieldData>``; a scalar
    is stored as a one-tuple array (Python float -> Float64, int -> Int64).
    """
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] not in (2, 3):
        raise ValueError(f"points must have shape (N, 2) or (N, 3), got {pts.shape}")
    n = pts.shape[0]
    if pts.shape[1] == 2:
        pts = np.concatenate([pts, np.zeros((n, 1))], axis=1)

    blocks: list[np.ndarray] = []
    offset = 0

    def entry(name: str, a, extra: str = "") -> str:
        nonlocal offset
        a, vtype = _as_le(a)
        ncomp = a.shape[1] if a.ndim == 2 else 1
        comp = f' NumberOfComponents="{ncomp}"' if ncomp != 1 else ""
        line = (f'<DataArray type="{vtype}" Name={quoteattr(name)}{comp}{extra} '
                f'format="appended" offset="{offset}"/>')
        blocks.append(a)
        offset += 8 + a.nbytes
        return line

    xml = ['<?xml version="1.0"?>',
           '<VTKFile type="UnstructuredGrid" version="1.0" byte_order="LittleEndian" header_type="UInt64">',
           "  <UnstructuredGrid>"]
    if field_data:
        xml.append("    <FieldData>")
        for name, value in field_data.items():
            a = np.asarray(value)
            a = a.reshape(1) if a.ndim == 0 else a
            xml.append("      " + entry(name, a, f' NumberOfTuples="{a.shape[0]}"'))
        xml.append("    </FieldData>")
    xml.append(f'    <Piece NumberOfPoints="{n}" NumberOfCells="{n}">')
    xml.append("      <PointData>")
    for name, a in point_data.items():
        xml.append("        " + entry(name, _point_array(name, a, n)))
    xml.append("      </PointData>")
    xml.append("      <Points>")
    xml.append("        " + entry("Points", pts))
    xml.append("      </Points>")
    xml.append("      <Cells>")
    xml.append("        " + entry("connectivity", np.arange(n, dtype=np.int64)))
    xml.append("        " + entry("offsets", np.arange(1, n + 1, dtype=np.int64)))
    xml.append("        " + entry("types", np.full(n, VTK_VERTEX, dtype=np.uint8)))
    xml.append("      </Cells>")
    xml.append("    </Piece>")
    xml.append("  </UnstructuredGrid>")
    xml.append('  <AppendedData encoding="raw">')
    header = ("\n".join(xml) + "\n   _").encode("utf-8")

    path = os.fspath(path)
    tmp = path + ".tmp"
    try:
        with open(tmp, "wb") as f:
            f.write(header)
            for a in blocks:
                f.write(np.uint64(a.nbytes).astype("<u8").tobytes())
                f.write(a.data)  # contiguous buffer, no copy
            f.write(b"\n  </AppendedData>\n</VTKFile>\n")
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise


def _read_array(el: ET.Element, data: bytes, base: int, header_dtype: str) -> np.ndarray:
    if el.get("format") != "appended":
        raise ValueError(f"only appended DataArrays are supported (got {el.get('format')!r})")
    dtype = np.dtype(_NP_TYPES[el.get("type")])
    start = base + int(el.get("offset"))
    hsize = np.dtype(header_dtype).itemsize
    nbytes = int(np.frombuffer(data, dtype=header_dtype, count=1, offset=start)[0])
    a = np.frombuffer(data, dtype=dtype, count=nbytes // dtype.itemsize, offset=start + hsize)
    a = a.astype(dtype.newbyteorder("="))  # native-order, writable copy
    ncomp = int(el.get("NumberOfComponents", "1"))
    return a.reshape(-1, ncomp) if ncomp != 1 else a


def read_vtu(path) -> tuple[np.ndarray, dict, dict]:
    """Read a file written by :func:`write_vtu`.

    Returns ``(points (N, 3), point_data, field_data)``. Vector arrays come
    back as (N, 3), bool arrays as uint8. Field data with a single tuple and
    component is returned as a numpy scalar, otherwise as an array.
    """
    with open(os.fspath(path), "rb") as f:
        data = f.read()
    i = data.find(b"<AppendedData")
    if i < 0:
        raise ValueError(f"{path}: no <AppendedData> block")
    tag_end = data.index(b">", i)
    if b'encoding="raw"' not in data[i:tag_end]:
        raise ValueError(f"{path}: only raw appended data is supported")
    base = data.index(b"_", tag_end) + 1
    root = ET.fromstring(data[:i] + b"</VTKFile>")
    if root.get("byte_order", "LittleEndian") != "LittleEndian":
        raise ValueError(f"{path}: only LittleEndian files are supported")
    if root.get("compressor"):
        raise ValueError(f"{path}: compressed files are not supported")
    hdt = "<u8" if root.get("header_type", "UInt32") == "UInt64" else "<u4"

    grid = root.find("UnstructuredGrid")
    field_data = {}
    for el in grid.findall("FieldData/DataArray"):
        a = _read_array(el, data, base, hdt)
        field_data[el.get("Name")] = a[0] if a.shape == (1,) else a
    piece = grid.find("Piece")
    point_data = {el.get("Name"): _read_array(el, data, base, hdt)
                  for el in piece.findall("PointData/DataArray")}
    points = _read_array(piece.find("Points/DataArray"), data, base, hdt)
    return points.reshape(-1, 3).astype(np.float64, copy=False), point_data, field_data
