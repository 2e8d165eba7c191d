"""The held-out proxy's sampler (benchmarks/qsm_proxy.py): points on QSM cylinders, area-weighted, seeded."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from tests.conftest import real_path

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
from qsm_proxy import qsm_cylinders, sample_cylinders  # noqa: E402


def test_points_lie_on_the_cylinders_in_proportion_to_their_areas() -> None:
    start = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    axis = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0]])
    length, radius = np.array([1.0, 0.5]), np.array([0.05, 0.3])  # areas 1 : 3
    pts = sample_cylinders(start, axis, length, radius, 40_000, 0.0, seed=4)
    first = pts[:, 0] < 0.5
    assert abs(first.mean() - 0.25) < 0.01
    assert np.allclose(np.hypot(pts[first, 0], pts[first, 1]), 0.05)
    assert np.allclose(np.hypot(pts[~first, 0] - 1.0, pts[~first, 2]), 0.3)
    assert pts[first, 2].min() >= 0 and pts[first, 2].max() <= 1.0 and pts[~first, 1].max() <= 0.5
    noisy = sample_cylinders(start, axis, length, radius, 40_000, 0.002, seed=4)
    spread = np.hypot(noisy[noisy[:, 0] < 0.5, 0], noisy[noisy[:, 0] < 0.5, 1]) - 0.05
    assert abs(np.std(spread) - 0.002) < 0.0002
    assert np.array_equal(noisy, sample_cylinders(start, axis, length, radius, 40_000, 0.002, seed=4))


def test_the_held_out_trees_treeqsm_model_gives_a_cloud_of_its_size() -> None:
    cyl = qsm_cylinders(real_path("qsm-formats", "treeqsm_QSM.mat"))
    assert len(cyl) == 1136
    pts = sample_cylinders(cyl.start, cyl.axis, cyl.length, cyl.radius, 14_667, 0.003, seed=1)
    assert pts.shape == (14_667, 3)
    assert abs(np.ptp(pts[:, 2]) - 3.7) < 0.3  # the 3.7 m tree
