"""The circle-fitting stage for primary branches: one stacked-circle model per segmented branch.

Two segmented branches whose measured circles overlap (centres closer than the sum of their radii,
axes within ``SAME_BRANCH_DEG``) are one branch that the data's gaps cut in two at its base (the
near and far arcs of a branch seen from two sides): their points are joined and fitted once.
"""

from __future__ import annotations

import numpy as np

from ..model.tree import Branch
from .config import ReconConfig
from .cylinders import model_branch
from .segment import Segmentation

SAME_BRANCH_DEG = 30.0
SPARSE_LAYERS = (1.0, 2.0, 3.0)  # layer depths tried in turn, x the branch layer


def _trunk_at(seg: Segmentation, z: float) -> tuple[np.ndarray, np.ndarray, float]:
    from .pipeline import trunk_at_height

    return trunk_at_height(seg.trunk.centers, seg.trunk.radii, z)


def _fit(k: int, pts: np.ndarray, attach: np.ndarray, seg: Segmentation, cfg: ReconConfig) -> Branch | None:
    """``model_branch`` of one segmented branch; where its layers hold too few points for two circles (a
    thin branch of a sparse scan), again with layers ``SPARSE_LAYERS`` x as deep."""
    trunk_at = _trunk_at(seg, float(attach[2]))
    for scale in SPARSE_LAYERS:
        piece_rng = np.random.default_rng([cfg.seed, k])  # a branch's RANSAC draws do not shift the others'
        layered = cfg.replace(branch_layer_m=scale * cfg.branch_layer_m)
        branch = model_branch(k, pts, attach, layered, piece_rng, max_radius=max(trunk_at[2], 0.005), trunk=trunk_at)
        if branch is not None:
            return branch
    return None


def overlapping(a: Branch, b: Branch) -> bool:
    """Whether the first circles of ``a`` and ``b`` overlap with axes within ``SAME_BRANCH_DEG``."""
    if a.cylinder is None or b.cylinder is None:
        return False
    gap = float(np.linalg.norm(a.circles.centers[0] - b.circles.centers[0]))
    cos = abs(float(a.cylinder.axis @ b.cylinder.axis))
    return gap < a.circles.radii[0] + b.circles.radii[0] and cos > np.cos(np.radians(SAME_BRANCH_DEG))


def fit_branches(seg: Segmentation, cfg: ReconConfig) -> tuple[list[Branch], list[np.ndarray]]:
    """Branch models (ids 0.., by union height) and the points (k, 3) each was fitted to."""
    points = list(seg.branch_points)
    attach = list(seg.attach)  # the union point of a joined pair: the first one's (nearer the ground)
    fits = [_fit(k, p, a, seg, cfg) for k, (p, a) in enumerate(zip(points, attach))]
    for _ in range(len(fits)):
        live = [(i, b) for i, b in enumerate(fits) if b is not None]
        pair = next(((i, j) for n, (i, a) in enumerate(live) for j, b in live[n + 1:] if overlapping(a, b)), None)
        if pair is None:
            break
        i, j = pair
        points[i] = np.concatenate([points[i], points[j]])
        fits[i] = _fit(i, points[i], attach[i], seg, cfg)
        fits[j] = None
    kept = [(b, p) for b, p in zip(fits, points) if b is not None]
    return [Branch(k, b.circles, b.cylinder, b.mesh) for k, (b, _) in enumerate(kept)], [p for _, p in kept]
