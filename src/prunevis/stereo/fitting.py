"""Step 5 of the citrus route: curve fitting of each centre-line piece and its key points.

The paper's Figure 6: a piece is replaced by segments whose distance to every centre-line point stays
under a threshold, keeping only segment end points. Douglas-Peucker does exactly that split (the point
farthest from the chord becomes a key point until every point is within the threshold); the fit is done
in the image, in pixels, as the paper does it, and each key point then gets its 3D position from depth and
its radius from the distance transform: r = r_px * z / f.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .camera import Camera
from .depth import NearestDepth
from .skeleton import Piece


def point_segment_distance(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(k,) distances of points (k, d) to the segments a-b, a and b (d,) or (k, d). Plain ufuncs (np.sum,
    np.clip and np.linalg.norm to the bit, without their wrappers: this runs once per split of every piece)."""
    ab = b - a
    denom = np.maximum(np.add.reduce(ab * ab, axis=-1), 1e-300)
    t = np.minimum(np.maximum(np.add.reduce((points - a) * ab, axis=-1) / denom, 0.0), 1.0)
    gap = points - (a + t[..., None] * ab)
    return np.sqrt(np.add.reduce(gap * gap, axis=-1))


def douglas_peucker(points: np.ndarray, tolerance: float) -> np.ndarray:
    """Sorted indices of the key points of the polyline ``points`` (k, d): the ends and every split point.

    Every point lies within ``tolerance`` (units of ``points``) of the segment between its key points.
    """
    k = len(points)
    if k <= 2:
        return np.arange(k)
    keep = np.zeros(k, bool)
    keep[[0, k - 1]] = True
    stack = [(0, k - 1)]
    while stack:
        i, j = stack.pop()
        if j - i < 2:
            continue
        d = point_segment_distance(points[i + 1:j], points[i], points[j])
        m = int(np.argmax(d))
        if d[m] > tolerance:
            split = i + 1 + m
            keep[split] = True
            stack += [(i, split), (split, j)]
    return np.flatnonzero(keep)


def segment_deviation(points: np.ndarray, key_index: np.ndarray) -> float:
    """Largest distance of ``points`` (k, d) to the fitted segment covering them (units of ``points``)."""
    if len(key_index) < 2:
        return 0.0
    seg = np.clip(np.searchsorted(key_index, np.arange(len(points)), side="right") - 1, 0, len(key_index) - 2)
    return float(point_segment_distance(points, points[key_index[seg]], points[key_index[seg + 1]]).max())


@dataclass(frozen=True)
class FittedPiece:
    """A centre-line piece after curve fitting.

    key_index : (q,) indices into ``piece.pixels``; key_points : (q, 3) camera frame, metres (on the
    branch axis: the surface depth plus the radius); key_radii : (q,) metres; deviation_px / deviation_m:
    the largest distance of the piece's centre-line points to its fitted segments in the image / in 3D.
    """

    piece: Piece
    key_index: np.ndarray
    key_points: np.ndarray
    key_radii: np.ndarray
    deviation_px: float
    deviation_m: float


def _smooth(values: np.ndarray, size: int) -> np.ndarray:
    from scipy import ndimage

    return ndimage.median_filter(values, size=min(size, len(values)) | 1, mode="nearest")


def depth_along(piece: Piece, depth: np.ndarray, filled: NearestDepth | np.ndarray, smooth_px: int = 9,
                free: tuple[bool, bool] = (False, False)) -> np.ndarray:
    """(k,) surface depth in metres along ``piece``: the measured values, interpolated along the piece over
    gaps (NaN in ``depth``), values off the running median (over 3 windows or an eighth of the piece) by
    more than 5 % dropped, then median-filtered.

    A piece without any measured value runs linearly between the ``filled`` depths (nearest mask pixel
    with a measured depth) of its two ends; a free end (a tip, see ``free_ends``) takes the other end's
    value, since next to a junction the nearest measured pixel is on the parent branch."""
    rows, cols = piece.pixels[:, 0], piece.pixels[:, 1]
    z = depth[rows, cols]
    ok = np.isfinite(z)
    if not ok.any():
        z0, z1 = filled[rows[0], cols[0]], filled[rows[-1], cols[-1]]
        if free[0] != free[1]:
            z0 = z1 = z1 if free[0] else z0
        return np.linspace(z0, z1, len(z))
    at = np.arange(len(z))
    z = np.interp(at, at[ok], z[ok])
    ref = _smooth(z, max(3 * smooth_px, len(z) // 8))  # long pieces: a crossing branch is no outlier to 3 windows
    good = ok & (np.abs(z - ref) <= 0.05 * ref)
    if good.any():
        z = np.interp(at, at[good], z[good])
    return _smooth(z, smooth_px)


def fit_piece(piece: Piece, depth: np.ndarray, filled: NearestDepth | np.ndarray, camera: Camera,
              tolerance_px: float = 1.5, smooth_px: int = 9, free: tuple[bool, bool] = (False, False),
              straighten: bool = False) -> FittedPiece:
    """Fit ``piece`` and give its key points 3D positions and radii.

    depth : (h, w) metres with NaN where unknown; filled : the same filled inside the mask (``depth.NearestDepth`` or
    ``fill_depth``'s image); depth and radius
    along the piece are median-filtered over ``smooth_px`` pixels (see ``depth_along``, also for ``free``).
    ``straighten``: fit a running mean of the pixel positions over one diameter instead of the pixels (for
    a path through junctions, where the thinned line kinks towards each branch).
    """
    from scipy import ndimage

    path = piece.pixels.astype(np.float64)
    if straighten and len(path) > 2:
        size = max(3, int(2 * piece.median_radius_px) | 1)
        path = ndimage.uniform_filter1d(path, size=min(size, len(path)), axis=0, mode="nearest")
    rows, cols = path[:, 0], path[:, 1]
    key = douglas_peucker(path, tolerance_px)
    z_surface = depth_along(piece, depth, filled, smooth_px, free)
    r_px = _smooth(piece.radius_px, smooth_px)
    r_m = r_px * z_surface / camera.focal
    centre = camera.back_project(rows, cols, z_surface + r_m)
    return FittedPiece(piece, key, centre[key], r_m[key], segment_deviation(path, key),
                       segment_deviation(centre, key))
