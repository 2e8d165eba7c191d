"""The obstacle model for a picking arm: frusta kept as parameters, and vectorized clearance queries.

Every module is a solid conical frustum from (p0, r0) to (p1, r1). A solid frustum is convex, so the
distance from a point moving along a straight arm segment to it is a convex function of the position:
the segment query is a golden-section search. The distance functions live in ``prunevis.geometry``
(shared with the tool-access check); this class keeps the model's parameters and its queries.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry.frustum import frustum_axes, segment_frustum_distance
from ..geometry.frustum import point_frustum_distance as frustum_distance

__all__ = ["ObstacleModel", "PathClearance", "frustum_distance"]

_CHUNK = 2_000_000  # point-module pairs per block


@dataclass(frozen=True, eq=False)
class ObstacleModel:
    """Frustum modules as parameters: p0, p1 (m, 3) metres; r0, r1 (m,) metres; piece (m,) int id of the
    centre-line piece each module came from; ``frame`` names the coordinate frame ("tree" or "camera")."""

    p0: np.ndarray
    r0: np.ndarray
    p1: np.ndarray
    r1: np.ndarray
    piece: np.ndarray
    frame: str = "tree"

    def __post_init__(self) -> None:
        for name, cols in (("p0", 3), ("p1", 3), ("r0", 0), ("r1", 0), ("piece", 0)):
            arr = np.asarray(getattr(self, name), np.int64 if name == "piece" else np.float64)
            arr = arr.reshape(-1, 3) if cols else arr.reshape(-1)
            object.__setattr__(self, name, arr)
        m = len(self.p0)
        if not all(len(getattr(self, k)) == m for k in ("p1", "r0", "r1", "piece")):
            raise ValueError("obstacle arrays differ in length")

    def __len__(self) -> int:
        return len(self.r0)

    def _axes(self) -> tuple[np.ndarray, np.ndarray]:
        return frustum_axes(self.p0, self.p1)

    def mesh(self, sides: int = 12) -> tuple[np.ndarray, np.ndarray]:
        """Vertices (m * 2 * sides, 3) and faces (m * 2 * sides, 3) by the paper's transformation."""
        from .modules import paper_frustum_modules

        return paper_frustum_modules(self.p0, self.r0, self.p1, self.r1, sides)

    def distance_matrix(self, points: np.ndarray) -> np.ndarray:
        """(k, m) distance of each point (k, 3) metres to each module (0 inside)."""
        points = np.asarray(points, np.float64).reshape(-1, 3)
        e, length = self._axes()
        out = np.empty((len(points), len(self)))
        step = max(1, _CHUNK // max(len(self), 1))
        for s in range(0, len(points), step):
            q = points[s:s + step, None, :]
            out[s:s + step] = frustum_distance(q, self.p0[None], e[None], length[None], self.r0[None], self.r1[None])
        return out

    def point_clearance(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Clearance (k,) metres of points (k, 3) to the nearest module (0 inside) and that module (k,).

        Exact; a KD-tree of module centres bounds the search: the 8 nearest centres give an upper bound
        u, and only modules whose bounding sphere comes within u are measured.
        """
        points = np.asarray(points, np.float64).reshape(-1, 3)
        k, m = len(points), len(self)
        if m == 0:
            return np.full(k, np.inf), np.full(k, -1)
        if m <= 256 or k == 0:
            d = self.distance_matrix(points)
            nearest = np.argmin(d, axis=1)
            return d[np.arange(k), nearest], nearest
        from scipy.spatial import cKDTree

        e, length = self._axes()
        centre = 0.5 * (self.p0 + self.p1)
        sphere = np.hypot(0.5 * length, np.maximum(self.r0, self.r1))
        tree = cKDTree(centre)
        _, near = tree.query(points, k=8)
        upper = frustum_distance(points[:, None], self.p0[near], e[near], length[near], self.r0[near],
                                 self.r1[near]).min(axis=1)
        lists = tree.query_ball_point(points, upper + sphere.max())
        counts = np.fromiter((len(x) for x in lists), np.int64, k)
        pi = np.repeat(np.arange(k), counts)
        mi = np.fromiter((j for x in lists for j in x), np.int64, int(counts.sum()))
        d = frustum_distance(points[pi], self.p0[mi], e[mi], length[mi], self.r0[mi], self.r1[mi])
        order = np.lexsort((d, pi))
        first = order[np.r_[True, pi[order][1:] != pi[order][:-1]]]
        dist, nearest = np.full(k, np.inf), np.full(k, -1)
        dist[pi[first]], nearest[pi[first]] = d[first], mi[first]
        return dist, nearest

    def segment_clearance(self, a: np.ndarray, b: np.ndarray, iterations: int = 60
                          ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Clearance of straight segments a-b (k, 3 each, metres) to the modules.

        Returns the smallest distance (k,) metres (0 where a segment enters a module), the nearest module
        (k,) and the parameter t (k,) in [0, 1] of the closest point a + t (b - a).
        """
        return segment_frustum_distance(a, b, self.p0, self.r0, self.p1, self.r1, iterations)

    def path_clearance(self, path: np.ndarray, arm_radius_m: float = 0.0) -> PathClearance:
        """Does an arm moving along the polyline ``path`` (k, 3) metres, as a tube of ``arm_radius_m``,
        hit a branch, and how close does it come?"""
        path = np.asarray(path, np.float64).reshape(-1, 3)
        if len(path) == 1:
            path = np.concatenate([path, path])
        dist, module, t = self.segment_clearance(path[:-1], path[1:])
        clear = dist - arm_radius_m
        seg = int(np.argmin(clear))
        point = path[seg] + t[seg] * (path[seg + 1] - path[seg])
        return PathClearance(float(clear[seg]), bool(clear[seg] <= 0.0), seg, int(module[seg]), point, clear)


@dataclass(frozen=True, eq=False)
class PathClearance:
    """Result of ``ObstacleModel.path_clearance``: the smallest clearance (metres, arm radius subtracted),
    whether it is a hit (<= 0), the segment and module where it happens, the closest path point (3,)
    and the clearance of every segment (k - 1,)."""

    clearance_m: float
    hit: bool
    segment: int
    module: int
    point: np.ndarray
    per_segment_m: np.ndarray
