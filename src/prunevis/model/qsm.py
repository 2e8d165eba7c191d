"""TreeQSM cylinder tables (the 15-column text that TreeQSM 2.x, aRchi and SimpleForest hand over).

Columns, one cylinder per row, metres: radius, length, start x y z, axis x y z, parent, extension, added,
UnmodRadius, branch, BranchOrder, PositionInBranch. An optional first line of column names is skipped.

The trunk is the chain of BranchOrder 0 cylinders, read as stacked circles (one circle at each cylinder's
start and one at the top of the last). Each branch number of BranchOrder 1 becomes a primary Branch: its
cylinders are chained by PositionInBranch, its first circle lies 2.5 cm along the chain from the union
(TreeQSM starts a child branch on its parent's surface) with the radius interpolated there, further circles
sit at the cylinder joints beyond it, and the Branch's Cylinder is its first cylinder.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import TreeFormatError
from .textio import parse_float, read_text
from .tree import MEASURE_OFFSET_M, Branch, Cylinder, StackedCircles, Tree, Trunk

COLUMNS = ("radius", "length", "start_x", "start_y", "start_z", "axis_x", "axis_y", "axis_z", "parent",
           "extension", "added", "UnmodRadius", "branch", "BranchOrder", "PositionInBranch")
N_COLUMNS = len(COLUMNS)
_DETECT_BYTES = 4096


def _tokens(line: str) -> list[str]:
    return line.split("#", 1)[0].replace(",", " ").split()


def _is_header(tokens: list[str]) -> bool:
    return len(tokens) == N_COLUMNS and any(t.lower().startswith("radius") for t in tokens)


def detect(path: Path) -> bool:
    """True for a file whose first data line holds 15 numbers (after an optional line of column names)."""
    path = Path(path)
    if not path.is_file():
        return False
    with path.open("rb") as fh:
        head = fh.read(_DETECT_BYTES)
    if b"\x00" in head:
        return False
    lines = head.decode("utf-8", errors="replace").splitlines()
    if len(head) == _DETECT_BYTES and len(lines) > 1:
        lines = lines[:-1]  # the last one may be cut
    for line in lines:
        tokens = _tokens(line)
        if not tokens or _is_header(tokens):
            continue
        if len(tokens) != N_COLUMNS:
            return False
        try:
            [float(t) for t in tokens]
        except ValueError:
            return False
        return True
    return False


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
    _check(table, lines, path)
    return table, lines


def _check(table: np.ndarray, lines: list[int], path: Path) -> None:
    def fail(mask: np.ndarray, reason: str) -> None:
        bad = np.flatnonzero(mask)
        if len(bad):
            raise TreeFormatError(path, reason.format(table[bad[0]]), lines[bad[0]])

    fail(table[:, 0] <= 0, "radius must be positive, found {0[0]:g}")
    fail(table[:, 1] <= 0, "length must be positive, found {0[1]:g}")
    fail(np.linalg.norm(table[:, 5:8], axis=1) < 1e-9, "cylinder axis has zero length")
    integral = table[:, [8, 12, 13, 14]]
    fail((integral != np.round(integral)).any(axis=1) | (integral < 0).any(axis=1),
         "parent, branch, BranchOrder and PositionInBranch must be non-negative integers")


def _chain(table: np.ndarray, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Cylinders ``rows`` ordered by PositionInBranch: starts (k, 3), unit axes (k, 3), lengths (k,), radii (k,)."""
    rows = rows[np.argsort(table[rows, 14], kind="stable")]
    axes = table[rows, 5:8] / np.linalg.norm(table[rows, 5:8], axis=1, keepdims=True)
    return table[rows, 2:5], axes, table[rows, 1], table[rows, 0]


def _trunk(table: np.ndarray, path: Path) -> StackedCircles:
    rows = np.flatnonzero(table[:, 13] == 0)
    if len(rows) == 0:
        raise TreeFormatError(path, "no trunk: the table has no cylinder of BranchOrder 0")
    starts, axes, lengths, radii = _chain(table, rows)
    centers = np.vstack([starts, starts[-1] + axes[-1] * lengths[-1]])
    return StackedCircles(centers, np.append(radii, radii[-1]), np.vstack([axes, axes[-1]]))


def branch_circles(starts: np.ndarray, axes: np.ndarray, lengths: np.ndarray, radii: np.ndarray,
                   offset: float = MEASURE_OFFSET_M) -> StackedCircles:
    """Stacked circles of one branch's cylinder chain, the first ``offset`` metres along it from the union.

    starts, axes : (k, 3) metres / unit vectors; lengths, radii : (k,) metres. Radii vary linearly between
    cylinder mid-points (constant before the first and after the last). Circles: one at ``offset`` (or at
    the end of a shorter chain), then one at every joint beyond it and one at the top.
    """
    ends = np.concatenate([[0.0], np.cumsum(lengths)])  # arc length at each joint, (k+1,)
    mids = 0.5 * (ends[:-1] + ends[1:])
    s_first = min(offset, float(ends[-1]))
    s = np.concatenate([[s_first], ends[(ends > s_first + 1e-6)]])
    k = np.clip(np.searchsorted(ends, s, side="right") - 1, 0, len(lengths) - 1)
    centers = starts[k] + axes[k] * (s - ends[k])[:, None]
    return StackedCircles(centers, np.interp(s, mids, radii), axes[k])


def read(path: Path) -> Tree:
    """Read a TreeQSM table as a Tree (trunk + BranchOrder 1 branches, ids = TreeQSM branch numbers)."""
    path = Path(path)
    table, _ = read_table(path)
    trunk = _trunk(table, path)
    branches = []
    order1 = table[:, 13] == 1
    for number in np.unique(table[order1, 12]).astype(int):
        rows = np.flatnonzero(order1 & (table[:, 12] == number))
        starts, axes, lengths, radii = _chain(table, rows)
        cylinder = Cylinder(starts[0], axes[0], radii[0], lengths[0])
        branches.append(Branch(int(number), branch_circles(starts, axes, lengths, radii), cylinder))
    ground_z = float(trunk.centers[0, 2])
    return Tree(path.stem, Trunk(trunk), tuple(branches), ground_z, source=f"TreeQSM table {path.name}",
                path=path)
