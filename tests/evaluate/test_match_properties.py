"""Properties of the geometric matcher (hypothesis)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from prunevis.evaluate.match import BranchFeature, match_by_geometry


def _features(rng: np.random.Generator, n: int) -> list[BranchFeature]:
    heights = np.sort(rng.uniform(0.3, 2.5, n))
    az = rng.uniform(0, 2 * np.pi, n)
    dirs = np.column_stack([np.cos(az), np.sin(az), rng.uniform(-0.2, 0.8, n)])
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    points = np.column_stack([0.03 * np.cos(az), 0.03 * np.sin(az), heights])
    return [BranchFeature(i, 0.01, points[i], dirs[i]) for i in range(n)]


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 30), st.integers(0, 2**31 - 1))
def test_a_renamed_shuffled_copy_matches_itself(n, seed):
    rng = np.random.default_rng(seed)
    truth = _features(rng, n)
    order = rng.permutation(n)
    recon = [BranchFeature(1000 + int(k), truth[k].diameter, truth[k].union_point, truth[k].direction)
             for k in order]
    assert match_by_geometry(recon, truth) == [(1000 + k, k) for k in range(n)]


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 30), st.integers(0, 2**31 - 1), st.floats(0.0, 0.5))
def test_pairs_are_one_to_one_and_gated(n, seed, jitter):
    rng = np.random.default_rng(seed)
    truth = _features(rng, n)
    recon = [BranchFeature(k, 0.01, f.union_point + rng.normal(0, jitter, 3), f.direction) for k, f in
             enumerate(_features(rng, max(1, n - 3)))]
    pairs = match_by_geometry(recon, truth, gate_m=0.1)
    assert len({r for r, _ in pairs}) == len({t for _, t in pairs}) == len(pairs)
    by_r, by_t = {f.id: f for f in recon}, {f.id: f for f in truth}
    for r, t in pairs:
        assert np.linalg.norm(by_r[r].union_point - by_t[t].union_point) <= 0.1
