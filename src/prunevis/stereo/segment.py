"""Step 1 of the citrus route: segment branches and trunk from the background and binarize.

Three cues, combined with AND where present: an alpha mask (an RGB-D frame whose background is already
masked out, as in the real DATR frame), a bark colour rule in HSV, and a depth window (the tree stands in
front of its background). The binary image is then cleaned: small specks removed and small holes filled.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class BarkColour:
    """Bark colour rule, OpenCV HSV units: hue 0..180 (half degrees), saturation and value 0..255."""

    hue: tuple[int, int] = (4, 32)
    saturation: tuple[int, int] = (45, 200)
    value: tuple[int, int] = (25, 215)


def bark_mask(rgb: np.ndarray, colour: BarkColour = BarkColour()) -> np.ndarray:
    """(h, w) bool: pixels of ``rgb`` (h, w, 3) uint8 whose HSV lies inside ``colour``'s box."""
    import cv2

    hsv = cv2.cvtColor(np.ascontiguousarray(rgb, dtype=np.uint8), cv2.COLOR_RGB2HSV)
    lo = np.array([colour.hue[0], colour.saturation[0], colour.value[0]], np.uint8)
    hi = np.array([colour.hue[1], colour.saturation[1], colour.value[1]], np.uint8)
    return cv2.inRange(hsv, lo, hi) > 0


def mask_box(mask: np.ndarray, margin: int) -> tuple[slice, slice]:
    """The rows and columns of ``mask``'s bounding box widened by ``margin`` pixels (within the image)."""
    rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
    if not len(rows):
        return slice(0, 0), slice(0, 0)
    h, w = mask.shape
    return (slice(max(rows[0] - margin, 0), min(rows[-1] + margin + 1, h)),
            slice(max(cols[0] - margin, 0), min(cols[-1] + margin + 1, w)))


def clean_mask(mask: np.ndarray, min_area_px: int = 60, max_hole_px: int = 40, max_slit_px: float = 2.0
               ) -> np.ndarray:
    """(h, w) bool: ``mask`` after a 3x3 closing, without components under ``min_area_px`` (8-connected),
    and with its holes filled where they are defects: under ``max_hole_px`` pixels, or slits and specks no
    wider than 2 ``max_slit_px`` (the largest disc inside the hole). Each would otherwise put a loop in the
    centre line and a cluster of junctions on the trunk; real gaps between branches are wider."""
    from scipy import ndimage

    rs, cs = mask_box(mask, 4)  # on the bounding box: the same result, the tree's pixels only
    if (rs.stop - rs.start, cs.stop - cs.start) != mask.shape:
        out = np.zeros(mask.shape, bool)
        out[rs, cs] = clean_mask(mask[rs, cs], min_area_px, max_hole_px, max_slit_px)
        return out
    import cv2

    eight = np.ones((3, 3), bool)
    closed = cv2.morphologyEx(np.ascontiguousarray(mask, np.uint8), cv2.MORPH_CLOSE, np.ones((3, 3), np.uint8),
                              borderType=cv2.BORDER_CONSTANT, borderValue=0)
    mask = closed.astype(bool) | mask
    labels, n = ndimage.label(mask, structure=eight)
    if n:
        area = np.bincount(labels.ravel(), minlength=n + 1)
        keep = area >= min_area_px
        keep[0] = False
        mask = keep[labels]
    holes, m = ndimage.label(~mask)
    if m:
        area = np.bincount(holes.ravel(), minlength=m + 1)
        small = area < max_hole_px
        small[0] = False
        border = np.unique(np.concatenate([holes[0], holes[-1], holes[:, 0], holes[:, -1]]))
        small[border] = False
        for label, box in enumerate(ndimage.find_objects(holes), start=1):  # the larger holes: a slit?
            if box is None or small[label] or label in border:
                continue
            hole = np.pad(holes[box] == label, 1)  # its own inscribed disc: the edge of the hole is mask
            edt = cv2.distanceTransform(hole.astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)  # exact, as scipy's
            small[label] = float(edt.max()) <= max_slit_px
        small[border] = False
        mask = mask | small[holes]
    return mask


def segment_branches(
    rgb: np.ndarray | None = None,
    alpha: np.ndarray | None = None,
    depth: np.ndarray | None = None,
    depth_range_m: tuple[float, float] | None = None,
    colour: BarkColour | None = BarkColour(),
    min_area_px: int = 60,
) -> np.ndarray:
    """(h, w) bool branch-and-trunk mask from whichever cues are given.

    rgb : (h, w, 3) uint8, used through ``colour`` unless ``colour`` is None or an ``alpha`` mask is given
    (an alpha mask is the better cue); alpha : (h, w) bool; depth : (h, w) metres (NaN = none), used through
    ``depth_range_m`` = (near, far) metres: pixels with a depth outside it are background, pixels without
    depth are kept (holes of stereo matching fall on thin branches).
    """
    shape = next(a.shape[:2] for a in (alpha, rgb, depth) if a is not None)
    mask = np.ones(shape, bool)
    if alpha is not None:
        mask &= alpha
    elif rgb is not None and colour is not None:
        mask &= bark_mask(rgb, colour)
    if depth is not None and depth_range_m is not None:
        near, far = depth_range_m
        with np.errstate(invalid="ignore"):
            outside = (depth < near) | (depth > far)
        mask &= ~outside
    return clean_mask(mask, min_area_px)
