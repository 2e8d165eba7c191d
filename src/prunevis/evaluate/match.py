"""Matching reconstructed primary branches to true ones.

Two ways, by what the truth knows:

* geometry (a tree): optimal assignment (``scipy.optimize.linear_sum_assignment``) on the union point and
  the branch direction, with a gate on both; pairs beyond the gate are never matched;
* order (a caliper list, bottom to top): by union height when the list has heights (assignment on the height
  difference, gated), else an order-preserving alignment of the diameters with gaps for missed and spurious
  branches (the reconstruction's branches sorted by union height).

``match_trees`` is the small check a pipeline test or benchmark needs (recall, diameter and direction errors
of two trees), made with the same features and the same geometric rule as the full evaluation.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from ..model.tree import Tree

DEFAULT_GATE_M = 0.10  # union points further apart than this are different branches
DEFAULT_MAX_ANGLE_RAD = math.radians(60.0)  # directions further apart than this are different branches
DEFAULT_HEIGHT_GATE_M = 0.10
_FORBIDDEN = 1e9


@dataclass(frozen=True, eq=False)
class BranchFeature:
    """What a matcher and the metrics need of one branch (metres, radians).

    union_point : (3,) or None; direction : (3,) unit growing direction or None; union_height : above the
    ground or None; angle : branch-to-trunk angle or None; diameter : 2.5 cm from the union.
    """

    id: int
    diameter: float
    union_point: np.ndarray | None = None
    direction: np.ndarray | None = None
    union_height: float | None = None
    angle: float | None = None


def match_by_geometry(recon: Sequence[BranchFeature], truth: Sequence[BranchFeature],
                      gate_m: float = DEFAULT_GATE_M,
                      max_angle_rad: float = DEFAULT_MAX_ANGLE_RAD) -> list[tuple[int, int]]:
    """Optimal one-to-one pairs ``(recon_id, truth_id)`` minimising distance/gate + angle/max_angle.

    Every feature needs a union point and a direction. Pairs whose union points are more than ``gate_m``
    apart, or whose directions differ by more than ``max_angle_rad``, are not matched. Sorted by truth id.
    """
    from scipy.optimize import linear_sum_assignment

    if not recon or not truth:
        return []
    rp = np.array([f.union_point for f in recon], dtype=float)  # (n, 3)
    tp = np.array([f.union_point for f in truth], dtype=float)  # (m, 3)
    rd = np.array([f.direction for f in recon], dtype=float)
    td = np.array([f.direction for f in truth], dtype=float)
    dist = np.linalg.norm(rp[:, None, :] - tp[None, :, :], axis=2)  # (n, m)
    angle = np.arccos(np.clip(rd @ td.T, -1.0, 1.0))
    cost = dist / gate_m + angle / max_angle_rad
    allowed = (dist <= gate_m) & (angle <= max_angle_rad)
    cost = np.where(allowed, cost, _FORBIDDEN)
    rows, cols = linear_sum_assignment(cost)
    pairs = [(recon[i].id, truth[j].id) for i, j in zip(rows, cols) if allowed[i, j]]
    return sorted(pairs, key=lambda p: p[1])


def _height_order(features: Sequence[BranchFeature]) -> list[BranchFeature]:
    return sorted(features, key=lambda f: (math.inf if f.union_height is None else f.union_height, f.id))


def match_by_order(recon: Sequence[BranchFeature], truth: Sequence[BranchFeature],
                   height_gate_m: float = DEFAULT_HEIGHT_GATE_M) -> list[tuple[int, int]]:
    """Pairs ``(recon_id, truth_id)`` for a truth listed bottom to top (a caliper sheet).

    With union heights on every truth entry: optimal assignment on the height difference (gated by
    ``height_gate_m``). Without: the reconstruction sorted by union height is aligned with the list in
    order (dynamic programming: a pair costs its diameter difference, a gap half the median diameter, so
    a branch missing in the middle does not shift all the others).
    """
    from scipy.optimize import linear_sum_assignment

    if not recon or not truth:
        return []
    recon = _height_order(recon)
    if all(t.union_height is not None for t in truth) and all(r.union_height is not None for r in recon):
        rh = np.array([r.union_height for r in recon], dtype=float)
        th = np.array([t.union_height for t in truth], dtype=float)
        diff = np.abs(rh[:, None] - th[None, :])
        allowed = diff <= height_gate_m
        rows, cols = linear_sum_assignment(np.where(allowed, diff, _FORBIDDEN))
        pairs = [(recon[i].id, truth[j].id) for i, j in zip(rows, cols) if allowed[i, j]]
        return sorted(pairs, key=lambda p: p[1])
    return _align_in_order([r.diameter for r in recon], [t.diameter for t in truth],
                           [r.id for r in recon], [t.id for t in truth])


def _align_in_order(rd: Sequence[float], td: Sequence[float], rid: Sequence[int],
                    tid: Sequence[int]) -> list[tuple[int, int]]:
    """Needleman-Wunsch alignment of two diameter sequences (metres); returns matched id pairs in order."""
    n, m = len(rd), len(td)
    scale = float(np.median(np.concatenate([rd, td])))
    gap = 0.5 * scale  # cheaper to skip than to pair branches that differ by more than the typical diameter
    score = np.zeros((n + 1, m + 1))
    score[:, 0] = gap * np.arange(n + 1)
    score[0, :] = gap * np.arange(m + 1)
    for i in range(1, n + 1):
        for j in range(1, m + 1):
            score[i, j] = min(score[i - 1, j - 1] + abs(rd[i - 1] - td[j - 1]),
                              score[i - 1, j] + gap, score[i, j - 1] + gap)
    pairs = []
    i, j = n, m
    while i > 0 and j > 0:
        if np.isclose(score[i, j], score[i - 1, j - 1] + abs(rd[i - 1] - td[j - 1])):
            pairs.append((rid[i - 1], tid[j - 1]))
            i, j = i - 1, j - 1
        elif np.isclose(score[i, j], score[i - 1, j] + gap):
            i -= 1
        else:
            j -= 1
    return pairs[::-1]


@dataclass(frozen=True)
class TreeMatch:
    """pairs : (k, 2) int (truth id, reconstructed id); diameter_error_m : (k,) reconstructed - true, each
    measured 2.5 cm from the union (the truth's own values where it carries GroundTruth); axis_error_rad :
    (k,) angle between the two growing directions; truth_count, found_count : branches on each side."""

    pairs: np.ndarray
    diameter_error_m: np.ndarray
    axis_error_rad: np.ndarray
    truth_count: int
    found_count: int

    @property
    def recall(self) -> float:
        return len(self.pairs) / self.truth_count if self.truth_count else 0.0

    @property
    def median_axis_error_rad(self) -> float:
        return float(np.median(self.axis_error_rad)) if len(self.pairs) else math.nan

    @property
    def median_abs_diameter_error_m(self) -> float:
        return float(np.median(np.abs(self.diameter_error_m))) if len(self.pairs) else math.nan


def match_trees(found: Tree, truth: Tree, gate_m: float = DEFAULT_GATE_M,
                max_angle_rad: float = DEFAULT_MAX_ANGLE_RAD) -> TreeMatch:
    """Match ``found``'s primary branches to ``truth``'s by geometry (``match_by_geometry``) and measure
    the matched pairs."""
    from .truth import tree_side

    recon_side, truth_side = tree_side(found, use_truth=False), tree_side(truth)
    pairs = match_by_geometry(recon_side.features, truth_side.features, gate_m, max_angle_rad)
    rf, tf = recon_side.by_id, truth_side.by_id
    diameter = np.array([rf[r].diameter - tf[t].diameter for r, t in pairs], dtype=float)
    dots = [float(np.dot(np.asarray(rf[r].direction), np.asarray(tf[t].direction))) for r, t in pairs]
    axis = np.arccos(np.clip(np.array(dots, dtype=float), -1.0, 1.0))
    table = np.array([(t, r) for r, t in pairs], dtype=np.int64).reshape(-1, 2)
    return TreeMatch(table, diameter, axis, len(truth_side.features), len(recon_side.features))
