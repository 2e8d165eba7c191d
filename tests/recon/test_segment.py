"""Segmentation: fragments of a branch cut off by a gap in the data join the branch they continue."""

from __future__ import annotations

import numpy as np

from prunevis.recon.segment import join_fragments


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
