"""A tree that prunevis reads (canonical, TreeViz, TreeQSM, AppleQSM ...) as the scene of a simulated capture,
with its ground truth as the pruning engine measures it.

``scene_tree(tree)`` returns the tree

- moved so that its trunk base (the lowest trunk circle's centre) stands at x = y = 0 on the ground z = 0
  (the sensors orbit the origin, and Open3D's float32 ray casting would lose millimetres at map
  coordinates); it is not turned;
- with a mesh for every part: its own where it has one, else one built from its circles, a branch's
  starting at its union point on the trunk centre line so that it meets the trunk's surface;
- with each branch's first circle at the measure point, ``MEASURE_OFFSET_M`` along the branch axis from
  the trunk surface (the surface of a cylinder of the trunk's diameter at the union round the trunk
  direction there), interpolated on the branch's circles; a branch moved there gets its basal cylinder
  fitted again to its circles (as generated branches have), and a branch whose first circle is already
  within ``AT_MEASURE_POINT_M`` of that point is left as it is (``measured_at_offset``);
- with ``truth`` = ``prunevis.pruning.measure.measure_tree`` of that tree, so that a reconstruction that
  recovers the tree exactly measures its truth exactly.

``check_in_view(tree)`` says where a tree is too large for the simulated Kinect v2.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..errors import PrunevisError
from ..model.frustum import circles_to_mesh
from ..model.tree import MEASURE_OFFSET_M, Branch, BranchTruth, Cylinder, GroundTruth, StackedCircles, Tree
from ._geometry import fit_basal_cylinder

AT_MEASURE_POINT_M = 0.001  # a first circle this close (along the axis) to the measure point stays
ALONG_TRUNK_SIN = 0.2  # a branch axis within asin(0.2) ~ 11.5 deg of the trunk has no crossing to measure from
BASAL_LENGTH_M = 0.12  # refitted cylinders: the circles within min(this, 0.3 L) of the first, as generated
ITERATIONS = 8  # measure -> move the first circle (axis refitted once, then kept): converges in 2-4


def placed(tree: Tree) -> Tree:
    """``tree`` moved so that its trunk base lies at (0, 0) on the ground z = 0 (no rotation)."""
    from ..evaluate.align import translate_tree, trunk_base

    return translate_tree(tree, -trunk_base(tree))


def _chain_from_union(branch: Branch, union: np.ndarray) -> StackedCircles:
    """The branch's circles with one of its first radius at ``union`` (3,) m before them (unless the first
    already lies there)."""
    c = branch.circles
    if float(np.linalg.norm(c.centers[0] - union)) < 1e-9:
        return c
    return StackedCircles(np.vstack([union, c.centers]), np.concatenate([c.radii[:1], c.radii]))


def _with_meshes(tree: Tree, sides: int) -> Tree:
    """Every part with a mesh: its own, else from its circles (a branch's from its union point)."""
    from ..pruning.measure import measure_tree

    unions = measure_tree(tree).arrays.union_point
    trunk = tree.trunk if tree.trunk.mesh is not None else replace(
        tree.trunk, mesh=circles_to_mesh(tree.trunk.circles, sides))
    branches = tuple(b if b.mesh is not None else replace(b, mesh=circles_to_mesh(_chain_from_union(b, u), sides))
                     for b, u in zip(tree.branches, unions, strict=True))
    return replace(tree, trunk=trunk, branches=branches)


def _at_measure_point(original: Branch, union: np.ndarray, direction: np.ndarray, target: float,
                      axis: np.ndarray | None = None) -> Branch:
    """``original`` with its circles starting ``target`` m along ``direction`` (unit, (3,)) from ``union``
    (3,): the circles nearer than that are dropped and one interpolated there takes their place (the
    chain taken from the union point, at the first radius up to the first circle, cut where it first
    passes that distance); basal cylinder refitted, or given ``axis`` (3,) where that is fixed already.
    Unchanged where no circle lies that far out."""
    chain = _chain_from_union(original, union)
    along = (chain.centers - union) @ direction
    past = np.flatnonzero(along > target)
    if len(past) == 0:
        return original
    j = int(past[0])
    w = (target - along[j - 1]) / (along[j] - along[j - 1])
    first = chain.centers[j - 1] + w * (chain.centers[j] - chain.centers[j - 1])
    radius = chain.radii[j - 1] + w * (chain.radii[j] - chain.radii[j - 1])
    circles = StackedCircles(np.vstack([first, chain.centers[j:]]), np.concatenate([[radius], chain.radii[j:]]))
    length = float(np.sum(np.linalg.norm(np.diff(circles.centers, axis=0), axis=1)))
    cylinder = fit_basal_cylinder(circles, min(BASAL_LENGTH_M, 0.3 * length))
    if axis is not None:
        cylinder = Cylinder(cylinder.base, axis, cylinder.radius, cylinder.height)
    return replace(original, circles=circles, cylinder=cylinder)


def measured_at_offset(tree: Tree) -> Tree:
    """``tree`` with each branch's first circle at the measure point (see the module docstring).

    Each round measures the tree and cuts every branch that is off afresh from its own circles. Where the
    union jumps between two trunk segments as the cut moves (a kinked centre line), the cut can alternate
    between two places: the round that came closest is kept."""
    from ..pruning.measure import measure_tree

    originals = {b.id: b for b in tree.branches}
    best: dict[int, tuple[float, Branch]] = {}  # the closest first circle seen: (|miss| m, branch)
    stuck: set[int] = set()  # branches whose circles cannot be cut at the point: left as they are
    axes: dict[int, np.ndarray] = {}  # the axis refitted after the first cut, kept so that the cut converges
    for round_ in range(ITERATIONS + 1):
        a = measure_tree(tree).arrays
        sin = np.sin(a.angle)
        target = 0.5 * a.trunk_diameter_at_union / np.maximum(sin, ALONG_TRUNK_SIN) + MEASURE_OFFSET_M
        miss = np.abs(np.einsum("ij,ij->i", a.first_center - a.union_point, a.direction) - target)
        miss[sin < ALONG_TRUNK_SIN] = 0.0  # along the trunk: no crossing to measure from
        for k, b in enumerate(tree.branches):
            if b.id not in best or miss[k] < best[b.id][0]:
                best[b.id] = (float(miss[k]), b)
        off = (miss > AT_MEASURE_POINT_M) & ~np.isin(a.ids, list(stuck))
        if not off.any() or round_ == ITERATIONS:
            break
        branches = list(tree.branches)
        for k in np.flatnonzero(off):
            bid = int(a.ids[k])
            moved = _at_measure_point(originals[bid], a.union_point[k], a.direction[k], float(target[k]),
                                      axes.get(bid))
            if moved is originals[bid]:
                stuck.add(bid)
            elif moved.cylinder is not None:
                axes.setdefault(bid, moved.cylinder.axis)
            branches[k] = replace(moved, mesh=tree.branches[k].mesh)
        tree = replace(tree, branches=tuple(branches))
    return replace(tree, branches=tuple(best[b.id][1] for b in tree.branches))


def engine_truth(tree: Tree) -> GroundTruth:
    """The ground truth of ``tree`` as the pruning engine measures it: per branch the diameter (first
    circle), union height and angle; the trunk diameter 30 cm above the ground."""
    from ..pruning.measure import measure_tree

    m = measure_tree(tree)
    branches = {bid: BranchTruth(b.diameter, b.union_height, b.angle) for bid, b in m.branches.items()}
    return GroundTruth(m.trunk_diameter_30cm, branches)


def scene_tree(tree: Tree, sides: int = 16, name: str | None = None, source: str | None = None) -> Tree:
    """``tree`` placed before the sensors with meshes, first circles at the measure point and its engine
    truth (module docstring). ``sides``: rings of the meshes built from circles. Raises PrunevisError for a
    tree without branches."""
    where = tree.path or tree.name
    if not tree.branches:
        raise PrunevisError(f"{where}: the tree has no primary branches to measure")
    out = measured_at_offset(_with_meshes(placed(tree), sides))
    out = replace(out, name=name or tree.name, source=source or f"prunevis synth --from {where}", photos=(),
                  path=None, warnings=())
    return replace(out, truth=engine_truth(out))


def check_in_view(tree: Tree) -> None:
    """PrunevisError (one line) where the simulated Kinect v2 cannot see the whole ``tree`` (placed, with
    meshes) from its farthest stand, ``kinect.MAX_VIEW_DISTANCE_M``: too tall for the 60 deg vertical view
    or too wide for the 70 deg horizontal one."""
    from .kinect import MAX_VIEW_DISTANCE_M, KinectIntrinsics, _extent, needed_view_distance

    intr = KinectIntrinsics()
    _, half_h, reach = _extent(tree)
    height = 2.0 * half_h
    needed = needed_view_distance(tree, intr)
    distance = float(np.clip(needed, 1.2, MAX_VIEW_DISTANCE_M))  # where the cameras stand (``_framing``)
    if needed > MAX_VIEW_DISTANCE_M or reach > distance * intr.cx / intr.fx:
        raise PrunevisError(
            f"{tree.path or tree.name}: {height:.2f} m tall and reaching {reach:.2f} m from the trunk, too large "
            f"for the simulated Kinect v2 (60 x 70 deg view, cameras at most {MAX_VIEW_DISTANCE_M:g} m away "
            "within its 4.5 m range)")
