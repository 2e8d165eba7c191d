"""KinectFusion-style capture: a short sweep of noisy frames fused in Open3D's ScalableTSDFVolume.

Open3D's tensor ``VoxelBlockGrid`` (hashed voxel blocks, CPU, tsdf + weight, no colour) is used: 4 mm
voxels, 16 mm truncation, depth beyond the tree (camera distance + 1 m) ignored so the room walls stay
out; surface points need the weight of 30 % of the frames. (The legacy ScalableTSDFVolume of the
open3d-cpu 0.20 wheel extracts no points, so it is not used.)
Frames use the true poses (KinectFusion's own tracking is not simulated).
"""

from __future__ import annotations

import io
from typing import Any

import numpy as np

SWEEP_DEG = 20.0
VOXEL_M = 0.004
TRUNC_M = 0.016


def ply_bytes(points: np.ndarray) -> bytes:
    """Binary little-endian PLY of (n, 3) points (float32, metres)."""
    pts = np.ascontiguousarray(points, dtype="<f4")
    header = (f"ply\nformat binary_little_endian 1.0\nelement vertex {len(pts)}\n"
              "property float x\nproperty float y\nproperty float z\nend_header\n").encode()
    buf = io.BytesIO()
    buf.write(header)
    buf.write(pts.tobytes())
    return buf.getvalue()


def fuse_sweep(tree: Any, scene: Any, azimuth_deg: float, frames: int, noise: str, seed: list[int],
               intr: Any) -> bytes:
    """Fuse ``frames`` noisy frames from azimuth_deg - 10 to + 10 deg; returns PLY bytes of the fused
    surface points in the camera frame of the central (nominal) view, metres."""
    import open3d as o3d

    from .kinect import _framing, render_depth, view_pose

    nominal = view_pose(tree, azimuth_deg, intr)
    o3c = o3d.core
    grid = o3d.t.geometry.VoxelBlockGrid(
        attr_names=("tsdf", "weight"), attr_dtypes=(o3c.float32, o3c.float32), attr_channels=(1, 1),
        voxel_size=VOXEL_M, block_resolution=8, block_count=60000, device=o3c.Device("CPU:0"))
    intrinsic = o3c.Tensor(intr.matrix, o3c.float64)
    offsets = np.linspace(-SWEEP_DEG / 2, SWEEP_DEG / 2, frames) if frames > 1 else np.zeros(1)
    target, _ = _framing(tree, intr)
    trunc_mult = TRUNC_M / VOXEL_M
    for k, off in enumerate(offsets):
        pose = view_pose(tree, azimuth_deg, intr, float(off))
        rng_seed = int(np.random.default_rng([*seed, k + 1]).integers(2**31))
        depth, _, _ = render_depth(tree, pose, noise, rng_seed, intr, scene)
        depth_max = float(np.linalg.norm(pose[:3, 3] - target)) + 1.0
        image = o3d.t.geometry.Image(o3c.Tensor(depth.astype(np.float32)))
        extrinsic = o3c.Tensor(np.linalg.inv(pose), o3c.float64)
        blocks = grid.compute_unique_block_coordinates(image, intrinsic, extrinsic, 1.0, depth_max, trunc_mult)
        grid.integrate(blocks, image, intrinsic, extrinsic, 1.0, depth_max, trunc_mult)
    min_weight = max(1.0, 0.3 * len(offsets))
    pts = grid.extract_point_cloud(weight_threshold=min_weight).point.positions.numpy().astype(np.float64)
    world_to_cam = np.linalg.inv(nominal)
    cam = pts @ world_to_cam[:3, :3].T + world_to_cam[:3, 3]
    return ply_bytes(cam)
