"""From fitted pieces to a tree directory and an obstacle model.

Mapping (the pieces are disconnected once junctions are removed):
- the trunk is the trunk path of the whole skeleton (``skeleton.trunk_path``: from the lowest centre-line
  pixel to the highest along the thickest route, junctions included), fitted like a piece; pieces lying
  along it are the trunk's. Without a path (no skeleton), the trunk is the chain grown from the most
  voluminous piece through pieces that continue it (gap under 6 end radii + 2 cm, chord within 40
  degrees of the trunk's end direction and starting ahead of it, radius at least 40 % of the end);
- every other piece with an end touching the trunk (in the image within 2 trunk radii + 3 px of the trunk
  path; without a path, in 3D within 2 trunk radii + 1 cm of its axis) starts a primary branch, first
  circle at that end; the branch is grown through junctions along its thickest aligned continuation (the
  trunk rule, thickest branches first); a branch shorter than 4 first radii is a junction stub, dropped.
  Ids 1, 2, ... by union height. Pieces in no branch (secondary shoots, pieces cut off at junctions) stay
  in the obstacle model only;
- plausible from one side: the trunk's radii taper (``tapering``), a branch's never grow away from the trunk,
  and a primary is no wider than the trunk where the pruning engine measures the diameter ratio;
- the obstacle model holds one frustum module per fitted segment of the trunk (piece -1) and of every
  piece not on the trunk.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import PrunevisError
from ..model import Branch, Cylinder, Mesh, StackedCircles, Tree, Trunk
from .attach import attach
from .camera import CAMERA_TO_ZUP
from .fitting import point_segment_distance
from .modules import paper_frustum_modules
from .obstacle import ObstacleModel
from .pipeline import StereoResult
from .segment import mask_box

MIN_BRANCH_LENGTH_TO_RADIUS = 4.0
MIN_PRIMARY_LENGTH_M = 0.05  # shorter "primaries" are stubs: no pruning decision is made on them
BASAL_LENGTH_M = 0.15
COS_40, COS_50 = float(np.cos(np.radians(40.0))), float(np.cos(np.radians(50.0)))


@dataclass(frozen=True, eq=False)
class Chain:
    points: np.ndarray  # (q, 3) metres, tree frame
    radii: np.ndarray  # (q,) metres
    piece: int


def _to_tree(result: StereoResult, points: np.ndarray) -> np.ndarray:
    cam = result.camera
    t = CAMERA_TO_ZUP if cam.camera_to_tree is None else np.asarray(cam.camera_to_tree)
    return points @ t[:3, :3].T + t[:3, 3]


def _chains(result: StereoResult) -> list[Chain]:
    """Chains of the kept pieces (keys 0..n-1) then of the short shoots (keys n, n+1, ...)."""
    fitted = list(result.pieces) + list(result.short_pieces)
    return [Chain(_to_tree(result, p.key_points), p.key_radii, i) for i, p in enumerate(fitted)]


def _pixels(result: StereoResult, key: int) -> tuple[np.ndarray, np.ndarray]:
    fitted = list(result.pieces) + list(result.short_pieces)
    return fitted[key].piece.pixels, fitted[key].piece.radius_px


def _linked(result: StereoResult, trunk_pixels: np.ndarray, keys: list[int]) -> set[int]:
    """The keys of pieces in the trunk's connected component of the mask."""
    from scipy import ndimage

    rs, cs = mask_box(result.mask, 1)  # the components of the mask lie in its bounding box
    labels, _ = ndimage.label(result.mask[rs, cs], structure=np.ones((3, 3), bool))
    at = np.array([rs.start, cs.start])
    trunk_labels = set(np.unique(labels[trunk_pixels[:, 0] - at[0], trunk_pixels[:, 1] - at[1]]).tolist()) - {0}
    return {k for k in keys if int(labels[tuple(_pixels(result, k)[0][0] - at)]) in trunk_labels}


def _plausible(c: Chain, trunk: Chain) -> Chain:
    """The branch tapering (radii never growing away from the trunk) and no wider than the trunk's radius at
    its key point nearest the branch's first circle (``build_tree`` then caps it at the union point)."""
    nearest = int(np.argmin(np.linalg.norm(trunk.points - c.points[0], axis=1)))
    radii = np.minimum(np.minimum.accumulate(c.radii), float(trunk.radii[nearest]))
    return Chain(c.points, radii, c.piece)


def tapering(radii: np.ndarray) -> np.ndarray:
    """(q,) the non-increasing sequence nearest ``radii`` (q,) in least squares (pool adjacent violators):
    a trunk that tapers from its base up. Seen from one side the silhouette widens where a branch leaves the
    trunk and narrows where the mask ends; pooling evens out both without trusting either end alone."""
    blocks: list[list[float]] = []  # [mean, count]
    for r in np.asarray(radii, float):
        blocks.append([r, 1.0])
        while len(blocks) > 1 and blocks[-2][0] < blocks[-1][0]:
            (m1, n1), (m2, n2) = blocks.pop(-2), blocks.pop(-1)
            blocks.append([(m1 * n1 + m2 * n2) / (n1 + n2), n1 + n2])
    return np.concatenate([np.full(int(n), m) for m, n in blocks]) if blocks else np.zeros(0)


def _trunk_radius_at_union(trunk: Trunk, branches: list[Chain], axes: list[tuple[np.ndarray, float]]) -> np.ndarray:
    """(n,) the trunk's radius (m) where each branch joins it, measured as the pruning engine measures the
    diameter ratio (``pruning.measure``: at the union point of the branch's axis), so that the ratio of a
    branch capped to it is at most 1."""
    from ..pruning.measure import measure_tree

    if not branches:
        return np.zeros(0)
    parts = tuple(Branch(i, StackedCircles(b.points, b.radii), Cylinder(b.points[0], a, float(b.radii[0]), h))
                  for i, (b, (a, h)) in enumerate(zip(branches, axes)))
    return 0.5 * measure_tree(Tree("t", trunk, parts)).arrays.trunk_diameter_at_union


def _joined(base: Mesh, parts: list[Chain], sides: int) -> Mesh:
    """``base`` with the frustum modules of ``parts`` added (secondary shoots in their primary's mesh)."""
    parts = [c for c in parts if len(c.points) >= 2]
    if not parts:
        return base
    v, f = paper_frustum_modules(np.concatenate([c.points[:-1] for c in parts]),  # every part's modules at once
                                 np.concatenate([c.radii[:-1] for c in parts]),
                                 np.concatenate([c.points[1:] for c in parts]),
                                 np.concatenate([c.radii[1:] for c in parts]), sides)
    faces = f.astype(np.int64) + len(base.vertices)
    return Mesh(np.concatenate([base.vertices, v]), np.concatenate([base.faces, faces]))


def _on_trunk(result: StereoResult) -> np.ndarray:
    """(n,) bool: pieces lying along the trunk path (at least half their pixels within 2 px of it, in
    city-block distance: two 4-neighbour steps)."""
    from scipy.spatial import cKDTree

    if result.trunk is None or not result.pieces:
        return np.zeros(len(result.pieces), bool)
    pixels = np.concatenate([p.piece.pixels for p in result.pieces]).astype(float)
    dist, _ = cKDTree(result.trunk.piece.pixels.astype(float)).query(pixels, p=1, distance_upper_bound=2.5)
    near = np.split(dist <= 2.0, np.cumsum([len(p.piece.pixels) for p in result.pieces])[:-1])
    return np.array([n.mean() >= 0.5 for n in near])


def _image_slack(result: StereoResult):
    """None without a trunk path; else a function of end pixels (2, 2) rows, cols giving, per end, the
    image distance to the trunk path minus twice the trunk's radius there minus 3 px (<= 0: touching)."""
    from scipy.spatial import cKDTree

    if result.trunk is None:
        return None
    pixels = result.trunk.piece.pixels
    radius = result.trunk.piece.radius_px
    tree = cKDTree(pixels)

    def slack(ends: np.ndarray) -> np.ndarray:
        dist, idx = tree.query(ends.astype(float))
        return dist - 2.0 * radius[idx] - 3.0

    return slack


def _trunk(result: StereoResult, chains: list[Chain]) -> tuple[Chain, dict[int, Chain]]:
    """The trunk chain (bottom to top) and the pieces left over, by index."""
    if result.trunk is not None and len(result.trunk.key_index) >= 2:
        trunk = Chain(_to_tree(result, result.trunk.key_points), result.trunk.key_radii, -1)
        if trunk.points[-1, 2] < trunk.points[0, 2]:
            trunk = _flip(trunk)
        on = _on_trunk(result)
        return trunk, {i: c for i, c in enumerate(chains) if not on[i]}
    seed = max(range(len(chains)), key=lambda i: _volume(chains[i]))
    trunk = chains[seed] if chains[seed].points[-1, 2] >= chains[seed].points[0, 2] else _flip(chains[seed])
    pool = {i: c for i, c in enumerate(chains) if i != seed}
    trunk = _extend(_extend(trunk, pool, True), pool, False)
    return trunk, pool


def _volume(c: Chain) -> float:
    seg = np.linalg.norm(np.diff(c.points, axis=0), axis=1)
    return float(np.sum(np.pi * (0.5 * (c.radii[1:] + c.radii[:-1])) ** 2 * seg))


def _basal_axis(c: Chain, basal_m: float = BASAL_LENGTH_M) -> tuple[np.ndarray, float]:
    """Unit direction (3,) and length (m) of the chord over a branch's first ``basal_m`` along its key
    points (or its whole length if shorter): the cylinder the pruning measures read the angle from; a
    longer chord than the first segment averages the depth noise of one view."""
    seg = np.linalg.norm(np.diff(c.points, axis=0), axis=1)
    along = np.concatenate([[0.0], np.cumsum(seg)])
    s = min(basal_m, float(along[-1]))
    end = np.array([np.interp(s, along, c.points[:, k]) for k in range(3)])
    chord = end - c.points[0]
    norm = float(np.linalg.norm(chord))
    if norm < 1e-9:
        chord, norm = c.points[-1] - c.points[0], float(np.linalg.norm(c.points[-1] - c.points[0]))
    return chord / max(norm, 1e-12), max(norm, 1e-6)


def _length(c: Chain) -> float:
    return float(np.linalg.norm(np.diff(c.points, axis=0), axis=1).sum())


def _flip(c: Chain) -> Chain:
    return Chain(c.points[::-1], c.radii[::-1], c.piece)


def _extend(trunk: Chain, pool: dict[int, Chain], upward: bool) -> Chain:
    """``trunk`` grown at its top (``upward``) or bottom end through the pieces of ``pool`` (taken out of it)
    that continue it, best first: gap under 6 end radii + 2 cm, chord within 40 degrees of the end
    direction and starting ahead of it, first radius at least 40 % of the end's; score radius x alignment
    / (1 + gap / end radius). Every piece is tried both ways round, all at once."""
    keys = list(pool)
    firsts = np.array([p for k in keys for p in (pool[k].points[0], pool[k].points[-1])]).reshape(-1, 3)  # (2L, 3)
    lasts = np.array([p for k in keys for p in (pool[k].points[-1], pool[k].points[0])]).reshape(-1, 3)
    r0 = np.array([r for k in keys for r in (pool[k].radii[0], pool[k].radii[-1])])
    chord = lasts - firsts
    chord_len = np.maximum(np.linalg.norm(chord, axis=1), 1e-12)
    taken = np.zeros(len(r0), bool)  # both ways round of the pieces already grown into the trunk
    while not taken.all():
        end = trunk.points[-1] if upward else trunk.points[0]
        inner = trunk.points[-2] if upward else trunk.points[1]
        r_end = float(trunk.radii[-1] if upward else trunk.radii[0])
        d = end - inner
        d /= max(float(np.linalg.norm(d)), 1e-12)
        step = firsts - end
        gap = np.linalg.norm(step, axis=1)
        align = chord @ d / chord_len
        ahead = np.where(gap > 2 * r_end, step @ d / np.maximum(gap, 1e-12), 1.0)
        ok = (gap <= 6 * r_end + 0.02) & (align >= COS_40) & (ahead >= COS_50) & (r0 >= 0.4 * r_end) & ~taken
        if not ok.any():
            return trunk
        score = np.where(ok, r0 * align / (1.0 + gap / max(r_end, 1e-6)), -np.inf)
        best = int(np.argmax(score))
        taken[2 * (best // 2):2 * (best // 2) + 2] = True
        cand = pool.pop(keys[best // 2])
        cand = cand if best % 2 == 0 else _flip(cand)
        if upward:
            trunk = Chain(np.concatenate([trunk.points, cand.points]), np.concatenate([trunk.radii, cand.radii]), -1)
        else:
            cand = _flip(cand)
            trunk = Chain(np.concatenate([cand.points, trunk.points]), np.concatenate([cand.radii, trunk.radii]), -1)
    return trunk


def _mesh(points: np.ndarray, radii: np.ndarray, sides: int) -> Mesh:
    v, f = paper_frustum_modules(points[:-1], radii[:-1], points[1:], radii[1:], sides)
    return Mesh(v, f.astype(np.int64))


def build_tree(result: StereoResult, name: str, sides: int = 12) -> tuple[Tree, ObstacleModel, dict]:
    """The tree (trunk + primary branches, metres, +z up), the obstacle model of every piece (same frame)
    and the mapping {"trunk_pieces", "branch_pieces", "secondary_pieces"} (piece indices)."""
    chains = _chains(result)
    n_kept = len(result.pieces)
    if not n_kept and result.trunk is None:
        raise PrunevisError("no branch piece survived short-shoot removal; nothing to model")
    trunk, pool = _trunk(result, chains[:n_kept])
    trunk_ids = sorted(set(range(n_kept)) - set(pool))
    tp, tr = trunk.points, tapering(trunk.radii)
    branches, branch_ids, secondary = [], [], []
    image_slack = _image_slack(result)
    keys = sorted(pool)
    if image_slack is not None and keys:  # in the image where there is a trunk path: depth noise cannot part them
        slacks = image_slack(np.concatenate([result.pieces[k].piece.pixels[[0, -1]] for k in keys])).reshape(-1, 2)
    for i, key in enumerate(keys):
        c = pool[key]
        if image_slack is not None:
            slack = slacks[i]
        else:
            ends = np.stack([c.points[0], c.points[-1]])
            dist = point_segment_distance(ends[:, None], tp[None, :-1], tp[None, 1:])  # (2 ends, trunk segments)
            j = np.argmin(dist, axis=1)
            slack = dist[[0, 1], j] - 2 * np.maximum(tr[j], tr[j + 1]) - 0.01
        if slack.min() > 0:
            secondary.append(key)
            continue
        c = c if slack[0] <= slack[1] else _flip(c)
        branches.append(c)
        branch_ids.append([key])
    # grow each primary branch through the junctions along its thickest aligned continuation
    rest = {k: pool[k] for k in secondary}
    for k in np.argsort([-float(b.radii[0]) for b in branches], kind="stable"):
        before = set(rest)
        branches[k] = _extend(branches[k], rest, True)
        branch_ids[k] += sorted(before - set(rest))
    rest.update({n_kept + i: c for i, c in enumerate(chains[n_kept:])})
    stubs = [k for k, b in enumerate(branches)
             if _length(b) < max(MIN_BRANCH_LENGTH_TO_RADIUS * float(b.radii[0]), MIN_PRIMARY_LENGTH_M)]
    for k in stubs:
        rest.update({key: pool[key] for key in branch_ids[k]})
    branches = [b for k, b in enumerate(branches) if k not in stubs]
    branch_ids = [ids for k, ids in enumerate(branch_ids) if k not in stubs]
    secondary = sorted(rest)
    branches = [_plausible(b, trunk) for b in branches]
    trunk_px = (result.trunk.piece.pixels, result.trunk.piece.radius_px) if result.trunk is not None else \
        (np.concatenate([_pixels(result, k)[0] for k in trunk_ids]), np.concatenate([_pixels(result, k)[1]
                                                                                     for k in trunk_ids]))
    owners = [trunk_px] + [(np.concatenate([_pixels(result, k)[0] for k in ids]),
                            np.concatenate([_pixels(result, k)[1] for k in ids])) for ids in branch_ids]
    linked = _linked(result, trunk_px[0], secondary)
    owner_of, detached = attach(owners, {k: _pixels(result, k) for k in secondary}, linked)
    shoots = [[rest[k] for k in secondary if owner_of.get(k) == j] for j in range(len(owners))]
    order = np.argsort([b.points[0, 2] for b in branches], kind="stable")
    axes = [_basal_axis(branches[k]) for k in order]
    at_union = _trunk_radius_at_union(Trunk(StackedCircles(tp, tr)), [branches[k] for k in order], axes)
    tree_branches = []
    for new_id, (k, (axis, height), cap) in enumerate(zip(order, axes, at_union), start=1):
        b = branches[k]
        radii = np.minimum(b.radii, cap)
        cyl = Cylinder(b.points[0], axis, float(radii[0]), height)
        mesh = _joined(_mesh(b.points, radii, sides), shoots[k + 1], sides)
        tree_branches.append(Branch(new_id, StackedCircles(b.points, radii), cyl, mesh))
    trunk_mesh = _joined(_mesh(tp, tr, sides), shoots[0], sides)
    tree = Tree(name, Trunk(StackedCircles(tp, tr), trunk_mesh), tuple(tree_branches),
                ground_z=float(tp[:, 2].min() - tr[0]), source="prunevis stereo (citrus route)")
    kept = [chains[i] for i in sorted(pool)] + chains[n_kept:]
    p0 = [c.points[:-1] for c in kept] + [tp[:-1]]
    p1 = [c.points[1:] for c in kept] + [tp[1:]]
    r0 = [c.radii[:-1] for c in kept] + [tr[:-1]]
    r1 = [c.radii[1:] for c in kept] + [tr[1:]]
    piece = [np.full(len(c.points) - 1, c.piece) for c in kept] + [np.full(len(tp) - 1, -1)]
    obstacles = ObstacleModel(np.concatenate(p0), np.concatenate(r0), np.concatenate(p1), np.concatenate(r1),
                              np.concatenate(piece), "tree")
    mapping = {"trunk_pieces": trunk_ids, "branch_pieces": [i for k in order for i in branch_ids[k]],
               "secondary_pieces": secondary, "detached_pieces": detached}
    return tree, obstacles, mapping
