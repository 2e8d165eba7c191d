"""A trunk seen from one side tapers: the nearest non-increasing radii (stereo.treebuild.tapering)."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from prunevis.stereo.treebuild import tapering


def test_a_bulge_at_a_junction_and_a_narrow_base_are_pooled() -> None:
    got = tapering(np.array([0.016, 0.037, 0.043, 0.030, 0.024, 0.016, 0.032, 0.015]))
    assert np.all(np.diff(got) <= 0)
    assert np.allclose(got[:3], (0.016 + 0.037 + 0.043) / 3) and np.allclose(got[5:7], 0.024)


@given(st.lists(st.floats(0.001, 0.2), min_size=1, max_size=40))
def test_tapering_is_non_increasing_keeps_the_sum_and_keeps_a_taper(radii: list[float]) -> None:
    r = np.array(radii)
    got = tapering(r)
    assert got.shape == r.shape and np.all(np.diff(got) <= 1e-12)
    assert np.isclose(got.sum(), r.sum())  # each pooled block is its mean
    assert np.allclose(tapering(np.sort(r)[::-1]), np.sort(r)[::-1]) and np.allclose(tapering(got), got)
