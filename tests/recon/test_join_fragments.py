import numpy as np
from scipy.spatial import cKDTree

from prunevis.recon.topology import join_fragments


def join_searching_every_branch(points: np.ndarray, labels: np.ndarray, near_m: float) -> np.ndarray:
    """The rule of ``join_fragments`` with each branch's points searched against all the others'."""
    labels = labels.copy()
    ids, sizes = np.unique(labels[labels >= 2], return_counts=True)
    for k in ids[np.argsort(sizes, kind="stable")]:
        mine = labels == k
        others = np.flatnonzero((labels >= 2) & ~mine)
        if not mine.any() or not len(others):
            continue
        gap, j = cKDTree(points[others]).query(points[mine], distance_upper_bound=near_m)
        near = np.isfinite(gap)
        if near.mean() > 0.5:
            labels[mine] = np.bincount(labels[others[j[near]]]).argmax()
    _, dense = np.unique(np.concatenate([[0, 1], labels]), return_inverse=True)
    return dense[2:]


def test_searching_only_within_a_branchs_reach_joins_the_same_fragments():
    rng = np.random.default_rng(7)
    for _ in range(20):
        centres = rng.uniform(0.0, 1.0, size=(12, 3))
        which = rng.integers(0, len(centres), size=3000)
        points = centres[which] + rng.normal(scale=rng.uniform(0.01, 0.1), size=(3000, 3))
        labels = np.where(rng.random(3000) < 0.2, rng.integers(0, 2, size=3000), which + 2)
        near_m = rng.uniform(0.005, 0.08)
        joined = join_fragments(points, labels, near_m)
        assert np.array_equal(joined, join_searching_every_branch(points, labels, near_m))
        assert len(np.unique(joined[joined >= 2])) <= len(np.unique(labels[labels >= 2]))


def test_a_fragment_beside_a_branch_is_joined_to_it():
    rng = np.random.default_rng(8)
    branch = np.column_stack([np.linspace(0, 1, 400), np.zeros(400), np.zeros(400)])
    fragment = branch[100:140] + [0.0, 0.01, 0.0] + rng.normal(scale=0.001, size=(40, 3))
    far = branch[:40] + [0.0, 0.5, 0.0]
    points = np.vstack([branch, fragment, far])
    labels = np.concatenate([np.full(400, 2), np.full(40, 3), np.full(40, 4)])
    joined = join_fragments(points, labels, 0.02)
    assert np.all(joined[400:440] == joined[0])
    assert np.all(joined[440:] != joined[0])
