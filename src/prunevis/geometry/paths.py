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
each group's most promising segment is refined first and exactly; segments that no query can then take,
and pairs whose part, while it stands, keeps their segment from being taken, keep coarse bounds
(``_by_groups``): the segments taken keep their exact bounds.
"""

from __future__ import annotations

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


class _Culled:
    """The refinement of ``segment_lower_bounds`` with an anchor (module docstring): open intervals
    ``open_`` (k, s, p) and bounds ``result`` (k, p), refined or settled row by row, in place."""

    def __init__(self, args: Samples, open_: np.ndarray, result: np.ndarray, fmin: np.ndarray, lb: np.ndarray,
                 ends: np.ndarray, cheap: np.ndarray, asked: np.ndarray, anchor: int, cap: np.ndarray,
                 floor: float, margin: float, parts: Parts, horizon: float, levels: int, tol: float) -> None:
        self.args, self.open_, self.result, self.fmin, self.ends, self.cheap = args, open_, result, fmin, ends, cheap
        self.coarse = lb.min(axis=1)  # (k, p): certified, and every refined bound is >= it - margin
        self.others = asked.copy()
        self.others[:, anchor] = False
        self.asked, self.anchor_part, self.cap, self.floor, self.margin = asked, anchor, cap, floor, margin
        self.parts, self.horizon, self.levels, self.tol = parts, horizon, levels, tol

    def _run(self, select: np.ndarray) -> None:
        """Refine the open intervals ``select`` (broadcasting to (k, s, p)) holds."""
        ki, si, pi = np.nonzero(self.open_ & select)
        _refine(*self.args, ki, si, pi, self.result, self.fmin, self.parts, self.horizon, self.levels, self.tol)
        self.open_ &= ~select

    def run_pairs(self, rows: np.ndarray, pairs: np.ndarray) -> None:
        """Refine every open interval of the pairs ``pairs`` (r, p) bool of segments ``rows`` (r,) int."""
        open_ = self.open_[rows] & pairs[:, None, :]
        ri, si, pi = np.nonzero(open_)
        _refine(*self.args, rows[ri], si, pi, self.result, self.fmin, self.parts, self.horizon, self.levels,
                self.tol)
        self.open_[rows] &= ~pairs[:, None, :]

    def keep_coarse(self, pairs: np.ndarray) -> None:
        """Pairs ``pairs`` (k, p) bool keep their coarse bound, unrefined."""
        self.result[pairs] = self.coarse[pairs]
        self.open_ &= ~pairs[:, None, :]

    def anchor(self, rows: np.ndarray) -> None:
        """Refine the anchor on ``rows`` (k,) bool; their pairs that cannot decide a query keep coarse bounds."""
        column = np.zeros(self.result.shape[1], bool)
        column[self.anchor_part] = True
        self._run(rows[:, None, None] & column)
        level = np.maximum(self.best(), self.floor)
        self.keep_coarse(rows[:, None] & self.others & (self.coarse >= level[:, None] + self.margin))

    def pairs(self, rows: np.ndarray) -> None:
        """Refine every open interval of ``rows`` (k,) bool."""
        self._run(rows[:, None, None])

    def final(self) -> np.ndarray:
        """(k, p) metres: the bounds as they stand (a pair's is final once it has no open interval)."""
        return np.where(self.ends, 0.0, np.minimum(np.minimum(self.result, self.cheap), self.horizon))

    def best(self) -> np.ndarray:
        """(k,) metres: min(anchor's bound, cap), the best score any query gives a segment (anchor refined)."""
        return np.minimum(np.where(self.ends[:, self.anchor_part], 0.0, self.result[:, self.anchor_part]), self.cap)

    def score(self, rows: np.ndarray) -> np.ndarray:
        """(r,) metres: the all-standing scores of segments ``rows`` (r,) int, once fully refined."""
        value = np.where(self.ends[rows], 0.0, np.minimum(np.minimum(self.result[rows], self.cheap[rows]),
                                                          self.horizon))
        return np.minimum(self.best()[rows], np.where(self.others[rows], value, np.inf).min(axis=1))


def _by_groups(state: _Culled, groups: np.ndarray, resolution: float, defer: bool) -> None:
    """Refine with ``groups`` (k,) int: in each group the segment with the best lower bound (the first) is
    refined fully, at all-standing score L, which every query gives it or more. A segment whose upper bound
    on any query's score (its anchor's smallest sample, cap) is below L by more than the rounding (2
    ``resolution``), or at most L and after it (ties go to the first), is never taken: it keeps its coarse
    bounds. Of the others, a pair with a sample below L - 2 resolution keeps its coarse bound too: while
    that part stands the segment is not taken, and otherwise its bound is not asked for. With ``defer`` the
    pairs left after that stay open (``PathBounds.refine``)."""
    k, anchor, margin = len(groups), state.anchor_part, state.margin
    top = np.minimum(np.where(state.ends[:, anchor], 0.0, state.fmin[:, anchor]), state.cap)
    pair_low = np.where(state.ends, 0.0, np.where(state.others, state.coarse - margin, np.inf)).min(axis=1)
    low = np.maximum(np.minimum(np.minimum(state.coarse[:, anchor] - margin, state.cap), pair_low), 0.0)
    n_groups = int(groups.max(initial=-1)) + 1
    high = np.full(n_groups, -np.inf)
    np.maximum.at(high, groups, low)
    first = np.full(n_groups, k)
    at_high = np.flatnonzero(low == high[groups])
    np.minimum.at(first, groups[at_high], at_high)
    first = np.where(first < k, first, -1)  # -1: a group with no segment
    lead = np.zeros(k, bool)
    lead[first[first >= 0]] = True
    state.anchor(lead)
    state.pairs(lead)
    score = np.full(n_groups, -np.inf)
    score[first >= 0] = state.score(first[first >= 0])
    bar = score[groups]  # L of each segment's group
    later = np.arange(k) > first[groups]
    losers = (((top <= bar) & later) | (top < bar - 2.0 * resolution)) & ~lead
    state.keep_coarse(losers[:, None] & state.asked)
    rest = ~lead & ~losers
    state.anchor(rest)
    state.keep_coarse(rest[:, None] & state.others & (state.fmin < bar[:, None] - 2.0 * resolution))
    if not defer:
        state.pairs(rest)


class PathBounds:
    """The bounds of ``path_bounds``: ``values`` (k, p) metres, final except on the pairs ``deferred`` (k, p)
    holds, which read a lower bound (their coarse bound less the margin) and whose final bound is at most
    ``high`` (k, p) (their smallest sample); ``refine`` makes them final. A final bound equals the one
    ``segment_lower_bounds`` gives."""

    def __init__(self, values: np.ndarray, state: _Culled | None = None) -> None:
        self.values = values
        self.high = values.copy()
        self.deferred: np.ndarray = np.zeros(values.shape, bool)
        self._state = state
        if state is not None:
            self.deferred = np.asarray(state.open_.any(axis=1), bool)
            self.values[self.deferred] = np.maximum(state.coarse - state.margin, 0.0)[self.deferred]
            self.high[self.deferred] = np.minimum(state.fmin, state.horizon)[self.deferred]

    def refine(self, pairs: np.ndarray) -> None:
        """Make the bounds of the deferred pairs among ``pairs`` (k, p) bool final, in place."""
        pairs = pairs & self.deferred
        if self._state is None or not pairs.any():
            return
        rows = np.flatnonzero(pairs.any(axis=1))
        self._state.run_pairs(rows, pairs[rows])
        self.values[pairs] = self.high[pairs] = self._state.final()[pairs]
        self.deferred &= ~pairs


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
    return path_bounds(a, b, parts, horizon_m, coarse_m, levels, tol_m, skip=skip, anchor=anchor, floor_m=floor_m,
                       ceiling=ceiling, groups=groups, resolution_m=resolution_m).values


def path_bounds(a: np.ndarray, b: np.ndarray, parts: Parts, horizon_m: float = np.inf,
                coarse_m: float = 0.04, levels: int = 3, tol_m: float = 0.00125, *,
                skip: np.ndarray | None = None, anchor: int | None = None, floor_m: float = 0.0,
                ceiling: np.ndarray | None = None, groups: np.ndarray | None = None,
                resolution_m: float = 1e-4, defer: bool = False) -> PathBounds:
    """``segment_lower_bounds`` as ``PathBounds``; with ``defer`` (and groups), the pairs of segments that
    some query may take are left for ``PathBounds.refine`` (a query then refines only what it needs)."""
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
        return PathBounds(np.full((k, n_parts), horizon_m))
    f = f.reshape(k, s + 1, n_parts)
    # a segment with an end inside a part meets it (a segment wholly inside never crosses the surface)
    ends = np.any(parts.inside(np.concatenate([a, b]), np.tile(want, (2, 1))).reshape(2, k, n_parts), axis=0)
    lb = _bounds(f[:, :-1], f[:, 1:], h, horizon_m)  # (k, s, p)
    fmin = f.min(axis=1)  # (k, p): the smallest sample so far
    open_: np.ndarray = lb < fmin[:, None] - tol_m  # intervals that may hide a minimum below the samples
    result = np.where(open_, np.inf, lb).min(axis=1)
    open_ &= ~ends[:, None]  # those read 0 anyway
    args: Samples = (a, ab, length, s, f)
    if anchor is None:
        ki, si, pi = np.nonzero(open_)
        _refine(*args, ki, si, pi, result, fmin, parts, horizon_m, levels, tol_m)
    else:
        cap = np.full(k, horizon_m) if ceiling is None else np.minimum(ceiling, horizon_m)
        state = _Culled(args, open_, result, fmin, lb, ends, cheap, asked, anchor, cap, floor_m, margin, parts,
                        horizon_m, levels, tol_m)
        if groups is None:
            everything = np.ones(k, bool)
            state.anchor(everything)
            state.pairs(everything)
        else:
            _by_groups(state, np.asarray(groups, np.int64).reshape(k), resolution_m, defer)
        return PathBounds(state.final(), state)
    return PathBounds(np.where(ends, 0.0, np.minimum(np.minimum(result, cheap), horizon_m)))


def capsule_mesh_distance(a: np.ndarray, b: np.ndarray, radius_m: float, vertices: np.ndarray,
                          faces: np.ndarray) -> np.ndarray:
    """(k,) metres between capsules (axis a-b, k segments of 3-vectors, radius ``radius_m``) and a triangle
    mesh (vertices (n, 3) metres, faces (m, 3)): a lower bound within 1.25 mm, negative on overlap."""
    from .mesh import MeshParts

    return segment_lower_bounds(a, b, MeshParts([(vertices, faces)]))[:, 0] - float(radius_m)
