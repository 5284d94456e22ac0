"""ParaView ``.pvd`` collection files (a time series of ``.vtu`` snapshots).

The file lists one ``<DataSet timestep=... group="" part="0" file=.../>``
per snapshot; ``file`` is relative to the folder that holds the ``.pvd``.
Times are written with ``repr`` precision so they read back exactly. Files are
written to ``path + ".tmp"`` and moved into place with :func:`os.replace`.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from xml.sax.saxutils import quoteattr

__all__ = ["write_pvd", "read_pvd"]


def write_pvd(path, entries: list[tuple[float, str]]) -> None:
    """Write a collection of ``(time, relative_vtu_path)`` entries to ``path``."""
    lines = ['<?xml version="1.0"?>',
             '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">',
             "  <Collection>"]
    for t, file in entries:
        lines.append(f'    <DataSet timestep="{float(t)!r}" group="" part="0" '
                     f"file={quoteattr(os.fspath(file))}/>")
    lines += ["  </Collection>", "</VTKFile>", ""]
    path = os.fspath(path)
    tmp = path + ".tmp"
    try:
        with open(tmp, "w", encoding="utf-8") as f:
            f.write("\n".join(lines))
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise


def read_pvd(path) -> list[tuple[float, str]]:
    """Return the ``(time, file)`` entries of a ``.pvd`` file, in file order."""
    root = ET.parse(os.fspath(path)).getroot()
    return [(float(ds.get("timestep")), ds.get("file"))
            for ds in root.iter("DataSet")]
