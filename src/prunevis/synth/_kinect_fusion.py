"""Fused captures: a short sweep of noisy frames (true poses), fused by one of two methods.

``points`` (the default): point-based fusion (after Keller et al., 3DV 2013): every frame's returns,
flying pixels dropped, are back-projected with the frame's pose and averaged in ``POINT_VOXEL_M`` cubes.
Each return keeps the lateral position of its own ray, so a thin branch keeps its width.

``tsdf``: KinectFusion-style. Open3D's tensor ``VoxelBlockGrid`` (hashed voxel blocks, CPU, tsdf +
weight, no colour): 4 mm voxels, 16 mm truncation, depth beyond the tree (camera distance + 1 m)
ignored so the room walls stay out; surface points need the weight of 15 % of the frames
(``MIN_WEIGHT_FRACTION``).

Both clean each frame first as Kinect v2 drivers do before fusion (libfreenect2's edge-aware filter):
a pixel with fewer than ``SUPPORT_MIN`` of its 8 neighbours within max(``SUPPORT_M``, ``SUPPORT_REL`` x
depth) in depth is a flying pixel and is dropped (a fixed 1 cm dropped most pixels of the far, thin
branches), so mixed returns at the silhouettes do not carve the thin branches out of the volume.
(The legacy ScalableTSDFVolume of the open3d-cpu 0.20 wheel extracts no points, so it is not used.)
Frames use the true poses (KinectFusion's own tracking is not simulated). A voxel takes the depth of
the one pixel its centre projects to, so at 2-3 m, where a pixel spans 6-9 mm, branch silhouettes are
quantised to the pixel grid: on our trees the fused surface sits +-2-3 mm off per branch, which is why
``points`` is the default.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import numpy as np

from ..model.cloud_header import ply_bytes

SWEEP_DEG = 20.0
VOXEL_M = 0.004
TRUNC_M = 0.016
SUPPORT_M = 0.01
SUPPORT_MIN = 1
SUPPORT_REL = 0.01
MIN_WEIGHT_FRACTION = 0.15  # share of the frames that must see a surface point
POINT_VOXEL_M = 0.002  # point-based fusion: returns averaged in cubes of this size
RAY_RADIUS_M = 0.003  # point-based fusion: returns this close across the rays see the same surface patch


def drop_unsupported(depth: np.ndarray, tolerance_m: float | None = None, min_support: int | None = None,
                     relative: float | None = None) -> np.ndarray:
    """Copy of a depth image (h, w) metres (0 = none) without its flying pixels: pixels that have fewer
    than ``min_support`` of their 8 neighbours within max(``tolerance_m``, ``relative`` x depth) in depth
    (the tolerance grows with depth, as the noise and a pixel's footprint do)."""
    tolerance_m = SUPPORT_M if tolerance_m is None else tolerance_m
    min_support = SUPPORT_MIN if min_support is None else min_support
    relative = SUPPORT_REL if relative is None else relative
    valid = depth > 0
    tol = np.maximum(tolerance_m, relative * depth)
    pad = np.pad(np.where(valid, depth, np.nan), 1, constant_values=np.nan)
    h, w = depth.shape
    support = np.zeros(depth.shape, np.int32)
    with np.errstate(invalid="ignore"):
        for dy in (-1, 0, 1):
            for dx in (-1, 0, 1):
                if dy or dx:
                    support += np.abs(pad[1 + dy:1 + dy + h, 1 + dx:1 + dx + w] - depth) <= tol
    return np.where(valid & (support >= min_support), depth, 0.0)


def sweep_frames(tree: Any, scene: Any, azimuth_deg: float, frames: int, noise: str, seed: list[int],
                 intr: Any) -> Iterator[tuple[np.ndarray, np.ndarray, float]]:
    """The sweep's frames, azimuth_deg - 10 to + 10 deg: (camera-to-world pose (4, 4), noisy depth (h, w)
    metres without its flying pixels, the depth beyond which the room lies (m)) per frame."""
    from .kinect import _framing, render_depth, view_pose

    offsets = np.linspace(-SWEEP_DEG / 2, SWEEP_DEG / 2, frames) if frames > 1 else np.zeros(1)
    target, _ = _framing(tree, intr)
    for k, off in enumerate(offsets):
        pose = view_pose(tree, azimuth_deg, intr, float(off))
        rng_seed = int(np.random.default_rng([*seed, k + 1]).integers(2**31))
        depth, _, _ = render_depth(tree, pose, noise, rng_seed, intr, scene)
        yield pose, drop_unsupported(depth), float(np.linalg.norm(pose[:3, 3] - target)) + 1.0


def fuse_sweep(tree: Any, scene: Any, azimuth_deg: float, frames: int, noise: str, seed: list[int],
               intr: Any) -> bytes:
    """TSDF fusion of the sweep's ``frames``; PLY bytes of the fused surface points in the camera frame of
    the central (nominal) view, metres."""
    import open3d as o3d

    from .kinect import view_pose

    o3c = o3d.core
    grid = o3d.t.geometry.VoxelBlockGrid(
        attr_names=("tsdf", "weight"), attr_dtypes=(o3c.float32, o3c.float32), attr_channels=(1, 1),
        voxel_size=VOXEL_M, block_resolution=8, block_count=60000, device=o3c.Device("CPU:0"))
    intrinsic = o3c.Tensor(intr.matrix, o3c.float64)
    trunc_mult = TRUNC_M / VOXEL_M
    for pose, depth, depth_max in sweep_frames(tree, scene, azimuth_deg, frames, noise, seed, intr):
        image = o3d.t.geometry.Image(o3c.Tensor(depth.astype(np.float32)))
        extrinsic = o3c.Tensor(np.linalg.inv(pose), o3c.float64)
        blocks = grid.compute_unique_block_coordinates(image, intrinsic, extrinsic, 1.0, depth_max, trunc_mult)
        grid.integrate(blocks, image, intrinsic, extrinsic, 1.0, depth_max, trunc_mult)
    min_weight = max(1.0, MIN_WEIGHT_FRACTION * max(frames, 1))
    pts = grid.extract_point_cloud(weight_threshold=min_weight).point.positions.numpy().astype(np.float64)
    world_to_cam = np.linalg.inv(view_pose(tree, azimuth_deg, intr))
    return ply_bytes(pts @ world_to_cam[:3, :3].T + world_to_cam[:3, 3])


def fuse_points(tree: Any, scene: Any, azimuth_deg: float, frames: int, noise: str, seed: list[int],
                intr: Any) -> bytes:
    """Point-based fusion of the same sweep: every frame's returns (flying pixels dropped) back-projected
    with its pose into the nominal view's camera frame, each return's depth averaged with the returns of
    the other frames on the same surface (``ray_average``), then averaged in ``POINT_VOXEL_M`` cubes;
    PLY bytes in the nominal view's camera frame."""
    import open3d as o3d

    from ._kinect_noise import axial_sigma_m, noise_level
    from .kinect import view_pose

    world_to_cam = np.linalg.inv(view_pose(tree, azimuth_deg, intr))
    v, u = np.mgrid[0:intr.height, 0:intr.width].astype(np.float64)
    rays = np.stack([(u - intr.cx) / intr.fx, (v - intr.cy) / intr.fy, np.ones_like(u)], axis=-1)
    parts, frame_of = [], []
    for k, (pose, depth, depth_max) in enumerate(sweep_frames(tree, scene, azimuth_deg, frames, noise, seed, intr)):
        keep = (depth > 0) & (depth <= depth_max)
        to_nominal = world_to_cam @ pose
        cam = rays[keep] * depth[keep][:, None]
        parts.append(cam @ to_nominal[:3, :3].T + to_nominal[:3, 3])
        frame_of.append(np.full(len(cam), k))
    pts = np.concatenate(parts)
    sigma = noise_level(noise).sigma_scale * axial_sigma_m(pts[:, 2], np.zeros(len(pts)))
    pts = ray_average(pts, np.concatenate(frame_of), sigma)
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts))
    return ply_bytes(np.asarray(cloud.voxel_down_sample(POINT_VOXEL_M).points))


def ray_average(points: np.ndarray, frame: np.ndarray, sigma: np.ndarray) -> np.ndarray:
    """Each point (n, 3) of a camera frame (+z the viewing direction) moved along its ray to the mean
    depth of the points of other frames (``frame`` (n,)) within ``RAY_RADIUS_M`` across the rays and
    3 ``sigma`` (n,) m in depth: the returns of one surface patch seen in several frames, averaged as
    a surfel is; the lateral position of each return is kept."""
    from scipy.spatial import cKDTree

    if len(points) == 0 or not np.any(sigma > 0):
        return points
    z = points[:, 2]
    lateral = points[:, :2] / z[:, None]  # ray direction: the lateral position on the unit image plane
    scale = np.median(z)
    tree = cKDTree(lateral * scale)
    pairs = tree.query_pairs(RAY_RADIUS_M, output_type="ndarray")
    i, j = pairs[:, 0], pairs[:, 1]
    tol = 3.0 * np.maximum(sigma[i], sigma[j])
    ok = (frame[i] != frame[j]) & (np.abs(z[i] - z[j]) <= tol)
    i, j = i[ok], j[ok]
    total = z.copy()
    count = np.ones(len(z))
    np.add.at(total, i, z[j])
    np.add.at(total, j, z[i])
    np.add.at(count, i, 1.0)
    np.add.at(count, j, 1.0)
    mean_z = total / count
    return points * (mean_z / z)[:, None]


FUSION_METHODS = {"points": fuse_points, "tsdf": fuse_sweep}
