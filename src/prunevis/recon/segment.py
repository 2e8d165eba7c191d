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
    height of its union with the trunk; attach : (b, 3) metres, the branch point nearest the trunk."""

    trunk: LayeredCircles
    trunk_mask: np.ndarray
    branch_points: list[np.ndarray]
    attach: np.ndarray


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
    return trunk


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


def segment_tree(points: np.ndarray, ground_z: float, cfg: ReconConfig, rng: np.random.Generator,
                 trunk: LayeredCircles | None = None) -> Segmentation:
    """Trunk circles, trunk mask (n,) and primary-branch point sets of a levelled cloud (n, 3)."""
    if trunk is None:
        trunk = fit_trunk(points, ground_z, cfg, rng)
    dist = trunk_distance(points, trunk)
    axis_xy = np.interp(points[:, 2], trunk.centers[:, 2], trunk.centers[:, 0]), np.interp(
        points[:, 2], trunk.centers[:, 2], trunk.centers[:, 1])
    horizontal = np.hypot(points[:, 0] - axis_xy[0], points[:, 1] - axis_xy[1])
    in_trunk_span = points[:, 2] <= trunk.centers[-1, 2] + cfg.trunk_layer_m
    trunk_mask = (dist < cfg.trunk_clearance_m) & in_trunk_span
    rest_idx = np.nonzero(~trunk_mask & (horizontal < cfg.max_radius_m))[0]
    rest = points[rest_idx]
    labels = connected_pieces(rest, cfg.cluster_eps_m)
    pieces: list[tuple[float, np.ndarray, np.ndarray]] = []
    if len(rest):
        order = np.argsort(labels, kind="stable")
        bounds = np.flatnonzero(np.diff(labels[order])) + 1
        for group in np.split(order, bounds):
            if len(group) < cfg.min_branch_points:
                continue
            d = dist[rest_idx[group]]
            k = int(np.argmin(d))
            if d[k] > cfg.attach_distance_m:
                continue
            pts = rest[group]
            pieces.append((float(pts[k, 2]), pts, pts[k]))
    pieces.sort(key=lambda p: p[0])
    attach = np.array([p[2] for p in pieces]).reshape(-1, 3)
    return Segmentation(trunk, trunk_mask, [p[1] for p in pieces], attach)
