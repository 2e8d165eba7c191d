"""Pieces that are not primaries join the part they grow from, in the image, or are reported detached.

After junction removal a secondary shoot (or a short shoot, or a junction stub) is a piece apart from its
parent: the junction's maximal disc lies between them. A piece joins the part (trunk, a primary branch, or
a piece that has joined already) whose centre line passes within twice that part's radius + 4 px of one of
its ends, nearest first, until none is left that touches; then a piece the mask joins to the trunk
(``linked``: in the trunk's connected mask component) joins the nearest part at any distance; only pieces
the mask itself parts from the trunk are detached. The image decides, not
the one-sided depth: a shoot seen touching its parent belongs to it whatever the depth noise says.
"""

from __future__ import annotations

import numpy as np

GAP_PX = 4.0


def attach(owners: list[tuple[np.ndarray, np.ndarray]], pieces: dict[int, tuple[np.ndarray, np.ndarray]],
           linked: set[int] | None = None) -> tuple[dict[int, int], list[int]]:
    """``owners``: per part (pixels (n, 2) rows, cols; radius_px (n,)) of the trunk and each primary;
    ``pieces``: by key, the same of each other piece; ``linked``: keys the mask joins to the trunk.
    Returns {key: owner index} and the detached keys.

    Each piece end keeps its nearest member pixel (distance, that pixel's radius, its owner), updated
    against each piece that joins, so a join costs one query of the ends of the pieces still left against
    the new piece."""
    from scipy.spatial import cKDTree

    keys = list(pieces)
    if not keys:
        return {}, []
    ends = np.stack([np.asarray(pieces[k][0], float)[[0, -1]] for k in keys])  # (L, 2 ends, 2)
    dist = np.full((len(keys), 2), np.inf)
    rad = np.zeros((len(keys), 2))
    owner = np.full((len(keys), 2), -1)

    left = np.ones(len(keys), bool)

    def absorb(px: np.ndarray, r: np.ndarray, who: int) -> None:
        """The ends of the pieces still left take ``px`` as their nearest member where it is nearer."""
        rows = np.flatnonzero(left)
        if not len(px) or not len(rows):
            return
        d, j = cKDTree(np.asarray(px, float)).query(ends[rows].reshape(-1, 2))
        d, j = d.reshape(-1, 2), j.reshape(-1, 2)
        piece, end = np.nonzero(d < dist[rows])
        at = rows[piece], end
        dist[at], rad[at], owner[at] = d[piece, end], np.asarray(r)[j[piece, end]], who

    for k, (px, r) in enumerate(owners):
        absorb(px, r, k)
    is_linked = np.array([k in (linked or ()) for k in keys])
    owner_of: dict[int, int] = {}
    while left.any():
        slack = dist - 2.0 * rad - GAP_PX
        end = np.argmin(slack, axis=1)
        best = np.where(left, slack[np.arange(len(keys)), end], np.inf)
        i = int(np.argmin(best))
        if not best[i] <= 0:  # none touches: the nearest piece the mask links to the trunk
            end = np.argmin(dist, axis=1)
            near = np.where(left & is_linked, dist[np.arange(len(keys)), end], np.inf)
            i = int(np.argmin(near))
            if not np.isfinite(near[i]):
                break
        who = int(owner[i, end[i]])
        owner_of[keys[i]] = who
        left[i] = False
        absorb(*pieces[keys[i]], who)
    return owner_of, sorted(k for k, still in zip(keys, left) if still)
