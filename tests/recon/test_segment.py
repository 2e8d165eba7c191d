"""Segmentation: fragments of a branch cut off by a gap in the data join the branch they continue; a piece
meeting the trunk in two far places is split, the two sides of one branch's base are not."""

from __future__ import annotations

import numpy as np

from prunevis.recon.config import ReconConfig
from prunevis.recon.segment import join_fragments, split_at_unions


def _rod(x0: float, x1: float, step: float = 0.003) -> np.ndarray:
    x = np.arange(x0, x1, step)
    return np.column_stack([x, np.zeros_like(x), np.full_like(x, 0.5)])


def test_a_fragment_beyond_a_gap_joins_the_branch_and_a_far_one_does_not() -> None:
    base = _rod(0.05, 0.20)
    attached = [(base, np.linspace(0.0, 0.15, len(base)))]
    near, chained, far = _rod(0.22, 0.30), _rod(0.32, 0.40), _rod(0.60, 0.70)
    out = join_fragments(attached, [far, chained, near], bridge_m=0.03)
    assert len(out) == 1
    pts, dist = out[0]
    assert len(pts) == len(base) + len(near) + len(chained)  # the chained one follows the near one
    assert not np.any(pts[:, 0] >= 0.6)
    assert np.all(np.isinf(dist[len(base):])) and np.array_equal(dist[:len(base)], attached[0][1])
    assert join_fragments(attached, [near], bridge_m=0.0)[0][0].shape == base.shape


def _tube(start: np.ndarray, direction: np.ndarray, radius: float, length: float, sides: tuple = (0, 1)) -> np.ndarray:
    """Surface points of a tube from ``start`` along unit ``direction``; ``sides`` picks the half rings kept
    (0: +y side, 1: -y side), as two views see a branch."""
    e1 = np.array([0.0, 0.0, 1.0])
    e2 = np.cross(direction, e1)
    out = []
    for s in np.arange(0.0, length, 0.003):
        for a in np.linspace(0.0, 2 * np.pi, 24, endpoint=False):
            if (0 if np.sin(a) >= 0 else 1) in sides:
                out.append(start + s * direction + radius * (np.cos(a) * e1 + np.sin(a) * e2))
    return np.array(out)


def _trunk_distance(points: np.ndarray, trunk_r: float = 0.03) -> np.ndarray:
    return np.hypot(points[:, 0], points[:, 1]) - trunk_r


def test_the_two_sides_of_one_branch_base_are_one_union() -> None:
    # a 3 cm branch leaving a vertical trunk along +x, its near-trunk points in two half rings 3 cm apart
    # (the middle of the base hidden), connected further out
    tube = _tube(np.array([0.045, 0.0, 1.0]), np.array([1.0, 0.0, 0.0]), 0.015, 0.4)
    base_gap = (tube[:, 0] < 0.08) & (np.abs(tube[:, 1]) < 0.01)
    pts = tube[~base_gap]
    parts = split_at_unions(pts, _trunk_distance(pts), 0.012, ReconConfig(attach_distance_m=0.03))
    assert len(parts) == 1 and len(parts[0][0]) == len(pts)


def test_two_branches_whose_tips_touch_are_split_between_their_unions() -> None:
    a = _tube(np.array([0.04, 0.0, 1.0]), np.array([1.0, 0.0, 0.0]), 0.01, 0.5)
    tip = np.array([0.04 + 0.5, 0.0, 1.0])
    b_dir = np.array([0.0, 1.0, 0.0])
    b_start = np.array([0.0, 0.04, 1.0])
    b = _tube(b_start, b_dir, 0.01, 0.5)
    bridge = np.linspace(tip, b_start + 0.5 * b_dir, 200)  # a shoot joins the two tips
    pts = np.vstack([a, b, bridge])
    parts = split_at_unions(pts, _trunk_distance(pts), 0.012, ReconConfig())
    assert len(parts) == 2
    assert {len(p) >= len(a) - 5 for p, _ in parts} == {True}
