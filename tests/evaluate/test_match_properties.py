"""Properties of the geometric matcher (hypothesis)."""

from __future__ import annotations

import numpy as np
import pytest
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


def test_match_trees_finds_the_kept_branches_and_their_diameter_errors():
    from prunevis.evaluate.match import match_trees

    from ..conftest import simple_tree
    from .helpers import renumbered, with_diameter_offsets, without

    truth = simple_tree(6)
    found = renumbered(without(with_diameter_offsets(truth, {2: 0.003}), {4}), {i: 10 + i for i in range(6)})
    match = match_trees(found, truth)
    assert match.truth_count == 6 and match.found_count == 5 and match.recall == 5 / 6
    assert sorted(map(tuple, match.pairs.tolist())) == [(i, 10 + i) for i in (0, 1, 2, 3, 5)]
    errors = dict(zip(match.pairs[:, 0].tolist(), match.diameter_error_m))
    assert errors[2] == pytest.approx(0.003, abs=1e-9) and errors[0] == pytest.approx(0.0, abs=1e-9)
    assert match.median_axis_error_rad == pytest.approx(0.0, abs=1e-6)
    assert np.isnan(match_trees(without(truth, set(range(6))), truth).median_abs_diameter_error_m)
