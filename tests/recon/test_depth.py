"""Cleaning and levelling a view: floor, walls, flying pixels."""

from __future__ import annotations

import numpy as np

from prunevis.recon.config import ReconConfig
from prunevis.recon.depth import SORTED_VOXELS_ABOVE, level_cloud, remove_walls, voxel_means


def _scene(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A floor (z = 0), a wall (y = 2) and a dense trunk-like cylinder (r 3.5 cm, 2 m) at the origin."""
    floor = np.column_stack([rng.uniform(-1.5, 1.5, 20000), rng.uniform(-1.5, 2.0, 20000), np.zeros(20000)])
    wall = np.column_stack([rng.uniform(-1.5, 1.5, 15000), np.full(15000, 2.0), rng.uniform(0, 2.0, 15000)])
    t = rng.uniform(-np.pi, 0, 12000)  # the half a camera on -y sees
    trunk = np.column_stack([0.035 * np.cos(t), 0.035 * np.sin(t), rng.uniform(0.0, 2.0, 12000)])
    pts = np.concatenate([floor, wall, trunk]) + rng.normal(0, 0.001, (47000, 3))
    return pts, trunk


def test_walls_go_and_a_dense_trunk_stays() -> None:
    rng = np.random.default_rng(0)
    pts, trunk = _scene(rng)
    above = pts[pts[:, 2] > 0.02]
    for seed in range(4):  # whatever plane RANSAC draws first
        kept = remove_walls(above, ReconConfig(seed=seed))
        assert np.sum(kept[:, 1] > 1.9) < 50
        assert np.sum(np.hypot(kept[:, 0], kept[:, 1]) < 0.05) > 0.95 * np.sum(trunk[:, 2] > 0.02)


def test_a_tilted_floor_is_levelled_to_z0_without_a_pose() -> None:
    rng = np.random.default_rng(1)
    pts, _ = _scene(rng)
    angle = np.radians(8.0)
    tilt = np.array([[1, 0, 0], [0, np.cos(angle), -np.sin(angle)], [0, np.sin(angle), np.cos(angle)]])
    moved = pts @ tilt.T + [0.1, 0.2, 0.7]
    lv = level_cloud(moved, None, np.eye(3), ReconConfig())
    assert lv.floor_found and lv.ground_z == 0.0
    assert lv.points[:, 2].min() > 0.015  # floor and below removed
    top = lv.points[np.argmax(lv.points[:, 2])]
    assert abs(top[2] - 2.0) < 0.02  # heights measured from the floor


def test_large_clouds_get_the_same_voxel_means_as_open3d() -> None:
    """Above SORTED_VOXELS_ABOVE points the means come from a sort of voxel keys: the same points as Open3D's
    voxel_down_sample gives (to the bit), at UTM-sized coordinates too; only their order differs."""
    import open3d as o3d

    rng = np.random.default_rng(3)
    pts, _ = _scene(rng)
    pts = np.concatenate([pts, pts + 0.0004, pts - 0.0011])  # voxels holding several points
    assert len(pts) > SORTED_VOXELS_ABOVE
    for offset in (np.zeros(3), np.array([512_000.0, 5_400_000.0, 120.0])):
        cloud = pts + offset
        origin = cloud.min(axis=0)
        ref = np.asarray(o3d.geometry.PointCloud(o3d.utility.Vector3dVector(cloud - origin))
                         .voxel_down_sample(0.003).points) + origin
        ours = voxel_means(cloud, 0.003)
        assert len(ours) == len(ref) < len(cloud)
        assert np.array_equal(ours[np.lexsort(ours.T)], ref[np.lexsort(ref.T)])
