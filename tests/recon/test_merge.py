"""Front/back merge: a known turn and shift is recovered; views that do not overlap are refused."""

from __future__ import annotations

import numpy as np
import pytest

from prunevis.errors import PrunevisError
from prunevis.recon.config import ReconConfig
from prunevis.recon.merge import Skeleton, _yaw, merge_views, trunk_overlap


def _skeleton(rng: np.random.Generator) -> Skeleton:
    z = np.arange(0.05, 1.5, 0.02)
    trunk = np.column_stack([0.01 * z, np.zeros_like(z), z])
    nodes, dirs, samples = [], [], [trunk]
    for k in range(6):
        az = 2.4 * k
        d = np.array([np.cos(az), np.sin(az), 0.2 + 0.1 * k])
        d /= np.linalg.norm(d)
        node = np.array([0.01 * (0.3 + 0.2 * k), 0.0, 0.3 + 0.2 * k])
        nodes.append(node)
        dirs.append(d)
        samples.append(node + np.arange(0.0, 0.4, 0.01)[:, None] * d)
    pts = np.concatenate(samples) + rng.normal(0, 0.001, (sum(map(len, samples)), 3))
    return Skeleton(trunk, np.array(nodes), np.array(dirs), np.full(6, 0.4), pts)


def _moved(s: Skeleton, transform: np.ndarray) -> Skeleton:
    inv = np.linalg.inv(transform)

    def tf(p: np.ndarray) -> np.ndarray:
        return p @ inv[:3, :3].T + inv[:3, 3]

    return Skeleton(tf(s.trunk), tf(s.nodes), s.directions @ inv[:3, :3].T, s.lengths, tf(s.samples))


def test_known_rigid_transform_is_recovered_from_skeleton_features() -> None:
    ref = _skeleton(np.random.default_rng(0))
    truth = np.eye(4)
    truth[:3, :3] = _yaw(np.radians(173.0))
    truth[:3, 3] = [0.35, -0.2, 0.0]
    mov = _moved(_skeleton(np.random.default_rng(1)), truth)
    result = merge_views(ref, mov, use_poses=False, cfg=ReconConfig())
    assert result.initial == "skeleton" and result.matched >= 4
    assert np.allclose(result.transform[:3, :3], truth[:3, :3], atol=0.01)
    assert np.allclose(result.transform[:3, 3], truth[:3, 3], atol=0.005)
    assert result.residual_m < 0.003 and result.overlap > 0.9


def test_views_that_do_not_overlap_fail_clearly() -> None:
    ref = _skeleton(np.random.default_rng(0))
    far = _moved(_skeleton(np.random.default_rng(1)), np.array(
        [[1, 0, 0, 3.0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]]))
    with pytest.raises(PrunevisError, match="do not overlap"):
        merge_views(ref, far, use_poses=True, cfg=ReconConfig())


def test_trunk_overlap_counts_the_shared_height_span() -> None:
    z = np.arange(0.0, 1.0, 0.02)[:, None]
    ref = np.hstack([np.zeros_like(z), np.zeros_like(z), z])
    mov = ref[10:] + [0.005, 0.0, 0.0]
    assert trunk_overlap(ref, mov, 0.02) == 1.0
    half = mov.copy()
    half[::2, 0] += 0.05
    assert trunk_overlap(ref, half, 0.02) == 0.5
    assert trunk_overlap(ref, ref + [0.0, 0.0, 0.95], 0.02) == 0.0  # spans share less than 10 cm
