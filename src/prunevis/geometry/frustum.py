"""Solid conical frusta: point distances in closed form and segment (capsule axis) distances by a vectorized
golden-section search.

A frustum runs from the circle (p0, r0) to (p1, r1). A solid frustum is convex, so the distance from a point
moving along a straight segment to it is a convex function of the position; the segment query is a
golden-section search over all (segment, frustum) pairs at once, after pairs that cannot be the nearest are
dropped with bounding spheres.
"""

from __future__ import annotations

from typing import Any

import numpy as np

_GOLD = (np.sqrt(5.0) - 1.0) / 2.0
_CHUNK = 2_000_000  # pairs per block


def frustum_axes(p0: np.ndarray, p1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit axes (m, 3) and lengths (m,) metres of frusta from p0 (m, 3) to p1 (m, 3)."""
    d = p1 - p0
    length = np.linalg.norm(d, axis=1)
    e = np.where(length[:, None] > 0, d / np.maximum(length, 1e-300)[:, None], np.array([0.0, 0.0, 1.0]))
    return e, length


def point_frustum_distance(q: np.ndarray, a: np.ndarray, e: np.ndarray, length: np.ndarray, r0: np.ndarray,
                           r1: np.ndarray) -> np.ndarray:
    """Distance (metres, 0 inside) of points q (..., 3) to solid frusta, all arguments broadcasting.

    a : (..., 3) first circle centre, e : (..., 3) unit axis, length, r0, r1 : (...) metres. In the
    frustum's meridian half-plane the solid is the trapezoid (0, 0), (0, r0), (L, r1), (L, 0); the
    distance is the 2D distance of (axial x, radial rho) to it.
    """
    rel = q - a
    x = np.sum(rel * e, axis=-1)
    rho = np.sqrt(np.maximum(np.sum(rel * rel, axis=-1) - x * x, 0.0))
    cap0 = np.hypot(x, np.maximum(rho - r0, 0.0))
    cap1 = np.hypot(x - length, np.maximum(rho - r1, 0.0))
    dr = r1 - r0
    seg2 = length * length + dr * dr
    t = np.clip((x * length + (rho - r0) * dr) / seg2, 0.0, 1.0)
    side = np.hypot(x - t * length, rho - (r0 + t * dr))
    inside = (x >= 0) & (x <= length) & (rho * length <= r0 * length + dr * x)
    return np.where(inside, 0.0, np.minimum(np.minimum(cap0, cap1), side))


def segment_frustum_distance(a: np.ndarray, b: np.ndarray, p0: np.ndarray, r0: np.ndarray, p1: np.ndarray,
                             r1: np.ndarray, iterations: int = 60) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Smallest distance of straight segments a-b (k, 3 each, metres) to solid frusta (m of them).

    Returns the distance (k,) metres (0 where a segment enters a frustum), the nearest frustum (k,) (-1 when
    there are none) and the parameter t (k,) in [0, 1] of the closest point a + t (b - a).
    """
    a, b = np.asarray(a, np.float64).reshape(-1, 3), np.asarray(b, np.float64).reshape(-1, 3)
    k, m = len(a), len(r0)
    if m == 0 or k == 0:
        return np.full(k, np.inf), np.full(k, -1), np.zeros(k)
    e, length = frustum_axes(p0, p1)
    centre = 0.5 * (p0 + p1)
    sphere = np.hypot(0.5 * length, np.maximum(r0, r1))
    ab = b - a
    denom = np.maximum(np.sum(ab * ab, axis=1), 1e-300)
    pairs_s, pairs_m, pairs_t = [], [], []
    step = max(1, _CHUNK // m)
    for s in range(0, k, step):
        sa, sab, sd = a[s:s + step, None], ab[s:s + step, None], denom[s:s + step, None]
        t0 = np.clip(np.sum((centre[None] - sa) * sab, axis=-1) / sd, 0.0, 1.0)
        closest = sa + t0[..., None] * sab
        lower = np.linalg.norm(closest - centre[None], axis=-1) - sphere[None]
        upper = point_frustum_distance(closest, p0[None], e[None], length[None], r0[None], r1[None])
        cand = lower <= upper.min(axis=1, keepdims=True)
        si, mi = np.nonzero(cand)
        pairs_s.append(si + s)
        pairs_m.append(mi)
        pairs_t.append(t0[si, mi])
    ps, pm = np.concatenate(pairs_s), np.concatenate(pairs_m)
    args = (p0[pm], e[pm], length[pm], r0[pm], r1[pm])
    pa, pab = a[ps], ab[ps]

    def f(t: np.ndarray) -> np.ndarray:
        return point_frustum_distance(pa + t[:, None] * pab, *args)

    lo, hi = np.zeros(len(ps)), np.ones(len(ps))
    x1, x2 = hi - _GOLD * (hi - lo), lo + _GOLD * (hi - lo)
    f1, f2 = f(x1), f(x2)
    for _ in range(iterations):
        left = f1 <= f2  # the minimum lies in [lo, x2]
        hi = np.where(left, x2, hi)
        lo = np.where(left, lo, x1)
        x1, x2 = np.where(left, hi - _GOLD * (hi - lo), x2), np.where(left, x1, lo + _GOLD * (hi - lo))
        fresh = f(np.where(left, x1, x2))
        f1, f2 = np.where(left, fresh, f2), np.where(left, f1, fresh)
    # the ends and the sphere-closest point too (a flat or boundary minimum)
    tc = np.stack([0.5 * (lo + hi), np.zeros(len(ps)), np.ones(len(ps)), np.concatenate(pairs_t)])
    dc = np.stack([f(t) for t in tc])
    best = np.argmin(dc, axis=0)
    dist, tbest = dc[best, np.arange(len(ps))], tc[best, np.arange(len(ps))]
    order = np.lexsort((dist, ps))
    first = np.r_[True, ps[order][1:] != ps[order][:-1]]
    sel = order[first]
    out_d, out_m, out_t = np.full(k, np.inf), np.full(k, -1), np.zeros(k)
    out_d[ps[sel]], out_m[ps[sel]], out_t[ps[sel]] = dist[sel], pm[sel], tbest[sel]
    return out_d, out_m, out_t


def capsule_frustum_distance(a: np.ndarray, b: np.ndarray, radius_m: float, p0: np.ndarray, r0: np.ndarray,
                             p1: np.ndarray, r1: np.ndarray) -> np.ndarray:
    """(k,) metres between capsules (axis a-b, k segments, radius ``radius_m``) and the nearest frustum;
    negative where a capsule overlaps one."""
    return segment_frustum_distance(a, b, p0, r0, p1, r1)[0] - float(radius_m)


def closed_frustum_mesh(p0: np.ndarray, r0: np.ndarray, p1: np.ndarray, r1: np.ndarray, sides: int = 12
                        ) -> tuple[np.ndarray, np.ndarray]:
    """Closed ``sides``-gonal prisms circumscribing the frusta (p0, p1 (m, 3), r0, r1 (m,) metres): vertices
    (m * 2 * sides, 3) and faces (m * (4 * sides - 4), 3), walls and end caps. Each solid contains its
    frustum and lies within r (1 / cos(pi / sides) - 1) of it (3.5 % of the radius at 12 sides)."""
    from ..model.frustum import frustum_modules

    grow = 1.0 / np.cos(np.pi / sides)
    verts, walls = frustum_modules(p0, np.asarray(r0) * grow, p1, np.asarray(r1) * grow, sides)
    k = np.arange(1, sides - 1)
    fan = np.concatenate([np.stack([np.zeros_like(k), k + 1, k], 1),  # first ring, facing back
                          np.stack([np.zeros_like(k), k, k + 1], 1) + sides])  # second ring
    caps = (fan[None] + (np.arange(len(np.atleast_1d(r0))) * 2 * sides)[:, None, None]).reshape(-1, 3)
    return verts, np.concatenate([walls.astype(np.int64), caps])


class FrustumParts:
    """Frusta grouped into parts (``part`` (m,) int in [0, n_parts)): capped point distances per part.

    p0, p1 (m, 3), r0, r1 (m,) metres. Distances are measured on a BVH per part (``MeshParts``) of the
    closed 12-sided prisms circumscribing the frusta: within 3.5 % of a frustum's radius of the distance to
    the frusta, and below it outside the prisms (so a path that keeps R from the prisms keeps R from the
    frusta). Whether a point lies inside is decided exactly (the closed form,
    candidates from a KD-tree of frustum centres).
    """

    SIDES = 12

    def __init__(self, p0: np.ndarray, r0: np.ndarray, p1: np.ndarray, r1: np.ndarray, part: np.ndarray,
                 n_parts: int) -> None:
        from .mesh import MeshParts

        self.p0, self.p1 = np.asarray(p0, np.float64).reshape(-1, 3), np.asarray(p1, np.float64).reshape(-1, 3)
        self.r0, self.r1 = np.asarray(r0, np.float64).reshape(-1), np.asarray(r1, np.float64).reshape(-1)
        self.part = np.asarray(part, np.int64).reshape(-1)
        self.n_parts = int(n_parts)
        self.e, self.length = frustum_axes(self.p0, self.p1)
        self.centre = 0.5 * (self.p0 + self.p1)
        self.sphere = np.hypot(0.5 * self.length, np.maximum(self.r0, self.r1))
        meshes = []
        for k in range(self.n_parts):
            rows = np.flatnonzero(self.part == k)
            meshes.append(closed_frustum_mesh(self.p0[rows], self.r0[rows], self.p1[rows], self.r1[rows],
                                              self.SIDES) if len(rows) else (np.zeros((0, 3)), np.zeros((0, 3))))
        self.meshes = MeshParts(meshes)
        self._buckets: Any = None

    def box_distances(self, points: np.ndarray) -> np.ndarray:
        """(n, n_parts) metres: lower bounds on the distances of points (n, 3) to each part's frusta."""
        return self.meshes.box_distances(points)

    def distances(self, points: np.ndarray, horizon_m: float, mask: np.ndarray | None = None) -> np.ndarray:
        """(n, n_parts) metres: min(distance of each point (n, 3) to each part's frusta, ``horizon_m``);
        the pairs measured as ``MeshParts.distances`` says."""
        return self.meshes.distances(points, horizon_m, mask)

    def pair_distances(self, points: np.ndarray, parts: np.ndarray, horizon_m: float) -> np.ndarray:
        """(n,) metres: min(distance of each point (n, 3) to the frusta of part ``parts`` (n,), ``horizon_m``)."""
        return self.meshes.pair_distances(points, parts, horizon_m)

    def _candidates(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(point, frustum) index pairs (each (q,)) whose frustum's bounding sphere holds the point: KD-trees
        of the centres, one per bucket of sphere radii within a factor 2 (so a few large trunk modules do not
        widen the search for the many small shoots), against a KD-tree of the points."""
        from scipy.spatial import cKDTree

        if self._buckets is None:
            grade = np.floor(np.log2(np.maximum(self.sphere, 1e-6) / max(float(self.sphere.min()), 1e-6)))
            self._buckets = [(cKDTree(self.centre[rows]), rows, float(self.sphere[rows].max()))
                             for rows in (np.flatnonzero(grade == g) for g in np.unique(grade))]
        queries = cKDTree(points)
        pairs_p, pairs_m = [], []
        for tree, rows, radius in self._buckets:
            near = queries.sparse_distance_matrix(tree, radius, output_type="ndarray")
            keep = near["v"] <= self.sphere[rows[near["j"]]]
            pairs_p.append(near["i"][keep])
            pairs_m.append(rows[near["j"][keep]])
        return np.concatenate(pairs_p).astype(np.int64), np.concatenate(pairs_m)

    def inside(self, points: np.ndarray, mask: np.ndarray | None = None) -> np.ndarray:
        """(n, n_parts) bool: points (n, 3) inside (or on) a frustum of the part; only pairs ``mask``
        (n, n_parts) bool holds (if given)."""
        points = np.asarray(points, np.float64).reshape(-1, 3)
        out = np.zeros((len(points), self.n_parts), bool)
        rows = np.arange(len(points)) if mask is None else np.flatnonzero(mask.any(axis=1))
        if len(self.r0) == 0 or len(rows) == 0:
            return out
        pi, mi = self._candidates(points[rows])
        d = point_frustum_distance(points[rows[pi]], self.p0[mi], self.e[mi], self.length[mi], self.r0[mi],
                                   self.r1[mi])
        out[rows[pi[d <= 0.0]], self.part[mi[d <= 0.0]]] = True
        return out if mask is None else out & mask
