"""Cylinder models (QSMs) as trees: one rule for TreeQSM, SimpleForest and aRchi tables.

The trunk is the chain of order-0 cylinders, read as stacked circles (one at each cylinder's start, one at
the top of the last). Each branch number among the order-1 cylinders becomes a primary Branch: its cylinders
in chain order, its measured circle 2.5 cm from the trunk surface along the chain with the radius
interpolated there (between cylinder mid-points), further circles at the joints beyond it, and its Cylinder
the first cylinder. Where the tool starts a child on its parent's surface (TreeQSM) that circle lies 2.5 cm
along the chain; where it starts it on the parent's axis (SimpleForest, aRchi), parent radius + 2.5 cm.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from ..errors import TreeFormatError
from .tree import MEASURE_OFFSET_M, Branch, Cylinder, StackedCircles, Tree, Trunk


@dataclass(frozen=True, eq=False)
class CylinderTable:
    """One row per cylinder, metres. start, axis : (n, 3) (axis unit); length, radius : (n,);
    parent : (n,) int row index of the parent cylinder or -1; branch : (n,) int branch number;
    order : (n,) int branching order, trunk 0; position : (n,) int place along its branch (chain order);
    lines : (n,) int the file line (or row) each cylinder came from, for error messages."""

    start: np.ndarray
    axis: np.ndarray
    length: np.ndarray
    radius: np.ndarray
    parent: np.ndarray
    branch: np.ndarray
    order: np.ndarray
    position: np.ndarray
    lines: np.ndarray

    def __len__(self) -> int:
        return len(self.radius)


def fail_at(table: CylinderTable, path: Path, mask: np.ndarray, reason: str, row_name: str | None = None) -> None:
    """TreeFormatError at the first row in ``mask``: its file line, or ``row_name`` and number (.mat)."""
    bad = np.flatnonzero(mask)
    if len(bad):
        where = int(table.lines[bad[0]])
        if row_name is None:
            raise TreeFormatError(path, reason, where)
        raise TreeFormatError(path, f"{row_name} {where}: {reason}")


def check_geometry(table: CylinderTable, path: Path, row_name: str | None = None) -> None:
    """TreeFormatError naming the first row with a non-positive radius or length or a zero axis."""
    for name, values in (("radius", table.radius), ("length", table.length)):
        fail_at(table, path, ~np.isfinite(values) | (values <= 0), f"cylinder {name} must be positive and finite",
                row_name)
    fail_at(table, path, ~np.isfinite(table.start).all(axis=1), "cylinder start is not finite", row_name)
    fail_at(table, path, ~(np.abs(np.linalg.norm(table.axis, axis=1) - 1) <= 1e-6), "cylinder axis has zero length",
            row_name)


def unit_rows(v: np.ndarray) -> np.ndarray:
    """(n, 3) rows scaled to unit length (zero rows stay zero; the caller's check rejects them)."""
    scale = np.max(np.abs(v), axis=1, keepdims=True)
    w = np.divide(v, scale, out=np.zeros_like(v), where=scale > 0)
    norm = np.linalg.norm(w, axis=1, keepdims=True)
    return np.divide(w, norm, out=np.zeros_like(w), where=norm > 0)


def _chain(table: CylinderTable, rows: np.ndarray) -> np.ndarray:
    return rows[np.argsort(table.position[rows], kind="stable")]


def branch_circles(starts: np.ndarray, axes: np.ndarray, lengths: np.ndarray, radii: np.ndarray,
                   offset: float = MEASURE_OFFSET_M) -> StackedCircles:
    """Stacked circles of one branch's cylinder chain, the first ``offset`` metres along it from its start.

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


def trunk_circles(table: CylinderTable, path: Path) -> StackedCircles:
    rows = np.flatnonzero(table.order == 0)
    if len(rows) == 0:
        raise TreeFormatError(path, "no trunk: no cylinder of the trunk's branching order")
    rows = _chain(table, rows)
    starts, axes = table.start[rows], table.axis[rows]
    centers = np.vstack([starts, starts[-1] + axes[-1] * table.length[rows[-1]]])
    return StackedCircles(centers, np.append(table.radius[rows], table.radius[rows[-1]]), np.vstack([axes, axes[-1]]))


def tree_from_cylinders(table: CylinderTable, path: Path, source: str,
                        child_start: Literal["surface", "axis"], metadata: dict | None = None) -> Tree:
    """The Tree of a cylinder model: trunk (order 0) and primary branches (order 1, ids = branch numbers).

    ``child_start`` says where the tool starts a child cylinder: on its parent's ``surface`` or ``axis``.
    Higher orders are not part of the tree model; their count goes into ``metadata["cylinders_not_read"]``.
    """
    trunk = trunk_circles(table, path)
    branches = []
    order1 = table.order == 1
    for number in np.unique(table.branch[order1]):
        rows = _chain(table, np.flatnonzero(order1 & (table.branch == number)))
        offset = MEASURE_OFFSET_M
        if child_start == "axis":
            parent = int(table.parent[rows[0]])
            offset += float(table.radius[parent]) if parent >= 0 else 0.0
        starts, axes, lengths, radii = table.start[rows], table.axis[rows], table.length[rows], table.radius[rows]
        cylinder = Cylinder(starts[0], axes[0], radii[0], lengths[0])
        branches.append(Branch(int(number), branch_circles(starts, axes, lengths, radii, offset), cylinder))
    info = dict(metadata or {})
    info["cylinders"] = len(table)
    info["cylinders_not_read"] = int(np.count_nonzero(table.order >= 2))
    return Tree(path.stem, Trunk(trunk), tuple(branches), float(trunk.centers[0, 2]), source=source, path=path,
                metadata=info)


def secondary_note(tree: Tree) -> str | None:
    """The warning for a tree read from a cylinder model whose higher-order cylinders were left out, or None."""
    dropped = tree.metadata.get("cylinders_not_read") if tree.metadata else None
    if isinstance(dropped, int) and dropped:
        return (f"secondary branches are not in the tree model: {dropped} cylinders of order 2 and higher in "
                f"{tree.source or tree.name} are not written")
    return None
