"""Certified lower bounds on the distance from straight segments (a capsule's axis) to obstacle parts.

The distance to a part's surface, capped at a horizon H, is 1-Lipschitz along a segment, so on an interval
of length h whose ends are at distances f0 and f1 the distance is at least (f0 + f1 - h) / 2. A first pass
samples every segment at spacing <= ``coarse_m``; for each part, the intervals whose bound lies more than
``tol`` below that part's smallest sample so far are split in 4 and sampled again (that part only), for
``levels`` rounds. The result is a lower bound within max(tol, coarse_m / (2 * 4**levels)) of the true
minimum (1.25 mm with the defaults: 4 cm, 3 levels) wherever that minimum is below H - coarse_m / 2; at
and beyond the horizon it reads H.
A segment that crosses a surface, or has an end inside a part, gets 0.

Culling for tool access (``anchor``): when one part stands in every query (the trunk) and a query asks only
for the smallest bound over the parts standing and whether a bound is below a floor (the tool radius R),
another part's bound matters only where it can fall below the level max(min(anchor's bound, ``ceiling``),
floor). Every sample of a pair, so every bound its refinement gives, is at least its coarse bound (the
smallest over its first-pass intervals) less m = max(tol, coarse_m / (2 * 4**levels)). So (1) before any
distance is measured, a pair whose coarse bound from the parts' bounding boxes is m or more above
max(min(anchor's smallest sample, ceiling), floor) keeps that bound; (2) the anchor is refined first, and a
pair whose coarse bound is m or more above the level is not refined and keeps its coarse bound. Both stay
certified lower bounds above the level, as the refined ones would be, so every such query gets the answer of
the full refinement. (3) With ``groups`` (a cut's directions, of which a query takes the best-scoring one),
a segment that no query can take (``_losers``) keeps its coarse bounds too: its score stays at most its
anchor's bound and ceiling, below the score of its group's leader, so it stays untaken, and the segments
taken keep their exact bounds.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

import numpy as np

_SPLIT = 4  # pieces per refined interval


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


Samples = tuple[np.ndarray, np.ndarray, np.ndarray, int, np.ndarray]  # a, b - a, lengths, intervals, samples


def _final(rows: np.ndarray, open_: np.ndarray, others: np.ndarray, args: Samples, result: np.ndarray,
           fmin: np.ndarray, cheap: np.ndarray, ends: np.ndarray, best: np.ndarray, parts: Parts, horizon: float,
           levels: int, tol: float) -> np.ndarray:
    """Refine segments ``rows`` (r,) fully now (their open intervals then closed, ``open_`` in place) and
    return their exact scores with every part standing (r,) metres."""
    mask = np.zeros(len(result), bool)
    mask[rows] = True
    ki, si, pi = np.nonzero(open_ & mask[:, None, None])
    _refine(*args, ki, si, pi, result, fmin, parts, horizon, levels, tol)
    open_[rows] = False
    value = np.where(ends[rows], 0.0, np.minimum(np.minimum(result[rows], cheap[rows]), horizon))
    return np.minimum(best[rows], np.where(others[rows], value, np.inf).min(axis=1))


def _losers(groups: np.ndarray, best: np.ndarray, low: np.ndarray, resolution: float,
            exact: Callable[[np.ndarray], np.ndarray]) -> np.ndarray:
    """(k,) bool: segments that no query takes. ``best``, ``low`` (k,) metres: upper and lower bounds on any
    query's score of each segment; ``exact(rows)``: the exact all-standing scores of segments ``rows``.

    In each group the segment of largest ``low`` (the first) is measured exactly, at L; every query scores
    it L or more (removing parts only raises scores), so a segment whose ``best`` is below L by more than
    the rounding (2 ``resolution``), or at most L and after it (ties go to the first), is never taken."""
    k = len(groups)
    top = np.full(int(groups.max(initial=-1)) + 1, -np.inf)
    np.maximum.at(top, groups, low)
    first = np.full(len(top), k)
    at_top = np.flatnonzero(low == top[groups])
    np.minimum.at(first, groups[at_top], at_top)
    first = first[first < k]
    score = np.full(len(top), -np.inf)
    score[groups[first]] = exact(first)
    bar, lead = score[groups], np.full(len(top), k)
    lead[groups[first]] = first
    lead_k = lead[groups]
    out = ((best <= bar) & (np.arange(k) > lead_k)) | (best < bar - 2.0 * resolution)
    out[first] = False
    return out


def segment_lower_bounds(a: np.ndarray, b: np.ndarray, parts: Parts, horizon_m: float = np.inf,
                         coarse_m: float = 0.04, levels: int = 3, tol_m: float = 0.00125, *,
                         skip: np.ndarray | None = None, anchor: int | None = None, floor_m: float = 0.0,
                         ceiling: np.ndarray | None = None, groups: np.ndarray | None = None,
                         resolution_m: float = 1e-4) -> np.ndarray:
    """(k, p) metres: lower bounds on the smallest distance from segments a-b (k, 3 each) to each of the p
    parts of ``parts`` (capped at ``horizon_m``; see the module docstring for the accuracy).

    skip : (k, p) bool, pairs not wanted (they read ``horizon_m``). anchor : a part standing in every query;
    then bounds of the other parts are exact (as without it) only where they can fall below
    max(min(anchor's bound, ceiling (k,) metres), floor_m), and above it elsewhere (module docstring).
    groups : (k,) int (with anchor), segments that are alternatives: a query takes, in each group, the segment
    of largest score (min over the parts standing and ceiling, rounded to ``resolution_m``; ties to the
    first); the bounds of a segment that cannot be taken by any query are left unrefined (module docstring).
    """
    a, b = np.asarray(a, np.float64).reshape(-1, 3), np.asarray(b, np.float64).reshape(-1, 3)
    k, ab = len(a), b - a
    length = np.linalg.norm(ab, axis=1)
    s = max(1, int(np.ceil(length.max(initial=0.0) / coarse_m)))
    h = (length / s)[:, None, None]
    pts = (a[:, None] + np.linspace(0.0, 1.0, s + 1)[None, :, None] * ab[:, None]).reshape(-1, 3)
    margin = max(tol_m, coarse_m / (2 * _SPLIT**levels))  # every refined bound >= the coarse one - margin
    n_parts = parts.box_distances(pts[:0]).shape[1]
    want = np.ones((k, n_parts), bool) if skip is None else ~np.asarray(skip, bool).reshape(k, n_parts)
    asked = want.copy()
    cheap = np.full((k, n_parts), np.inf)  # bounds of pairs settled without measuring them
    box = parts.box_distances(pts).reshape(k, s + 1, n_parts)
    near = box < horizon_m  # the pairs worth measuring
    if anchor is not None and k:
        only = np.zeros_like(near)
        only[..., anchor] = near[..., anchor] & want[:, None, anchor]
        fa = parts.distances(pts, horizon_m, only.reshape(-1, n_parts))[:, anchor].reshape(k, s + 1)
        # the anchor's bound is at most its smallest sample, so no query asks below this level
        upper = np.maximum(np.minimum(fa.min(axis=1), horizon_m if ceiling is None else ceiling), floor_m)
        coarse = _bounds(box[:, :-1], box[:, 1:], h, horizon_m).min(axis=1)  # <= the true coarse bound
        settled: np.ndarray = want & (coarse - margin >= upper[:, None])
        settled[:, anchor] = False
        cheap = np.where(settled, coarse, np.inf)
        want &= ~settled
    measure = near & want[:, None]
    if anchor is not None and k:
        measure[..., anchor] = False  # measured above
    f = parts.distances(pts, horizon_m, measure.reshape(-1, n_parts))
    if anchor is not None and k:
        f[:, anchor] = fa.reshape(-1)
    if k == 0 or n_parts == 0:
        return np.full((k, n_parts), horizon_m)
    f = f.reshape(k, s + 1, n_parts)
    # a segment with an end inside a part meets it (a segment wholly inside never crosses the surface)
    ends = np.any(parts.inside(np.concatenate([a, b]), np.tile(want, (2, 1))).reshape(2, k, n_parts), axis=0)
    lb = _bounds(f[:, :-1], f[:, 1:], h, horizon_m)  # (k, s, p)
    fmin = f.min(axis=1)  # (k, p): the smallest sample so far
    open_: np.ndarray = lb < fmin[:, None] - tol_m  # intervals that may hide a minimum below the samples
    result = np.where(open_, np.inf, lb).min(axis=1)
    open_ &= ~ends[:, None]  # those read 0 anyway
    args: Samples = (a, ab, length, s, f)
    if anchor is not None:
        ki, si, pi = np.nonzero(open_[..., anchor:anchor + 1])
        _refine(*args, ki, si, pi + anchor, result, fmin, parts, horizon_m, levels, tol_m)
        best = np.where(ends[:, anchor], 0.0, result[:, anchor])  # the best score any query gives a segment
        if ceiling is not None:
            best = np.minimum(best, ceiling)
        best = np.minimum(best, horizon_m)
        level = np.maximum(best, floor_m)
        coarse = lb.min(axis=1)
        decides: np.ndarray = coarse < level[:, None] + margin
        decides[:, anchor] = True
        result = np.where(decides, result, coarse)
        open_ &= decides[:, None]
        open_[..., anchor] = False
        if groups is not None:
            others = asked.copy()
            others[:, anchor] = False
            low = np.where(ends, 0.0, np.where(decides & others, coarse - margin, np.inf)).min(axis=1)
            out = _losers(np.asarray(groups, np.int64).reshape(k), best, np.maximum(np.minimum(best, low), 0.0),
                          resolution_m, lambda rows: _final(rows, open_, others, args, result, fmin, cheap, ends,
                                                            best, parts, horizon_m, levels, tol_m))
            result = np.where(out[:, None] & others, coarse, result)
            open_[out] = False
    ki, si, pi = np.nonzero(open_)
    _refine(*args, ki, si, pi, result, fmin, parts, horizon_m, levels, tol_m)
    result = np.minimum(np.minimum(result, cheap), horizon_m)
    return np.where(ends, 0.0, result)


def capsule_mesh_distance(a: np.ndarray, b: np.ndarray, radius_m: float, vertices: np.ndarray,
                          faces: np.ndarray) -> np.ndarray:
    """(k,) metres between capsules (axis a-b, k segments of 3-vectors, radius ``radius_m``) and a triangle
    mesh (vertices (n, 3) metres, faces (m, 3)): a lower bound within 1.25 mm, negative on overlap."""
    from .mesh import MeshParts

    return segment_lower_bounds(a, b, MeshParts([(vertices, faces)]))[:, 0] - float(radius_m)
