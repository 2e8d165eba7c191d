"""SimpleForest and aRchi cylinder CSVs (docs/formats/simpleforest.md, docs/formats/archi.md).

Both list one cylinder per row with its start and end point (metres), radius, parent cylinder, branching
order and branch. Both start a child cylinder on its parent's axis, so the measured circle lies at parent
radius + 2.5 cm along the chain (``cylinders.tree_from_cylinders``). aRchi counts the trunk as order 1,
SimpleForest as 0. Column names are matched without spaces, quotes or case (SimpleForest writes ``" ID"``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import TreeFormatError
from .cylinders import CylinderTable, check_geometry, tree_from_cylinders, unit_rows
from .sniff import csv_header
from .textio import content_lines, parse_float
from .tree import Tree


@dataclass(frozen=True)
class CsvLayout:
    """Which column holds what; ``no_parent`` marks a root cylinder; ``trunk_order`` is the trunk's order."""

    tool: str
    id: str
    parent: str
    radius: str
    order: str
    branch: str
    no_parent: int
    trunk_order: int
    start: tuple[str, str, str] = ("startx", "starty", "startz")
    end: tuple[str, str, str] = ("endx", "endy", "endz")

    @property
    def used(self) -> tuple[str, ...]:
        return (self.id, self.parent, *self.start, *self.end, self.radius, self.order, self.branch)


CSV_LAYOUTS = {
    "simpleforest": CsvLayout("SimpleForest", "id", "parentid", "radius", "branchorder", "branchid", -1, 0),
    "archi": CsvLayout("aRchi", "cyl_id", "parent_id", "radius_cyl", "branching_order", "axis_id", 0, 1),
}
_INTEGRAL = ("id", "parent", "order", "branch")


def _rows(path: Path, layout: CsvLayout) -> tuple[np.ndarray, np.ndarray, dict[str, str]]:
    """The used columns (n, 11) in ``layout.used`` order, the file line of each row, and the file's own
    spelling of each column name (for messages)."""
    lines = list(content_lines(path))
    if not lines:
        raise TreeFormatError(path, f"empty file: expected a {layout.tool} header")
    header = csv_header(lines[0][1])
    missing = [c for c in layout.used if c not in header]
    if missing:
        raise TreeFormatError(path, f"{layout.tool} header lacks column(s) {', '.join(missing)}", lines[0][0])
    index = [header.index(c) for c in layout.used]
    spelled = [name.strip().strip('"') for name in lines[0][1].split(",")]
    names = {c: spelled[k] for c, k in zip(layout.used, index, strict=True)}
    values = []
    numbers = []
    for number, text in lines[1:]:
        fields = text.split(",")
        if len(fields) != len(header):
            raise TreeFormatError(path, f"expected {len(header)} fields, found {len(fields)}", number)
        values.append([parse_float(fields[k].strip().strip('"'), path, number, names[c])
                       for k, c in zip(index, layout.used, strict=True)])
        numbers.append(number)
    if not values:
        raise TreeFormatError(path, "no cylinders in the table")
    return np.array(values, dtype=np.float64), np.array(numbers, dtype=np.int64), names


def _positions(parent: np.ndarray, same: np.ndarray, path: Path, lines: np.ndarray) -> np.ndarray:
    """(n,) place of each cylinder along its branch: 1 where its parent is in another branch, else parent's + 1.

    ``same[i]``: cylinder i continues its parent's branch. A loop of parents raises TreeFormatError.
    """
    n = len(parent)
    pos = np.zeros(n, dtype=np.int64)
    for i in range(n):
        walk = []
        j = i
        while pos[j] == 0:
            walk.append(j)
            if not same[j]:
                break
            j = int(parent[j])
            if len(walk) > n:
                raise TreeFormatError(path, "parent links form a loop", int(lines[i]))
        base = 0 if pos[j] == 0 else int(pos[j])
        for k in reversed(walk):
            base += 1
            pos[k] = base
    return pos


def table_from_csv(path: Path, kind: str) -> CylinderTable:
    """The CylinderTable of a SimpleForest (``kind`` "simpleforest") or aRchi ("archi") CSV."""
    layout = CSV_LAYOUTS[kind]
    values, lines, names = _rows(path, layout)
    col = dict(zip(("id", "parent", "sx", "sy", "sz", "ex", "ey", "ez", "radius", "order", "branch"),
                   values.T, strict=True))
    for name in _INTEGRAL:
        bad = np.flatnonzero((col[name] != np.round(col[name])) | (np.abs(col[name]) > 2**31))
        if len(bad):
            raise TreeFormatError(path, f"{names[getattr(layout, name)]} must be a whole number, found "
                                  f"{col[name][bad[0]]:g}", int(lines[bad[0]]))
    ids = col["id"].astype(np.int64)
    unique, first = np.unique(ids, return_index=True)
    if len(unique) != len(ids):
        dup = np.setdiff1d(np.arange(len(ids)), first)[0]
        raise TreeFormatError(path, f"{names[layout.id]} {ids[dup]} appears twice", int(lines[dup]))
    parent_ids = col["parent"].astype(np.int64)
    root = parent_ids == layout.no_parent
    where = np.searchsorted(unique, parent_ids)
    found = (where < len(unique)) & (unique[np.minimum(where, len(unique) - 1)] == parent_ids)
    bad = np.flatnonzero(~root & ~found)
    if len(bad):
        raise TreeFormatError(path, f"{names[layout.parent]} {parent_ids[bad[0]]} names no cylinder",
                              int(lines[bad[0]]))
    parent = np.where(root, -1, first[np.minimum(where, len(unique) - 1)])
    order = col["order"].astype(np.int64) - layout.trunk_order
    bad = np.flatnonzero(order < 0)
    if len(bad):
        raise TreeFormatError(path, f"{names[layout.order]} must be at least {layout.trunk_order} (the trunk)",
                              int(lines[bad[0]]))
    branch = col["branch"].astype(np.int64)
    start = np.column_stack([col["sx"], col["sy"], col["sz"]])
    step = np.column_stack([col["ex"], col["ey"], col["ez"]]) - start
    with np.errstate(over="ignore", invalid="ignore"):
        length = np.linalg.norm(step, axis=1)
    safe = np.maximum(parent, 0)
    same = ~root & (branch[safe] == branch) & (order[safe] == order)
    table = CylinderTable(start, unit_rows(step), length, col["radius"], parent, branch, order,
                          _positions(parent, same, path, lines), lines)
    check_geometry(table, path)
    return table


def read_kind(path: Path, kind: str) -> Tree:
    path = Path(path)
    layout = CSV_LAYOUTS[kind]
    return tree_from_cylinders(table_from_csv(path, kind), path, f"{layout.tool} CSV {path.name}", "axis",
                               {"format": f"{layout.tool} CSV"})


def read_simpleforest(path: Path) -> Tree:
    """Read a SimpleForest cylinder CSV as a Tree (trunk order 0, primaries by branchID)."""
    return read_kind(path, "simpleforest")


def read_archi(path: Path) -> Tree:
    """Read an aRchi cylinder CSV as a Tree (trunk order 1, primaries of order 2 by axis_ID)."""
    return read_kind(path, "archi")
