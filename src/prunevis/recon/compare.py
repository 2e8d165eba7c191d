"""Match reconstructed branches to a known tree: recall and diameter errors for tests and benchmarks.

(The full accuracy report lives in prunevis.evaluate; this is the small check the pipeline needs.)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model.tree import Branch, Tree


@dataclass(frozen=True)
class BranchMatch:
    """pairs : (k, 2) (truth id, reconstructed id); diameter_error_m : (k,) reconstructed - true;
    axis_error_rad : (k,) angle between the basal cylinder axes (NaN where one has no cylinder)."""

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
        ok = np.isfinite(self.axis_error_rad)
        return float(np.median(self.axis_error_rad[ok])) if ok.any() else float("nan")

    @property
    def median_abs_diameter_error_m(self) -> float:
        return float(np.median(np.abs(self.diameter_error_m))) if len(self.pairs) else float("nan")


def true_diameter(tree: Tree, branch_id: int) -> float:
    """The truth's diameter (m) where the tree has one, else twice its first circle's radius."""
    if tree.truth is not None and branch_id in tree.truth.branches:
        return float(tree.truth.branches[branch_id].diameter)
    return tree.branch(branch_id).diameter


def match_branches(found: Tree, truth: Tree, gate_m: float = 0.08) -> BranchMatch:
    """Pair branches by the distance between their first circles (the union with the trunk) plus the
    angle between their directions (1 rad counts as ``gate_m``); pairs beyond ``gate_m`` are misses."""
    from scipy.optimize import linear_sum_assignment

    if not found.branches or not truth.branches:
        return BranchMatch(np.zeros((0, 2), np.int64), np.zeros(0), np.zeros(0), len(truth.branches),
                           len(found.branches))

    def start_dir(t: Tree) -> tuple[np.ndarray, np.ndarray]:
        starts = np.array([b.circles.centers[0] for b in t.branches])
        ends = np.array([b.circles.centers[min(len(b.circles) - 1, 5)] for b in t.branches])
        d = ends - starts
        return starts, d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-9)

    ts, td = start_dir(truth)
    fs, fd = start_dir(found)
    cost = np.linalg.norm(ts[:, None] - fs[None], axis=2) + gate_m * np.arccos(np.clip(td @ fd.T, -1, 1))
    rows, cols = linear_sum_assignment(cost)
    keep = cost[rows, cols] < gate_m
    rows, cols = rows[keep], cols[keep]
    pairs = np.array([[truth.branches[r].id, found.branches[c].id] for r, c in zip(rows, cols)]).reshape(-1, 2)
    err = np.array([found.branches[c].diameter - true_diameter(truth, truth.branches[r].id)
                    for r, c in zip(rows, cols)])
    axis = np.array([_axis_angle(truth.branches[r], found.branches[c]) for r, c in zip(rows, cols)])
    return BranchMatch(pairs, err, axis, len(truth.branches), len(found.branches))


def _axis_angle(a: Branch, b: Branch) -> float:
    if a.cylinder is None or b.cylinder is None:
        return float("nan")
    return float(np.arccos(np.clip(abs(float(a.cylinder.axis @ b.cylinder.axis)), 0.0, 1.0)))
