"""Circles that follow a branch along its own curving axis, from the union out to where its points end.

A primary branch's points hold its secondaries too. Its main axis is found as TreeQSM finds a
segment's: the points are voxelised, a neighbour graph over the voxels gives every voxel its geodesic
distance from the branch's first circle, shells of that distance split into connected pieces make a
tree, and the main axis runs from the base always into the child whose subtree holds the most points.
The piece centroids, smoothed, are the guide path. Circles are then fitted one layer at a time in the
plane normal to the guide at that arc length, to the main axis's points only, each window predicted
from the previous circle: a curving or drooping branch is modelled over its whole length, and a side
shoot is neither followed nor fitted.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .circles import median_of_few, ransac_circle, running_median
from .config import ReconConfig
from .graph import voxelise

SHELL_LAYERS = 2  # geodesic shell width, in layers
TANGENT_HALF_SPAN_M = 0.025  # the guide's direction at s is that of the chord from s - this to s + this
GRAPH_REACH = 2.5  # voxels closer than this many voxel sizes are neighbours
REACH_SLACK_M = 0.05  # a layer's points lie within this (and the window) of its arc length, geodesically
MAX_BRIDGES = 10  # gaps in the data crossed per branch, at most
FACE_M = 1e-9  # a point on a layer's face is in it (the union point lies on the first layer's), however rounded


@dataclass(frozen=True)
class MainAxis:
    """path : (k, 3) metres, the smoothed guide from the first circle outwards; on_axis : (n,) bool, the
    points of the pieces the path runs through (the main axis, without its side shoots); reach : (n,)
    metres, each point's geodesic distance from the first circle (inf where the graph does not reach);
    path_reach : (k,) metres, that of each path point."""

    path: np.ndarray
    on_axis: np.ndarray
    reach: np.ndarray
    path_reach: np.ndarray


@dataclass(frozen=True)
class FollowedCircles:
    """centres : (m, 3) metres; radii : (m,) metres; normals : (m, 3) unit circle-plane normals;
    on_axis : (n,) bool, the points of the main axis (``MainAxis.on_axis``)."""

    centres: np.ndarray
    radii: np.ndarray
    normals: np.ndarray
    on_axis: np.ndarray


def _geodesic(centroids: np.ndarray, sources: np.ndarray, reach: float, bridge: float
              ) -> tuple[np.ndarray, np.ndarray, object]:
    """Geodesic distance (v,) from ``sources`` over the voxel graph (edges shorter than ``reach`` m;
    pieces cut off by a gap in the data are joined by their shortest link when it is under ``bridge``
    m), the predecessors (v,) and the graph."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import dijkstra
    from scipy.spatial import cKDTree

    tree = cKDTree(centroids)
    pairs = tree.query_pairs(reach, output_type="ndarray").reshape(-1, 2)
    rows, cols = pairs[:, 0].astype(np.int64), pairs[:, 1].astype(np.int64)
    length = np.linalg.norm(centroids[rows] - centroids[cols], axis=1) + 1e-9
    n = len(centroids)
    for _ in range(MAX_BRIDGES + 1):
        graph = coo_matrix((length, (rows, cols)), shape=(n, n)).tocsr()
        dist, pred, _ = dijkstra(graph, directed=False, indices=sources, min_only=True, return_predecessors=True)
        lost = np.flatnonzero(~np.isfinite(dist))
        reached = np.flatnonzero(np.isfinite(dist))
        if len(lost) == 0 or len(reached) == 0:
            break
        gap, nearest = cKDTree(centroids[reached]).query(centroids[lost])
        if gap.min() > bridge:
            break
        k = int(np.argmin(gap))  # one link per round: the shortest; the piece it reaches comes with it
        a, b = int(lost[k]), int(reached[nearest[k]])
        rows, cols = np.append(rows, a), np.append(cols, b)
        length = np.append(length, np.linalg.norm(centroids[[a]] - centroids[[b]], axis=1) + 1e-9)
    return dist, pred, graph


def main_axis(points: np.ndarray, start: np.ndarray, start_radius: float, voxel_m: float,
              bridge_m: float) -> MainAxis:
    """The main axis of a branch's points (n, 3) from its first circle (centre ``start`` (3,), radius
    ``start_radius`` m); voxels of ``voxel_m``; gaps up to ``bridge_m`` are crossed (module docstring)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    voxel_of, centroids, counts = voxelise(points, voxel_m)
    near = np.linalg.norm(centroids - start, axis=1)
    sources = np.flatnonzero(near <= start_radius + voxel_m)
    if len(sources) == 0:
        sources = np.array([int(np.argmin(near))])
    dist, pred, graph = _geodesic(centroids, sources, GRAPH_REACH * voxel_m, bridge_m)
    ok = np.isfinite(dist)
    shell = np.where(ok, np.floor(dist / (SHELL_LAYERS * voxel_m)), -1).astype(np.int64)
    # pieces: voxels of one shell connected within it
    coo = graph.tocoo()
    same = (shell[coo.row] == shell[coo.col]) & (shell[coo.row] >= 0)
    within = coo_matrix((np.ones(int(same.sum())), (coo.row[same], coo.col[same])), shape=graph.shape)
    _, piece = connected_components(within, directed=False)
    piece = np.where(ok, piece, -1)
    pieces = np.unique(piece[ok])
    index = np.full(piece.max() + 2, -1, np.int64)
    index[pieces] = np.arange(len(pieces))
    node = np.where(ok, index[piece], -1)  # (v,) 0..p-1, -1 unreached
    p = len(pieces)
    node_shell = np.zeros(p, np.int64)
    node_shell[node[ok]] = shell[ok]
    weight = np.bincount(node[ok], weights=counts[ok], minlength=p)
    position = np.zeros((p, 3))
    np.add.at(position, node[ok], centroids[ok] * counts[ok, None])
    position /= np.maximum(weight, 1)[:, None]
    # a piece's parent: the piece most of its voxels' predecessors lie in (a shell nearer the start)
    child = node[ok & (pred >= 0)]
    parent_of = node[pred[ok & (pred >= 0)]]
    cross = child != parent_of
    parent = np.full(p, -1, np.int64)
    if cross.any():
        keys, votes = np.unique(child[cross] * p + parent_of[cross], return_counts=True)  # pairs in row order
        pairs = np.column_stack([keys // p, keys % p])
        order = np.lexsort((-votes, pairs[:, 0]))  # per child, most votes first
        pairs = pairs[order]
        first = np.concatenate([[True], pairs[1:, 0] != pairs[:-1, 0]])
        parent[pairs[first, 0]] = pairs[first, 1]
    parent[node_shell <= node_shell[np.maximum(parent, 0)]] = -1  # only towards the start
    subtree = weight.copy()
    for k in np.argsort(-node_shell, kind="stable"):  # outermost first: weights flow to the base
        if parent[k] >= 0:
            subtree[parent[k]] += subtree[k]
    children: list[list[int]] = [[] for _ in range(p)]
    for k in np.flatnonzero(parent >= 0):
        children[int(parent[k])].append(int(k))
    roots = np.flatnonzero(parent < 0)
    s = int(roots[np.argmax(subtree[roots])])
    path = [s]
    while children[s]:
        s = max(children[s], key=lambda c: float(subtree[c]))
        path.append(s)
    on_axis = np.isin(node, path)[voxel_of]
    guide = np.vstack([start, _smooth(position[path])])
    node_reach = np.bincount(node[ok], weights=(dist * counts)[ok], minlength=p) / np.maximum(weight, 1)
    return MainAxis(guide, on_axis, dist[voxel_of], np.concatenate([[0.0], np.maximum.accumulate(node_reach[path])]))


def _smooth(path: np.ndarray, width: int = 3) -> np.ndarray:
    """(k, 3) a running mean of ``width`` points along ``path`` (k, 3) (shorter at the ends)."""
    if len(path) < 3:
        return path
    half, k = width // 2, len(path)
    lo, hi = np.maximum(np.arange(k) - half, 0), np.minimum(np.arange(k) + half + 1, k)
    total = path[lo].astype(np.float64)  # each window summed from its first point on, as np.mean sums it
    for step in range(1, 2 * half + 1):
        more = lo + step < hi
        total[more] += path[(lo + step)[more]]
    return total / (hi - lo)[:, None]


def _arc(path: np.ndarray) -> np.ndarray:
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])


def _at(path: np.ndarray, arc: np.ndarray, s: np.ndarray) -> np.ndarray:
    """(m, 3) the points at arc lengths ``s`` (m,) (metres, clipped to the path) of ``path`` (k, 3) with arc
    lengths ``arc`` (k,)."""
    s = np.asarray(s, dtype=np.float64)
    if len(arc) < 2:
        return np.repeat(path[:1], len(s), axis=0)
    k = np.clip(np.searchsorted(arc, s) - 1, 0, len(arc) - 2)
    w = np.clip((s - arc[k]) / np.maximum(arc[k + 1] - arc[k], 1e-12), 0.0, 1.0)
    return path[k] + w[:, None] * (path[k + 1] - path[k])


def _plane(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors (3,) spanning the plane normal to unit ``n`` (3,)."""
    x, y, z = float(n[0]), float(n[1]), float(n[2])
    u = np.array([0.0, -z, y]) if abs(x) <= min(abs(y), abs(z)) else (
        np.array([z, 0.0, -x]) if abs(y) <= abs(z) else np.array([-y, x, 0.0]))  # n x the axis least along it
    u /= np.sqrt(u @ u)
    return u, np.array([y * u[2] - z * u[1], z * u[0] - x * u[2], x * u[1] - y * u[0]])


def follow_branch(points: np.ndarray, start: np.ndarray, start_radius: float, direction: np.ndarray,
                  cfg: ReconConfig, rng: np.random.Generator, max_radius: float,
                  trusted_start: bool = True) -> FollowedCircles:
    """Circles along a branch's main axis through its points (n, 3), one per ``cfg.branch_layer_m`` of
    arc length, from the start circle (centre ``start`` (3,), radius ``start_radius`` m, growing along
    unit ``direction`` (3,)) outwards; none wider than ``max_radius``. Each is held to the circle before
    it as ``recon.circles.layered_circles`` holds its layers (radius within ``cfg.radius_jump``, centre
    within ``cfg.centre_jump`` radii); ``cfg.max_missed_layers`` rejected layers in a row, or the end of
    the points, end it. The start circle seeds the first window and is not itself a circle of the stack;
    when it is not ``trusted_start`` (a guess, not fitted to the branch's points) the first circle is free.
    Where the guide goes on beyond the last circle (a tip too thin or sparse for a circle a layer), the last
    radius (the median of the last three) is carried along it, one circle a layer, to where its points end."""
    layer = cfg.branch_layer_m
    axis = main_axis(points, start, start_radius, layer, cfg.bridge_m)
    order = np.argsort(axis.reach[axis.on_axis], kind="stable")
    pts, reach = points[axis.on_axis][order], axis.reach[axis.on_axis][order]
    path, arc = axis.path, _arc(axis.path)
    length = float(arc[-1])
    direction = np.asarray(direction, dtype=np.float64)
    centres: list[np.ndarray] = []
    radii: list[float] = []
    normals: list[np.ndarray] = []
    last, t, ref_r = np.asarray(start, dtype=np.float64), direction, float(start_radius)
    missed, held, last_s = 0, trusted_start, 0.0
    # the layers' arc lengths (summed one layer at a time) and the guide there, all at once
    steps = np.cumsum(np.concatenate([[-layer], np.full(int((length + 0.5 * layer) / layer) + 2, layer)]))[1:]
    steps = steps[steps <= length + 0.5 * layer]
    aheads = _at(path, arc, steps + TANGENT_HALF_SPAN_M) - _at(path, arc, steps - TANGENT_HALF_SPAN_M)
    on_guide = _at(path, arc, steps)
    guide_reach = np.interp(steps, arc, axis.path_reach)
    for i, s in enumerate(steps.tolist()):
        if missed > cfg.max_missed_layers:
            break
        ahead = aheads[i]
        span = float(np.sqrt(ahead @ ahead))
        t = ahead / span if span > 1e-9 else t  # a guide that stalls: carry on as before
        if s < TANGENT_HALF_SPAN_M:  # near the start the branch axis from its basal cylinder leads
            w = max(s, 0.0) / TANGENT_HALF_SPAN_M
            t = (1 - w) * direction + w * t
            t /= np.sqrt(t @ t)
        pred = last + float((on_guide[i] - last) @ t) * t  # the last centre carried to this plane
        u, v = _plane(t)
        window = cfg.window_radius_factor * ref_r + cfg.window_margin_m
        g = float(guide_reach[i])
        lo_i, hi_i = np.searchsorted(reach, [g - REACH_SLACK_M - window, g + REACH_SLACK_M + window])
        rel = pts[lo_i:hi_i] - pred
        slab = rel[np.abs(rel @ t) < 0.5 * layer + FACE_M]
        xy = np.column_stack([slab @ u, slab @ v])
        win = xy[np.hypot(xy[:, 0], xy[:, 1]) < window]
        hi = min(ref_r * (1 + cfg.radius_jump), max_radius) if held else max_radius
        lo = max(ref_r * (1 - cfg.radius_jump) if held else 0.001, 0.001, min(cfg.circle_inlier_m, 0.5 * hi))
        prior = (np.zeros(2), ref_r, cfg.prior_weight) if held and cfg.prior_weight > 0 else None
        circle = ransac_circle(win, rng, cfg.ransac_iterations, cfg.circle_inlier_m, (lo, max(hi, lo)), prior)
        good = circle is not None and circle.inliers >= max(5, 0.3 * len(win))
        if good and held and np.linalg.norm(circle.center) > cfg.centre_jump * ref_r + 0.5 * cfg.window_margin_m:
            good = False
        if not good:
            missed += 1 if centres else 0  # nothing yet: keep going out to the first good layer
            continue
        missed, held, last_s = 0, True, s
        last = pred + circle.center[0] * u + circle.center[1] * v
        centres.append(last)
        radii.append(circle.radius)
        normals.append(t)
        ref_r = median_of_few(radii[-3:])
    if not centres:
        return FollowedCircles(np.zeros((0, 3)), np.zeros(0), np.zeros((0, 3)), axis.on_axis)
    radii_out = running_median(np.asarray(radii), cfg.radius_median)
    rest = np.flatnonzero(steps > last_s + 0.5 * layer)  # the guide goes on where no circle could be fitted
    if len(rest):  # a thin tip: the last radius carried along the guide, out to its points' end
        tip = aheads[rest] / np.maximum(np.linalg.norm(aheads[rest], axis=1, keepdims=True), 1e-12)
        centres.extend(on_guide[rest])
        normals.extend(tip)
        radii_out = np.concatenate([radii_out, np.full(len(rest), float(np.median(radii[-3:])))])
    return FollowedCircles(np.asarray(centres), radii_out, np.asarray(normals), axis.on_axis)


def off_trunk(points: np.ndarray, trunk_point: np.ndarray, trunk_axis: np.ndarray, trunk_radius: float,
              clearance_m: float) -> np.ndarray:
    """(n,) bool: the points (n, 3) farther than ``clearance_m`` outside the trunk (through ``trunk_point``
    along unit ``trunk_axis``, radius ``trunk_radius`` m). The segmentation can leave trunk bark with a
    branch near its union; fitted with the branch's own points, they would widen its basal circles."""
    d = points - trunk_point
    off = np.linalg.norm(d - (d @ trunk_axis)[:, None] * trunk_axis, axis=1)
    return off > trunk_radius + clearance_m

