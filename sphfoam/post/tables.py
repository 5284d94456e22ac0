"""Generated markdown tables that keep what they cannot regenerate.

A study report rebuilds its table from the runs on disk; on a fresh checkout
those are only the runs made there (the run folders are not committed). Each
row therefore starts with its run's name in backticks, and ``merge_rows`` keeps
the rows already in the file that it does not regenerate (their runs are not
on disk, or not finished there), so that regenerating a report never silently
drops an earlier result. A rerun under the same name replaces its row."""
from __future__ import annotations

import re
from pathlib import Path

_KEY = re.compile(r"^\| `([^`]+)` \|")


def row_key(line: str) -> str | None:
    """The run name a table row starts with, or None for other lines."""
    m = _KEY.match(line)
    return m.group(1) if m else None


def merge_rows(path: Path, rows: list[str]) -> tuple[list[str], list[str]]:
    """``rows`` (each ``| `run` | ...``) plus the rows of ``path`` whose run is
    not among them, sorted by run name. Returns (rows, the run names kept from the file)."""
    new = {row_key(r): r for r in rows}
    if None in new:
        raise ValueError("every generated row must start with | `run name` |")
    columns = {r.count("|") for r in rows}
    kept = {}
    if Path(path).is_file():
        for line in Path(path).read_text().splitlines():
            k = row_key(line)
            if k is not None and k not in new:
                if columns and line.count("|") not in columns:
                    raise ValueError(f"{path}: the row of {k} has {line.count('|') - 1} columns, the new rows "
                                     f"{max(columns) - 1}: the table's layout changed (migrate the file first)")
                kept[k] = line
    merged = {**kept, **new}
    return [merged[k] for k in sorted(merged)], sorted(kept)
