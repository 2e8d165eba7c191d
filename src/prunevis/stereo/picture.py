"""A picture of what the route found in one image: mask, centre line, kept pieces and key points."""

from __future__ import annotations

import numpy as np

from ..model.images import encode_png
from .pipeline import StereoResult

MASK_RGB = (70, 70, 70)
CENTRE_LINE_RGB = (255, 255, 255)
KEY_POINT_RGB = (0, 140, 255)


def centre_line_image(result: StereoResult) -> np.ndarray:
    """(h, w, 3) uint8: mask grey, thinned centre line white, kept pieces in distinct colours, key points
    as blue 3x3 dots."""
    h, w = result.mask.shape
    img = np.zeros((h, w, 3), np.uint8)
    img[result.mask] = MASK_RGB
    img[result.skeleton] = CENTRE_LINE_RGB
    if not result.pieces:
        return img
    colours = np.random.default_rng(0).integers(90, 256, (len(result.pieces), 3)).astype(np.uint8)
    pix = np.concatenate([p.piece.pixels for p in result.pieces])
    which = np.repeat(np.arange(len(result.pieces)), [len(p.piece.pixels) for p in result.pieces])
    img[pix[:, 0], pix[:, 1]] = colours[which]
    keys = np.concatenate([p.piece.pixels[p.key_index] for p in result.pieces])
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            img[np.clip(keys[:, 0] + dr, 0, h - 1), np.clip(keys[:, 1] + dc, 0, w - 1)] = KEY_POINT_RGB
    return img


def centre_line_picture(result: StereoResult) -> bytes:
    """``centre_line_image`` as PNG bytes."""
    return encode_png(centre_line_image(result))
