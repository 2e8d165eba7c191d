"""Fit figures that need no truth: how well a tree model explains a point cloud.

The model is a set of truncated cones (frusta): one between each pair of consecutive circles of the
trunk and of every branch, or one per cylinder of a QSM table. The distance of a point to the model is
its exact distance to the nearest cone's lateral surface, in float64 (analytic: in the plane through
the axis a frustum's side is the segment from (0, r0) to (L, r1)). That is exact where a mesh is
faceted (a 16-sided trunk of 25 cm radius is 4.8 mm inside its circles between vertices) and keeps
millimetres at UTM-sized coordinates (everything is recentred first). Candidates: an octree over the
points, from one cell down to ``LEAF_M`` cells; a cell keeps those of its parent's frusta that may be nearest
to some point in it (the distance is 1-Lipschitz, so its value at the cell's centre bounds it over the cell),
and every point is then measured against its cell's few candidates at once. Exact, and linear in the points.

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
from .graph import column_max, column_min

EXACT_WITHIN_M = 0.25
LEAF_M = 0.0025  # metres; the octree's smallest cells
FEW_POINTS = 4  # a cell of this many points or fewer is not divided further
PAIRS = 2_000_000  # point-frustum pairs measured at once (about 150 MB of temporaries)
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


def _cells(p: np.ndarray) -> tuple[np.ndarray, list[np.ndarray], list[np.ndarray], list[np.ndarray],
                                     np.ndarray, float, int]:
    """The octree of the points p (n, 3), recentred metres, down to leaf cells of ``LEAF_M`` (more where the
    cloud spans over 2 km): each point's leaf (n,); per level l = 0..L the cells' integer corners (c_l, 3) in
    leaf units, each cell's parent (c_l,) at level l - 1 and its number of points (c_l,); the grid origin
    (3,), the leaf size (m) and L. Level 0 is one cell."""
    origin = column_min(p)
    leaf = max(LEAF_M, float((column_max(p) - origin).max()) / 2**20)  # 21 bits a coordinate in one int64 key
    q = np.floor((p - origin) / leaf).astype(np.int64)
    depth = max(int(np.ceil(np.log2(q.max() + 1))), 0)
    bits = max(depth, 1)
    mask = (1 << bits) - 1
    key = (q[:, 0] << (2 * bits)) | (q[:, 1] << bits) | q[:, 2]
    del q
    keys, leaf_of, held = np.unique(key, return_inverse=True, return_counts=True)
    cells = np.column_stack([keys >> (2 * bits), (keys >> bits) & mask, keys & mask])
    corners, parents, points = [cells << 0], [], [held.astype(np.float64)]
    for level in range(depth - 1, -1, -1):  # bottom up: each level's cells are its children's, halved
        up = cells >> 1
        keys, first, inv = np.unique((up[:, 0] << (2 * bits)) | (up[:, 1] << bits) | up[:, 2],
                                     return_index=True, return_inverse=True)
        cells = up[first]
        parents.append(inv.ravel())
        corners.append(cells << (depth - level))
        points.append(np.bincount(inv.ravel(), weights=points[-1], minlength=len(first)))
    parents.append(np.zeros(1, np.int64))
    return leaf_of.ravel(), corners[::-1], parents[::-1], points[::-1], origin, leaf, depth


def _candidates(corners: list[np.ndarray], parents: list[np.ndarray], points: list[np.ndarray],
                origin: np.ndarray, leaf: float, depth: int, ax: _Axes, exact_within_m: float
                ) -> tuple[np.ndarray, np.ndarray]:
    """Per leaf cell the frusta that may be nearest to a point in it, as pairs (leaf, frustum) sorted by
    leaf then frustum. From the root down, a cell keeps the frusta of its parent whose distance from its
    centre, less its half diagonal e, is within the least such distance plus e (or within ``exact_within_m``):
    the distance being 1-Lipschitz, the nearest frustum of each point within that is among them. A cell with
    one candidate or at most ``FEW_POINTS`` points is settled: its leaves inherit its candidates."""
    cell, frustum = np.zeros(len(ax.r0), np.int64), np.arange(len(ax.r0))
    settled = np.zeros(len(cell), bool)
    for level in range(depth + 1):
        if level:  # each pair of the parent level, for each of the parent's children
            par = parents[level]
            order = np.argsort(par, kind="stable")
            count = np.bincount(par, minlength=len(corners[level - 1]))
            begin = np.cumsum(count) - count
            rep = count[cell]
            pair = np.repeat(np.arange(len(cell)), rep)
            within = np.arange(len(pair)) - np.repeat(np.cumsum(rep) - rep, rep)
            cell, frustum, settled = order[begin[cell[pair]] + within], frustum[pair], settled[pair]
        live = np.flatnonzero(~settled)
        if len(live) == 0:
            continue
        scale = 2 ** (depth - level)
        c = cell[live]
        centre = origin + (corners[level][c] + 0.5 * scale) * leaf
        half = 0.5 * np.sqrt(3.0) * scale * leaf + 1e-9
        d, _ = _side_distance(centre, ax, frustum[live])
        best = np.full(len(corners[level]), np.inf)
        np.minimum.at(best, c, d + half)
        drop = live[(d - half > np.minimum(best[c], exact_within_m)) & (d + half > best[c])]
        keep = np.ones(len(cell), bool)
        keep[drop] = False
        cell, frustum, settled = cell[keep], frustum[keep], settled[keep]
        few = (np.bincount(cell, minlength=len(corners[level])) == 1) | (points[level] <= FEW_POINTS)
        settled |= few[cell]
    order = np.lexsort((frustum, cell))
    return cell[order], frustum[order]


def distances(points: np.ndarray, frusta: Frusta, exact_within_m: float = EXACT_WITHIN_M
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per point (n, 3) metres: distance (n,) to the model surface, index (n,) of the nearest frustum and
    the arc position (n,) of the nearest surface point along that frustum's part, metres. Exact for every
    point within ``exact_within_m`` of the model; beyond, an upper bound (the nearest of the candidates).

    Candidates per leaf cell of an octree over the points (``_candidates``), then every point against its
    cell's candidates at once, ``PAIRS`` pairs at a time. Ties go to the lowest frustum index.
    """
    centre = 0.5 * (frusta.starts.min(axis=0) + frusta.starts.max(axis=0))
    ax = _Axes.of(frusta, centre)
    p = np.asarray(points, dtype=np.float64) - centre
    n = len(p)
    out_d, out_i, out_s = np.empty(n), np.empty(n, np.int64), np.empty(n)
    if n == 0:
        return out_d, out_i, out_s
    leaf_of, corners, parents, held, origin, leaf, depth = _cells(p)
    cell, frustum = _candidates(corners, parents, held, origin, leaf, depth, ax, exact_within_m)
    count = np.bincount(cell, minlength=len(corners[-1]))
    begin = np.cumsum(count) - count
    per_point = count[leaf_of]
    ends = np.cumsum(per_point)
    lo = 0
    while lo < n:
        hi = max(int(np.searchsorted(ends, (ends[lo - 1] if lo else 0) + PAIRS, side="right")), lo + 1)
        rep = per_point[lo:hi]
        who = np.repeat(np.arange(lo, hi), rep)
        within = np.arange(len(who)) - np.repeat(np.cumsum(rep) - rep, rep)
        fr = frustum[begin[leaf_of[who]] + within]
        dd, ss = _side_distance(p[who], ax, fr)
        groups = np.cumsum(rep) - rep
        least = np.minimum.reduceat(dd, groups)
        hit = np.flatnonzero(dd == np.repeat(least, rep))
        first = hit[np.r_[True, who[hit][1:] != who[hit][:-1]]]
        out_d[lo:hi], out_i[lo:hi], out_s[lo:hi] = least, fr[first], ss[first]
        lo = hi
    out_s += frusta.s0[out_i]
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
