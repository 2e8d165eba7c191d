"""Triangle-mesh parts: capped point distances per part, each part on its own BVH (Open3D's
RaycastingScene, built on first use), with bounding boxes to skip parts beyond the horizon."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np


def point_box_distance(points: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """(n, p) metres from points (n, 3) to axis-aligned boxes lo, hi (p, 3) (0 inside)."""
    gap = np.maximum(lo[None] - points[:, None], 0.0) + np.maximum(points[:, None] - hi[None], 0.0)
    return np.sqrt(np.einsum("npk,npk->np", gap, gap))


class MeshParts:
    """Triangle meshes as parts: ``meshes`` is a sequence of (vertices (n, 3) metres, faces (m, 3) int).
    ``vertex_cull``: skip points whose nearest vertex (a KD-tree) shows the surface beyond the horizon; a
    KD query costs about as much as a BVH one, so it pays only where it skips many (on TreeViz tree1 it
    saved time on the part meshes and cost time on the prisms of a 10^4-frustum obstacle model)."""

    def __init__(self, meshes: Sequence[tuple[np.ndarray, np.ndarray]], vertex_cull: bool = True) -> None:
        self.meshes = [(np.asarray(v, np.float64).reshape(-1, 3), np.asarray(f, np.int64).reshape(-1, 3))
                       for v, f in meshes]
        self.n_parts = len(self.meshes)
        empty = np.array([np.inf] * 3), np.array([-np.inf] * 3)
        bounds = [(v.min(axis=0), v.max(axis=0)) if len(f) else empty for v, f in self.meshes]
        self.lo = np.array([b[0] for b in bounds]).reshape(-1, 3)
        self.hi = np.array([b[1] for b in bounds]).reshape(-1, 3)
        self._scenes: dict[int, tuple[Any, np.ndarray]] = {}
        self.vertex_cull = vertex_cull
        self._vertex_trees: dict[int, Any] = {}
        # every surface point lies within its triangle's longest edge / sqrt(3) of one of its vertices
        self.reach = np.array([float(np.linalg.norm(v[f] - v[np.roll(f, 1, axis=1)], axis=2).max()) / np.sqrt(3.0)
                               if len(f) else 0.0 for v, f in self.meshes])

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
        return point_box_distance(np.asarray(points, np.float64).reshape(-1, 3), self.lo, self.hi)

    def distances(self, points: np.ndarray, horizon_m: float, mask: np.ndarray | None = None) -> np.ndarray:
        """(n, n_parts) metres: min(distance of each point (n, 3) to each part's surface, ``horizon_m``);
        only points whose distance to a part's bounding box is under the horizon, and pairs ``mask``
        (n, n_parts) bool holds (if given), are measured; the others read the horizon."""
        points = np.asarray(points, np.float64).reshape(-1, 3)
        out = np.full((len(points), self.n_parts), float(horizon_m))
        if len(points) == 0 or self.n_parts == 0:
            return out
        near = point_box_distance(points, self.lo, self.hi) < horizon_m
        if mask is not None:
            near &= mask
        for part in np.flatnonzero(near.any(axis=0)):
            rows = np.flatnonzero(near[:, part])
            if self.vertex_cull:
                rows = rows[self._vertex_bound(int(part), points[rows], horizon_m) < horizon_m]
            out[rows, part] = np.minimum(self.part_distance(int(part), points[rows]), horizon_m)
        return out

    def _vertex_bound(self, part: int, points: np.ndarray, horizon_m: float) -> np.ndarray:
        """(n,) metres: a lower bound on the distance to the part's surface, from its nearest vertex (a
        KD-tree, built on first use): distance to that vertex minus the part's ``reach``."""
        if part not in self._vertex_trees:
            from scipy.spatial import cKDTree

            self._vertex_trees[part] = cKDTree(self.meshes[part][0])
        d, _ = self._vertex_trees[part].query(points, distance_upper_bound=horizon_m + self.reach[part])
        return np.asarray(d) - self.reach[part]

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
        for part in np.unique(parts):
            rows = np.flatnonzero(parts == part)
            out[rows] = np.minimum(self.part_distance(int(part), points[rows]), horizon_m)
        return out

    def brute_distances(self, points: np.ndarray) -> np.ndarray:
        """(n, n_parts) metres: every point measured against every part, no culling (a baseline)."""
        points = np.asarray(points, np.float64).reshape(-1, 3)
        return np.stack([self.part_distance(p, points) for p in range(self.n_parts)], axis=1) \
            if self.n_parts else np.zeros((len(points), 0))
