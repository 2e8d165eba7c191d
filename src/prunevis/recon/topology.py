"""Trunk / primary-branch segmentation by the tree's own topology (recon/graph.py's segment tree).

The trunk is the leader path: the heaviest way up from the base segment where it ends near the top
and is straight, else the heaviest way among the straight ways to tips near the top, each weighed by
how far inside the search's bounds its tip lies. Every other
child of a leader segment is the root of a primary branch, and the whole subtree below it (its
secondaries and shoots) is that branch's points. A
subtree counts as a primary when it reaches at least ``primary_length_factor`` x the trunk's radius
at its union (and three shells) beyond the leader and holds ``min_branch_points`` points, or when it
is long for its own shape: it reaches ``primary_shape_factor`` x its own radius (from the covariance
of its points) and at least 2 trunk radii (and three shells), with ``SHAPE_SUPPORT`` x
``min_branch_points`` points (a thin shoot or stub on a thick trunk); shorter or thicker ones are
bumps, noise or limb stumps and stay with the trunk. The trunk's circles are fitted to the
leader's points only, followed up to the leader's top, with draws of a fixed seed (``TRUNK_SEED``) on
points in ``steady_order`` (what is bark is the same for every ``ReconConfig.seed`` and point order);
leader points farther than the clearance from that surface go to the primary they touch (the base of
a branch that leaves the trunk at a narrow angle shares its shells).
"""

from __future__ import annotations

import numpy as np

from ..errors import PrunevisError
from .circles import LayeredCircles, grows, layered_circles, ransac_circle
from .config import ReconConfig
from .graph import CloudGraph, SegmentTree, cloud_graph, column_max, column_min, distinct_rows, segment_tree
from .segment import Segmentation, noise_scaled, point_spacing, surface_noise, trunk_distance

BASE_REACH = 2.0  # a branch's base shares the leader's shells this x the trunk's radius from its own points, at most
SHAPE_SUPPORT = 2 / 3  # a branch long for its own radius needs this x min_branch_points points
TRUNK_SEED = 0  # the trunk's circle draws: fixed, so the bark/branch split does not follow cfg.seed


def steady_order(points: np.ndarray, step_m: float = 1e-4) -> np.ndarray:
    """(n,) indices that sort a levelled cloud's points (n, 3) by height (in ``step_m`` steps), then by
    distance from the cloud's median vertical: one order for a point set however it was read, turned
    about the vertical or shifted, so the draws on it come out the same."""
    z = np.floor((points[:, 2] - points[:, 2].min()) / step_m)
    r = np.linalg.norm(points[:, :2] - np.median(points[:, :2], axis=0), axis=1)
    return np.lexsort((r, z))


def segment_centres(tree: SegmentTree, g: CloudGraph) -> np.ndarray:
    """(s, 3) metres: the centroid of each segment's own points."""
    seg = tree.segment_of_voxel
    ok = seg >= 0
    m = len(tree.parent)
    own = np.bincount(seg[ok], weights=g.counts[ok], minlength=m)
    sums = np.column_stack([np.bincount(seg[ok], weights=g.counts[ok] * g.centres[ok, k], minlength=m)
                            for k in range(3)])
    return sums / np.maximum(own, 1e-12)[:, None]


def path_to(tree: SegmentTree, tip: int) -> list[int]:
    """Segments from the root down to ``tip``, base first."""
    path = [tip]
    while tree.parent[path[-1]] >= 0:
        path.append(int(tree.parent[path[-1]]))
    return path[::-1]


def heaviest_way(tree: SegmentTree, children: list[list[int]], root: int, margin: dict[int, float]) -> list[int]:
    """Segments from ``root`` to one of the tips in ``margin`` (tip: how far inside the search's bounds it
    lies, 0 on a bound, 1 at best), base first: at every fork on into the child whose points times the best
    margin of the tips it holds is the largest, so a tip that a small tilt takes across a bound weighs
    next to nothing on either side of it."""
    best = np.full(len(tree.parent), -1.0)
    for tip, m in margin.items():
        path = path_to(tree, tip)
        best[path] = np.maximum(best[path], m)
    path = [root]
    while path[-1] not in margin:
        path.append(max((k for k in children[path[-1]] if best[k] >= 0),
                        key=lambda k: (tree.weight[k] * best[k], tree.weight[k], -k)))
    return path


STEM_SEARCH = ((0.2, 1.05), (0.3, 1.1), (0.5, 1.15))
HEAVY_LEADER = (0.2, 1.1)  # the heaviest way up is the leader when it ends this near the top, this straight


def leader_path(tree: SegmentTree, g: CloudGraph) -> list[int]:
    """Segments of the leader, base first. The heaviest way up (from the heaviest root, on into the
    child holding the most points at every fork) is the leader when its tip lies within
    ``HEAVY_LEADER``'s fraction of the tree's height of the point above the base at the top's height
    and its way up (through segment centroids, every few percent of the height) is at most its bound
    x its base-to-tip distance: a leader that bends keeps its top over a straighter, lighter shoot.
    Else a straight way to a tip near the top, as TreeQSM searches the stem's top: tips within a
    fraction of the height of that point whose way up is at most the round's bound x their base-to-tip
    distance are candidates, each with its margin (how far inside both bounds it lies, 0 on one), and
    the leader is the heaviest way up among them (at every fork on into the child whose points times
    its best candidate's margin are the most), so a thinner limb as straight as the stem that a small
    tilt brings into the round does not take the stem's place, nor a heavier limb whose tip a small
    tilt takes across a bound (it weighs next to nothing either side of it); else
    the search widens (``STEM_SEARCH``: fraction of the height, bound). When no round has a candidate,
    the straightest of the first round's tips (those nearest the top) is the leader."""
    children = tree.children()
    centre = segment_centres(tree, g)
    roots = np.flatnonzero(tree.parent < 0)
    root = int(roots[np.argmax(tree.weight[roots])])
    tips = [s for s in range(len(tree.parent)) if not children[s] and path_to(tree, s)[0] == root]
    if not tips:
        return [root]
    base = centre[root]
    tip_xyz = centre[tips]
    top = float(tip_xyz[:, 2].max())
    height = max(top - float(base[2]), g.shell_m)
    off = np.hypot(np.hypot(*(tip_xyz[:, :2] - base[:2]).T), top - tip_xyz[:, 2])
    step = max(1, int(round(0.03 * height / g.shell_m)))
    ratios: dict[int, float] = {}

    def ratio(tip: int) -> float:
        if tip not in ratios:
            nodes = centre[path_to(tree, tip)]
            nodes = np.vstack([nodes[::step], nodes[-1:]])
            length = float(np.linalg.norm(np.diff(nodes, axis=0), axis=1).sum())
            ratios[tip] = length / max(float(np.linalg.norm(nodes[-1] - nodes[0])), 1e-12)
        return ratios[tip]

    heavy = root  # TreeQSM's rule for a branch's main axis: on into the child holding the most points
    while children[heavy]:
        heavy = max(children[heavy], key=lambda k: (tree.weight[k], -k))
    near_top, bound = HEAVY_LEADER
    if heavy in tips and off[tips.index(heavy)] < near_top * height and ratio(heavy) <= bound:
        return path_to(tree, heavy)
    first = None
    for fraction, bound in STEM_SEARCH:
        near = [t for t, d in zip(tips, off) if d < fraction * height]
        if near:
            first = min(near, key=lambda t: (ratio(t), t)) if first is None else first
            margin = {t: min(1.0 - d / (fraction * height), (bound - ratio(t)) / (bound - 1.0))
                      for t, d in zip(tips, off) if d < fraction * height and ratio(t) <= bound}
            if margin:
                return heaviest_way(tree, children, root, margin)
    return path_to(tree, first)  # none straight enough: the straightest of those nearest the top


def sparse_scaled(cfg: ReconConfig, spacing: float) -> ReconConfig:
    """``cfg`` with trunk layers, inlier distances and window margins at least as coarse as a cloud
    sampled every ``spacing`` metres needs (unchanged for the dense clouds the defaults are set for)."""
    return cfg.replace(trunk_layer_m=max(cfg.trunk_layer_m, 2.0 * spacing),
                       circle_inlier_m=max(cfg.circle_inlier_m, 0.4 * spacing),
                       cylinder_inlier_m=max(cfg.cylinder_inlier_m, 0.4 * spacing),
                       cylinder_length_m=max(cfg.cylinder_length_m, 8.0 * spacing),
                       window_margin_m=max(cfg.window_margin_m, 2.0 * spacing),
                       branch_layer_m=max(cfg.branch_layer_m, 2.0 * spacing),
                       branch_start_m=max(cfg.branch_start_m, 3.0 * spacing),
                       trunk_clearance_m=max(cfg.trunk_clearance_m, 1.5 * spacing))


def leader_layer(points: np.ndarray, layer_m: float, min_points: int = 40) -> float:
    """The trunk layer depth (m): ``layer_m``, doubled while the median of the leader's points (n, 3)
    per layer in its lowest ten layers is under ``min_points`` (a sparse scan needs thicker layers)."""
    z = points[:, 2] - points[:, 2].min()
    for _ in range(6):
        counts = np.bincount(np.floor(z[z < 10 * layer_m] / layer_m).astype(np.int64), minlength=10)
        if np.median(counts) >= min_points:
            break
        layer_m *= 2.0
    return layer_m


def fit_leader(points: np.ndarray, cfg: ReconConfig, rng: np.random.Generator) -> LayeredCircles:
    """Stacked circles (z layers of ``cfg.trunk_layer_m``) of the leader's points (n, 3), from a circle
    on its lowest layers (at least 150 points of them). A stack wider anywhere than ``trunk_taper_cap`` x
    its lowest radii, or growing faster than ``circles.grows`` allows (a limb running beside the trunk
    taken into its layers), is fitted again with both limits."""
    z0 = float(points[:, 2].min())
    height = 2 * cfg.trunk_layer_m
    while np.count_nonzero(points[:, 2] < z0 + height) < 150 and height < 16 * cfg.trunk_layer_m:
        height *= 2
    slab = points[points[:, 2] < z0 + height]
    extent = float(np.ptp(slab[:, :2], axis=0).max()) if len(slab) else 0.0
    circle = ransac_circle(slab[:, :2], rng, cfg.ransac_iterations * 4, cfg.circle_inlier_m * 1.5,
                           (0.002, max(0.01, extent)))
    if circle is None:
        raise PrunevisError(f"no trunk: no circle fits the {len(slab)} lowest points of the leader")
    cap = max(3.0 * circle.radius, 0.02)
    trunk = layered_circles(points, cfg, rng, cfg.trunk_layer_m, z0, circle.center, circle.radius, max_radius=cap,
                            own_points=True)
    if len(trunk.radii) < 2:
        raise PrunevisError("no trunk: fewer than two trunk layers gave a circle (is the up axis right? try --up)")
    inlier = cfg.noise_inlier_factor * surface_noise(points, trunk)
    if inlier > 1.2 * cfg.circle_inlier_m:  # noisier than the defaults assume: refit with wider inliers
        wider = layered_circles(points, noise_scaled(cfg, inlier), rng, cfg.trunk_layer_m, z0, circle.center,
                                circle.radius, max_radius=cap, own_points=True)
        if len(wider.radii) >= 2:
            trunk = wider
    cap = cfg.trunk_taper_cap * float(np.median(trunk.radii[:5]))  # a trunk does not thicken upwards
    if trunk.radii.max() > cap or grows(trunk, cfg):
        capped = layered_circles(points, cfg, rng, cfg.trunk_layer_m, z0, circle.center, min(circle.radius, cap),
                                 max_radius=cap, own_points=True, limit_growth=True)
        if len(capped.radii) >= 2:
            trunk = capped
    return resume_on_leader(points, trunk, cfg, rng, cap)


def steady_leader(points: np.ndarray, cfg: ReconConfig) -> LayeredCircles:
    """``fit_leader`` of the leader's points (n, 3) in ``steady_order`` with draws of ``TRUNK_SEED``: the
    same trunk (and so the same bark) for every ``cfg.seed``, point order and turn about the vertical."""
    return fit_leader(points[steady_order(points)], cfg, np.random.default_rng(TRUNK_SEED))


def resume_on_leader(points: np.ndarray, trunk: LayeredCircles, cfg: ReconConfig, rng: np.random.Generator,
                     cap: float, min_points: int = 10) -> LayeredCircles:
    """The stack picked up again, layer by layer, wherever it stopped below the top of the leader's
    points (n, 3): the leader is the trunk's own points, so a circle of at most 1.2 x the last radius
    (and ``cap``) on the leader's points of the next three layers, centred on their median, restarts
    it; a trunk that narrows at a fork or leans where it bends is followed to the top."""
    z = points[:, 2]
    top = float(z.max())
    layer = cfg.trunk_layer_m
    start = float(trunk.centers[-1, 2]) + 0.5 * layer
    while start < top - 2 * layer:
        r = float(trunk.radii[-1])
        slab = points[(z >= start) & (z < start + 3 * layer)]
        more = None
        if len(slab) >= min_points:
            centre = np.median(slab[:, :2], axis=0)
            near = slab[np.linalg.norm(slab[:, :2] - centre, axis=1) < 2.0 * r + cfg.window_margin_m]
            circle = ransac_circle(near[:, :2], rng, cfg.ransac_iterations, cfg.circle_inlier_m,
                                   (min(0.002, 0.5 * r), min(1.2 * r, cap)))
            if circle is not None and circle.inliers >= min_points:
                more = layered_circles(points, cfg, rng, layer, start, circle.center, circle.radius,
                                       max_radius=min(1.2 * r, cap), trusted_start=True, own_points=True)
        if more is None or len(more.radii) < 2:
            start += layer
            continue
        trunk = LayeredCircles(np.concatenate([trunk.centers, more.centers]), np.concatenate([trunk.radii, more.radii]),
                               np.concatenate([trunk.point_counts, more.point_counts]))
        start = float(trunk.centers[-1, 2]) + 0.5 * layer
    return trunk


def segment_moments(points: np.ndarray, segment: np.ndarray, m: int) -> np.ndarray:
    """(m, 13): per segment of ``segment`` (n,) (-1: none) the count, the sums of x, y, z and of their
    nine products of its points (n, 3, taken about their mean): summed over a subtree, what the
    covariance of its points needs."""
    ok = segment >= 0
    s, p = segment[ok], points[ok]
    p = p - p.mean(axis=0) if len(p) else p
    cols = [np.ones(len(p))] + [p[:, k] for k in range(3)] + [p[:, i] * p[:, j] for i in range(3) for j in range(3)]
    return np.column_stack([np.bincount(s, c, m) for c in cols])


def own_radius(moments: np.ndarray) -> float:
    """Metres: the radius of a branch from the moments of its points (a row of ``segment_moments``),
    sqrt(2 x the middle eigenvalue of their covariance) (a piece of a cylinder of radius r, short or
    long, has r^2 / 2 across its axis); inf under 3 points."""
    if moments[0] < 3:
        return np.inf
    mean = moments[1:4] / moments[0]
    cov = moments[4:].reshape(3, 3) / moments[0] - np.outer(mean, mean)
    return float(np.sqrt(2.0 * max(float(np.linalg.eigvalsh(cov)[1]), 0.0)))


def primaries(tree: SegmentTree, path: list[int], surface_m: np.ndarray, on_trunk: np.ndarray,
              min_length_m: np.ndarray, lowest_m: np.ndarray,
              near_m: np.ndarray, cfg: ReconConfig, moments: np.ndarray | None = None) -> tuple[list[int], list[int]]:
    """Roots of the primary branches, and the segments off the leader that are trunk after all.

    Children of leader segments are looked at in turn: one whose points lie on the trunk surface
    (``on_trunk`` (s,) bool: a strip of bark the leader's shells cut off, a flare) is trunk, and its
    own children are looked at instead; any other is a primary when its subtree reaches at least
    ``min_length_m`` (s,) metres from the trunk surface (``surface_m`` (s,): the largest distance of
    a segment's points from it) and holds ``min_branch_points`` points, or, given the segments' point
    ``moments`` (``segment_moments``), when it reaches ``near_m`` and ``cfg.primary_shape_factor`` x
    its own radius (``own_radius`` of its subtree's points) with ``SHAPE_SUPPORT`` x
    ``min_branch_points`` points. The rest are stubs. A
    branch that forks into two or more such subtrees where it still comes within ``near_m`` (s,)
    metres of the trunk surface (``lowest_m`` (s,): the smallest distance of a segment's points from
    it) is two branches whose bases touch, not one: the forks are looked at instead."""
    children = tree.children()
    reach = surface_m.copy()  # the farthest each subtree gets
    total = None if moments is None else moments.copy()  # and the moments of its points
    for s in np.argsort(-tree.start, kind="stable"):  # leaves first
        p = tree.parent[s]
        if p >= 0:
            reach[p] = max(reach[p], reach[s])
            if total is not None:
                total[p] += total[s]
    on_path = set(path)
    roots, bark = [], []
    stack = [c for s in path for c in children[s] if c not in on_path]
    while stack:
        c = stack.pop()
        if on_trunk[c]:
            bark.append(c)
            stack.extend(children[c])
            continue
        if not (tree.weight[c] >= cfg.min_branch_points and reach[c] >= min_length_m[c]) and not (
                total is not None and tree.weight[c] >= SHAPE_SUPPORT * cfg.min_branch_points
                and reach[c] >= max(near_m[c], cfg.primary_shape_factor * own_radius(total[c]))):
            continue

        def big(x: int, c: int = c) -> list[int]:
            return [k for k in children[x] if tree.weight[k] >= cfg.min_branch_points and reach[k] >= min_length_m[c]]

        chain = [c]  # down the branch while it stays near the trunk and does not fork
        while len(big(chain[-1])) == 1 and lowest_m[big(chain[-1])[0]] <= near_m[c]:
            chain.append(big(chain[-1])[0])
        if len(big(chain[-1])) >= 2 and lowest_m[chain[-1]] <= near_m[c]:
            bark.extend(chain)
            stack.extend(k for x in chain for k in children[x] if k not in chain)
        else:
            roots.append(c)
    return roots, bark


def grow_bases(points: np.ndarray, labels: np.ndarray, off: np.ndarray, link_m: float,
               reach_m: float = np.inf) -> np.ndarray:
    """Labels (n,) with the leader's points off the trunk surface (``off`` (n,) bool) given to the branch
    (label >= 2) they reach through each other by steps under ``link_m`` metres, nearest first: the
    base of a branch that runs beside the trunk shares its shells, and comes back to it here."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import dijkstra
    from scipy.spatial import cKDTree

    idx = np.flatnonzero(off | (labels >= 2))
    if not off.any() or not (labels >= 2).any():
        return labels
    pairs = cKDTree(points[idx]).query_pairs(link_m, output_type="ndarray").reshape(-1, 2)
    w = np.linalg.norm(points[idx[pairs[:, 0]]] - points[idx[pairs[:, 1]]], axis=1) + 1e-9
    n = len(idx)
    graph = coo_matrix((w, (pairs[:, 0], pairs[:, 1])), shape=(n, n)).tocsr()
    sources = np.flatnonzero(labels[idx] >= 2)
    dist, _, source = dijkstra(graph, directed=False, indices=sources, min_only=True, return_predecessors=True,
                               limit=reach_m)
    grown = labels.copy()
    ok = np.isfinite(dist) & (source >= 0)
    grown[idx[ok]] = labels[idx[source[ok]]]
    return grown


def join_fragments(points: np.ndarray, labels: np.ndarray, near_m: float) -> np.ndarray:
    """Labels (n,) with each branch (label >= 2) whose points mostly lie within ``near_m`` metres of
    one other branch's joined to it, smallest first (the far arc of a branch's base, cut off from the
    near one by a gap in the data, is not a branch of its own)."""
    from scipy.spatial import cKDTree

    labels = labels.copy()
    ids, sizes = np.unique(labels[labels >= 2], return_counts=True)
    for k in ids[np.argsort(sizes, kind="stable")]:
        mine = labels == k
        if not mine.any():
            continue
        lo, hi = column_min(points[mine]) - near_m, column_max(points[mine]) + near_m
        others = np.flatnonzero((labels >= 2) & ~mine & np.all((points >= lo) & (points <= hi), axis=1))
        if not len(others):  # only the other branches' points within reach of this one's box are searched
            continue
        gap, j = cKDTree(points[others]).query(points[mine], distance_upper_bound=near_m)
        near = np.isfinite(gap)
        if near.mean() > 0.5:
            labels[mine] = np.bincount(labels[others[j[near]]]).argmax()
    _, dense = np.unique(np.concatenate([[0, 1], labels]), return_inverse=True)
    return dense[2:]


def subtree_mask(tree: SegmentTree, root: int) -> np.ndarray:
    """(s,) bool: the segments of ``root``'s subtree."""
    children = tree.children()
    mask = np.zeros(len(tree.parent), bool)
    stack = [root]
    while stack:
        s = stack.pop()
        mask[s] = True
        stack.extend(children[s])
    return mask


def segment_by_topology(points: np.ndarray, ground_z: float,
                        cfg: ReconConfig) -> tuple[Segmentation, CloudGraph, ReconConfig]:
    """Trunk circles, trunk mask (n,), primary-branch point sets and per-point labels of a levelled
    cloud (n, 3): label 0 unassigned (not reached, or a stub), 1 trunk, 2 + k primary k. Returns the
    segmentation, its graph and the config scaled to the cloud's spacing (for the circle fits). The
    trunk is fitted with draws of ``TRUNK_SEED`` on the leader's points in ``steady_order``."""
    if len(points) < 50:
        raise PrunevisError(f"no trunk: only {len(points)} points")
    spacing = point_spacing(distinct_rows(points)) or cfg.voxel_m  # repeated points are not denser
    cfg = sparse_scaled(cfg, spacing)
    g = cloud_graph(points, spacing, base_height_m=max(2 * cfg.trunk_layer_m, 0.05))
    tree = segment_tree(g)
    path = leader_path(tree, g)
    seg_of_point = tree.segment_of_voxel[g.voxel_of_point]
    on_path = np.zeros(len(tree.parent), bool)
    on_path[path] = True
    leader = (seg_of_point >= 0) & on_path[np.maximum(seg_of_point, 0)]
    cfg = cfg.replace(trunk_layer_m=leader_layer(points[leader], cfg.trunk_layer_m))
    trunk = steady_leader(points[leader], cfg)
    dist = trunk_distance(points, trunk)
    m = len(tree.parent)
    has = seg_of_point >= 0
    sp, sd = seg_of_point[has], dist[has]
    size = np.maximum(np.bincount(sp, minlength=m), 1)
    on_trunk = np.bincount(sp, sd < cfg.trunk_clearance_m, m) / size > 0.5
    surface = np.full(m, -np.inf)
    np.maximum.at(surface, sp, sd)
    radius_at = np.interp(np.bincount(sp, points[has, 2], m) / size, trunk.centers[:, 2], trunk.radii)
    min_length = np.maximum(3 * g.shell_m, cfg.primary_length_factor * radius_at)
    lowest = np.full(m, np.inf)
    np.minimum.at(lowest, sp, sd)
    near = np.maximum(2 * radius_at, 3 * g.shell_m)
    moments = segment_moments(points, seg_of_point, m) if cfg.primary_shape_factor > 0 else None
    roots, bark = primaries(tree, path, surface, on_trunk, min_length, lowest,
                            near, cfg, moments)
    if bark:  # strips of bark the shells cut off: the trunk is fitted again with them
        on_path[bark] = True
        leader = has & on_path[np.maximum(seg_of_point, 0)]
        trunk = steady_leader(points[leader], cfg)
    labels = np.where(leader, 1, 0)
    for k, r in enumerate(roots):
        inside = subtree_mask(tree, r) & ~on_path
        labels[has & inside[np.maximum(seg_of_point, 0)]] = 2 + k
    dist = trunk_distance(points, trunk)
    labels = grow_bases(points, labels, leader & (dist > cfg.trunk_clearance_m), g.link_m,
                        BASE_REACH * float(trunk.radii.max()))
    labels[(labels >= 2) & (dist < cfg.trunk_clearance_m) & (points[:, 2] <= trunk.centers[-1, 2])] = 1
    labels = join_fragments(points, labels, 2 * g.link_m)
    pieces = []
    for k in range(int(labels.max()) - 1):
        pts = points[labels == 2 + k]
        d = dist[labels == 2 + k]
        i = int(np.argmin(d))
        pieces.append((float(pts[i, 2]), pts, pts[i]))
    order = sorted(range(len(pieces)), key=lambda i: pieces[i][0])
    relabel = np.arange(len(pieces) + 2)
    relabel[2 + np.array(order, dtype=np.int64)] = 2 + np.arange(len(order))
    labels = relabel[labels]
    seg = Segmentation(trunk, labels == 1, [pieces[i][1] for i in order],
                       np.array([pieces[i][2] for i in order]).reshape(-1, 3), spacing,
                       surface_noise(points, trunk), labels)
    return seg, g, cfg
