"""Front/back merge: skeleton features for an initial transform, ICP on what both views see.

Each levelled view gets a skeleton: trunk circle centres in layers twice as thick as the model's
(unbiased even from one side, since a circle fitted to half a ring still finds its centre) and, per
primary branch, its union point, growing direction, length and axis samples (centroids of 1 cm
slices, moved back by the half-cylinder offset). The geometric attributes of a branch node (height
of the union = distance to the root along the trunk, angle with the trunk, length) give
correspondences between views for every candidate turn about the trunk; the best-scoring turn and
its matched nodes give the initial transform. A trimmed point-to-point ICP then refines it on the
skeleton points only, since front and back see opposite halves of every surface. Both views are
levelled on their floors first, so the transform is a turn about +z and a shift.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import PrunevisError
from .config import ReconConfig
from .segment import segment_tree


@dataclass(frozen=True, eq=False)
class Skeleton:
    """trunk : (t, 3) circle centres; nodes : (b, 3) union points; directions : (b, 3) unit;
    lengths : (b,) metres; samples : (s, 3) all skeleton points (trunk centres + branch axes)."""

    trunk: np.ndarray
    nodes: np.ndarray
    directions: np.ndarray
    lengths: np.ndarray
    samples: np.ndarray


@dataclass(frozen=True)
class MergeResult:
    transform: np.ndarray  # (4, 4) moving -> reference
    residual_m: float  # ICP inlier RMSE on the skeletons
    overlap: float  # fraction of moving skeleton points near the reference skeleton
    matched: int  # branch nodes matched for the initial transform
    initial: str  # "poses" or "skeleton"


HALF_CYLINDER_OFFSET = np.pi / 4  # mean depth of a cylinder's visible half, sampled evenly across the image


def _axis_samples(pts: np.ndarray, attach: np.ndarray, d: np.ndarray, camera: np.ndarray | None) -> np.ndarray:
    """Centroids (s, 3) of 1 cm slices of a branch along unit ``d``, moved away from the camera by
    pi/4 r: the centroid of the visible half of a cylinder of radius r lies that far in front of its
    axis (r = sqrt(3) x the spread across the view, as for points even across the width 2 r)."""
    t = (pts - attach) @ d
    bins = np.floor(t / 0.01).astype(np.int64)
    uniq, inv = np.unique(bins, return_inverse=True)
    cnt = np.bincount(inv, minlength=len(uniq))
    sums = np.column_stack([np.bincount(inv, weights=pts[:, k], minlength=len(uniq)) for k in range(3)])
    means = sums / cnt[:, None]
    if camera is None:
        return means[cnt >= 3]
    view = means.mean(axis=0) - camera
    view -= (view @ d) * d
    view /= max(float(np.linalg.norm(view)), 1e-9)
    across = np.cross(d, view)
    spread = (pts - means[inv]) @ across
    radius = np.sqrt(3.0) * float(np.std(spread))
    return means[cnt >= 3] + HALF_CYLINDER_OFFSET * radius * view


def skeleton(points: np.ndarray, ground_z: float, cfg: ReconConfig, rng: np.random.Generator,
             camera: np.ndarray | None = None) -> Skeleton:
    """The skeleton of one levelled view (points (n, 3), metres, +z up); ``camera`` (3,) is the
    viewpoint in the same frame (branch axes are corrected for seeing only their near half)."""
    seg = segment_tree(points, ground_z, cfg.replace(trunk_layer_m=2 * cfg.trunk_layer_m, bridge_m=0.0), rng)
    nodes, dirs, lengths, samples = [], [], [], [seg.trunk.centers]
    for pts, attach in zip(seg.branch_points, seg.attach):
        centred = pts - pts.mean(axis=0)
        d = np.linalg.svd(centred, full_matrices=False)[2][0]
        if float((pts.mean(axis=0) - attach) @ d) < 0:
            d = -d
        samples.append(_axis_samples(pts, attach, d, camera))
        nodes.append(attach)
        dirs.append(d)
        lengths.append(float(((pts - attach) @ d).max()))
    return Skeleton(seg.trunk.centers, np.array(nodes).reshape(-1, 3), np.array(dirs).reshape(-1, 3),
                    np.array(lengths), np.concatenate(samples))


def _yaw(theta: float) -> np.ndarray:
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _match(ref: Skeleton, mov: Skeleton, rot: np.ndarray, shift: np.ndarray) -> tuple[float, np.ndarray]:
    """Matching cost and (k, 2) index pairs of branch nodes after turning ``mov`` by rot + shift."""
    from scipy.optimize import linear_sum_assignment

    if len(ref.nodes) == 0 or len(mov.nodes) == 0:
        return 0.0, np.zeros((0, 2), np.int64)
    nodes = mov.nodes @ rot.T + shift
    dirs = mov.directions @ rot.T
    dz = np.abs(ref.nodes[:, None, 2] - nodes[None, :, 2]) / 0.05
    ang = np.arccos(np.clip(ref.directions @ dirs.T, -1, 1)) / np.radians(20.0)
    dl = np.abs(ref.lengths[:, None] - mov.lengths[None, :]) / np.maximum(ref.lengths[:, None], 0.1)
    cost = dz**2 + ang**2 + dl**2
    rows, cols = linear_sum_assignment(cost)
    keep = cost[rows, cols] < 3.0
    pairs = np.column_stack([rows[keep], cols[keep]])
    # a match scores 3 - cost; unmatched nodes score nothing
    return float(np.sum(3.0 - cost[rows[keep], cols[keep]])), pairs


def initial_transform(ref: Skeleton, mov: Skeleton) -> tuple[np.ndarray, int]:
    """4x4 moving -> reference: a turn about +z and a shift, from matched branch nodes (levelled views).

    Every turn in 2 deg steps is tried (trunk bases put together); the best-scoring one is refined by a
    least-squares turn + shift over the matched nodes and the trunk centres.
    """
    best = (-1.0, 0.0, np.zeros((0, 2), np.int64))
    for theta in np.radians(np.arange(0.0, 360.0, 2.0)):
        rot = _yaw(theta)
        shift = ref.trunk[0] - rot @ mov.trunk[0]
        shift[2] = 0.0
        score, pairs = _match(ref, mov, rot, shift)
        if score > best[0]:
            best = (score, theta, pairs)
    _, theta, pairs = best
    rot = _yaw(theta)
    n = min(len(ref.trunk), len(mov.trunk))
    src = np.concatenate([mov.trunk[:n], mov.nodes[pairs[:, 1]]])
    dst = np.concatenate([ref.trunk[:n], ref.nodes[pairs[:, 0]]])
    if len(pairs) >= 2:  # least-squares yaw + translation (2D Procrustes on xy)
        a = src[:, :2] - src[:, :2].mean(0)
        b = dst[:, :2] - dst[:, :2].mean(0)
        h = a.T @ b
        rot = _yaw(float(np.arctan2(h[0, 1] - h[1, 0], h[0, 0] + h[1, 1])))
    out = np.eye(4)
    out[:3, :3] = rot
    out[:3, 3] = dst.mean(0) - rot @ src.mean(0)
    out[2, 3] = 0.0  # both views are levelled on their floors
    return out, len(pairs)


def _yaw_fit(src: np.ndarray, dst: np.ndarray, weights: np.ndarray | None = None) -> np.ndarray:
    """4x4 turn about +z and shift that best maps src (k, 3) onto dst (k, 3) (weighted least squares)."""
    w = np.ones(len(src)) if weights is None else weights
    w = w / w.sum()
    cs, cd = w @ src, w @ dst
    a = src[:, :2] - cs[:2]
    b = dst[:, :2] - cd[:2]
    h = (a * w[:, None]).T @ b
    out = np.eye(4)
    out[:3, :3] = _yaw(float(np.arctan2(h[0, 1] - h[1, 0], h[0, 0] + h[1, 1])))
    out[:3, 3] = cd - out[:3, :3] @ cs
    return out


def refine(ref: Skeleton, mov: Skeleton, init: np.ndarray, cfg: ReconConfig) -> tuple[np.ndarray, float]:
    """Trimmed ICP of the moving skeleton's points onto the reference's from ``init``, over a turn about
    +z and a shift (both views are levelled, so tilt is not free). Correspondences: nearest points
    within ``icp_distance_m``, halved down to 1 cm as it converges, the worst 30 % dropped. Trunk
    centres (unbiased) together weigh ``trunk_weight`` times all branch samples, so they fix the shift
    while the branches, spread round the trunk, fix the turn. Returns the 4x4 transform and the RMS
    distance (m) of the kept pairs."""
    from scipy.spatial import cKDTree

    tree = cKDTree(ref.samples)
    n_trunk = len(mov.trunk)
    n = len(mov.samples)
    base_w = np.ones(n)
    if 0 < n_trunk < n:
        base_w[:n_trunk] = cfg.trunk_weight * (n - n_trunk) / n_trunk
    transform = init.copy()
    limit = cfg.icp_distance_m
    rms = float("nan")
    for _ in range(60):
        moved = mov.samples @ transform[:3, :3].T + transform[:3, 3]
        dist, idx = tree.query(moved, distance_upper_bound=limit)
        ok = np.isfinite(dist)
        if ok.sum() < 6:
            break
        keep = ok & (dist <= np.quantile(dist[ok], 0.7))
        step = _yaw_fit(moved[keep], ref.samples[idx[keep]], base_w[keep])
        transform = step @ transform
        rms = float(np.sqrt(np.mean(dist[keep] ** 2)))
        if np.linalg.norm(step[:3, 3]) < 1e-5 and abs(step[1, 0]) < 1e-5:
            if limit <= 0.01:
                break
            limit = max(0.01, limit / 2)
    return transform, rms


def trunk_overlap(ref: np.ndarray, mov: np.ndarray, distance: float) -> float:
    """Fraction of the moving trunk centres (m, 3), in the height span both trunks cover, within
    ``distance`` metres of the reference trunk axis (its centres (r, 3) joined by straight pieces);
    0 when the spans share less than 10 cm."""
    lo, hi = max(ref[0, 2], mov[0, 2]), min(ref[-1, 2], mov[-1, 2])
    if hi - lo < 0.1:
        return 0.0
    common = mov[(mov[:, 2] >= lo) & (mov[:, 2] <= hi)]
    axis = np.column_stack([np.interp(common[:, 2], ref[:, 2], ref[:, k]) for k in range(2)])
    return float(np.mean(np.linalg.norm(common[:, :2] - axis, axis=1) <= distance))


def skeleton_residual(ref: Skeleton, mov: Skeleton, transform: np.ndarray, gate_m: float) -> float:
    """RMS distance (m) of the best 70 % of the moving skeleton's points (moved by ``transform``) to
    their nearest reference skeleton points within ``gate_m``; ``gate_m`` when none is that near."""
    from scipy.spatial import cKDTree

    moved = mov.samples @ transform[:3, :3].T + transform[:3, 3]
    dist, _ = cKDTree(ref.samples).query(moved, distance_upper_bound=gate_m)
    ok = np.isfinite(dist)
    if ok.sum() < 6:
        return gate_m
    keep = ok & (dist <= np.quantile(dist[ok], 0.7))
    return float(np.sqrt(np.mean(dist[keep] ** 2)))


def merge_views(ref: Skeleton, mov: Skeleton, use_poses: bool, cfg: ReconConfig) -> MergeResult:
    """Align the moving view's skeleton to the reference one; fail when they do not overlap.

    With poses the skeletons are compared at the poses first: when they agree within
    ``pose_trust_m`` (``skeleton_residual``) the poses are kept, since the skeleton ICP itself is
    only good to about 2 deg (branch axes seen from one side are estimates); otherwise ICP corrects
    them."""
    if use_poses:
        init, matched = np.eye(4), 0
        at_poses = skeleton_residual(ref, mov, init, cfg.icp_distance_m)
        if at_poses <= cfg.pose_trust_m:
            transform, residual = init, at_poses
        else:
            transform, residual = refine(ref, mov, init, cfg)
    else:
        init, matched = initial_transform(ref, mov)
        transform, residual = refine(ref, mov, init, cfg)
    overlap = trunk_overlap(ref.trunk, mov.trunk @ transform[:3, :3].T + transform[:3, 3], cfg.overlap_distance_m)
    if overlap < cfg.overlap_min_fraction:
        raise PrunevisError(
            f"the views do not overlap: after alignment only {100 * overlap:.0f}% of the second view's trunk "
            f"centres lie within {100 * cfg.overlap_distance_m:.1f} cm of the first view's trunk axis (need "
            f"{100 * cfg.overlap_min_fraction:.0f}%)")
    return MergeResult(transform, residual, overlap, matched, "poses" if use_poses else "skeleton")
