"""Trees as cylinder models: TreeQSM's 15-column text and a CSV in rTwig's standardised column names.

One rule makes the cylinders of a tree (``tree_cylinders``), so both files hold the same cylinders:

- trunk: one cylinder between each pair of consecutive circles, with the lower circle's radius (order 0,
  branch 0, or the first number above all branch ids where a branch has id 0). Read back, the trunk circles
  at the joints come out exactly; the top circle takes the radius of the last cylinder.
- primary branch (order 1, branch = its id): a first cylinder that starts 2.5 cm before the measured circle,
  along the branch direction, and ends on it, with its radius; then one cylinder from each circle to the next,
  with the lower circle's radius. A TreeQSM reader (children start on the parent's surface) puts the measured
  circle back where it was, with its radius and direction; radii further out come back as cylinder radii.
  Its parent is the trunk cylinder nearest its start.
Secondary branches and meshes are not in these files: ``tree_cylinders`` says so in its warnings.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .tree import MEASURE_OFFSET_M, Branch, Tree

MIN_LENGTH_M = 1e-9
RTWIG_COLUMNS = ("id", "parent", "start_x", "start_y", "start_z", "axis_x", "axis_y", "axis_z", "end_x", "end_y",
                 "end_z", "radius", "length", "branch", "branch_position", "branch_order")


@dataclass(frozen=True, eq=False)
class Cylinders:
    """start, axis : (n, 3) m / unit; length, radius : (n,) m; parent, extension : (n,) 1-based row or 0;
    branch, order, position : (n,) int."""

    start: np.ndarray
    axis: np.ndarray
    length: np.ndarray
    radius: np.ndarray
    parent: np.ndarray
    extension: np.ndarray
    branch: np.ndarray
    order: np.ndarray
    position: np.ndarray


def _chain(points: np.ndarray, radii: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Cylinders between consecutive points (repeats skipped): starts, unit axes, lengths, radii."""
    keep = np.concatenate([[True], np.linalg.norm(np.diff(points, axis=0), axis=1) > MIN_LENGTH_M])
    points, radii = points[keep], radii[keep]
    step = np.diff(points, axis=0)
    length = np.linalg.norm(step, axis=1)
    return points[:-1], step / np.maximum(length, MIN_LENGTH_M)[:, None], length, radii[:-1]


def _branch_direction(branch: Branch) -> np.ndarray | None:
    """The branch's direction as the engine takes it: its cylinder's axis, else first-to-next circle."""
    if branch.cylinder is not None:
        return branch.cylinder.axis
    step = branch.circles.centers[1:] - branch.circles.centers[0]
    length = np.linalg.norm(step, axis=1)
    good = np.flatnonzero(length > MIN_LENGTH_M)
    return step[good[0]] / length[good[0]] if len(good) else None


def _nearest_segment(point: np.ndarray, starts: np.ndarray, axes: np.ndarray, lengths: np.ndarray) -> int:
    t = np.clip(np.einsum("ij,ij->i", point - starts, axes), 0.0, lengths)
    return int(np.argmin(np.linalg.norm(starts + axes * t[:, None] - point, axis=1)))


def _branch_numbers(tree: Tree, warnings: list[str]) -> dict[int, int]:
    """Branch id -> branch number in the file: the id itself, or fresh numbers above all ids where negative."""
    numbers = {b.id: b.id for b in tree.branches}
    negative = sorted(i for i in numbers if i < 0)
    if negative:
        top = max([0, *numbers])
        numbers.update({i: top + 1 + k for k, i in enumerate(negative)})
        warnings.append(f"negative branch ids {negative} are written as branches {[numbers[i] for i in negative]}")
    return numbers


def tree_cylinders(tree: Tree) -> tuple[Cylinders, list[str]]:
    """The cylinders of ``tree`` (trunk first, then each primary) and warnings for what they cannot hold."""
    warnings: list[str] = []
    t_start, t_axis, t_len, t_rad = _chain(tree.trunk.circles.centers, tree.trunk.circles.radii)
    if len(t_start) == 0:
        t_start, t_axis = tree.trunk.circles.centers[:1], np.array([[0.0, 0.0, 1.0]])
        t_len, t_rad = np.array([MIN_LENGTH_M * 10]), tree.trunk.circles.radii[:1]
        warnings.append("the trunk has a single circle: written as one very short cylinder")
    n_trunk = len(t_start)
    ids = _branch_numbers(tree, warnings)
    trunk_number = 0 if 0 not in ids.values() else max(ids.values()) + 1
    parts = [(t_start, t_axis, t_len, t_rad, np.r_[0, np.arange(1, n_trunk)], trunk_number, 0)]
    count = n_trunk
    for b in tree.branches:
        direction = _branch_direction(b)
        if direction is None:
            warnings.append(f"branch {b.id} has a single circle and no direction: not written")
            continue
        c0, r0 = b.circles.centers[0], b.circles.radii[0]
        base = c0 - direction * MEASURE_OFFSET_M
        s, a, length, r = _chain(b.circles.centers, b.circles.radii)
        starts = np.vstack([base, s])
        axes = np.vstack([direction, a])
        lengths = np.concatenate([[MEASURE_OFFSET_M], length])
        radii = np.concatenate([[r0], r])
        parent = np.arange(count, count + len(starts))  # 1-based index of the previous row
        parent[0] = 1 + _nearest_segment(base, t_start, t_axis, t_len)
        parts.append((starts, axes, lengths, radii, parent, ids[b.id], 1))
        count += len(starts)
    if any(b.mesh is not None for b in tree.branches) or tree.trunk.mesh is not None:
        warnings.append("meshes are not kept in a cylinder file (the cylinders give the shape); where a "
                        "branch's mesh and circles disagree, its direction now follows the circles")
    start = np.vstack([p[0] for p in parts])
    axis = np.vstack([p[1] for p in parts])
    length = np.concatenate([p[2] for p in parts])
    radius = np.concatenate([p[3] for p in parts])
    parent = np.concatenate([p[4] for p in parts]).astype(np.int64)
    branch = np.concatenate([np.full(len(p[0]), p[5]) for p in parts]).astype(np.int64)
    order = np.concatenate([np.full(len(p[0]), p[6]) for p in parts]).astype(np.int64)
    position = np.concatenate([np.arange(1, len(p[0]) + 1) for p in parts]).astype(np.int64)
    extension = np.zeros(len(radius), dtype=np.int64)
    continues = np.flatnonzero(position[1:] > 1)  # row k+1 continues row k
    extension[continues] = continues + 2
    return Cylinders(start, axis, length, radius, parent, extension, branch, order, position), warnings


def _num(values: np.ndarray) -> list[str]:
    return [repr(float(v)) for v in values]


def treeqsm_text(cyl: Cylinders) -> str:
    """TreeQSM's 15 columns (header line, then one row per cylinder), full float precision."""
    header = ("radius length start_x start_y start_z axis_x axis_y axis_z parent extension added UnmodRadius "
              "branch BranchOrder PositionInBranch")
    rows = [header]
    for i in range(len(cyl.radius)):
        rows.append(" ".join([*_num(cyl.radius[i:i + 1]), *_num(cyl.length[i:i + 1]), *_num(cyl.start[i]),
                              *_num(cyl.axis[i]), str(cyl.parent[i]), str(cyl.extension[i]), "0",
                              *_num(cyl.radius[i:i + 1]), str(cyl.branch[i]), str(cyl.order[i]),
                              str(cyl.position[i])]))
    return "\n".join(rows) + "\n"


def rtwig_csv_text(cyl: Cylinders) -> str:
    """A CSV in rTwig's standardised column names (ids 1-based, parent 0 for the base cylinder)."""
    rows = [",".join(RTWIG_COLUMNS)]
    end = cyl.start + cyl.axis * cyl.length[:, None]
    for i in range(len(cyl.radius)):
        rows.append(",".join([str(i + 1), str(cyl.parent[i]), *_num(cyl.start[i]), *_num(cyl.axis[i]),
                              *_num(end[i]), *_num(cyl.radius[i:i + 1]), *_num(cyl.length[i:i + 1]),
                              str(cyl.branch[i]), str(cyl.position[i]), str(cyl.order[i])]))
    return "\n".join(rows) + "\n"
