"""Depth images to clean, levelled point clouds: background, flying pixels and the floor removed."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .config import ReconConfig
from .graph import column_max, column_min


@dataclass(frozen=True, eq=False)
class LevelledCloud:
    """points : (n, 3) metres, +z up (the world frame when the view had a pose); ground_z : metres;
    floor_found : whether a floor plane was detected (else ground_z is the lowest points' height)."""

    points: np.ndarray
    ground_z: float
    floor_found: bool
    transform: np.ndarray  # (4, 4) from the view's input frame to this frame


def depth_to_points(depth: np.ndarray, intrinsics: dict[str, float]) -> np.ndarray:
    """Back-project a depth image. depth : (h, w) metres (0 = none) -> (n, 3) camera frame, metres
    (x right, y down, z forward), one point per valid pixel in row-major order."""
    v, u = np.nonzero(depth > 0)
    z = depth[v, u]
    x = (u - intrinsics["cx"]) / intrinsics["fx"] * z
    y = (v - intrinsics["cy"]) / intrinsics["fy"] * z
    return np.column_stack([x, y, z])


def clip_range(points: np.ndarray, cfg: ReconConfig) -> np.ndarray:
    """Drop points whose camera depth (z) is outside [min_depth_m, max_depth_m]: the background."""
    z = points[:, 2]
    return points[(z >= cfg.min_depth_m) & (z <= cfg.max_depth_m)]


SORTED_VOXELS_ABOVE = 100_000  # points: from here a sort of voxel keys is quicker than Open3D's hash grid


def voxel_means(points: np.ndarray, voxel_m: float) -> np.ndarray:
    """One point, the mean, per occupied ``voxel_m`` cube of points (n, 3): (m, 3), about the cloud's own
    corner so UTM-sized coordinates keep their millimetres. Open3D's grid (cubes from the least corner less
    half a voxel; sums in input order). Up to ``SORTED_VOXELS_ABOVE`` points Open3D's ``voxel_down_sample``
    (in its hash order); above, the same means from a sort of voxel keys, ordered by voxel (x, then y, then z),
    four times as fast at 300k points."""
    origin = column_min(points) if len(points) else np.zeros(3)
    local = points - origin
    if len(points) <= SORTED_VOXELS_ABOVE:
        import open3d as o3d

        cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(local))
        return np.asarray(cloud.voxel_down_sample(voxel_m).points) + origin
    cell = np.floor((local + 0.5 * voxel_m) / voxel_m).astype(np.int64)
    dims = column_max(cell) + 1
    if float(dims[0]) * float(dims[1]) * float(dims[2]) < 2.0**62:
        _, inv = np.unique((cell[:, 0] * dims[1] + cell[:, 1]) * dims[2] + cell[:, 2], return_inverse=True)
    else:  # too many cells for one int64 key
        _, inv = np.unique(cell, axis=0, return_inverse=True)
    del cell
    inv = inv.ravel()
    count = np.bincount(inv)
    return np.column_stack([np.bincount(inv, weights=local[:, k]) / count for k in range(3)]) + origin


def thin(points: np.ndarray, voxel_m: float, max_points: int | None = None) -> np.ndarray:
    """Voxel-thin (n, 3) points to one (the mean) per ``voxel_m`` cube; where more than ``max_points``
    remain, the voxel grows with the cloud (a surface's voxel count falls as 1/size^2) until they fit."""
    if len(points) == 0 or voxel_m <= 0:
        return points
    out = voxel_means(points, voxel_m)
    while max_points is not None and len(out) > max_points:
        voxel_m *= 1.05 * np.sqrt(len(out) / max_points)
        out = voxel_means(points, voxel_m)
    return out


def denoise(points: np.ndarray, cfg: ReconConfig, std: float | None = None) -> np.ndarray:
    """Drop statistical outliers (flying pixels): points whose mean distance to their
    ``outlier_neighbors`` nearest neighbours exceeds the mean by ``outlier_std`` deviations."""
    import open3d as o3d

    if len(points) <= cfg.outlier_neighbors + 1:
        return points
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    cloud, _ = cloud.remove_statistical_outlier(cfg.outlier_neighbors, std or cfg.outlier_std)
    return np.asarray(cloud.points)


def thin_and_denoise(points: np.ndarray, cfg: ReconConfig, std: float | None = None) -> np.ndarray:
    """``thin`` to ``voxel_m`` then ``denoise``. (n, 3) -> (m, 3)."""
    return denoise(thin(points, cfg.voxel_m), cfg, std)


def _occupancy(points: np.ndarray, normal: np.ndarray, cell: float = 0.05, min_size: float = 1.0) -> float:
    """Fraction of the 5 cm cells inside the 2-98 % extent of points (n, 3) projected on their plane
    that hold a point: near 1 for a wall, small for branches that happen to lie in one plane; 0 when
    the extent is under ``min_size`` metres either way (a trunk is dense but narrow)."""
    u = np.cross(normal, [0.0, 0.0, 1.0])
    u = u / max(float(np.linalg.norm(u)), 1e-9)
    v = np.cross(normal, u)
    uv = np.column_stack([points @ u, points @ v])
    lo, hi = np.percentile(uv, 2, axis=0), np.percentile(uv, 98, axis=0)
    if np.min(hi - lo) < min_size:
        return 0.0  # a strip (a trunk seen edge-on), not a wall
    inside = uv[np.all((uv >= lo) & (uv <= hi), axis=1)]
    shape = np.maximum(np.ceil((hi - lo) / cell).astype(int), 1)
    cells = np.unique(np.minimum(((inside - lo) / cell).astype(int), shape - 1), axis=0)
    return len(cells) / float(np.prod(shape))


def remove_walls(points: np.ndarray, cfg: ReconConfig) -> np.ndarray:
    """Drop large near-vertical planes (room walls, a backdrop): RANSAC planes with normal within
    ``wall_tilt_deg`` of horizontal holding at least ``wall_min_fraction`` of the points and covering
    their extent (at least 1 m each way) densely (``_occupancy`` >= 0.5), up to four."""
    import open3d as o3d

    o3d.utility.random.seed(cfg.seed)
    rest = points
    for _ in range(4):
        if len(rest) < 200:
            break
        cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(rest))
        plane, inliers = cloud.segment_plane(cfg.floor_distance_m, 3, 200)
        normal = np.asarray(plane[:3]) / np.linalg.norm(plane[:3])
        if len(inliers) < cfg.wall_min_fraction * len(points) or abs(normal[2]) > np.sin(np.radians(cfg.wall_tilt_deg)):
            break
        if _occupancy(rest[np.asarray(inliers)], normal) < 0.5:
            break  # a sparse plane of lines: the trunk and branches that happen to lie in one plane
        keep = np.ones(len(rest), bool)
        keep[np.asarray(inliers)] = False
        rest = rest[keep]
    return rest


def _rotation_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(3, 3) rotation taking unit vector a to unit vector b (Rodrigues)."""
    v = np.cross(a, b)
    c = float(np.dot(a, b))
    if np.linalg.norm(v) < 1e-12:
        if c > 0:
            return np.eye(3)
        axis = np.eye(3)[int(np.argmin(np.abs(a)))]
        axis = axis - a * np.dot(axis, a)
        axis /= np.linalg.norm(axis)
        return 2 * np.outer(axis, axis) - np.eye(3)
    k = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + k + k @ k / (1 + c)


def find_floor(points: np.ndarray, cfg: ReconConfig) -> tuple[np.ndarray, float] | None:
    """The floor: a RANSAC plane (Open3D, seeded) with normal within ``floor_tilt_deg`` of +z holding at
    least 5 % of the points, among the three largest planes. Returns (unit normal (3,) pointing up,
    offset d with n . p + d = 0) or None."""
    import open3d as o3d

    o3d.utility.random.seed(cfg.seed)
    rest = points
    for _ in range(3):
        if len(rest) < 100:
            return None
        cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(rest))
        plane, inliers = cloud.segment_plane(cfg.floor_distance_m / 2, 3, 300)
        normal, d = np.asarray(plane[:3], dtype=np.float64), float(plane[3])
        scale = np.linalg.norm(normal)
        normal, d = normal / scale, d / scale
        if normal[2] < 0:
            normal, d = -normal, -d
        if len(inliers) < 0.05 * len(points):
            return None
        if np.degrees(np.arccos(min(1.0, normal[2]))) <= cfg.floor_tilt_deg:
            # the floor is below the tree: most points lie above the plane
            if np.mean(points @ normal + d > 0) > 0.5:
                return normal, d
        keep = np.ones(len(rest), bool)
        keep[np.asarray(inliers)] = False
        rest = rest[keep]
    return None


def level_cloud(points: np.ndarray, pose: np.ndarray | None, up: np.ndarray, cfg: ReconConfig) -> LevelledCloud:
    """Camera-frame points (n, 3) to a levelled frame with the floor removed.

    With a pose the frame is the world frame (pose: camera-to-world). Without one the points are
    rotated by ``up`` (3, 3), then levelled on the floor plane when one is found (floor at z = 0).
    Then walls are removed (``remove_walls``) and flying pixels (``denoise``).
    """
    transform = np.eye(4)
    if pose is not None:
        transform = pose.copy()
    else:
        transform[:3, :3] = up
    pts = points @ transform[:3, :3].T + transform[:3, 3]
    floor = find_floor(pts, cfg)
    if floor is None:
        ground = float(np.percentile(pts[:, 2], 0.5)) if len(pts) else 0.0
        return LevelledCloud(denoise(remove_walls(pts, cfg), cfg), ground, False, transform)
    normal, d = floor
    if pose is None:
        level = np.eye(4)
        level[:3, :3] = _rotation_between(normal, np.array([0.0, 0.0, 1.0]))
        level[2, 3] = d  # plane n.p + d = 0 goes to z = 0
        transform = level @ transform
        pts = points @ transform[:3, :3].T + transform[:3, 3]
        height = pts[:, 2]
        ground = 0.0
    else:
        height = pts @ normal + d
        ground = float(np.median(pts[np.abs(height) < cfg.floor_distance_m, 2])) if np.any(
            np.abs(height) < cfg.floor_distance_m) else float(-d / max(normal[2], 1e-9))
    keep = height > cfg.floor_distance_m
    return LevelledCloud(denoise(remove_walls(pts[keep], cfg), cfg), ground, True, transform)
