"""RANSAC circles and the adaptive layered-circle model."""

from __future__ import annotations

import numpy as np
import pytest

from prunevis.recon.circles import circumcircles, grows, layered_circles, ransac_circle, running_median
from prunevis.recon.config import ReconConfig


def test_circumcircle_of_three_points_on_a_known_circle() -> None:
    ang = np.array([[0.1, 1.7, 4.0]])
    pts = np.stack([0.3 + 0.05 * np.cos(ang), -0.2 + 0.05 * np.sin(ang)], axis=-1)[0]
    centers, radii = circumcircles(pts[None, 0], pts[None, 1], pts[None, 2])
    assert np.allclose(centers[0], [0.3, -0.2]) and np.isclose(radii[0], 0.05)
    _, r = circumcircles(np.zeros((1, 2)), np.ones((1, 2)), 2 * np.ones((1, 2)))
    assert np.isnan(r[0])


@pytest.mark.parametrize("arc", [2 * np.pi, np.pi])  # a full ring, or the half one view sees
def test_noisy_circle_gives_its_radius_back(arc: float) -> None:
    rng = np.random.default_rng(1)
    t = rng.uniform(0, arc, 400)
    xy = np.column_stack([0.1 + 0.025 * np.cos(t), 0.2 + 0.025 * np.sin(t)]) + rng.normal(0, 0.001, (400, 2))
    outliers = rng.uniform(-0.1, 0.3, (100, 2)) + [0.1, 0.1]
    fit = ransac_circle(np.concatenate([xy, outliers]), np.random.default_rng(0), 300, 0.003)
    assert fit is not None
    assert abs(fit.radius - 0.025) < 0.0015
    assert np.linalg.norm(fit.center - [0.1, 0.2]) < 0.002


def test_too_few_points_give_no_circle() -> None:
    assert ransac_circle(np.zeros((3, 2)), np.random.default_rng(0)) is None


def test_running_median_removes_a_spike() -> None:
    r = np.array([1.0, 1.0, 5.0, 1.0, 1.0])
    assert np.allclose(running_median(r, 3), 1.0)
    first = np.array([4.0, 2.0, 2.1, 1.9, 2.0, 2.0])  # an outlier at the end is not repeated into the window
    assert abs(running_median(first, 5)[0] - 2.1) < 1e-12


def test_layered_circles_ignore_a_branch_beside_the_trunk() -> None:
    """Branch points next to a trunk must not inflate its circles (the adaptive window)."""
    rng = np.random.default_rng(2)
    z = rng.uniform(0, 0.6, 6000)
    t = rng.uniform(0, 2 * np.pi, 6000)
    trunk = np.column_stack([0.03 * np.cos(t), 0.03 * np.sin(t), z]) + rng.normal(0, 0.0007, (6000, 3))
    s = rng.uniform(0, 0.3, 3000)
    u = rng.uniform(0, 2 * np.pi, 3000)
    branch = np.column_stack([0.03 + s, 0.01 * np.cos(u), 0.3 + 0.5 * s + 0.01 * np.sin(u)])
    pts = np.concatenate([trunk, branch])
    stack = layered_circles(pts, ReconConfig(), np.random.default_rng(0), 0.02, 0.0, np.zeros(2), 0.03)
    assert len(stack.radii) >= 25
    assert np.all(np.abs(stack.radii - 0.03) < 0.004), stack.radii
    assert np.all(np.linalg.norm(stack.centers[:, :2], axis=1) < 0.004)


def test_running_median_is_nanmedian_over_nan_padded_windows():
    rng = np.random.default_rng(8)
    for _ in range(300):
        n, width = int(rng.integers(0, 30)), int(rng.choice([1, 3, 5, 7]))
        values = rng.normal(size=n) * 10 ** rng.uniform(-4, 1)
        values[rng.random(n) < 0.2] = 0.5  # ties
        half = width // 2
        pad = np.pad(values, half, constant_values=np.nan)
        expected = values if width <= 1 or n < 3 else np.nanmedian(
            np.lib.stride_tricks.sliding_window_view(pad, 2 * half + 1), axis=1)
        assert np.array_equal(running_median(values, width), expected)


def test_a_trunk_stack_with_limited_growth_does_not_thicken_upwards() -> None:
    """A column that widens from 5 to 10 cm over a metre (a limb's base taken into the trunk's layers) is
    flagged by ``grows``; fitted with ``limit_growth`` no circle is wider than 1 + ``trunk_growth`` times
    the narrowest of the ``trunk_growth_m`` below it."""
    rng = np.random.default_rng(3)
    z = rng.uniform(0, 2.0, 20000)
    t = rng.uniform(0, 2 * np.pi, 20000)
    r = np.interp(z, [0.0, 1.0, 2.0], [0.05, 0.05, 0.10])
    pts = np.column_stack([r * np.cos(t), r * np.sin(t), z]) + rng.normal(0, 0.0007, (20000, 3))
    cfg = ReconConfig()
    free = layered_circles(pts, cfg, np.random.default_rng(0), 0.02, 0.0, np.zeros(2), 0.05)
    assert grows(free, cfg) and free.radii.max() > 0.08
    held = layered_circles(pts, cfg, np.random.default_rng(0), 0.02, 0.0, np.zeros(2), 0.05, limit_growth=True)
    assert not grows(held, cfg.replace(trunk_growth=cfg.trunk_growth + 0.01))  # within the rule, to rounding
    assert held.radii.max() < (1 + cfg.trunk_growth) * 0.05 + 0.002
    assert np.all(np.abs(held.radii[held.centers[:, 2] < 0.95] - 0.05) < 0.002)  # below the widening: unchanged
