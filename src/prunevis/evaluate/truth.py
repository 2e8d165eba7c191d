"""Branch features and pruning measures of either side of an evaluation.

A side is a Tree (measured with the pruning engine; where it carries GroundTruth, its truth values replace
the measured ones) or a caliper sheet (values only, no geometry). Both end up as the same two things: a list
of ``BranchFeature`` for the matcher and a ``TreeMeasures`` for the pruning algorithms.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from types import MappingProxyType

import numpy as np

from ..model.tree import MEASURE_OFFSET_M, Tree
from ..pruning.measure import BranchArrays, TreeMeasures, measure_tree
from .caliper import CaliperTruth
from .match import BranchFeature


@dataclass(frozen=True, eq=False)
class Side:
    """One side of an evaluation: ``features`` by branch, ``measures`` for LTR and cut decisions,
    ``geometric`` (union points and directions known: match by geometry), ``label`` for reports."""

    features: tuple[BranchFeature, ...]
    measures: TreeMeasures
    geometric: bool
    label: str
    tree: Tree | None = None

    @property
    def by_id(self) -> dict[int, BranchFeature]:
        return {f.id: f for f in self.features}


def _arrays_with(measures: TreeMeasures, diameter: np.ndarray, angle: np.ndarray, union_height: np.ndarray,
                 trunk_diameter: float) -> TreeMeasures:
    """``measures`` with per-branch diameter (m), angle (rad), union height (m) and the trunk diameter at
    30 cm (m) replaced; LCSA, TCSA, TC and the diameter ratio follow."""
    a = measures.arrays
    ratio_base = np.where(a.trunk_diameter_at_union > 0, a.trunk_diameter_at_union, trunk_diameter)
    arrays = replace(a, diameter=diameter, lcsa=np.pi * diameter**2 / 4.0, angle=angle,
                     union_height=union_height, ratio=diameter / np.where(ratio_base > 0, ratio_base, np.inf))
    branches = arrays.measures_by_id()
    return TreeMeasures(trunk_diameter, math.pi * trunk_diameter**2 / 4.0, math.pi * trunk_diameter,
                        MappingProxyType(branches), arrays)


FIRST_CIRCLE_TOLERANCE_M = 0.005  # a first circle this close to that point is taken as it is


def comparison_diameters(tree: Tree, measures: TreeMeasures) -> np.ndarray:
    """(n,) branch diameters (m) ``MEASURE_OFFSET_M`` along each branch axis from the trunk surface: the
    first circle where it lies within ``FIRST_CIRCLE_TOLERANCE_M`` of that point (our trees, synthetic or
    reconstructed, put it there), else 2 r interpolated between the circles by their position along the
    axis (clamped to the first and last circle). The trunk surface is where the axis leaves a cylinder
    of the trunk's diameter at the union round the trunk direction there."""
    a = measures.arrays
    out = a.diameter.copy()
    for k, branch in enumerate(tree.branches):
        sin = np.sin(a.angle[k])
        if sin < 0.2 or len(branch.circles) < 2:  # along the trunk: no crossing to measure from
            continue
        target = 0.5 * a.trunk_diameter_at_union[k] / sin + MEASURE_OFFSET_M
        along = (branch.circles.centers - a.union_point[k]) @ a.direction[k]
        radii = branch.circles.radii
        if abs(along[0] - target) <= FIRST_CIRCLE_TOLERANCE_M or target < along[0]:
            continue
        past = np.flatnonzero(along > target)
        j = int(past[0]) if len(past) else len(along) - 1
        if np.any(np.diff(along[:j + 1]) <= 0):  # the circles up to there do not run along the axis
            continue
        out[k] = 2.0 * float(np.interp(target, along[:j + 1], radii[:j + 1]))
    return out


def tree_side(tree: Tree, label: str = "", use_truth: bool = True) -> Side:
    """Measure ``tree`` with the pruning engine; diameters are taken where the truth is
    (``comparison_diameters``); with ``use_truth``, its GroundTruth values (where given) replace the
    measured ones."""
    measures = measure_tree(tree)
    a = measures.arrays
    diameters = comparison_diameters(tree, measures)
    if np.any(diameters != a.diameter):
        measures = _arrays_with(measures, diameters, a.angle, a.union_height, measures.trunk_diameter_30cm)
        a = measures.arrays
    truth = tree.truth if use_truth else None
    if truth is not None:
        diameter = a.diameter.copy()
        angle = a.angle.copy()
        height = a.union_height.copy()
        for k, bid in enumerate(a.ids.tolist()):
            bt = truth.branches.get(int(bid))
            if bt is None:
                continue
            diameter[k] = bt.diameter
            if bt.angle is not None:
                angle[k] = bt.angle
            if bt.union_height is not None:
                height[k] = bt.union_height
        trunk_d = truth.trunk_diameter_30cm if truth.trunk_diameter_30cm is not None else measures.trunk_diameter_30cm
        measures = _arrays_with(measures, diameter, angle, height, float(trunk_d))
        a = measures.arrays
    features = tuple(
        BranchFeature(int(a.ids[k]), float(a.diameter[k]), a.union_point[k].copy(), a.direction[k].copy(),
                      float(a.union_height[k]), float(a.angle[k]))
        for k in range(len(a)))
    return Side(features, measures, True, label or tree.name, tree)


def caliper_side(caliper: CaliperTruth, label: str = "") -> Side:
    """A side from a caliper sheet: ids 1..n bottom to top, no geometry; angles unknown (NaN)."""
    n = len(caliper.diameters)
    ids = np.arange(1, n + 1, dtype=np.int64)
    diameter = np.asarray(caliper.diameters, dtype=float)
    heights = (np.full(n, np.nan) if caliper.union_heights is None
               else np.asarray(caliper.union_heights, dtype=float))
    trunk_d = caliper.trunk_diameter_30cm if caliper.trunk_diameter_30cm is not None else math.nan
    zeros = np.zeros((n, 3))
    trunk_at_union = np.full(n, trunk_d)
    arrays = BranchArrays(ids=ids, diameter=diameter, lcsa=np.pi * diameter**2 / 4.0, angle=np.full(n, np.nan),
                          ratio=diameter / trunk_at_union, union_point=zeros, union_height=heights,
                          direction=zeros, trunk_direction=np.tile([0.0, 0.0, 1.0], (n, 1)),
                          trunk_diameter_at_union=trunk_at_union, first_center=zeros)
    measures = _arrays_with(TreeMeasures(trunk_d, 0.0, 0.0, MappingProxyType({}), arrays), diameter,
                            arrays.angle, heights, trunk_d)
    features = tuple(
        BranchFeature(int(ids[k]), float(diameter[k]), None, None,
                      None if caliper.union_heights is None else float(heights[k]), None)
        for k in range(n))
    return Side(features, measures, False, label or caliper.name)
