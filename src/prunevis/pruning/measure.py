"""Pruning measurements of a tree (paper section 3.3, equations 1-2), vectorized over branches and trees.

Definitions (metres and radians; see docs/pruning.md):

- trunk diameter 30 cm above ``ground_z``: linear interpolation of 2 r between trunk circles by height (+z);
  TCSA = pi D^2 / 4, TC = pi D.
- trunk centreline: the polyline through the trunk circle centres, ordered by height.
- branch direction N: the cylinder axis, or (no cylinder) the direction from the first to the second circle
  centre, oriented so that N . (c - u) > 0 with c = ``Branch.far_end``; angle = arccos(d.N / (|d| |N|)).
- union point u: where the branch axis meets the trunk, i.e. the point of the centreline closest to the
  branch axis line (through the first circle centre along N): closest approach of that line to each
  centreline segment (clamped to the segment), the nearest segment winning (near-ties: the lower). Where
  the branch has no direction or its axis makes less than 10 deg with that segment, u is the centreline
  point nearest the first circle centre. Union height = u_z - ground_z.
- trunk direction d: the principal direction (least-squares line) of the trunk circle centres within
  ``TRUNK_DIRECTION_WINDOW_M`` in height of u, widened to the 3 nearest in height where fewer lie inside
  (all circles when the trunk has fewer), pointing up (+z); vertical where those centres coincide
  (``pruning/trunk_direction.py``).
- branch diameter: 2 r of the first circle; LCSA = pi d^2 / 4; ratio = branch diameter over the trunk
  diameter at the union (interpolated along the same centreline segment).

``measure_tree`` measures one tree; ``measure_batch`` measures many trees stacked into arrays (``TreeBatch``),
and ``measure_tree`` is ``measure_batch`` on a batch of one, so both share one code path.
"""

from __future__ import annotations

import weakref
from collections.abc import Iterable
from dataclasses import dataclass
from functools import cached_property
from types import MappingProxyType

import numpy as np

from ..errors import PruningError
from ..model.tree import Branch, Tree
from .trunk_direction import TRUNK_DIRECTION_MIN_CIRCLES as TRUNK_DIRECTION_MIN_CIRCLES
from .trunk_direction import TRUNK_DIRECTION_WINDOW_M as TRUNK_DIRECTION_WINDOW_M
from .trunk_direction import trunk_directions

TRUNK_HEIGHT_M = 0.30  # TCSA is taken 30 cm above the ground
_EPS = 1e-12
PARALLEL_LIMIT_RAD = np.radians(10.0)  # a branch axis closer than this to the trunk: nearest-point union
_BLOCK_SLOTS = 20_000  # branch slots per block of trees in the union search (arrays that stay in cache)
_TIE_M2 = 1e-14  # squared distances (m^2) this close count as a tie: the lower segment wins


@dataclass(frozen=True)
class BranchMeasures:
    """One branch: diameter (m), LCSA (m^2), angle to the trunk (rad), diameter ratio (unitless),
    union point (3,) on the trunk centreline (m) and union height above the ground (m)."""

    id: int
    diameter: float
    lcsa: float
    angle: float
    ratio: float
    union_point: np.ndarray
    union_height: float


@dataclass(frozen=True, eq=False)
class BranchArrays:
    """Struct-of-arrays form of the branch measures, in tree order.

    ids : (n,) int64; diameter : (n,) m; lcsa : (n,) m^2; angle : (n,) rad; ratio : (n,) unitless;
    union_point : (n, 3) m; union_height : (n,) m; direction : (n, 3) unit branch direction N;
    trunk_direction : (n, 3) unit trunk direction d at the union; trunk_diameter_at_union : (n,) m;
    first_center : (n, 3) m, centre of the first circle.
    """

    ids: np.ndarray
    diameter: np.ndarray
    lcsa: np.ndarray
    angle: np.ndarray
    ratio: np.ndarray
    union_point: np.ndarray
    union_height: np.ndarray
    direction: np.ndarray
    trunk_direction: np.ndarray
    trunk_diameter_at_union: np.ndarray
    first_center: np.ndarray

    def __len__(self) -> int:
        return len(self.ids)

    def index_of(self, branch_ids: Iterable[int]) -> np.ndarray:
        """(k,) int positions of ``branch_ids`` in these arrays; unknown ids raise PruningError."""
        lookup = {int(b): k for k, b in enumerate(self.ids.tolist())}
        wanted = [int(b) for b in branch_ids]
        missing = [b for b in wanted if b not in lookup]
        if missing:
            known = ", ".join(map(str, lookup)) or "none"
            raise PruningError(f"unknown branch id(s): {', '.join(map(str, missing))} (known: {known})")
        return np.array([lookup[b] for b in wanted], dtype=np.int64)

    def remaining_mask(self, cut_ids: Iterable[int] = ()) -> np.ndarray:
        """(n,) bool, True for the branches not in ``cut_ids`` (unknown cut ids raise PruningError)."""
        mask = np.ones(len(self.ids), dtype=bool)
        mask[self.index_of(cut_ids)] = False
        return mask

    def measures_by_id(self) -> dict[int, BranchMeasures]:
        """The same measures one branch at a time, keyed by branch id (tree order)."""
        return {
            int(self.ids[i]): BranchMeasures(int(self.ids[i]), float(self.diameter[i]), float(self.lcsa[i]),
                                             float(self.angle[i]), float(self.ratio[i]), self.union_point[i],
                                             float(self.union_height[i]))
            for i in range(len(self))
        }


@dataclass(frozen=True, eq=False)
class TreeMeasures:
    """Measures of one tree: trunk diameter 30 cm above the ground (m), TCSA (m^2), trunk circumference TC
    (m) and, per branch id, ``BranchMeasures`` (``branches``) and the same as arrays (``arrays``)."""

    trunk_diameter_30cm: float
    tcsa: float
    tc: float
    branches: MappingProxyType
    arrays: BranchArrays

    @property
    def ids(self) -> list[int]:
        return [int(i) for i in self.arrays.ids]

    @cached_property
    def batch(self) -> BatchMeasures:
        """The same measures as a batch of one tree ((1,) and (1, n) read-only views), so that the
        single-tree rules run as the batch rules do."""
        a = self.arrays
        d30, tcsa, tc = (np.array([v]) for v in (self.trunk_diameter_30cm, self.tcsa, self.tc))
        valid = np.ones((1, len(a)), dtype=bool)
        for arr in (d30, tcsa, tc, valid):
            arr.setflags(write=False)
        return BatchMeasures(
            d30, tcsa, tc, a.ids[None], valid, a.diameter[None], a.lcsa[None], a.angle[None], a.ratio[None],
            a.union_point[None], a.union_height[None], a.direction[None], a.trunk_direction[None],
            a.trunk_diameter_at_union[None], a.first_center[None])

    def cut_mask(self, cut_ids: Iterable[int] = ()) -> np.ndarray:
        """(1, n) bool cut mask of ``cut_ids`` for ``batch`` (unknown ids raise PruningError)."""
        return ~self.arrays.remaining_mask(cut_ids)[None]


@dataclass(frozen=True, eq=False)
class TreeBatch:
    """Many trees stacked into arrays (T trees, m trunk circles, B branch slots per tree).

    trunk_centers : (T, m, 3) m, ordered by height (pad by repeating the top circle); trunk_radii : (T, m) m;
    ground_z : (T,) m; ids : (T, B) int64; valid : (T, B) bool (False for padding);
    first_centers : (T, B, 3) m; directions : (T, B, 3) branch direction before orientation (cylinder axis,
    or first-to-second circle); far_ends : (T, B, 3) m; diameters : (T, B) m (0 for padding);
    trunk_count : (T,) int, the real trunk circles of each tree (the rest is padding), or None: all m are real.
    """

    trunk_centers: np.ndarray
    trunk_radii: np.ndarray
    ground_z: np.ndarray
    ids: np.ndarray
    valid: np.ndarray
    first_centers: np.ndarray
    directions: np.ndarray
    far_ends: np.ndarray
    diameters: np.ndarray
    trunk_count: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class BatchMeasures:
    """Measures of a ``TreeBatch``: trunk_diameter_30cm, tcsa, tc : (T,); per branch slot (T, B):
    diameter, lcsa, angle, ratio, union_height, trunk_diameter_at_union; union_point, direction,
    trunk_direction : (T, B, 3); ids, valid : (T, B)."""

    trunk_diameter_30cm: np.ndarray
    tcsa: np.ndarray
    tc: np.ndarray
    ids: np.ndarray
    valid: np.ndarray
    diameter: np.ndarray
    lcsa: np.ndarray
    angle: np.ndarray
    ratio: np.ndarray
    union_point: np.ndarray
    union_height: np.ndarray
    direction: np.ndarray
    trunk_direction: np.ndarray
    trunk_diameter_at_union: np.ndarray
    first_centers: np.ndarray

    def remaining_mask(self, cut: np.ndarray | None = None) -> np.ndarray:
        """(T, B) bool, True for the real branch slots not marked in ``cut`` ((T, B) bool, or None: none cut)."""
        return self.valid if cut is None else self.valid & ~cut


def _branch_direction(branch: Branch) -> np.ndarray:
    """(3,) raw growing direction of a branch: cylinder axis, else first-to-second circle, else normal."""
    cyl = branch.cylinder
    if cyl is not None:
        return np.asarray(cyl.axis, dtype=np.float64)
    circles = branch.circles
    if len(circles) >= 2:
        step = circles.centers[1:] - circles.centers[0]
        length = np.linalg.norm(step, axis=1)
        good = np.nonzero(length > _EPS)[0]
        if len(good):
            return step[good[0]]
    if circles.normals is not None:
        return np.asarray(circles.normals[0], dtype=np.float64)
    return np.zeros(3)  # decided later: c - u


def _trunk_arrays(tree: Tree) -> tuple[np.ndarray, np.ndarray]:
    circles = tree.trunk.circles
    if len(circles) == 0:
        raise PruningError(f"tree {tree.name!r} has no trunk circles")
    order = np.argsort(circles.centers[:, 2], kind="stable")
    return circles.centers[order], circles.radii[order]


def stack_trees(trees: list[Tree] | tuple[Tree, ...]) -> TreeBatch:
    """Stack trees into a ``TreeBatch`` (padding trunks by repeating the top circle, branches by masks)."""
    if not trees:
        raise PruningError("no trees to measure")
    trunks = [_trunk_arrays(t) for t in trees]
    m = max(len(r) for _, r in trunks)
    b = max(max((len(t.branches) for t in trees), default=0), 1)
    n_trees = len(trees)
    trunk_centers = np.zeros((n_trees, m, 3))
    trunk_radii = np.zeros((n_trees, m))
    ids = np.zeros((n_trees, b), dtype=np.int64)
    valid = np.zeros((n_trees, b), dtype=bool)
    first = np.zeros((n_trees, b, 3))
    dirs = np.zeros((n_trees, b, 3))
    far = np.zeros((n_trees, b, 3))
    diam = np.zeros((n_trees, b))
    for i, (tree, (centers, radii)) in enumerate(zip(trees, trunks)):
        k = len(radii)
        trunk_centers[i, :k] = centers
        trunk_centers[i, k:] = centers[-1]
        trunk_radii[i, :k] = radii
        trunk_radii[i, k:] = radii[-1]
        for j, br in enumerate(tree.branches):
            ids[i, j] = br.id
            valid[i, j] = True
            first[i, j] = br.circles.centers[0]
            dirs[i, j] = _branch_direction(br)
            far[i, j] = br.far_end
            diam[i, j] = br.diameter
    ground = np.array([float(t.ground_z) for t in trees])
    count = np.array([len(r) for _, r in trunks], dtype=np.int64)
    return TreeBatch(trunk_centers, trunk_radii, ground, ids, valid, first, dirs, far, diam, count)


def interpolate_by_height(z: np.ndarray, values: np.ndarray, height: np.ndarray) -> np.ndarray:
    """Row-wise linear interpolation, clamped at the ends (like ``np.interp``).

    z : (T, m) sorted ascending per row; values : (T, m); height : (T,) or (T, k). Returns height's shape.
    """
    h = np.asarray(height, dtype=np.float64)
    squeeze = h.ndim == 1
    h2 = h[:, None] if squeeze else h
    m = z.shape[1]
    if m == 1:
        out = np.broadcast_to(values[:, :1], h2.shape).copy()
        return out[:, 0] if squeeze else out
    hi = np.clip((z[:, None, :] < h2[:, :, None]).sum(axis=2), 1, m - 1)
    lo = hi - 1
    z0 = np.take_along_axis(z, lo, axis=1)
    z1 = np.take_along_axis(z, hi, axis=1)
    v0 = np.take_along_axis(values, lo, axis=1)
    v1 = np.take_along_axis(values, hi, axis=1)
    dz = z1 - z0
    t = np.where(dz > _EPS, (h2 - z0) / np.where(dz > _EPS, dz, 1.0), 0.0)
    t = np.clip(t, 0.0, 1.0)
    out = v0 + t * (v1 - v0)
    return out[:, 0] if squeeze else out


def _unit(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    length = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(length > _EPS, length, 1.0), length[..., 0]


def _first_min(dist2: np.ndarray) -> np.ndarray:
    """(T, B) index of the smallest of (s, T, B) squared distances; near-ties (``_TIE_M2``) go to the lowest."""
    best = dist2.min(axis=0)
    best += _TIE_M2
    return np.argmax(dist2 <= best, axis=0)


def _dot3(a: tuple[np.ndarray, ...], b: tuple[np.ndarray, ...]) -> np.ndarray:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _segment_terms(p: tuple[np.ndarray, ...], n: tuple[np.ndarray, ...], a: np.ndarray, e: np.ndarray
                   ) -> tuple[np.ndarray, ...]:
    """Closest-approach terms of segments (start a, step e : (T, 3) one per tree, or (T, B, 3) one per branch)
    to the points p and the lines p + s n (components, (T, B) each), with w = p - a:
    (|w|^2, w.e, |e|^2, t of the nearest point, n.w, |n x e|^2 (0 where parallel), P(w).P(e), t of the line)."""
    lift = (lambda v, i: v[:, i, None]) if a.ndim == 2 else (lambda v, i: v[..., i])
    w = tuple(p[i] - lift(a, i) for i in range(3))
    e3 = tuple(lift(e, i) for i in range(3))
    ee = _dot3(e3, e3)
    long = ee > _EPS * _EPS
    we = _dot3(w, e3)
    t_pt = np.clip(np.where(long, we / np.where(long, ee, 1.0), 0.0), 0.0, 1.0)
    nw = _dot3(n, w)
    ne = _dot3(n, e3)
    cross2 = ee - ne * ne  # |n x e|^2
    skew = cross2 > 1e-12 * ee
    ws = we - nw * ne  # P(w) . P(e), P the projection across n
    t_ln = np.where(skew, np.clip(ws / np.where(skew, cross2, 1.0), 0.0, 1.0), t_pt)
    return _dot3(w, w), we, ee, t_pt, nw, np.where(skew, cross2, 0.0), ws, t_ln


def _closest_on_polyline(points: np.ndarray, directions: np.ndarray, vertices: np.ndarray
                         ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``_closest_on_trees`` over blocks of about ``_BLOCK_SLOTS`` branch slots, whose arrays stay in cache."""
    n_trees, n_branches = points.shape[:2]
    step = max(1, _BLOCK_SLOTS // max(n_branches, 1))
    if n_trees <= step:
        return _closest_on_trees(points, directions, vertices)
    union = np.empty(points.shape)
    seg = np.empty((n_trees, n_branches), dtype=np.int64)
    t = np.empty((n_trees, n_branches))
    for lo in range(0, n_trees, step):
        block = slice(lo, lo + step)
        union[block], seg[block], t[block] = _closest_on_trees(points[block], directions[block], vertices[block])
    return union, seg, t


def _closest_on_trees(points: np.ndarray, directions: np.ndarray, vertices: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Union points on per-tree polylines: closest approach to the lines through ``points`` along ``directions``.

    points : (T, B, 3) m, first circle centres; directions : (T, B, 3) branch directions (any length, either
    sign; zero: none); vertices : (T, m, 3), m >= 2, the centre lines. For each line and each segment the
    closest pair is found with the segment parameter clamped to [0, 1]; the segment with the smallest
    distance wins (near-ties: the lower). Where a branch has no direction, or its line makes less than
    ``PARALLEL_LIMIT_RAD`` with the winning segment, the point of the polyline nearest ``points`` is taken
    instead. Returns (union (T, B, 3), segment index (T, B), parameter t in [0, 1] along it (T, B)).
    Loops over the segments with (T, B) arrays, then gathers the winners.
    """
    origin = vertices[:, :1]  # work relative to each polyline's start, for precision
    rel = vertices - origin
    p = tuple(np.ascontiguousarray(points[..., i] - origin[:, :, i]) for i in range(3))
    n_full, n_len = _unit(directions)
    n = tuple(np.ascontiguousarray(n_full[..., i]) for i in range(3))
    starts, steps = rel[:, :-1], rel[:, 1:] - rel[:, :-1]
    n_seg = steps.shape[1]
    d_pt = np.empty((n_seg, *n_len.shape))
    d_ln = np.empty_like(d_pt)
    for j in range(n_seg):
        ww, we, ee, t_pt, nw, cross2, ws, t_ln = _segment_terms(p, n, starts[:, j], steps[:, j])
        d_pt[j] = ww - 2.0 * t_pt * we + t_pt * t_pt * ee  # |w - t e|^2
        d_ln[j] = ww - nw * nw - 2.0 * t_ln * ws + t_ln * t_ln * cross2  # |P(w - t e)|^2
    k_pt, k_ln = _first_min(d_pt), _first_min(d_ln)

    def at(k: np.ndarray) -> tuple[np.ndarray, np.ndarray, tuple[np.ndarray, ...]]:
        a = np.take_along_axis(starts, k[..., None], axis=1)  # (T, B, 3): each branch's own segment
        e = np.take_along_axis(steps, k[..., None], axis=1)
        return a, e, _segment_terms(p, n, a, e)

    _, _, ln_terms = at(k_ln)
    ee, cross2 = ln_terms[2], ln_terms[5]
    sin2 = np.where(ee > _EPS * _EPS, cross2 / np.where(ee > _EPS * _EPS, ee, 1.0), 0.0)
    use_line = (n_len > _EPS) & (sin2 >= np.sin(PARALLEL_LIMIT_RAD) ** 2)
    k = np.where(use_line, k_ln, k_pt)
    a_k, e_k, terms = at(k)
    t = np.where(use_line, terms[7], terms[3])
    return a_k + t[..., None] * e_k + origin, k, t


def measure_batch(batch: TreeBatch) -> BatchMeasures:
    """Measure every tree of ``batch`` at once (no Python loop over trees or branches)."""
    tc_centers, tc_radii = batch.trunk_centers, batch.trunk_radii
    n_trees, m = tc_radii.shape
    trunk_d = 2.0 * tc_radii
    z = tc_centers[:, :, 2]
    d30 = interpolate_by_height(z, trunk_d, batch.ground_z + TRUNK_HEIGHT_M)
    tcsa = np.pi * d30**2 / 4.0
    tc = np.pi * d30
    first = batch.first_centers
    if m >= 2:
        union, k, t = _closest_on_polyline(first, batch.directions, tc_centers)
        d_lo = np.take_along_axis(trunk_d, k, axis=1)
        d_hi = np.take_along_axis(trunk_d, k + 1, axis=1)
        trunk_d_union = d_lo + t * (d_hi - d_lo)
    else:
        union = np.broadcast_to(tc_centers[:, :1, :], first.shape).copy()
        trunk_d_union = np.broadcast_to(trunk_d[:, :1], first.shape[:2]).copy()
    count = np.full(n_trees, m, dtype=np.int64) if batch.trunk_count is None else np.asarray(batch.trunk_count)
    d_unit = trunk_directions(tc_centers, count, union[..., 2])
    outward = batch.far_ends - union
    n_raw = np.where((np.linalg.norm(batch.directions, axis=-1) > _EPS)[..., None], batch.directions, outward)
    n_unit, n_len = _unit(n_raw)
    flip = np.einsum("tbk,tbk->tb", n_unit, outward) < 0.0
    n_unit = np.where(flip[..., None], -n_unit, n_unit)
    cos = np.clip(np.einsum("tbk,tbk->tb", d_unit, n_unit), -1.0, 1.0)
    angle = np.where(n_len > _EPS, np.arccos(cos), 0.0)
    diam = np.where(batch.valid, batch.diameters, 0.0)
    lcsa = np.pi * diam**2 / 4.0
    ratio = np.where(trunk_d_union > _EPS, diam / np.where(trunk_d_union > _EPS, trunk_d_union, 1.0), np.inf)
    union_height = union[..., 2] - batch.ground_z[:, None]
    return BatchMeasures(d30, tcsa, tc, batch.ids, batch.valid, diam, lcsa, angle, ratio, union,
                         union_height, n_unit, d_unit, trunk_d_union, first)


_MEASURED: weakref.WeakKeyDictionary[Tree, TreeMeasures] = weakref.WeakKeyDictionary()


def measure_tree(tree: Tree) -> TreeMeasures:
    """Measure one tree (see the module docstring for the definitions). ``Tree`` is frozen, so its measures
    are kept while the tree lives: the loader, the sessions and the plan writer share one measurement."""
    measures = _MEASURED.get(tree)
    if measures is None:
        measures = _MEASURED[tree] = _measure_one(tree)
    return measures


def _measure_one(tree: Tree) -> TreeMeasures:
    batch = stack_trees([tree])
    bm = measure_batch(batch)
    n = len(tree.branches)
    arrays = BranchArrays(
        ids=bm.ids[0, :n].copy(), diameter=bm.diameter[0, :n].copy(), lcsa=bm.lcsa[0, :n].copy(),
        angle=bm.angle[0, :n].copy(), ratio=bm.ratio[0, :n].copy(), union_point=bm.union_point[0, :n].copy(),
        union_height=bm.union_height[0, :n].copy(), direction=bm.direction[0, :n].copy(),
        trunk_direction=bm.trunk_direction[0, :n].copy(),
        trunk_diameter_at_union=bm.trunk_diameter_at_union[0, :n].copy(),
        first_center=bm.first_centers[0, :n].copy())
    for arr in (arrays.ids, arrays.diameter, arrays.lcsa, arrays.angle, arrays.ratio, arrays.union_point,
                arrays.union_height, arrays.direction, arrays.trunk_direction, arrays.trunk_diameter_at_union,
                arrays.first_center):
        arr.setflags(write=False)
    branches = arrays.measures_by_id()
    return TreeMeasures(float(bm.trunk_diameter_30cm[0]), float(bm.tcsa[0]), float(bm.tc[0]),
                        MappingProxyType(branches), arrays)


def require_tcsa(measures: TreeMeasures) -> None:
    """PruningError when the trunk cross-section is zero (LTR undefined)."""
    if measures.tcsa <= 0.0:
        raise PruningError("trunk cross-sectional area is zero: LTR is undefined")


def ltr(measures: TreeMeasures, cut_ids: Iterable[int] = ()) -> float:
    """Limb-to-trunk ratio (equation 2): sum of the LCSA of the remaining branches over TCSA (unitless);
    ``batch_ltr`` on the tree as a batch of one."""
    require_tcsa(measures)
    return float(batch_ltr(measures.batch, measures.cut_mask(cut_ids))[0])


def batch_ltr(bm: BatchMeasures, cut: np.ndarray | None = None) -> np.ndarray:
    """(T,) LTR of each tree of a batch (NaN where TCSA is zero); ``cut`` : (T, B) bool marks cut branches.

    The LCSA are added one after another in tree order (a running sum), so padding and cut slots add exact
    zeros and a tree's LTR is the same number alone or in any batch."""
    keep = bm.remaining_mask(cut)
    lcsa = np.where(keep, bm.lcsa, 0.0)
    total = np.cumsum(lcsa, axis=1)[:, -1] if lcsa.shape[1] else np.zeros(len(lcsa))
    return total / np.where(bm.tcsa > 0, bm.tcsa, np.nan)
