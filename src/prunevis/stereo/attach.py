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
    Returns {key: owner index} and the detached keys."""
    from scipy.spatial import cKDTree

    owner_of: dict[int, int] = {}
    left = dict(pieces)
    members: list[tuple[np.ndarray, np.ndarray, int]] = [(px, r, k) for k, (px, r) in enumerate(owners) if len(px)]
    while left and members:
        pix = np.concatenate([m[0] for m in members]).astype(float)
        rad = np.concatenate([m[1] for m in members])
        idx = np.concatenate([np.full(len(m[0]), m[2]) for m in members])
        tree = cKDTree(pix)
        best: tuple[float, int, int] | None = None
        touching = True
        for key, (px, _) in left.items():
            dist, j = tree.query(px[[0, -1]].astype(float))
            slack = dist - 2.0 * rad[j] - GAP_PX
            e = int(np.argmin(slack))
            if slack[e] <= 0 and (best is None or slack[e] < best[0]):
                best = (float(slack[e]), key, int(idx[j[e]]))
        if best is None:  # none touches: the nearest piece the mask links to the trunk
            touching = False
        for key, (px, _) in left.items() if not touching else ():
            dist, j = tree.query(px[[0, -1]].astype(float))
            e = int(np.argmin(dist))
            if key in (linked or ()) and (best is None or dist[e] < best[0]):
                best = (float(slack[e]), key, int(idx[j[e]]))
        if best is None:
            break
        _, key, owner = best
        owner_of[key] = owner
        px, r = left.pop(key)
        members.append((px, r, owner))
    return owner_of, sorted(left)
