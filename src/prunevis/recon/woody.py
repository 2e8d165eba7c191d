"""Is there a tree in this cloud? Two signs of woody structure, checked before segmentation.

1. Branch-like neighbourhoods: seen at a twelfth of its height, a tree is a set of tubes (its trunk and
   branches are thinner than that), so the covariance of a point's neighbourhood has one dominant axis (linearity
   (l1 - l2) / l1 is the largest of the three dimensionality features of Demantke et al., 2011:
   linearity, planarity (l2 - l3) / l1, scattering l3 / l1). A building, the ground or a wall is planar.
   At least ``MIN_LINEAR`` of the points must be linear.
2. A trunk: in the band from 5 to 15 % of the height above the lowest points, the largest piece of
   connected points (links of 4 point spacings) is a column narrower than ``MAX_TRUNK_WIDTH`` of the
   cloud's width. A house's walls span its whole footprint there.

At a few point spacings instead, the trunk of a densely scanned young tree (a Kinect capture) is a
plane, and such a tree is 20 % linear, as a house is.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import PrunevisError

NEIGHBOURS = 200
SAMPLE = 1500
VOXEL_OF_HEIGHT = 1 / 100
RADIUS_OF_HEIGHT = 1 / 12
MIN_LINEAR = 0.35
MAX_TRUNK_WIDTH = 0.35
BAND = (0.05, 0.15)


@dataclass(frozen=True)
class Woodiness:
    """linear : share of sampled points whose neighbourhood is linear; planar : share that is planar;
    base_width : the widest extent (m) of the largest connected piece of the base band; width : the
    cloud's horizontal extent (1-99 %, m); spacing : median nearest-neighbour distance (m)."""

    linear: float
    planar: float
    base_width: float
    width: float
    spacing: float

    @property
    def has_trunk(self) -> bool:
        return self.base_width <= MAX_TRUNK_WIDTH * self.width

    @property
    def woody(self) -> bool:
        return self.linear >= MIN_LINEAR and self.has_trunk


def _base_width(points: np.ndarray, spacing: float) -> float:
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    z = points[:, 2]
    lo, hi = np.percentile(z, [0.5, 99.5])
    band = points[(z > lo + BAND[0] * (hi - lo)) & (z < lo + BAND[1] * (hi - lo))]
    if len(band) < 3:
        return 0.0
    pairs = cKDTree(band).query_pairs(4 * spacing, output_type="ndarray")
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(band), len(band)))
    _, label = connected_components(graph, directed=False)
    piece = band[label == np.argmax(np.bincount(label))]
    return float(np.ptp(piece[:, :2], axis=0).max())


def woodiness(points: np.ndarray, seed: int = 0) -> Woodiness:
    """The two signs of a tree in points (n, 3), metres, +z up, measured at the scale of the cloud's height
    H: thinned to H / 100, neighbourhoods of radius H / 12 (at most ``NEIGHBOURS`` points, ``SAMPLE`` of them)."""
    from scipy.spatial import cKDTree

    from .depth import voxel_means

    lo, hi = np.percentile(points[:, 2], [0.5, 99.5])
    height = max(float(hi - lo), 1e-3)
    thinned = voxel_means(points, height * VOXEL_OF_HEIGHT)
    index = cKDTree(thinned)
    rng = np.random.default_rng(seed)
    sample = thinned[rng.choice(len(thinned), min(len(thinned), SAMPLE), replace=False)]
    k = min(NEIGHBOURS, len(thinned))
    dist, near = index.query(sample, k=k, distance_upper_bound=height * RADIUS_OF_HEIGHT, workers=-1)
    inside = np.isfinite(dist)
    spacing = float(np.median(dist[:, 1])) if k > 1 else height
    nb = thinned[np.minimum(near, len(thinned) - 1)] * inside[..., None]
    count = np.maximum(inside.sum(axis=1), 1)[:, None, None]
    mean = nb.sum(axis=1, keepdims=True) / count
    local = (nb - mean) * inside[..., None]
    ev = np.linalg.eigvalsh(local.transpose(0, 2, 1) @ local)[:, ::-1]
    l1 = np.maximum(ev[:, 0], 1e-30)
    kind = np.argmax(np.column_stack([ev[:, 0] - ev[:, 1], ev[:, 1] - ev[:, 2], ev[:, 2]]) / l1[:, None], axis=1)
    kind[inside.sum(axis=1) < 6] = 3  # too few neighbours: no shape
    width = float(np.ptp(np.percentile(points[:, :2], [1, 99], axis=0), axis=0).max())
    return Woodiness(float(np.mean(kind == 0)), float(np.mean(kind == 1)), _base_width(thinned, spacing),
                     width, spacing)


def require_woody(points: np.ndarray, source: Path | str, seed: int = 0) -> Woodiness:
    """``woodiness`` of points (n, 3), or PrunevisError (one line) saying what was looked for and not found."""
    if len(points) < 10:
        raise PrunevisError(f"{source}: no woody structure: only {len(points)} points")
    w = woodiness(points, seed)
    if w.woody:
        return w
    missing = []
    if w.linear < MIN_LINEAR:
        missing.append(f"branch-like (linear) neighbourhoods around {100 * w.linear:.0f} % of the points "
                       f"(a tree has {100 * MIN_LINEAR:.0f} % or more; {100 * w.planar:.0f} % are planar)")
    if not w.has_trunk:
        missing.append(f"no trunk: the base (5-15 % of the height) is {w.base_width:.2f} m across, "
                       f"{100 * w.base_width / max(w.width, 1e-9):.0f} % of the cloud's width "
                       f"(a trunk is under {100 * MAX_TRUNK_WIDTH:.0f} %)")
    raise PrunevisError(f"{source}: no woody structure found: looked for branch-like neighbourhoods and a "
                        f"trunk column at the base; found {'; '.join(missing)}")
