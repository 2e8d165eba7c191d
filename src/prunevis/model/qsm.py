"""TreeQSM cylinder tables (the 15-column text that TreeQSM 2.x hands over; docs/formats/treeqsm.md).

Columns, one cylinder per row, metres: radius, length, start x y z, axis x y z, parent, extension, added,
UnmodRadius, branch, BranchOrder, PositionInBranch. An optional first line of column names is skipped.
The tree is built by ``cylinders.tree_from_cylinders``; TreeQSM starts a child branch on its parent's
surface, so the measured circle lies 2.5 cm along the chain from the union.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import TreeFormatError
from .cylinders import CylinderTable, branch_circles, tree_from_cylinders, unit_rows
from .textio import parse_float, read_text
from .tree import Tree

__all__ = ["COLUMNS", "branch_circles", "check_table", "cylinder_table", "read", "read_table"]

COLUMNS = ("radius", "length", "start_x", "start_y", "start_z", "axis_x", "axis_y", "axis_z", "parent",
           "extension", "added", "UnmodRadius", "branch", "BranchOrder", "PositionInBranch")
N_COLUMNS = len(COLUMNS)


def _tokens(line: str) -> list[str]:
    return line.split("#", 1)[0].replace(",", " ").split()


def _is_header(tokens: list[str]) -> bool:
    return len(tokens) == N_COLUMNS and any(t.lower().startswith("radius") for t in tokens)


def read_table(path: Path) -> tuple[np.ndarray, list[int]]:
    """The (n, 15) cylinder table and each row's 1-based line number; TreeFormatError on any defect."""
    path = Path(path)
    rows: list[list[float]] = []
    lines: list[int] = []
    for number, raw in enumerate(read_text(path).splitlines(), start=1):
        tokens = _tokens(raw)
        if not tokens or (not rows and _is_header(tokens)):
            continue
        if len(tokens) != N_COLUMNS:
            raise TreeFormatError(path, f"expected {N_COLUMNS} numbers per cylinder (TreeQSM table), "
                                  f"found {len(tokens)}", number)
        rows.append([parse_float(t, path, number, COLUMNS[k]) for k, t in enumerate(tokens)])
        lines.append(number)
    if not rows:
        raise TreeFormatError(path, "no cylinders in the table")
    table = np.array(rows, dtype=np.float64)
    check_table(table, lines, path)
    return table, lines


def check_table(table: np.ndarray, lines: list[int] | np.ndarray, path: Path, row_name: str | None = None) -> None:
    """TreeFormatError at the first bad row of the (n, 15) columns: its line, or ``row_name`` and number."""
    def fail(mask: np.ndarray, reason: str) -> None:
        bad = np.flatnonzero(mask)
        if len(bad):
            text = reason.format(table[bad[0]])
            if row_name is None:
                raise TreeFormatError(path, text, int(lines[bad[0]]))
            raise TreeFormatError(path, f"{row_name} {lines[bad[0]]}: {text}")

    fail(~np.isfinite(table).all(axis=1), "not a finite number")
    fail(table[:, 0] <= 0, "radius must be positive, found {0[0]:g}")
    fail(table[:, 1] <= 0, "length must be positive, found {0[1]:g}")
    fail(np.linalg.norm(table[:, 5:8] / np.maximum(np.abs(table[:, 5:8]).max(axis=1, keepdims=True), 1e-300),
                        axis=1) < 1e-9, "cylinder axis has zero length")
    integral = table[:, [8, 12, 13, 14]]
    fail((integral != np.round(integral)).any(axis=1) | (integral < 0).any(axis=1) | (integral > 2**31).any(axis=1),
         "parent, branch, BranchOrder and PositionInBranch must be non-negative integers (below 2^31)")


def cylinder_table(table: np.ndarray, lines: list[int] | np.ndarray) -> CylinderTable:
    """The (n, 15) TreeQSM columns as a CylinderTable (parent 1-based -> row index, 0 -> -1)."""
    n = len(table)
    parent = table[:, 8].astype(np.int64) - 1
    parent = np.where((parent >= 0) & (parent < n), parent, -1)
    return CylinderTable(table[:, 2:5], unit_rows(table[:, 5:8]), table[:, 1], table[:, 0], parent,
                         table[:, 12].astype(np.int64), table[:, 13].astype(np.int64),
                         table[:, 14].astype(np.int64), np.asarray(lines, dtype=np.int64))


def read(path: Path) -> Tree:
    """Read a TreeQSM table as a Tree (trunk + BranchOrder 1 branches, ids = TreeQSM branch numbers)."""
    path = Path(path)
    table, lines = read_table(path)
    return tree_from_cylinders(cylinder_table(table, lines), path, f"TreeQSM table {path.name}", "surface",
                               {"format": "TreeQSM text"})
