"""Certified lower bounds on the distance from straight segments (a capsule's axis) to obstacle parts.

The distance to a part's surface, capped at a horizon H, is 1-Lipschitz along a segment, so on an interval
of length h whose ends are at distances f0 and f1 the distance is at least (f0 + f1 - h) / 2. A first pass
samples every segment at spacing <= ``coarse_m``; for each part, the intervals whose bound lies more than
``tol`` below that part's smallest sample so far are split in 4 and sampled again (that part only), for
``levels`` rounds. The result is a lower bound within max(tol, coarse_m / (2 * 4**levels)) of the true
minimum (1.25 mm with the defaults: 4 cm, 3 levels) wherever that minimum is below H - coarse_m / 2; at
and beyond the horizon it reads H.
A segment that crosses a surface, or has an end inside a part, gets 0.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

_SPLIT = 4  # pieces per refined interval


class Parts(Protocol):
    def distances(self, points: np.ndarray, horizon_m: float) -> np.ndarray:
        """(n, parts) metres: min(distance of points (n, 3) to each part, horizon)."""

    def pair_distances(self, points: np.ndarray, parts: np.ndarray, horizon_m: float) -> np.ndarray:
        """(n,) metres: min(distance of each point (n, 3) to its part ``parts`` (n,), horizon)."""

    def inside(self, points: np.ndarray) -> np.ndarray:
        """(n, parts) bool: points (n, 3) inside a part (where an unsigned distance cannot tell)."""


def _bounds(f0: np.ndarray, f1: np.ndarray, h: np.ndarray, horizon: float) -> np.ndarray:
    """Lower bounds on intervals of length h whose ends are at capped distances f0, f1 (broadcasting)."""
    far = (f0 >= horizon) & (f1 >= horizon)
    return np.where(far, horizon, np.maximum(0.5 * (f0 + f1 - h), 0.0))


def segment_lower_bounds(a: np.ndarray, b: np.ndarray, parts: Parts, horizon_m: float = np.inf,
                         coarse_m: float = 0.04, levels: int = 3, tol_m: float = 0.00125) -> np.ndarray:
    """(k, p) metres: lower bounds on the smallest distance from segments a-b (k, 3 each) to each of the p
    parts of ``parts`` (capped at ``horizon_m``; see the module docstring for the accuracy)."""
    a, b = np.asarray(a, np.float64).reshape(-1, 3), np.asarray(b, np.float64).reshape(-1, 3)
    k = len(a)
    length = np.linalg.norm(b - a, axis=1)
    s = max(1, int(np.ceil(length.max(initial=0.0) / coarse_m)))
    t = np.linspace(0.0, 1.0, s + 1)
    pts = a[:, None] + t[None, :, None] * (b - a)[:, None]
    f = parts.distances(pts.reshape(-1, 3), horizon_m)
    n_parts = f.shape[1]
    if k == 0 or n_parts == 0:
        return np.full((k, n_parts), horizon_m)
    f = f.reshape(k, s + 1, n_parts)
    lb = _bounds(f[:, :-1], f[:, 1:], (length / s)[:, None, None], horizon_m)  # (k, s, p)
    fmin = f.min(axis=1)  # (k, p): the smallest sample so far
    open_ = lb < fmin[:, None] - tol_m  # intervals that may hide a minimum below the samples
    result = np.where(open_, np.inf, lb).min(axis=1)
    ki, si, pi = np.nonzero(open_)
    t0, dt = si / s, np.full(len(ki), 1.0 / s)
    g0, g1 = f[ki, si, pi], f[ki, si + 1, pi]
    q = np.linspace(0.0, 1.0, _SPLIT + 1)
    for level in range(levels):
        if not len(ki):
            break
        tt = t0[:, None] + dt[:, None] * q[None]  # (r, SPLIT + 1) segment parameters of the pieces' ends
        sub = a[ki, None] + tt[..., None] * (b - a)[ki, None]
        inner = parts.pair_distances(sub[:, 1:-1].reshape(-1, 3), np.repeat(pi, _SPLIT - 1), horizon_m)
        g = np.concatenate([g0[:, None], inner.reshape(len(ki), _SPLIT - 1), g1[:, None]], axis=1)
        piece = _bounds(g[:, :-1], g[:, 1:], (length[ki] * dt / _SPLIT)[:, None], horizon_m)  # (r, SPLIT)
        np.minimum.at(fmin, (ki, pi), g.min(axis=1))
        still = piece < fmin[ki, pi][:, None] - tol_m
        if level == levels - 1:
            still[:] = False
        np.minimum.at(result, (ki, pi), np.where(still, np.inf, piece).min(axis=1))
        r, j = np.nonzero(still)
        ki, pi, dt = ki[r], pi[r], dt[r] / _SPLIT
        t0 = t0[r] + j * dt
        g0, g1 = g[r, j], g[r, j + 1]
    # a segment with an end inside a part meets it (a segment wholly inside never crosses the surface)
    ends = parts.inside(np.concatenate([a, b])).reshape(2, k, n_parts).any(axis=0)
    return np.where(ends, 0.0, np.minimum(result, horizon_m))


def capsule_mesh_distance(a: np.ndarray, b: np.ndarray, radius_m: float, vertices: np.ndarray,
                          faces: np.ndarray) -> np.ndarray:
    """(k,) metres between capsules (axis a-b, k segments of 3-vectors, radius ``radius_m``) and a triangle
    mesh (vertices (n, 3) metres, faces (m, 3)): a lower bound within 1.25 mm, negative on overlap."""
    from .mesh import MeshParts

    return segment_lower_bounds(a, b, MeshParts([(vertices, faces)]))[:, 0] - float(radius_m)
