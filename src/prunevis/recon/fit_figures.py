"""Fit figures that need no truth: how well a tree model explains a point cloud.

The model is a set of truncated cones (frusta): one between each pair of consecutive circles of the
trunk and of every branch, or one per cylinder of a QSM table. The distance of a point to the model is
its exact distance to the nearest cone's lateral surface, in float64 (analytic: in the plane through
the axis a frustum's side is the segment from (0, r0) to (L, r1)). That is exact where a mesh is
faceted (a 16-sided trunk of 25 cm radius is 4.8 mm inside its circles between vertices) and keeps
millimetres at UTM-sized coordinates (everything is recentred first). Candidate frusta per point are
the owners of its ``CANDIDATES`` nearest samples on the model's centre lines (cKDTree; spaced by the
radius, so a thick trunk's few samples are not outnumbered by a thin branch's); the nearest of them is
taken. (Samples on the surfaces were tried: a kd-tree query from a point far off a broad surface visits
most of it, 400 us per point.)

Figures: the fraction of points within ``within_m`` (1 cm) of the model, the median distance, and per
branch its support: the points nearer to it than to any other part and within ``support_distance_m`` of
its surface, and of those the ones in its first ``support_length_m`` (10 cm from its first circle).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ..model.fit import BranchSupport, TreeFit, fit_json
from ..model.tree import Tree
from .config import ReconConfig

CANDIDATES = 16
EXACT_WITHIN_M = 0.25
# metres; candidates are searched per class of radius, a factor 2 wide, so a class's reach (radius + half
# sample step) spans few of its samples and CANDIDATES of them nearly always suffice
RADIUS_CLASSES = (0.0, 0.005, 0.01, 0.02, 0.04, 0.08, 0.16, 0.32, np.inf)
CHUNK = 500_000
TRUNK = -1


@dataclass(frozen=True, eq=False)
class Frusta:
    """starts, ends : (m, 3) axis end points, metres; r0, r1 : (m,) radii at them, metres; part : (m,)
    int, the branch id (``TRUNK`` = -1 for the trunk); s0 : (m,) arc length of ``starts`` along the part."""

    starts: np.ndarray
    ends: np.ndarray
    r0: np.ndarray
    r1: np.ndarray
    part: np.ndarray
    s0: np.ndarray

    def __len__(self) -> int:
        return len(self.r0)


def _stack_frusta(centers: np.ndarray, radii: np.ndarray, part: int) -> Frusta:
    if len(centers) == 1:  # one circle: a disc-thin cone
        centers, radii = np.vstack([centers, centers]), np.append(radii, radii)
    seg = np.linalg.norm(np.diff(centers, axis=0), axis=1)
    return Frusta(centers[:-1], centers[1:], radii[:-1], radii[1:], np.full(len(seg), part),
                  np.concatenate([[0.0], np.cumsum(seg)[:-1]]))


def concat(parts: list[Frusta]) -> Frusta:
    return Frusta(*(np.concatenate([getattr(p, k) for p in parts]) for k in ("starts", "ends", "r0", "r1",
                                                                              "part", "s0")))


def tree_frusta(tree: Tree) -> Frusta:
    """The frusta of a tree's stacked circles: trunk (part -1) and each branch (part = its id)."""
    parts = [_stack_frusta(tree.trunk.circles.centers, tree.trunk.circles.radii, TRUNK)]
    parts += [_stack_frusta(b.circles.centers, b.circles.radii, b.id) for b in tree.branches]
    return concat(parts)


def cylinder_frusta(starts: np.ndarray, axes: np.ndarray, lengths: np.ndarray, radii: np.ndarray,
                    part: np.ndarray | None = None) -> Frusta:
    """Frusta of plain cylinders (a QSM table's rows): starts, axes (m, 3), lengths, radii (m,) metres."""
    axes = axes / np.linalg.norm(axes, axis=1, keepdims=True)
    part = np.full(len(radii), TRUNK) if part is None else np.asarray(part, dtype=np.int64)
    return Frusta(starts, starts + axes * lengths[:, None], radii, radii, part, np.zeros(len(radii)))


def _axis_samples(f: Frusta, centre: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Points along every frustum's axis (recentred), spaced by its radius (0.5 to 5 cm), and their owners."""
    length = np.linalg.norm(f.ends - f.starts, axis=1)
    step = np.clip(np.maximum(f.r0, f.r1), 0.005, 0.05)
    count = np.ceil(length / step).astype(np.int64) + 1
    owner = np.repeat(np.arange(len(f)), count)
    local = np.arange(len(owner)) - np.repeat(np.cumsum(count) - count, count)
    t = (local / np.maximum(count[owner] - 1, 1))[:, None]
    return f.starts[owner] - centre + (f.ends - f.starts)[owner] * t, owner


@dataclass(frozen=True, eq=False)
class _Axes:
    """Per frustum, recentred: start a (m, 3), unit axis u (m, 3), length (m,), r0 (m,), dr = r1 - r0 (m,)."""

    a: np.ndarray
    u: np.ndarray
    length: np.ndarray
    r0: np.ndarray
    dr: np.ndarray

    @classmethod
    def of(cls, f: Frusta, centre: np.ndarray) -> _Axes:
        axis = f.ends - f.starts
        length = np.linalg.norm(axis, axis=1)
        return cls(f.starts - centre, axis / np.maximum(length, 1e-12)[:, None], length, f.r0, f.r1 - f.r0)


def _side_distance(p: np.ndarray, ax: _Axes, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distance from points p (n, 3) to the sides of frusta ``idx`` (n, k) (or (n,)), and the arc position
    (same shape) along each axis of the nearest point of the side. In the plane through the axis the side is
    the segment from (0, r0) to (L, r1); the point is at (t, rho)."""
    pp = p if idx.ndim == 1 else p[:, None, :]
    d = pp - ax.a[idx]
    u = ax.u[idx]
    t = np.einsum("...i,...i->...", d, u)
    rho = np.sqrt(np.maximum(np.einsum("...i,...i->...", d, d) - t * t, 0.0))
    e_t, e_r, r0 = ax.length[idx], ax.dr[idx], ax.r0[idx]
    s = np.clip((t * e_t + (rho - r0) * e_r) / np.maximum(e_t**2 + e_r**2, 1e-24), 0.0, 1.0)
    return np.hypot(t - s * e_t, rho - (r0 + s * e_r)), s * e_t


def _nearest(p: np.ndarray, cand: np.ndarray, ax: _Axes) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Of candidate frusta cand (n, k) per point p (n, 3): the least distance, its frustum and arc position."""
    d, s = _side_distance(p, ax, cand)
    best = np.argmin(d, axis=1)
    rows = np.arange(len(p))
    return d[rows, best], cand[rows, best], s[rows, best]


def _improve(p: np.ndarray, who: np.ndarray, fr: np.ndarray, ax: _Axes, d: np.ndarray, i: np.ndarray,
             s: np.ndarray) -> None:
    """Lower d, i, s (n,) in place where frustum fr[j] is nearer to point who[j] than its current best."""
    if len(who) == 0:
        return
    dd, ss = _side_distance(p[who], ax, fr)
    order = np.lexsort((dd, who))
    first = order[np.r_[True, who[order][1:] != who[order][:-1]]]
    better = first[dd[first] < d[who[first]]]
    d[who[better]], i[who[better]], s[who[better]] = dd[better], fr[better], ss[better]


def distances(points: np.ndarray, frusta: Frusta, exact_within_m: float = EXACT_WITHIN_M
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per point (n, 3) metres: distance (n,) to the model surface, index (n,) of the nearest frustum and
    the arc position (n,) of the nearest surface point along that frustum's part, metres. Exact for every
    point within ``exact_within_m`` of the model; beyond, an upper bound (the nearest of the candidates).

    Per radius class of frusta: the nearest axis sample gives a first distance d; a frustum nearer than
    c = min(d, exact_within_m) has an axis sample within c + reach (its class's radius and half sample
    step), so the classes that can hold one are searched again, ``CANDIDATES`` samples deep, and where the
    last of those is not beyond c + reach either, the whole ball.
    """
    from scipy.spatial import cKDTree

    centre = 0.5 * (frusta.starts.min(axis=0) + frusta.starts.max(axis=0))
    ax = _Axes.of(frusta, centre)
    rmax = np.maximum(frusta.r0, frusta.r1)
    classes = []  # (kd-tree of axis samples, their frusta, reach)
    for lo, hi in zip(RADIUS_CLASSES[:-1], RADIUS_CLASSES[1:]):
        members = np.flatnonzero((rmax >= lo) & (rmax < hi))
        if len(members):
            sub = Frusta(frusta.starts[members], frusta.ends[members], frusta.r0[members], frusta.r1[members],
                         frusta.part[members], frusta.s0[members])
            samples, owner = _axis_samples(sub, centre)
            reach = float(rmax[members].max() + 0.5 * np.clip(rmax[members], 0.005, 0.05).max())
            classes.append((cKDTree(samples), members[owner], reach))
    out_d, out_i, out_s = (np.empty(len(points)), np.empty(len(points), np.int64), np.empty(len(points)))
    for lo in range(0, len(points), CHUNK):
        p = np.asarray(points[lo:lo + CHUNK], dtype=np.float64) - centre
        first = [tree.query(p, k=1, workers=-1) for tree, _, _ in classes]
        cand = np.column_stack([owner[near] for (_, near), (_, owner, _) in zip(first, classes)])
        d, i, s = _nearest(p, cand, ax)
        for (dist1, _), (tree, owner, reach) in zip(first, classes):
            rows = np.flatnonzero(dist1 <= np.minimum(d, exact_within_m) + reach)
            if len(rows) == 0 or tree.n == 1:
                continue
            k = min(CANDIDATES, tree.n)
            dk, near = tree.query(p[rows], k=k, workers=-1)
            dd, fr, ss = _nearest(p[rows], owner[near.reshape(len(rows), k)], ax)
            better = dd < d[rows]
            d[rows[better]], i[rows[better]], s[rows[better]] = dd[better], fr[better], ss[better]
            wide = rows[(dk[:, -1] <= np.minimum(d[rows], exact_within_m) + reach) & (tree.n > k)]
            if len(wide):
                balls = tree.query_ball_point(p[wide], np.minimum(d[wide], exact_within_m) + reach, workers=-1)
                sizes = np.fromiter((len(x) for x in balls), np.int64, len(balls))
                _improve(p, np.repeat(wide, sizes), owner[np.concatenate([np.asarray(x, np.int64) for x in balls])],
                         ax, d, i, s)
        out_d[lo:lo + CHUNK], out_i[lo:lo + CHUNK], out_s[lo:lo + CHUNK] = d, i, s + frusta.s0[i]
    return out_d, out_i, out_s


def coverage(dist: np.ndarray, within_m: float = 0.01) -> dict[str, float | int]:
    """The cloud-level figures of point distances (n,) metres, as stored (units in the key names)."""
    return {"points": int(len(dist)), "within_m": within_m, "fraction_within": float(np.mean(dist <= within_m)),
            "median_distance_m": float(np.median(dist))}


def tree_fit(points: np.ndarray, tree: Tree, within_m: float = 0.01, support_distance_m: float = 0.02,
             support_length_m: float = 0.10, min_points: int = 30) -> TreeFit:
    """The fit of ``tree`` to ``points`` (n, 3), metres, both in the tree's frame."""
    frusta = tree_frusta(tree)
    dist, nearest, arc = distances(points, frusta)
    part = frusta.part[nearest]
    held = dist <= support_distance_m
    branches = {}
    for b in tree.branches:
        mine = held & (part == b.id)
        first = int(np.count_nonzero(mine & (arc < support_length_m)))
        branches[b.id] = BranchSupport(int(np.count_nonzero(mine)), first, first < min_points)
    cov = coverage(dist, within_m)
    return TreeFit(int(cov["points"]), within_m, float(cov["fraction_within"]), float(cov["median_distance_m"]),
                       support_distance_m, support_length_m, min_points, branches)


def fit_points(views: list, levelled: list, merged: np.ndarray) -> tuple[np.ndarray, str]:
    """The points a reconstruction is judged on, in the tree's frame, and what they are: a cloud file's
    every input point (not thinned, nothing removed), else the merged cloud of a capture's views (their
    background, floor and flying pixels removed: the rest of a depth image is not the tree)."""
    if len(views) == 1 and not views[0].camera:
        t = levelled[0].transform
        return views[0].points @ t[:3, :3].T + t[:3, 3], "input"
    return merged, "merged"


def reconstruction_fit(tree: Tree, views: list, levelled: list, merged: np.ndarray, cfg: ReconConfig
                       ) -> tuple[Tree, dict[str, Any]]:
    """``tree`` with its fit (``Tree.fit``) to the reconstruction's points (``fit_points``), and the fit's
    JSON for ``reconstruction.json`` (with which points were measured and how long it took)."""
    start = time.perf_counter()
    points, which = fit_points(views, levelled, merged)
    fit = tree_fit(points, tree, cfg.fit_within_m, cfg.support_distance_m, cfg.support_length_m,
                   cfg.low_support_points)
    doc = fit_json(fit)
    doc.update(measured_on=which, seconds=round(time.perf_counter() - start, 3))
    return replace(tree, fit=fit), doc
