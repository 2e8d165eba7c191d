"""Circles that follow a curving branch along its own axis, over its whole length, past its side shoots."""

from __future__ import annotations

import numpy as np
import pytest

from prunevis.recon.config import ReconConfig
from prunevis.recon.cylinders import model_branch
from prunevis.recon.follow import follow_branch, main_axis, off_trunk

TRUNK = (np.array([0.0, 0.0, 0.5]), np.array([0.0, 0.0, 1.0]), 0.03)  # a 6 cm trunk along +z through the origin


def _tube(centre_line: np.ndarray, radius: float, per_m: int, noise: float, rng: np.random.Generator) -> np.ndarray:
    """Points (n, 3) on the surface of a tube of ``radius`` m round the polyline ``centre_line`` (k, 3)."""
    steps = np.diff(centre_line, axis=0)
    lengths = np.linalg.norm(steps, axis=1)
    n = int(per_m * lengths.sum())
    s = rng.uniform(0.0, lengths.sum(), n)
    k = np.minimum(np.searchsorted(np.cumsum(lengths), s), len(steps) - 1)
    t = steps[k] / lengths[k, None]
    base = centre_line[k] + t * (s - np.concatenate([[0.0], np.cumsum(lengths)])[k])[:, None]
    ref = np.where(np.abs(t[:, 2:3]) < 0.9, [[0.0, 0.0, 1.0]], [[1.0, 0.0, 0.0]])
    u = np.cross(t, ref)
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    v = np.cross(t, u)
    a = rng.uniform(0, 2 * np.pi, n)
    radial = np.cos(a)[:, None] * u + np.sin(a)[:, None] * v
    return base + radius * radial + rng.normal(0.0, noise, (n, 3))


def _arc(radius_of_bend: float, turn_deg: float, start: np.ndarray, k: int = 400) -> np.ndarray:
    """(k, 3) a centre line leaving ``start`` along +x and bending up in the x-z plane through ``turn_deg``."""
    a = np.linspace(0.0, np.radians(turn_deg), k)
    return start + radius_of_bend * np.column_stack([np.sin(a), np.zeros(k), 1.0 - np.cos(a)])


def _distance_to_line(points: np.ndarray, line: np.ndarray) -> np.ndarray:
    """(n,) metres from each point (n, 3) to the densely sampled polyline ``line`` (k, 3)."""
    from scipy.spatial import cKDTree

    return cKDTree(line).query(points)[0]


def test_a_curved_branch_is_followed_over_its_whole_length_with_its_radius():
    rng = np.random.default_rng(5)
    line = _arc(0.4, 80.0, np.array([0.03, 0.0, 0.5]))  # 56 cm of branch turning 80 deg upwards
    pts = _tube(line, 0.01, 40_000, 0.0005, rng)
    branch = model_branch(3, pts, line[0], ReconConfig(), np.random.default_rng(0), max_radius=0.03, trunk=TRUNK)
    assert branch is not None
    c = branch.circles
    off = _distance_to_line(c.centers, line)
    assert np.max(off) < 0.004  # every centre within a few mm of the true centre line
    reached = np.linalg.norm(c.centers[-1] - line[-1])
    assert reached < 0.03  # out to where the points end, 80 deg round the bend
    assert abs(branch.diameter - 0.02) < 0.002
    assert np.median(np.abs(c.radii - 0.01)) < 0.001
    # the circles lie across the branch: each normal along the centre line's direction there
    tangent = np.gradient(line, axis=0)
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    from scipy.spatial import cKDTree

    nearest = cKDTree(line).query(c.centers)[1]
    assert np.median(np.abs(np.sum(c.plane_normals() * tangent[nearest], axis=1))) > np.cos(np.radians(10))


def test_a_branch_with_a_side_shoot_follows_its_main_axis():
    """The main axis bends up 60 deg; a thinner shoot goes on straight from 12 cm out: the circles stay on
    the main axis (a straight stack would run on into the shoot)."""
    rng = np.random.default_rng(6)
    main = _arc(0.4, 60.0, np.array([0.03, 0.0, 0.5]))
    fork = main[np.argmin(np.abs(main[:, 0] - 0.15))]
    shoot = fork + np.linspace(0.0, 0.25, 120)[:, None] * np.array([1.0, 0.0, 0.0])
    pts = np.vstack([_tube(main, 0.012, 30_000, 0.0005, rng), _tube(shoot, 0.006, 30_000, 0.0005, rng)])
    branch = model_branch(0, pts, main[0], ReconConfig(), np.random.default_rng(0), max_radius=0.03, trunk=TRUNK)
    assert branch is not None
    c = branch.circles
    assert np.max(_distance_to_line(c.centers, main)) < 0.004  # never onto the shoot
    assert np.linalg.norm(c.centers[-1] - main[-1]) < 0.03  # out to the main axis's end
    assert abs(branch.diameter - 0.024) < 0.002


def test_the_main_axis_is_the_heavier_child_at_a_fork():
    rng = np.random.default_rng(7)
    stem = np.column_stack([np.linspace(0.0, 0.2, 50), np.zeros(50), np.zeros(50)])
    heavy = stem[-1] + np.linspace(0, 0.3, 60)[:, None] * np.array([0.8, -0.6, 0.0])
    light = stem[-1] + np.linspace(0, 0.3, 60)[:, None] * np.array([0.8, 0.6, 0.0])
    pts = np.vstack([_tube(stem, 0.01, 20_000, 0.0, rng), _tube(heavy, 0.01, 20_000, 0.0, rng),
                     _tube(light, 0.005, 20_000, 0.0, rng)])
    axis = main_axis(pts, stem[0], 0.01, 0.01, 0.07)
    assert axis.path[-1, 1] < -0.15  # the path ends on the heavy child
    assert not axis.on_axis[np.linalg.norm(pts - light[-1], axis=1) < 0.1].any()


def test_a_branch_across_a_gap_in_the_data_is_followed_beyond_it():
    rng = np.random.default_rng(8)
    line = np.column_stack([np.linspace(0.03, 0.5, 300), np.zeros(300), np.full(300, 0.5)])
    pts = _tube(line, 0.01, 30_000, 0.0005, rng)
    pts = pts[(pts[:, 0] < 0.2) | (pts[:, 0] > 0.24)]  # 4 cm occluded
    stack = follow_branch(pts, line[5], 0.01, np.array([1.0, 0, 0]), ReconConfig(), np.random.default_rng(0), 0.03)
    assert stack.centres[-1, 0] > 0.45
    assert np.max(np.abs(stack.centres[:, 1:] - [0.0, 0.5])) < 0.003


def test_off_trunk_leaves_out_the_bark_near_the_union():
    rng = np.random.default_rng(9)
    trunk_pts = _tube(np.array([[0.0, 0.0, 0.4], [0.0, 0.0, 0.6]]), 0.03, 20_000, 0.0005, rng)
    branch_pts = _tube(np.array([[0.03, 0.0, 0.5], [0.3, 0.0, 0.5]]), 0.01, 20_000, 0.0005, rng)
    own = off_trunk(np.vstack([trunk_pts, branch_pts]), *TRUNK, 0.012)
    assert not own[: len(trunk_pts)].any()
    assert own[len(trunk_pts):].mean() > 0.9


def test_a_branch_with_trunk_bark_round_its_union_is_measured_at_its_own_diameter():
    rng = np.random.default_rng(10)
    trunk_pts = _tube(np.array([[0.0, 0.0, 0.3], [0.0, 0.0, 0.7]]), 0.03, 30_000, 0.0005, rng)
    line = np.column_stack([np.linspace(0.03, 0.4, 200), np.zeros(200), 0.5 + np.linspace(0.0, 0.1, 200)])
    branch_pts = _tube(line, 0.008, 30_000, 0.0005, rng)
    bark = trunk_pts[np.linalg.norm(trunk_pts - line[0], axis=1) < 0.06]  # the segmentation left it with the branch
    branch = model_branch(0, np.vstack([branch_pts, bark]), line[0], ReconConfig(), np.random.default_rng(0),
                          max_radius=0.03, trunk=TRUNK)
    assert branch is not None
    assert abs(branch.diameter - 0.016) < 0.0015


@pytest.mark.parametrize("seed", [1, 2])
def test_a_turned_branch_gives_the_same_circles(seed):
    """The same branch turned about the trunk: the same diameter and number of circles."""
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(seed)
    line = _arc(0.5, 60.0, np.array([0.03, 0.0, 0.5]))
    pts = _tube(line, 0.01, 30_000, 0.0005, rng)
    turn = Rotation.from_euler("z", 73.0, degrees=True).as_matrix()
    a = model_branch(0, pts, line[0], ReconConfig(), np.random.default_rng(0), max_radius=0.03, trunk=TRUNK)
    b = model_branch(0, pts @ turn.T, line[0] @ turn.T, ReconConfig(), np.random.default_rng(0), max_radius=0.03,
                     trunk=TRUNK)
    assert a is not None and b is not None
    assert abs(a.diameter - b.diameter) < 0.0005
    assert abs(len(a.circles) - len(b.circles)) <= 2


def test_guide_smoothing_is_the_running_mean_of_the_points_around_each():
    from prunevis.recon.follow import _smooth

    rng = np.random.default_rng(9)
    for k in range(3, 25):
        path = rng.normal(size=(k, 3)) * 10 ** rng.uniform(-3, 3)
        for width in (3, 5):
            half = width // 2
            expected = np.array([path[max(0, i - half):i + half + 1].mean(axis=0) for i in range(k)])
            assert np.array_equal(_smooth(path, width), expected)
