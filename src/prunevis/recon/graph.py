"""A tree's topology from its cloud: a voxel graph, shortest paths from the base, geodesic shells.

As the QSM tools do (TreeQSM's cover sets and segments by geodesic distance, raycloudtools' shortest
paths from the ground): the cloud is cut into voxels; voxels closer than ``link`` are neighbours
(cKDTree), pieces the data's gaps cut off are joined to the nearest voxel already reached;
``scipy.sparse.csgraph.dijkstra`` gives each voxel its geodesic distance from the base. Voxels in
one shell of geodesic distance that touch each other form a *segment*; a segment's parent is the
segment its nearest-to-base voxel's shortest path comes from. Every scale (voxel, link, shell) is a
multiple of the cloud's own point spacing.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np


@dataclass(frozen=True, eq=False)
class CloudGraph:
    """voxel_of_point : (n,) index of each point's voxel; centres : (v, 3) metres, voxel centroids;
    counts : (v,) points per voxel; edges : (e, 2) voxel index pairs; distance : (v,) metres of
    geodesic distance from the base (inf where not reached); predecessor : (v,) previous voxel on
    the shortest path (-1 at the base and where not reached); voxel_m, shell_m, link_m : metres (voxel
    size, shell depth, neighbour distance)."""

    voxel_of_point: np.ndarray
    centres: np.ndarray
    counts: np.ndarray
    edges: np.ndarray
    distance: np.ndarray
    predecessor: np.ndarray
    voxel_m: float
    shell_m: float
    link_m: float


@dataclass(frozen=True, eq=False)
class SegmentTree:
    """segment_of_voxel : (v,) segment of each voxel (-1 where not reached); parent : (s,) parent
    segment (-1 for the root); start : (s,) metres, the segment's smallest geodesic distance;
    reach : (s,) metres, the largest geodesic distance in its subtree; weight : (s,) points in its
    subtree."""

    segment_of_voxel: np.ndarray
    parent: np.ndarray
    start: np.ndarray
    reach: np.ndarray
    weight: np.ndarray

    def children(self) -> list[list[int]]:
        """Each segment's children (built once; not to be changed by the caller)."""
        return self._children

    @cached_property
    def _children(self) -> list[list[int]]:
        out: list[list[int]] = [[] for _ in range(len(self.parent))]
        for s, p in enumerate(self.parent.tolist()):
            if p >= 0:
                out[p].append(s)
        return out


def column_min(a: np.ndarray) -> np.ndarray:
    """``a.min(axis=0)`` of a tall array (n, d) column by column: numpy reduces a few columns at a time
    twenty times slower (15 ms against 0.7 ms for 343k points)."""
    return np.array([a[:, k].min() for k in range(a.shape[1])], dtype=a.dtype)


def column_max(a: np.ndarray) -> np.ndarray:
    """``a.max(axis=0)`` of a tall array (n, d) column by column (``column_min``)."""
    return np.array([a[:, k].max() for k in range(a.shape[1])], dtype=a.dtype)


def distinct_rows(points: np.ndarray) -> np.ndarray:
    """The distinct rows of ``points`` (n, d) in lexicographic order: ``np.unique(points, axis=0)``, a few
    times faster (one lexsort of the columns)."""
    if len(points) < 2:
        return np.array(points, copy=True)
    ordered = points[np.lexsort(points.T[::-1])]
    return ordered[np.r_[True, (ordered[1:] != ordered[:-1]).any(axis=1)]]


def voxelise(points: np.ndarray, voxel_m: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Points (n, 3) to voxels of ``voxel_m``: (voxel of each point (n,), centroids (v, 3), counts (v,))."""
    keys = np.floor((points - column_min(points)) / voxel_m).astype(np.int64)
    size = column_max(keys) + 1 if len(keys) else np.ones(3, np.int64)
    flat = (keys[:, 0] * size[1] + keys[:, 1]) * size[2] + keys[:, 2]  # row order = lexicographic (x, y, z)
    _, inverse, counts = np.unique(flat, return_inverse=True, return_counts=True)
    inverse = inverse.reshape(-1)
    centres = np.column_stack([np.bincount(inverse, weights=points[:, k], minlength=len(counts)) for k in range(3)])
    return inverse, centres / counts[:, None], counts


def _join_pieces(centres: np.ndarray, edges: np.ndarray, base: np.ndarray, max_gap: float) -> np.ndarray:
    """``edges`` plus one link from each piece of the graph that the base's piece does not reach to
    its nearest voxel in the grown piece, nearest first, when that gap is under ``max_gap`` metres."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    n = len(centres)
    graph = coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(n, n))
    _, label = connected_components(graph, directed=False)
    reached = np.isin(label, np.unique(label[base]))
    extra = []
    for _ in range(64):  # each round joins every piece within max_gap of the grown piece
        if reached.all():
            break
        inside = np.flatnonzero(reached)
        outside = np.flatnonzero(~reached)
        gap, idx = cKDTree(centres[inside]).query(centres[outside], distance_upper_bound=max_gap)
        ok = np.isfinite(gap)
        if not ok.any():
            break
        joined = False
        for lab in np.unique(label[outside[ok]]):
            members = ok & (label[outside] == lab)
            k = np.flatnonzero(members)[int(np.argmin(gap[members]))]
            extra.append((outside[k], inside[idx[k]]))
            joined = True
        reached = np.isin(label, np.unique(np.concatenate([label[base], label[[e[0] for e in extra]]])))
        if not joined:
            break
    return np.vstack([edges, np.array(extra, dtype=np.int64).reshape(-1, 2)])


def cloud_graph(points: np.ndarray, spacing: float, base_height_m: float, voxel_factor: float = 1.5,
                link_factor: float = 4.0, shell_factor: float = 3.0, gap_factor: float = 6.0,
                min_gap_m: float = 0.0) -> CloudGraph:
    """The voxel graph of a levelled cloud (n, 3; +z up) and its shortest paths from the base: the
    voxels of the largest piece of the lowest ``base_height_m`` metres. Voxels are ``voxel_factor`` x
    the point ``spacing`` (m); neighbours within ``link_factor`` voxels; gaps up to ``gap_factor``
    voxels are bridged; shells are ``shell_factor`` voxels deep."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components, dijkstra
    from scipy.spatial import cKDTree

    voxel = voxel_factor * spacing
    of_point, centres, counts = voxelise(points, voxel)
    edges = cKDTree(centres).query_pairs(link_factor * voxel, output_type="ndarray").reshape(-1, 2)
    low = np.flatnonzero(centres[:, 2] < centres[:, 2].min() + base_height_m)
    n = len(centres)
    sub = edges[np.isin(edges[:, 0], low) & np.isin(edges[:, 1], low)]
    lookup = np.full(n, -1)
    lookup[low] = np.arange(len(low))
    g = coo_matrix((np.ones(len(sub)), (lookup[sub[:, 0]], lookup[sub[:, 1]])), shape=(len(low), len(low)))
    _, lab = connected_components(g, directed=False)
    weight = np.bincount(lab, weights=counts[low])
    base = low[lab == int(np.argmax(weight))]
    edges = _join_pieces(centres, edges, base, max(gap_factor * voxel, min_gap_m))
    length = np.linalg.norm(centres[edges[:, 0]] - centres[edges[:, 1]], axis=1) + 1e-9
    graph = coo_matrix((length, (edges[:, 0], edges[:, 1])), shape=(n, n)).tocsr()
    dist, pred, _ = dijkstra(graph, directed=False, indices=base, min_only=True, return_predecessors=True)
    pred = np.where(pred < 0, -1, pred)
    return CloudGraph(of_point, centres, counts, edges, dist, pred, voxel, shell_factor * voxel, link_factor * voxel)


def _most_linked_below(seg: np.ndarray, shell: np.ndarray, edges: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For each segment with links into the shell below its own: (those segments (k,), the segment
    there it has the most voxel links with (k,)). A limb that runs beside the trunk is linked to both;
    its own lower part, not the trunk a shortest path hops over from, is its parent."""
    a, b = np.concatenate([edges[:, 0], edges[:, 1]]), np.concatenate([edges[:, 1], edges[:, 0]])
    down = (seg[a] >= 0) & (seg[b] >= 0) & (shell[b] == shell[a] - 1)
    m = int(seg.max()) + 1 if len(seg) else 1
    keys, counts = np.unique(seg[a[down]] * m + seg[b[down]], return_counts=True)  # the pairs in row order
    if not len(keys):
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    pairs = np.column_stack([keys // m, keys % m])
    order = np.lexsort((pairs[:, 1], -counts, pairs[:, 0]))  # per segment: most links first, ties by id
    pairs = pairs[order]
    keep = np.ones(len(pairs), bool)
    keep[1:] = pairs[1:, 0] != pairs[:-1, 0]
    return pairs[keep, 0], pairs[keep, 1]


def segment_tree(g: CloudGraph) -> SegmentTree:
    """Segments of the graph: voxels in one geodesic shell (``g.shell_m`` deep) linked to each other;
    each segment's parent is the segment of the shell below that it has the most voxel links with (the
    one its nearest-to-base voxel's shortest path comes from, where it has none)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    n = len(g.centres)
    reached = np.isfinite(g.distance)
    shell = np.where(reached, np.floor(g.distance / g.shell_m), -1).astype(np.int64)
    a, b = g.edges[:, 0], g.edges[:, 1]
    same = reached[a] & (shell[a] == shell[b])
    graph = coo_matrix((np.ones(int(same.sum())), (a[same], b[same])), shape=(n, n))
    _, label = connected_components(graph, directed=False)
    _, seg = np.unique(np.where(reached, label, -1), return_inverse=True)
    seg = seg.reshape(-1) - (0 if reached.all() else 1)  # unreached voxels -> -1
    seg[~reached] = -1
    m = int(seg.max()) + 1
    order = np.argsort(g.distance, kind="stable")
    order = order[reached[order]]
    first = np.full(m, -1)
    first[seg[order[::-1]]] = order[::-1]  # the nearest-to-base voxel of each segment
    pred = g.predecessor[first]
    parent = np.where(pred >= 0, seg[np.maximum(pred, 0)], -1)
    parent[parent == np.arange(m)] = -1
    linked, below = _most_linked_below(seg, shell, g.edges)
    parent[linked] = below
    start = g.distance[first]
    weight = np.bincount(seg[reached], weights=g.counts[reached], minlength=m)
    reach = np.full(m, -np.inf)
    np.maximum.at(reach, seg[reached], g.distance[reached])
    for s in np.argsort(-start, kind="stable"):  # leaves first: add each subtree into its parent
        p = parent[s]
        if p >= 0:
            weight[p] += weight[s]
            reach[p] = max(reach[p], reach[s])
    return SegmentTree(seg, parent, start, reach, weight)
