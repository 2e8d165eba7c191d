"""Depth for the stereo route: OpenCV StereoSGBM on a rectified pair, and hole filling inside a mask."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import PrunevisError
from .camera import Camera


def sgbm_depth(left: np.ndarray, right: np.ndarray, camera: Camera, max_disparity_px: int = 128,
               block_size: int = 5) -> np.ndarray:
    """(h, w) depth in metres of the left image of a rectified pair (NaN where matching failed).

    left, right : (h, w, 3) uint8 RGB. Depth z = fx * baseline / disparity. ``max_disparity_px`` is rounded
    up to a multiple of 16 (StereoSGBM's rule); it sets the nearest depth that can be seen.
    """
    import cv2

    if camera.baseline_m is None:
        raise PrunevisError("binocular depth needs a calibration with baseline_m")
    if left.shape != right.shape:
        raise PrunevisError(f"left and right images differ in size: {left.shape} vs {right.shape}")
    num = int(np.ceil(max(16, max_disparity_px) / 16.0) * 16)
    channels = 3
    matcher = cv2.StereoSGBM.create(
        minDisparity=0, numDisparities=num, blockSize=block_size,
        P1=8 * channels * block_size**2, P2=32 * channels * block_size**2, disp12MaxDiff=1,
        uniquenessRatio=5, speckleWindowSize=60, speckleRange=2, mode=cv2.STEREO_SGBM_MODE_SGBM_3WAY)
    gl = cv2.cvtColor(np.ascontiguousarray(left), cv2.COLOR_RGB2BGR)
    gr = cv2.cvtColor(np.ascontiguousarray(right), cv2.COLOR_RGB2BGR)
    disparity = matcher.compute(gl, gr).astype(np.float64) / 16.0
    depth = np.full(disparity.shape, np.nan)
    good = disparity > 0.5
    depth[good] = camera.fx * camera.baseline_m / disparity[good]
    return depth


class NearestDepth:
    """``fill_depth``'s values at the pixels asked for, without filling the whole image: ``filled[row, col]``
    is a ``mask`` pixel's measured depth, else that of its nearest mask pixel with one (a k-d tree over those
    pixels, built at the first pixel that needs it); NaN off the mask. Raises PrunevisError when no mask
    pixel has a depth."""

    def __init__(self, depth: np.ndarray, mask: np.ndarray) -> None:
        self.depth, self.mask = depth, mask
        self.valid = mask & np.isfinite(depth)
        if not self.valid.any():
            raise PrunevisError("no pixel of the branch mask has a depth")
        self._tree: Any = None  # scipy.spatial.cKDTree
        self._known = np.zeros((0, 2), np.int64)

    def nearest(self, pixels: np.ndarray) -> np.ndarray:
        """(k,) metres: the depth of the nearest pixel with a measured depth to each pixel (k, 2) rows, cols."""
        from scipy.spatial import cKDTree

        if self._tree is None:
            self._known = np.argwhere(self.valid)
            self._tree = cKDTree(self._known)
        _, i = self._tree.query(pixels)
        return self.depth[self._known[i, 0], self._known[i, 1]]

    def __getitem__(self, pixel: tuple[int, int]) -> float:
        row, col = pixel
        if self.valid[row, col]:
            return float(self.depth[row, col])
        return float(self.nearest(np.array([[row, col]]))[0]) if self.mask[row, col] else float("nan")

    def image(self) -> np.ndarray:
        """(h, w) metres: every mask pixel's value; NaN off the mask."""
        filled = np.where(self.valid, self.depth, np.nan)
        missing = np.argwhere(self.mask & ~self.valid)
        if len(missing):
            filled[missing[:, 0], missing[:, 1]] = self.nearest(missing)
        return filled


def fill_depth(depth: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """(h, w) depth in metres with every ``mask`` pixel lacking depth given its nearest valid mask pixel's.

    Pixels outside ``mask`` become NaN. Raises PrunevisError when no mask pixel has a depth.
    """
    return NearestDepth(depth, mask).image()


def drop_background_depth(depth: np.ndarray, mask: np.ndarray, camera: Camera, margin_px: float = 2.0,
                          guard_px: int = 8) -> np.ndarray:
    """(h, w) depth with NaN on ``mask`` pixels whose disparity is not ``margin_px`` in front of the
    background next to them: the nearest pixel with a depth that is more than ``guard_px`` from the mask
    (closer to the mask, block matching spreads the branch's own disparity onto the background).

    Block matching on a branch a few pixels wide often returns the background's disparity; the tree stands
    in front of its background, so such values are dropped and later filled along the branch.
    """
    from scipy import ndimage

    if camera.baseline_m is None:
        return depth
    with np.errstate(divide="ignore", invalid="ignore"):
        disparity = camera.fx * camera.baseline_m / depth
    back = ~ndimage.binary_dilation(mask, iterations=guard_px) & np.isfinite(disparity)
    if not back.any():
        return depth
    _, (rows, cols) = ndimage.distance_transform_edt(~back, return_indices=True)
    behind = disparity[rows, cols]
    with np.errstate(invalid="ignore"):
        bad = mask & ~(disparity >= behind + margin_px)
    return np.where(bad, np.nan, depth)
