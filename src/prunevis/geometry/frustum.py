"""Solid conical frusta: point distances in closed form and segment (capsule axis) distances by a vectorized
golden-section search.

A frustum runs from the circle (p0, r0) to (p1, r1). A solid frustum is convex, so the distance from a point
moving along a straight segment to it is a convex function of the position; the segment query is a
golden-section search over all (segment, frustum) pairs at once, after pairs that cannot be the nearest are
dropped with bounding spheres.
"""

from __future__ import annotations

import itertools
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


class FrustumParts:
    """Frusta grouped into parts (``part`` (m,) int in [0, n_parts)): capped point distances per part.

    p0, p1 (m, 3), r0, r1 (m,) metres. Each part keeps a KD-tree of its frustum centres (built on first
    use); a point is measured against its K nearest centres, which is exact once the K-th centre is farther
    than the best distance plus the part's largest bounding sphere (else, or beyond K, every frustum whose
    sphere comes within the horizon is measured).
    """

    K = 8

    def __init__(self, p0: np.ndarray, r0: np.ndarray, p1: np.ndarray, r1: np.ndarray, part: np.ndarray,
                 n_parts: int) -> None:
        self.p0, self.p1 = np.asarray(p0, np.float64).reshape(-1, 3), np.asarray(p1, np.float64).reshape(-1, 3)
        self.r0, self.r1 = np.asarray(r0, np.float64).reshape(-1), np.asarray(r1, np.float64).reshape(-1)
        self.part = np.asarray(part, np.int64).reshape(-1)
        self.n_parts = int(n_parts)
        self.e, self.length = frustum_axes(self.p0, self.p1)
        self.centre = 0.5 * (self.p0 + self.p1)
        self.sphere = np.hypot(0.5 * self.length, np.maximum(self.r0, self.r1))
        self.members = [np.flatnonzero(self.part == k) for k in range(self.n_parts)]
        self.reach = np.array([self.sphere[m].max() if len(m) else 0.0 for m in self.members])
        big = np.array([np.inf] * 3)
        self.lo = np.array([(self.centre[m] - self.sphere[m, None]).min(0) if len(m) else big
                            for m in self.members]).reshape(-1, 3)
        self.hi = np.array([(self.centre[m] + self.sphere[m, None]).max(0) if len(m) else -big
                            for m in self.members]).reshape(-1, 3)
        self._trees: dict[int, Any] = {}

    def _measure(self, q: np.ndarray, mi: np.ndarray) -> np.ndarray:
        return point_frustum_distance(q, self.p0[mi], self.e[mi], self.length[mi], self.r0[mi], self.r1[mi])

    def part_distance(self, k: int, points: np.ndarray, horizon_m: float) -> np.ndarray:
        """(n,) metres: min(distance of points (n, 3) to the frusta of part ``k``, ``horizon_m``), exact."""
        members = self.members[k]
        out = np.full(len(points), float(horizon_m))
        if len(members) == 0 or len(points) == 0:
            return out
        if k not in self._trees:
            from scipy.spatial import cKDTree

            self._trees[k] = cKDTree(self.centre[members])
        tree, bound = self._trees[k], horizon_m + self.reach[k]
        kk = min(self.K, len(members))
        dc, j = tree.query(points, k=kk, distance_upper_bound=bound)
        dc, j = dc.reshape(len(points), kk), j.reshape(len(points), kk)
        found = j < len(members)
        mi = members[np.where(found, j, 0)]
        d = np.where(found, self._measure(points[:, None], mi), np.inf)
        out = np.minimum(d.min(axis=1), horizon_m)
        unsure = np.flatnonzero(np.isfinite(dc[:, -1]) & (out > dc[:, -1] - self.reach[k]))
        if len(unsure):  # more candidates than K: every frustum within reach
            lists = tree.query_ball_point(points[unsure], bound)
            counts = np.fromiter((len(x) for x in lists), np.int64, len(unsure))
            pi = np.repeat(unsure, counts)
            mj = members[np.fromiter(itertools.chain.from_iterable(lists), np.int64, int(counts.sum()))]
            np.minimum.at(out, pi, self._measure(points[pi], mj))
        return out

    def distances(self, points: np.ndarray, horizon_m: float) -> np.ndarray:
        """(n, n_parts) metres: min(distance of each point (n, 3) to each part's frusta, ``horizon_m``)."""
        from .mesh import point_box_distance

        points = np.asarray(points, np.float64).reshape(-1, 3)
        out = np.full((len(points), self.n_parts), float(horizon_m))
        if len(points) == 0:
            return out
        near = point_box_distance(points, self.lo, self.hi) < horizon_m
        for k in np.flatnonzero(near.any(axis=0)):
            rows = np.flatnonzero(near[:, k])
            out[rows, k] = self.part_distance(int(k), points[rows], horizon_m)
        return out

    def pair_distances(self, points: np.ndarray, parts: np.ndarray, horizon_m: float) -> np.ndarray:
        """(n,) metres: min(distance of each point (n, 3) to the frusta of part ``parts`` (n,), ``horizon_m``)."""
        points = np.asarray(points, np.float64).reshape(-1, 3)
        out = np.full(len(points), float(horizon_m))
        for k in np.unique(parts):
            rows = np.flatnonzero(parts == k)
            out[rows] = self.part_distance(int(k), points[rows], horizon_m)
        return out
