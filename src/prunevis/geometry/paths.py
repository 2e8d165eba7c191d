"""Certified lower bounds on the distance from straight segments (a capsule's axis) to obstacle parts.

The distance to a part's surface, capped at a horizon H, is 1-Lipschitz along a segment, so on an interval
of length h whose ends are at distances f0 and f1 the distance is at least (f0 + f1 - h) / 2. A first pass
samples every segment at spacing <= ``coarse_m``; for each part, the intervals whose bound lies more than
``tol`` below that part's smallest sample so far are split in 4 and sampled again (that part only), for
``levels`` rounds. The result is a lower bound within max(tol, coarse_m / (2 * 4**levels)) of the true
minimum (1.25 mm with the defaults: 4 cm, 3 levels) wherever that minimum is below H - coarse_m / 2; at
and beyond the horizon it reads H. A segment that crosses a surface, or has an end inside a part, gets 0.
Samples whose point is H or more from a part's bounding box are not measured (they read H).

A pair's bound depends on that (segment, part) pair alone, so ``PathBounds`` works pair by pair, on demand:
a pair is unmeasured (its bound is at least its bounding-box bound less m), measured (first pass: at least
its coarse bound, the smallest over its intervals, less m; at most its smallest sample) or final. Here
m = max(tol, coarse_m / (2 * 4**levels)): every sample of an interval is at least the interval's bound, and
refinement stops on a piece once its bound is within tol of the smallest sample, or at the last level
(pieces of length h / 4**levels), so every refined bound is at least the coarse bound less m. A final bound
is the one the whole computation (``segment_lower_bounds``) gives.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

import numpy as np

_SPLIT = 4  # pieces per refined interval

UNMEASURED, MEASURED, FINAL = 0, 1, 2


class Parts(Protocol):
    def box_distances(self, points: np.ndarray) -> np.ndarray:
        """(n, parts) metres: cheap lower bounds on the distances of points (n, 3) to each part."""

    def distances(self, points: np.ndarray, horizon_m: float, mask: np.ndarray | None = None) -> np.ndarray:
        """(n, parts) metres: min(distance of points (n, 3) to each part, horizon), measured for the pairs
        ``mask`` (n, parts) bool holds (without it: those that may be under the horizon); others read it."""

    def pair_distances(self, points: np.ndarray, parts: np.ndarray, horizon_m: float) -> np.ndarray:
        """(n,) metres: min(distance of each point (n, 3) to its part ``parts`` (n,), horizon)."""

    def inside(self, points: np.ndarray, mask: np.ndarray | None = None) -> np.ndarray:
        """(n, parts) bool: points (n, 3) inside a part (where an unsigned distance cannot tell)."""


def _bounds(f0: np.ndarray, f1: np.ndarray, h: np.ndarray, horizon: float) -> np.ndarray:
    """Lower bounds on intervals of length h whose ends are at capped distances f0, f1 (broadcasting)."""
    far = (f0 >= horizon) & (f1 >= horizon)
    return np.where(far, horizon, np.maximum(0.5 * (f0 + f1 - h), 0.0))


def _refine(a: np.ndarray, ab: np.ndarray, length: np.ndarray, s: int, f: np.ndarray, ki: np.ndarray,
            si: np.ndarray, pi: np.ndarray, result: np.ndarray, fmin: np.ndarray, parts: Parts, horizon: float,
            levels: int, tol: float) -> None:
    """Refine the open coarse intervals (ki segment, si interval, pi part) of samples ``f`` (k, s + 1, p)
    into ``result`` and ``fmin`` (k, p), in place."""
    t0, dt = si / s, np.full(len(ki), 1.0 / s)
    g0, g1 = f[ki, si, pi], f[ki, si + 1, pi]
    q = np.linspace(0.0, 1.0, _SPLIT + 1)
    for level in range(levels):
        if not len(ki):
            break
        tt = t0[:, None] + dt[:, None] * q[None]  # (r, SPLIT + 1) segment parameters of the pieces' ends
        sub = a[ki, None] + tt[..., None] * ab[ki, None]
        inner = parts.pair_distances(sub[:, 1:-1].reshape(-1, 3), np.repeat(pi, _SPLIT - 1), horizon)
        g = np.concatenate([g0[:, None], inner.reshape(len(ki), _SPLIT - 1), g1[:, None]], axis=1)
        piece = _bounds(g[:, :-1], g[:, 1:], (length[ki] * dt / _SPLIT)[:, None], horizon)  # (r, SPLIT)
        np.minimum.at(fmin, (ki, pi), g.min(axis=1))
        still = piece < fmin[ki, pi][:, None] - tol
        if level == levels - 1:
            still[:] = False
        np.minimum.at(result, (ki, pi), np.where(still, np.inf, piece).min(axis=1))
        r, j = np.nonzero(still)
        ki, pi, dt = ki[r], pi[r], dt[r] / _SPLIT
        t0 = t0[r] + j * dt
        g0, g1 = g[r, j], g[r, j + 1]


class PathBounds:
    """Lower bounds on the distances from segments a-b (k, 3 each) to the p parts of ``parts``, capped at
    ``horizon_m``, worked out pair by pair when ``advance`` asks (module docstring).

    ``values`` (k, p) metres: the bound where ``stage`` (k, p) is FINAL, else a lower bound on it; ``high``
    (k, p): an upper bound on it. ``skip`` (k, p) bool: pairs not wanted (final at the horizon). The parts
    ``measured`` are measured at once (their first pass)."""

    def __init__(self, a: np.ndarray, b: np.ndarray, parts: Parts, horizon_m: float = np.inf,
                 coarse_m: float = 0.04, levels: int = 3, tol_m: float = 0.00125, *, skip: np.ndarray | None = None,
                 measured: Sequence[int] = ()) -> None:
        a, b = np.asarray(a, np.float64).reshape(-1, 3), np.asarray(b, np.float64).reshape(-1, 3)
        k, ab = len(a), b - a
        length = np.linalg.norm(ab, axis=1)
        s = max(1, int(np.ceil(length.max(initial=0.0) / coarse_m)))
        self.args = (a, ab, length, s)
        self.parts, self.horizon, self.levels, self.tol = parts, float(horizon_m), levels, tol_m
        self.h = (length / s)[:, None, None]
        self.points = a[:, None] + np.linspace(0.0, 1.0, s + 1)[None, :, None] * ab[:, None]  # (k, s + 1, 3)
        self.margin = max(tol_m, coarse_m / (2 * _SPLIT**levels))  # every refined bound >= coarse - margin
        n_parts = parts.box_distances(self.points[:0, 0]).shape[1]
        want = np.ones((k, n_parts), bool) if skip is None else ~np.asarray(skip, bool).reshape(k, n_parts)
        box = parts.box_distances(self.points.reshape(-1, 3)).reshape(k, s + 1, n_parts)
        self.near = (box < horizon_m) & want[:, None]  # the samples worth measuring
        self.f = np.full((k, s + 1, n_parts), self.horizon)  # samples (measured ones and horizon ones)
        self.open_ = np.zeros((k, s, n_parts), bool)  # intervals still to refine
        self.result = np.full((k, n_parts), np.inf)  # smallest bound of the closed intervals
        self.fmin = np.full((k, n_parts), self.horizon)  # smallest sample so far
        box_bound = _bounds(box[:, :-1], box[:, 1:], self.h, horizon_m).min(axis=1) if k else np.zeros((0, n_parts))
        self.stage = np.where(self.near.any(axis=1), UNMEASURED, FINAL)  # the others read the horizon
        self.values = np.where(self.stage == UNMEASURED, np.maximum(box_bound - self.margin, 0.0), self.horizon)
        self.high = np.full((k, n_parts), self.horizon)
        if k and n_parts:
            # a segment with an end inside a part meets it (a segment wholly inside never crosses the surface)
            boxed = np.concatenate([box[:, 0] <= 0.0, box[:, -1] <= 0.0]) & np.tile(want, (2, 1))  # in the box
            ends = np.any(parts.inside(np.concatenate([a, b]), boxed).reshape(2, k, n_parts), axis=0)
            self.values[ends] = self.high[ends] = 0.0
            self.stage[ends] = FINAL
        if measured:
            first = np.zeros((k, n_parts), bool)
            first[:, list(measured)] = True
            self.advance(np.arange(k), first)

    def advance(self, rows: np.ndarray, pairs: np.ndarray) -> None:
        """Take the pairs ``pairs`` (r, p) bool of segments ``rows`` (r,) int (distinct) one stage on: measure
        the unmeasured ones, refine the measured ones."""
        rows = np.asarray(rows, np.int64)
        stage = self.stage[rows]
        todo = pairs & (stage == MEASURED)
        self._measure(rows, pairs & (stage == UNMEASURED))
        self._refine(rows, todo)

    def finish(self) -> np.ndarray:
        """(k, p) metres: every bound final."""
        while (self.stage != FINAL).any():
            self.advance(np.arange(len(self.stage)), self.stage != FINAL)
        return self.values

    def _measure(self, rows: np.ndarray, pairs: np.ndarray) -> None:
        keep = pairs.any(axis=1)
        rows, pairs = rows[keep], pairs[keep]
        if not len(rows):
            return
        take = pairs[:, None, :] & self.near[rows]
        n_parts = pairs.shape[1]
        got = self.parts.distances(self.points[rows].reshape(-1, 3), self.horizon, take.reshape(-1, n_parts))
        f = np.where(take, got.reshape(take.shape), self.f[rows])
        self.f[rows] = f
        lb = _bounds(f[:, :-1], f[:, 1:], self.h[rows], self.horizon)  # (r, s, p)
        fmin = f.min(axis=1)
        open_ = (lb < fmin[:, None] - self.tol) & pairs[:, None, :]
        self.open_[rows] |= open_
        self.fmin[rows] = np.where(pairs, fmin, self.fmin[rows])
        self.result[rows] = np.where(pairs, np.where(open_, np.inf, lb).min(axis=1), self.result[rows])
        self.values[rows] = np.where(pairs, np.maximum(lb.min(axis=1) - self.margin, 0.0), self.values[rows])
        self.high[rows] = np.where(pairs, np.minimum(fmin, self.horizon), self.high[rows])
        self.stage[rows] = np.where(pairs, MEASURED, self.stage[rows])
        self._close(rows, pairs & ~open_.any(axis=1))

    def _refine(self, rows: np.ndarray, pairs: np.ndarray) -> None:
        keep = pairs.any(axis=1)
        rows, pairs = rows[keep], pairs[keep]
        if not len(rows):
            return
        ri, si, pi = np.nonzero(self.open_[rows] & pairs[:, None, :])
        _refine(*self.args, self.f, rows[ri], si, pi, self.result, self.fmin, self.parts, self.horizon, self.levels,
                self.tol)
        self.open_[rows] &= ~pairs[:, None, :]
        self._close(rows, pairs)

    def _close(self, rows: np.ndarray, done: np.ndarray) -> None:
        """Pairs ``done`` (r, p) bool of segments ``rows`` (r,) have no open interval left: final."""
        final = np.minimum(self.result[rows], self.horizon)
        self.values[rows] = np.where(done, final, self.values[rows])
        self.high[rows] = np.where(done, final, self.high[rows])
        self.stage[rows] = np.where(done, FINAL, self.stage[rows])


def segment_lower_bounds(a: np.ndarray, b: np.ndarray, parts: Parts, horizon_m: float = np.inf,
                         coarse_m: float = 0.04, levels: int = 3, tol_m: float = 0.00125, *,
                         skip: np.ndarray | None = None) -> np.ndarray:
    """(k, p) metres: lower bounds on the smallest distance from segments a-b (k, 3 each) to each of the p
    parts of ``parts`` (capped at ``horizon_m``; see the module docstring for the accuracy). skip : (k, p)
    bool, pairs not wanted (they read ``horizon_m``)."""
    return PathBounds(a, b, parts, horizon_m, coarse_m, levels, tol_m, skip=skip).finish()


def capsule_mesh_distance(a: np.ndarray, b: np.ndarray, radius_m: float, vertices: np.ndarray,
                          faces: np.ndarray) -> np.ndarray:
    """(k,) metres between capsules (axis a-b, k segments of 3-vectors, radius ``radius_m``) and a triangle
    mesh (vertices (n, 3) metres, faces (m, 3)): a lower bound within 1.25 mm, negative on overlap."""
    from .mesh import MeshParts

    return segment_lower_bounds(a, b, MeshParts([(vertices, faces)]))[:, 0] - float(radius_m)
