"""Steps 2-4 of the citrus route: distance transform, thinning, junction removal, short-shoot removal.

Thinning is scikit-image's ``skeletonize`` (Zhang-Suen) followed by ``thin`` (Guo and Hall's
two-subiteration parallel algorithm, as in Lam, Lee and Suen 1992; here ``thin_line``: scikit-image's
``thin`` evaluated on the line's pixels only, not on every pixel of the image) on its result. Both delete only simple
pixels (the 8-connectivity of the image is preserved), as the paper's Yokoi connectivity-number thinning
does. ``skeletonize`` alone leaves staircase corners with a redundant 4-neighbour, which would count as
junctions (more than two neighbours) on every diagonal bend; ``thin`` alone yields a strictly
one-pixel-wide line but needs one pass per pixel of half-width and takes about 15x longer on a
2.3-megapixel mask. ``thin`` on the already thin ``skeletonize`` output converges in a few passes: the
line of ``thin`` at the cost of ``skeletonize``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from scipy.sparse import csr_matrix

EIGHT = np.ones((3, 3), bool)


def centre_line(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Thinned centre line (h, w) bool and Euclidean distance transform (h, w) float, pixels, of ``mask``
    (its 3x3 maximum: the ridge value on a line one pixel off the centre)."""
    from skimage.morphology import skeletonize

    mask = np.asarray(mask, bool)
    skeleton = np.zeros_like(mask)
    rows, cols = np.nonzero(mask.any(axis=1))[0], np.nonzero(mask.any(axis=0))[0]
    if len(rows):
        box = (slice(max(rows[0] - 1, 0), rows[-1] + 2), slice(max(cols[0] - 1, 0), cols[-1] + 2))
        skeleton[box] = thin_line(skeletonize(mask[box]))
    return skeleton, ridge_distance(mask)


# the 8 neighbours and their bits in the code of a pixel's neighbourhood (scikit-image's ``thin``: 1 east,
# then anticlockwise: 2 north-east, 4 north, ... 128 south-east)
_NEIGHBOURS = ((0, 1), (-1, 1), (-1, 0), (-1, -1), (0, -1), (1, -1), (1, 0), (1, 1))


def _thinning_tables() -> tuple[np.ndarray, np.ndarray]:
    """(256,) bool each: whether a pixel with that neighbourhood code goes in Guo and Hall's first and
    second subiteration (conditions G1, G2 and G3 or G3'; scikit-image's G123_LUT and G123P_LUT)."""
    bits = (np.arange(256)[:, None] >> np.arange(8)) & 1 == 1  # (256, 8) neighbour k set
    nxt, prev = np.roll(bits, -1, axis=1), np.roll(bits, 1, axis=1)  # neighbour k + 1, k - 1 (mod 8)
    even = np.array([0, 2, 4, 6])
    g1 = (~bits[:, even] & (bits[:, even + 1] | bits[:, (even + 2) % 8])).sum(axis=1) == 1
    odd = np.array([1, 3, 5, 7])
    n1, n2 = (bits[:, odd] | prev[:, odd]).sum(axis=1), (bits[:, odd] | nxt[:, odd]).sum(axis=1)
    g2 = np.isin(np.minimum(n1, n2), (2, 3))
    g3 = ~((bits[:, 1] | bits[:, 2] | ~bits[:, 7]) & bits[:, 0])
    g3p = ~((bits[:, 5] | bits[:, 6] | ~bits[:, 3]) & bits[:, 4])
    return g1 & g2 & g3, g1 & g2 & g3p


def thin_line(image: np.ndarray) -> np.ndarray:
    """``skimage.morphology.thin`` of ``image`` (h, w) bool, to convergence, the same pixels: each
    subiteration codes the neighbourhoods of the set pixels only (a thin line is a few per cent of its
    box), deletes those its table marks at once, and the passes stop when one deletes nothing."""
    tables = _thinning_tables()
    grid = np.pad(np.asarray(image, bool), 1)
    rows, cols = np.nonzero(grid)
    while True:
        before = len(rows)
        for table in tables:
            code = np.zeros(len(rows), np.int64)
            for bit, (dr, dc) in enumerate(_NEIGHBOURS):
                code |= grid[rows + dr, cols + dc].astype(np.int64) << bit
            gone = table[code]
            grid[rows[gone], cols[gone]] = False
            rows, cols = rows[~gone], cols[~gone]
        if len(rows) == before:
            return grid[1:-1, 1:-1].copy()


def ridge_distance(mask: np.ndarray) -> np.ndarray:
    """(h, w) float: the exact Euclidean distance transform of ``mask`` (px; OpenCV's precise mask,
    Felzenszwalb's algorithm, many times faster than scipy's here) and its 3x3 maximum (the ridge within a
    pixel: skeletonize may run one pixel off the centre); 0 outside the mask. Outside the image is mask."""
    import cv2

    m = np.ascontiguousarray(mask, dtype=np.uint8)
    edt = cv2.distanceTransform(m, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    ridge = cv2.dilate(edt, np.ones((3, 3), np.uint8), borderType=cv2.BORDER_CONSTANT, borderValue=0)
    return np.where(mask, ridge.astype(np.float64), 0.0)


def neighbour_count(skeleton: np.ndarray) -> np.ndarray:
    """(h, w) int: the number of 8-neighbours of each pixel that are on ``skeleton``."""
    from scipy import ndimage

    kernel = np.ones((3, 3), np.int32)
    kernel[1, 1] = 0
    return ndimage.convolve(skeleton.astype(np.int32), kernel, mode="constant") * skeleton


def remove_junctions(skeleton: np.ndarray, edt: np.ndarray | None = None) -> tuple[np.ndarray, int]:
    """The skeleton without its junction pixels (more than two 8-neighbours), and how many there were.

    With ``edt`` (the mask's distance transform, pixels) the pixels inside each junction's maximal disc
    (closer to the junction than its distance to the edge) go too: there a thin branch's centre line runs
    inside its parent and its distance transform measures the parent, not itself.
    """
    from scipy.spatial import cKDTree

    rows, cols = np.nonzero(skeleton)
    grid = np.pad(skeleton, 1)  # each line pixel's 8-neighbours, on the line's pixels only
    count = sum(grid[rows + 1 + dr, cols + 1 + dc].astype(np.int64) for dr, dc in _NEIGHBOURS)
    junction = np.zeros(skeleton.shape, bool)
    junction[rows[count > 2], cols[count > 2]] = True
    out = skeleton & ~junction
    if edt is not None and junction.any():
        centres = np.argwhere(junction)
        line = np.argwhere(out)
        dist, nearest = cKDTree(centres).query(line)  # each centre-line pixel's nearest junction
        inside = dist < edt[centres[nearest, 0], centres[nearest, 1]]
        out[line[inside, 0], line[inside, 1]] = False
    return out, int(junction.sum())


@dataclass(frozen=True)
class Piece:
    """One branch piece of the centre line, ordered from one end to the other.

    pixels : (k, 2) int rows, cols; radius_px : (k,) float, distance transform minus half a pixel;
    length_px : float, the path length along the pixels (1 per straight step, sqrt 2 per diagonal one).
    """

    pixels: np.ndarray
    radius_px: np.ndarray
    length_px: float

    @property
    def median_radius_px(self) -> float:
        return float(np.median(self.radius_px))


def skeleton_graph(skeleton: np.ndarray) -> tuple[np.ndarray, np.ndarray, csr_matrix]:
    """Pixel rows (n,), cols (n,) of ``skeleton`` and its 8-neighbour graph (n x n CSR, step lengths 1 or
    sqrt 2)."""
    from scipy.sparse import coo_matrix

    rows, cols = np.nonzero(skeleton)
    n = len(rows)
    index = np.full(skeleton.shape, -1, np.int64)
    index[rows, cols] = np.arange(n)
    padded = np.pad(index, 1, constant_values=-1)
    src, dst, wgt = [], [], []
    for dr, dc in ((0, 1), (1, -1), (1, 0), (1, 1)):
        other = padded[rows + 1 + dr, cols + 1 + dc]
        ok = other >= 0
        src.append(np.arange(n)[ok])
        dst.append(other[ok])
        wgt.append(np.full(int(ok.sum()), np.hypot(dr, dc)))
    s, d, w = np.concatenate(src), np.concatenate(dst), np.concatenate(wgt)
    graph = coo_matrix((np.concatenate([w, w]), (np.concatenate([s, d]), np.concatenate([d, s]))), shape=(n, n))
    return rows, cols, graph.tocsr()


def trunk_path(skeleton: np.ndarray, edt: np.ndarray) -> Piece | None:
    """The trunk's centre line through the whole thinned skeleton (junctions included), bottom to top.

    From the lowest skeleton pixel (largest row: the camera is upright) to the highest one connected to it,
    along the path of least sum of step / r^2: thick limbs are cheap, so the path keeps to the trunk and
    leader where branches cross in front of it and break it into short pieces. None without a skeleton.
    """
    from scipy.sparse.csgraph import dijkstra

    rows, cols, graph = skeleton_graph(skeleton)
    if len(rows) < 2:
        return None
    radius = np.maximum(edt[rows, cols] - 0.5, 0.5)
    coo = graph.tocoo()
    cost = coo.data * 0.5 * (1.0 / radius[coo.row] ** 2 + 1.0 / radius[coo.col] ** 2)
    weighted = type(graph)((cost, (coo.row, coo.col)), shape=graph.shape)
    start = int(np.argmax(rows))
    dist, pred = dijkstra(weighted, directed=False, indices=start, return_predecessors=True)
    reach = np.flatnonzero(np.isfinite(dist))
    end = int(reach[np.argmin(rows[reach])])
    path = [end]
    while pred[path[-1]] >= 0:
        path.append(int(pred[path[-1]]))
    idx = np.array(path[::-1])
    if len(idx) < 2:
        return None
    steps = np.hypot(np.diff(rows[idx]), np.diff(cols[idx]))
    return Piece(np.column_stack([rows[idx], cols[idx]]), radius[idx], float(steps.sum()))


def order_pieces(skeleton: np.ndarray, edt: np.ndarray) -> list[Piece]:
    """Split ``skeleton`` (h, w) bool into its 8-connected pieces, each ordered along its longest path.

    All pieces at once: one graph of the skeleton pixels, two multi-source Dijkstra runs (farthest pixel
    from any seed, then farthest from that end) find both ends of every piece. Pixels off the longest
    path (spurs of a pixel or two left by junction removal) are dropped.
    """
    from scipy import ndimage
    from scipy.sparse.csgraph import dijkstra

    rows, cols, graph = skeleton_graph(skeleton)
    n = len(rows)
    if n == 0:
        return []
    labels, count = ndimage.label(skeleton, structure=EIGHT)
    node_label = labels[rows, cols]
    _, seeds = np.unique(node_label, return_index=True)
    dist = dijkstra(graph, directed=False, indices=seeds, min_only=True)
    ends = _argmax_per_label(dist, node_label)
    dist2, pred, _ = dijkstra(graph, directed=False, indices=ends, min_only=True, return_predecessors=True)
    far = _argmax_per_label(dist2, node_label)
    radius = np.maximum(edt[rows, cols] - 0.5, 0.5)
    pieces = []
    for end in far:
        path = [int(end)]
        while pred[path[-1]] >= 0:
            path.append(int(pred[path[-1]]))
        idx = np.array(path[::-1])
        pieces.append(Piece(np.column_stack([rows[idx], cols[idx]]), radius[idx], float(dist2[end])))
    return pieces


def _argmax_per_label(values: np.ndarray, labels: np.ndarray) -> np.ndarray:
    """Node index of the largest value within each label (labels in ascending order)."""
    order = np.lexsort((values, labels))
    last = np.r_[labels[order][1:] != labels[order][:-1], True]
    return order[last]


def free_ends(pieces: list[Piece], skeleton: np.ndarray, split: np.ndarray) -> np.ndarray:
    """(n, 2) bool: whether each end (first, last pixel) of each piece is free, i.e. not next to a
    pixel that junction removal took out of ``skeleton`` (``split`` is the skeleton after removal)."""
    from scipy.spatial import cKDTree

    ends = np.array([[p.pixels[0], p.pixels[-1]] for p in pieces], np.int64).reshape(-1, 2, 2)
    removed = np.argwhere(skeleton & ~split)
    if not len(removed) or not len(ends):
        return np.ones(ends.shape[:2], bool)
    # within two 8-neighbour steps (the 5 x 5 square) of a removed pixel: Chebyshev distance <= 2
    gap, _ = cKDTree(removed).query(ends.reshape(-1, 2), p=np.inf, distance_upper_bound=2.5)
    return (gap > 2.0).reshape(-1, 2)


def remove_short_shoots(pieces: list[Piece], min_length_to_radius: float = 4.0,
                        free: np.ndarray | None = None) -> tuple[list[Piece], int]:
    """Pieces whose length-to-radius ratio is at least ``min_length_to_radius``, and how many were cut.

    With ``free`` (n, 2) from ``free_ends`` only shoots are judged (pieces with a free end, the paper's
    short branches at the periphery); a piece between two junctions is kept whatever its length.
    """
    keep = []
    for i, p in enumerate(pieces):
        interior = free is not None and not free[i].any()
        long_enough = p.length_px >= min_length_to_radius * p.median_radius_px
        if len(p.pixels) >= 2 and (interior or long_enough):
            keep.append(p)
    return keep, len(pieces) - len(keep)
