"""Triangle-mesh parts: capped point distances per part, each part on its own BVH (Open3D's
RaycastingScene, built on first use), with bounding boxes to skip parts beyond the horizon."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np


def point_box_distance(points: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """(n, p) metres from points (n, 3) to axis-aligned boxes lo, hi (p, 3) (0 inside; inf to an empty box,
    lo = inf, hi = -inf)."""
    total = np.zeros((len(points), len(lo)))
    for axis in range(3):
        x = points[:, axis:axis + 1]
        gap = np.maximum(np.maximum(lo[None, :, axis] - x, x - hi[None, :, axis]), 0.0)
        total += gap * gap
    return np.sqrt(total)


class MeshParts:
    """Triangle meshes as parts: ``meshes`` is a sequence of (vertices (n, 3) metres, faces (m, 3) int).
    Beyond the bounding-box test there is no further culling: a KD query for the nearest vertex costs about
    as much as the BVH's distance query (TreeViz tree1, in bench_access's workloads)."""

    def __init__(self, meshes: Sequence[tuple[np.ndarray, np.ndarray]]) -> None:
        self.meshes = [(np.asarray(v, np.float64).reshape(-1, 3), np.asarray(f, np.int64).reshape(-1, 3))
                       for v, f in meshes]
        self.n_parts = len(self.meshes)
        empty = np.array([np.inf] * 3), np.array([-np.inf] * 3)
        bounds = [(v.min(axis=0), v.max(axis=0)) if len(f) else empty for v, f in self.meshes]
        self.lo = np.array([b[0] for b in bounds]).reshape(-1, 3)
        self.hi = np.array([b[1] for b in bounds]).reshape(-1, 3)
        self.filled = np.flatnonzero([len(f) > 0 for _, f in self.meshes])  # parts with triangles
        self._scenes: dict[int, tuple[Any, np.ndarray]] = {}

    def _scene(self, part: int) -> tuple[Any, np.ndarray]:
        """The part's RaycastingScene and the origin its float32 vertices are relative to."""
        if part not in self._scenes:
            import open3d as o3d

            v, f = self.meshes[part]
            origin = 0.5 * (self.lo[part] + self.hi[part])
            scene = o3d.t.geometry.RaycastingScene()
            scene.add_triangles(o3d.core.Tensor.from_numpy(np.ascontiguousarray(v - origin, np.float32)),
                                o3d.core.Tensor.from_numpy(np.ascontiguousarray(f, np.uint32)))
            self._scenes[part] = (scene, origin)
        return self._scenes[part]

    def part_distance(self, part: int, points: np.ndarray) -> np.ndarray:
        """(n,) metres: unsigned distance of points (n, 3) to the surface of mesh ``part`` (exact, float32)."""
        import open3d as o3d

        points = np.asarray(points, np.float64).reshape(-1, 3)
        if len(points) == 0 or len(self.meshes[part][1]) == 0:
            return np.full(len(points), np.inf)
        scene, origin = self._scene(part)
        q = o3d.core.Tensor.from_numpy(np.ascontiguousarray(points - origin, np.float32))
        return scene.compute_distance(q).numpy().astype(np.float64)

    def box_distances(self, points: np.ndarray) -> np.ndarray:
        """(n, n_parts) metres: distances of points (n, 3) to the parts' bounding boxes (lower bounds)."""
        points = np.asarray(points, np.float64).reshape(-1, 3)
        out = np.full((len(points), self.n_parts), np.inf)
        out[:, self.filled] = point_box_distance(points, self.lo[self.filled], self.hi[self.filled])
        return out

    def distances(self, points: np.ndarray, horizon_m: float, mask: np.ndarray | None = None) -> np.ndarray:
        """(n, n_parts) metres: min(distance of each point (n, 3) to each part's surface, ``horizon_m``);
        measured for the pairs ``mask`` (n, n_parts) bool holds (the caller's culling, e.g. by
        ``box_distances``), or without it, those whose bounding box is under the horizon; others read it."""
        points = np.asarray(points, np.float64).reshape(-1, 3)
        out = np.full((len(points), self.n_parts), float(horizon_m))
        if len(points) == 0 or self.n_parts == 0:
            return out
        cols = self.filled
        if mask is None:
            near = point_box_distance(points, self.lo[cols], self.hi[cols]) < horizon_m
        else:
            near = mask[:, cols]
        for j in np.flatnonzero(near.any(axis=0)):
            part = cols[j]
            rows = np.flatnonzero(near[:, j])
            out[rows, part] = np.minimum(self.part_distance(int(part), points[rows]), horizon_m)
        return out

    def inside(self, points: np.ndarray, mask: np.ndarray | None = None) -> np.ndarray:
        """(n, n_parts) bool: points (n, 3) inside a part's mesh (majority of 3 ray-parity votes, so a mesh
        with small holes still holds its inside); only pairs ``mask`` (n, n_parts) holds (if given)."""
        import open3d as o3d

        points = np.asarray(points, np.float64).reshape(-1, 3)
        out = np.zeros((len(points), self.n_parts), bool)
        p = points[:, None]
        box: np.ndarray = np.all(p >= self.lo[None], axis=2) & np.all(p <= self.hi[None], axis=2)
        if mask is not None:
            box &= mask
        for part in np.flatnonzero(box.any(axis=0)):
            rows = np.flatnonzero(box[:, part])
            scene, origin = self._scene(int(part))
            q = o3d.core.Tensor.from_numpy(np.ascontiguousarray(points[rows] - origin, np.float32))
            out[rows, part] = scene.compute_occupancy(q, nsamples=3).numpy() > 0.5
        return out

    def pair_distances(self, points: np.ndarray, parts: np.ndarray, horizon_m: float) -> np.ndarray:
        """(n,) metres: min(distance of each point (n, 3) to the part ``parts`` (n,) names, ``horizon_m``)."""
        points = np.asarray(points, np.float64).reshape(-1, 3)
        out = np.full(len(points), float(horizon_m))
        for part in np.intersect1d(parts, self.filled):  # an empty part reads the horizon
            rows = np.flatnonzero(parts == part)
            out[rows] = np.minimum(self.part_distance(int(part), points[rows]), horizon_m)
        return out

    def brute_distances(self, points: np.ndarray) -> np.ndarray:
        """(n, n_parts) metres: every point measured against every part, no culling (a baseline)."""
        points = np.asarray(points, np.float64).reshape(-1, 3)
        return np.stack([self.part_distance(p, points) for p in range(self.n_parts)], axis=1) \
            if self.n_parts else np.zeros((len(points), 0))
