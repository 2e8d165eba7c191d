"""Automatic trunk / primary-branch segmentation of a levelled tree cloud (+z up).

The trunk is found first (densest column above the ground, then stacked circles upwards); points
within its radius + a clearance of its axis are trunk points; the rest is cut into pieces connected
within ``cluster_eps_m``, and each large piece that touches the trunk is a primary branch (with the
shoots growing from it).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import PrunevisError
from .circles import LayeredCircles, layered_circles, ransac_circle
from .config import ReconConfig


@dataclass(frozen=True, eq=False)
class Segmentation:
    """trunk : the trunk's circles; branch_points : one (k, 3) array per primary branch, ordered by the
    height of its union with the trunk; attach : (b, 3) metres, the branch point nearest the trunk;
    spacing : the sampling distance of the non-trunk points (m, ``point_spacing``);
    noise : the points' robust spread about the trunk surface (m); labels : (n,) per input point, 0
    unassigned, 1 trunk, 2 + k primary k (None where the segmentation does not label points)."""

    trunk: LayeredCircles
    trunk_mask: np.ndarray
    branch_points: list[np.ndarray]
    attach: np.ndarray
    spacing: float = 0.0  # sampling distance of the non-trunk points, metres
    noise: float = 0.0  # robust spread of the points about the trunk surface, metres
    labels: np.ndarray | None = None


def trunk_seed(points: np.ndarray, ground_z: float, cfg: ReconConfig,
               rng: np.random.Generator) -> tuple[np.ndarray, float]:
    """Centre (2,) and radius (m) of the trunk just above the ground: the densest 4 cm column of the
    lowest 25 cm, then a RANSAC circle on the points within 15 cm of it."""
    z0 = ground_z + cfg.trunk_start_m
    low = points[(points[:, 2] >= z0) & (points[:, 2] < z0 + 0.25)]
    if len(low) < 20:
        raise PrunevisError(f"no trunk: only {len(low)} points in the 25 cm above the ground (z = {ground_z:.3f} m)")
    cell = 0.04
    keys = np.floor(low[:, :2] / cell).astype(np.int64)
    uniq, inverse, counts = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
    # a column and its 8 neighbours
    score = np.zeros(len(uniq))
    lookup = {tuple(k): i for i, k in enumerate(uniq)}
    for i, k in enumerate(uniq):
        score[i] = sum(counts[lookup[(k[0] + dx, k[1] + dy)]] for dx in (-1, 0, 1) for dy in (-1, 0, 1)
                       if (k[0] + dx, k[1] + dy) in lookup)
    best = uniq[int(np.argmax(score))]
    centre = (best + 0.5) * cell
    near = low[np.linalg.norm(low[:, :2] - centre, axis=1) < 0.15]
    slab = near[near[:, 2] < near[:, 2].min() + 0.08]
    circle = ransac_circle(slab[:, :2], rng, cfg.ransac_iterations * 2, cfg.circle_inlier_m * 1.5, (0.004, 0.15))
    if circle is None:
        return np.median(near[:, :2], axis=0), 0.03
    return circle.center, circle.radius


def fit_trunk(points: np.ndarray, ground_z: float, cfg: ReconConfig, rng: np.random.Generator) -> LayeredCircles:
    """Stacked circles of the trunk: layers parallel to the ground with the adaptive window."""
    centre, radius = trunk_seed(points, ground_z, cfg, rng)
    trunk = layered_circles(points, cfg, rng, cfg.trunk_layer_m, ground_z + cfg.trunk_start_m, centre, radius)
    if len(trunk.radii) < 2:
        raise PrunevisError("no trunk: fewer than two trunk layers gave a circle (is +z up? try --up)")
    inlier = cfg.noise_inlier_factor * surface_noise(points, trunk)
    if inlier > 1.2 * cfg.circle_inlier_m:  # noisier than the defaults assume: refit with wider inliers
        cfg = noise_scaled(cfg, inlier)
        wider = layered_circles(points, cfg, rng, cfg.trunk_layer_m, ground_z + cfg.trunk_start_m, centre, radius)
        if len(wider.radii) >= 2:
            trunk = wider
    cap = cfg.trunk_taper_cap * float(np.median(trunk.radii[:5]))  # a trunk does not thicken upwards
    if trunk.radii.max() > cap:
        capped = layered_circles(points, cfg, rng, cfg.trunk_layer_m, ground_z + cfg.trunk_start_m, centre,
                                 min(radius, cap), max_radius=cap)
        if len(capped.radii) >= 2:
            trunk = capped
    return _continue_trunk(points, trunk, cfg, rng, cap)


def _continue_trunk(points: np.ndarray, trunk: LayeredCircles, cfg: ReconConfig, rng: np.random.Generator,
                    cap: float, tries: int = 3) -> LayeredCircles:
    """Pick the trunk up again where its stack stopped below the top of the cloud (a fork, a bend, an
    occluded stretch): a circle of about the last radius within 15 cm of the last centre, in the
    lowest 6 cm of the points up to 25 cm above the last layer, restarts the stack from there. No
    circle is wider than ``cap`` (m)."""
    for _ in range(tries):
        top, r = trunk.centers[-1], float(trunk.radii[-1])
        z = points[:, 2]
        near = np.hypot(points[:, 0] - top[0], points[:, 1] - top[1]) < 0.15
        above = points[near & (z > top[2] + cfg.trunk_layer_m) & (z < top[2] + 0.25)]
        if len(above) < 20:
            break
        slab = above[above[:, 2] < above[:, 2].min() + 0.06]
        circle = ransac_circle(slab[:, :2], rng, cfg.ransac_iterations, cfg.circle_inlier_m,
                               (0.6 * r, min(1.4 * r, cap)), (top[:2], r, cfg.prior_weight))
        if circle is None or circle.inliers < 10:
            break
        z0 = float(slab[:, 2].min())
        more = layered_circles(points, cfg, rng, cfg.trunk_layer_m, z0, circle.center, circle.radius, max_radius=cap)
        if len(more.radii) < 3:
            break
        trunk = LayeredCircles(np.concatenate([trunk.centers, more.centers]), np.concatenate([trunk.radii, more.radii]),
                               np.concatenate([trunk.point_counts, more.point_counts]))
    return trunk


def surface_noise(points: np.ndarray, trunk: LayeredCircles) -> float:
    """Robust standard deviation (m) of the points within 2 cm of the trunk surface about it
    (1.4826 x the median absolute deviation of their distances)."""
    d = trunk_distance(points, trunk)
    span = (points[:, 2] >= trunk.centers[0, 2]) & (points[:, 2] <= trunk.centers[-1, 2])
    near = d[span & (np.abs(d) < 0.02)]
    if len(near) < 20:
        return 0.0
    return float(1.4826 * np.median(np.abs(near - np.median(near))))


def noise_scaled(cfg: ReconConfig, inlier: float) -> ReconConfig:
    """``cfg`` with circle and cylinder inlier distances of at least ``inlier`` metres."""
    return cfg.replace(circle_inlier_m=max(cfg.circle_inlier_m, inlier),
                       cylinder_inlier_m=max(cfg.cylinder_inlier_m, inlier))


def trunk_distance(points: np.ndarray, trunk: LayeredCircles) -> np.ndarray:
    """(n,) metres from each point to the trunk surface (negative inside); above the top circle the
    distance to that circle's centre minus its radius."""
    zc = trunk.centers[:, 2]
    cx = np.interp(points[:, 2], zc, trunk.centers[:, 0])
    cy = np.interp(points[:, 2], zc, trunk.centers[:, 1])
    r = np.interp(points[:, 2], zc, trunk.radii)
    radial = np.hypot(points[:, 0] - cx, points[:, 1] - cy) - r
    above = points[:, 2] > zc[-1]
    if above.any():
        top = trunk.centers[-1]
        radial[above] = np.linalg.norm(points[above] - top, axis=1) - trunk.radii[-1]
    return radial


def connected_pieces(points: np.ndarray, eps: float) -> np.ndarray:
    """(n,) label of the piece each point belongs to (points chained within ``eps`` metres)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    n = len(points)
    if n == 0:
        return np.zeros(0, np.int64)
    pairs = cKDTree(points).query_pairs(eps, output_type="ndarray")
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, labels = connected_components(graph, directed=False)
    return labels


def point_spacing(points: np.ndarray) -> float:
    """The sampling distance (m): the 30th percentile of the distances from each point to its nearest
    neighbour (a low percentile, so isolated flying pixels do not count; 0 for fewer than 10 points)."""
    from scipy.spatial import cKDTree

    if len(points) < 10:
        return 0.0
    d, _ = cKDTree(points).query(points, k=2)
    return float(np.percentile(d[:, 1], 30))


def merge_close_groups(points: np.ndarray, groups: list[np.ndarray], distance: float) -> list[np.ndarray]:
    """Index groups (each into ``points`` (n, 3)) joined where their centroids lie within ``distance``
    metres (single linkage): the near and far sides of one branch's base, which the clearance round the
    trunk can cut apart, form one union, not two."""
    if len(groups) < 2:
        return groups
    centroids = np.array([points[g].mean(axis=0) for g in groups])
    labels = connected_pieces(centroids, distance)
    return [np.concatenate([g for g, lab in zip(groups, labels) if lab == k]) for k in np.unique(labels)]


def split_at_unions(points: np.ndarray, dist: np.ndarray, eps: float,
                    cfg: ReconConfig) -> list[tuple[np.ndarray, np.ndarray]]:
    """Split a piece (k, 3) that meets the trunk in more than one place (two branches whose tips or
    shoots touch): the points within ``attach_distance_m`` of the trunk surface (``dist`` (k,)) form
    unions; each point goes to the union nearest along the piece (shortest path over links shorter
    than ``eps``). Returns (points, dist) per part; the piece itself when it has one union."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import dijkstra
    from scipy.spatial import cKDTree

    near = np.flatnonzero(dist <= cfg.attach_distance_m)
    if len(near) < 2:
        return [(points, dist)]
    union_labels = connected_pieces(points[near], eps)
    groups = [near[union_labels == u] for u in np.unique(union_labels)]
    groups = merge_close_groups(points, [g for g in groups if len(g) >= 5], cfg.union_merge_m)
    if len(groups) < 2:
        return [(points, dist)]
    pairs = cKDTree(points).query_pairs(eps, output_type="ndarray")
    weights = np.linalg.norm(points[pairs[:, 0]] - points[pairs[:, 1]], axis=1) + 1e-9
    n = len(points)
    graph = coo_matrix((weights, (pairs[:, 0], pairs[:, 1])), shape=(n, n)).tocsr()
    sources = np.concatenate(groups)
    owner = np.repeat(np.arange(len(groups)), [len(g) for g in groups])
    _, _, nearest = dijkstra(graph, directed=False, indices=sources, min_only=True, return_predecessors=True)
    lookup = np.full(n, -1)
    lookup[sources] = owner
    part = np.where(nearest >= 0, lookup[np.maximum(nearest, 0)], -1)
    return [(points[part == g], dist[part == g]) for g in range(len(groups)) if np.any(part == g)]


def join_fragments(attached: list[tuple[np.ndarray, np.ndarray]], loose: list[np.ndarray],
                   bridge_m: float, rounds: int = 3) -> list[tuple[np.ndarray, np.ndarray]]:
    """Give each loose fragment (k, 3) (a stretch of branch cut off by a gap in the data: occlusion,
    a thin stretch the fusion lost) to the attached piece (points (k, 3), trunk distances (k,)) it
    comes within ``bridge_m`` metres of, nearest first; ``rounds`` passes, so chains of fragments
    follow. Fragments that join nothing are dropped. Returns the attached pieces, grown."""
    from scipy.spatial import cKDTree

    if not attached or not loose or bridge_m <= 0:
        return attached
    parts = [[pts] for pts, _ in attached]
    dists = [[d] for _, d in attached]
    frontier = [pts for pts, _ in attached]
    for _ in range(rounds):
        if not loose or not frontier:
            break
        owner = np.repeat(np.arange(len(frontier)), [len(f) for f in frontier])
        tree = cKDTree(np.concatenate(frontier))
        frontier_next: list[np.ndarray] = [np.zeros((0, 3))] * len(attached)
        still = []
        for frag in loose:
            gap, idx = tree.query(frag, distance_upper_bound=bridge_m)
            if not np.isfinite(gap).any():
                still.append(frag)
                continue
            j = int(owner[idx[int(np.argmin(gap))]])
            parts[j].append(frag)
            dists[j].append(np.full(len(frag), np.inf))
            frontier_next[j] = np.concatenate([frontier_next[j], frag])
        loose = still
        frontier = frontier_next
        if not any(len(f) for f in frontier):
            break
    return [(np.concatenate(p), np.concatenate(d)) for p, d in zip(parts, dists)]


def segment_tree(points: np.ndarray, ground_z: float, cfg: ReconConfig, rng: np.random.Generator,
                 trunk: LayeredCircles | None = None) -> Segmentation:
    """Trunk circles, trunk mask (n,) and primary-branch point sets of a levelled cloud (n, 3)."""
    if trunk is None:
        trunk = fit_trunk(points, ground_z, cfg, rng)
    noise = surface_noise(points, trunk)
    dist = trunk_distance(points, trunk)
    axis_xy = np.interp(points[:, 2], trunk.centers[:, 2], trunk.centers[:, 0]), np.interp(
        points[:, 2], trunk.centers[:, 2], trunk.centers[:, 1])
    horizontal = np.hypot(points[:, 0] - axis_xy[0], points[:, 1] - axis_xy[1])
    in_trunk_span = points[:, 2] <= trunk.centers[-1, 2] + cfg.trunk_layer_m
    trunk_mask = (dist < cfg.trunk_clearance_m) & in_trunk_span
    rest_idx = np.nonzero(~trunk_mask & (horizontal < cfg.max_radius_m))[0]
    rest = points[rest_idx]
    spacing = point_spacing(rest)
    eps = max(cfg.cluster_eps_m, cfg.cluster_spacing_factor * spacing)
    labels = connected_pieces(rest, eps)
    attached: list[tuple[np.ndarray, np.ndarray]] = []
    loose: list[np.ndarray] = []
    if len(rest):
        order = np.argsort(labels, kind="stable")
        bounds = np.flatnonzero(np.diff(labels[order])) + 1
        for group in np.split(order, bounds):
            if dist[rest_idx[group]].min() > cfg.attach_distance_m:
                loose.append(rest[group])
                continue
            for pts, d in split_at_unions(rest[group], dist[rest_idx[group]], eps, cfg):
                if d.min() <= cfg.attach_distance_m:
                    attached.append((pts, d))
                else:
                    loose.append(pts)
    attached = join_fragments(attached, loose, cfg.bridge_m)
    pieces: list[tuple[float, np.ndarray, np.ndarray]] = []
    for pts, d in attached:
        k = int(np.argmin(d))
        if len(pts) >= cfg.min_branch_points:
            pieces.append((float(pts[k, 2]), pts, pts[k]))
    pieces.sort(key=lambda p: p[0])
    attach = np.array([p[2] for p in pieces]).reshape(-1, 3)
    return Segmentation(trunk, trunk_mask, [p[1] for p in pieces], attach, spacing, noise)
