"""The citrus route end to end: images -> mask -> centre line -> pieces -> key points -> modules.

``run_rgbd`` takes a colour image, a depth image (mm) and intrinsics (what the Bumblebee2 gave the
paper: xyz per pixel); ``run_binocular`` a rectified pair and its calibration (depth by StereoSGBM).
Both return a ``StereoResult`` with the per-image figures the paper claims: centre-line pixels versus
key points (data reduction) and the largest deviation of the fitted segments.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from functools import cached_property
from pathlib import Path

import numpy as np

from ..errors import PrunevisError
from .camera import Camera, check_size, read_camera, read_color, read_depth_mm
from .depth import NearestDepth, drop_background_depth, fill_depth, sgbm_depth
from .fitting import FittedPiece, fit_piece
from .segment import BarkColour, mask_box, segment_branches
from .skeleton import centre_line, free_ends, order_pieces, remove_junctions, remove_short_shoots, trunk_path


@dataclass(frozen=True)
class StereoOptions:
    """Thresholds of the route. tolerance_px: curve-fitting distance threshold (pixels);
    min_length_to_radius: short-shoot threshold; smooth_px: median window along a piece for depth and
    radius; depth_range_m: (near, far) window of the segmentation, metres; min_area_px: smallest mask
    component kept; max_disparity_px: StereoSGBM search range (default: the calibration's, else 128);
    colour: bark colour rule (None: off)."""

    tolerance_px: float = 1.5
    min_length_to_radius: float = 4.0
    smooth_px: int = 9
    depth_range_m: tuple[float, float] | None = None
    min_area_px: int = 60
    max_disparity_px: int | None = None
    colour: BarkColour | None = field(default_factory=BarkColour)


@dataclass(frozen=True, eq=False)
class StereoResult:
    """What the route found in one image. mask, skeleton : (h, w) bool; measured : (h, w) the depth as
    measured, metres, NaN where none; pieces : the fitted pieces; seconds : wall time per step; trunk : the
    fitted trunk path through the whole skeleton (``skeleton.trunk_path``), junctions included."""

    camera: Camera
    mask: np.ndarray
    skeleton: np.ndarray
    measured: np.ndarray
    pieces: list[FittedPiece]
    junctions: int
    short_shoots: int
    seconds: dict[str, float]
    trunk: FittedPiece | None = None
    short_pieces: list[FittedPiece] = field(default_factory=list)

    @cached_property
    def depth(self) -> np.ndarray:
        """(h, w) metres: ``measured`` filled inside the mask (``depth.fill_depth``), made when first asked for."""
        return fill_depth(self.measured, self.mask)

    @property
    def centre_line_px(self) -> int:
        """Pixels of the thinned centre line, each a {(x, y, z), R} point before data optimization."""
        return int(self.skeleton.sum())

    @property
    def kept_px(self) -> int:
        """Centre-line pixels left after junction and short-shoot removal."""
        return int(sum(len(p.piece.pixels) for p in self.pieces))

    @property
    def key_points(self) -> int:
        return int(sum(len(p.key_index) for p in self.pieces))

    @property
    def segments(self) -> int:
        return int(sum(len(p.key_index) - 1 for p in self.pieces))

    def report(self) -> dict[str, float | int]:
        """Per-image figures: counts, the data reduction and the largest deviations (px and mm)."""
        dev_px = max((p.deviation_px for p in self.pieces), default=0.0)
        dev_m = max((p.deviation_m for p in self.pieces), default=0.0)
        return {
            "mask_px": int(self.mask.sum()), "centre_line_px": self.centre_line_px, "junction_px": self.junctions,
            "short_shoots_removed": self.short_shoots, "pieces": len(self.pieces), "kept_centre_line_px": self.kept_px,
            "key_points": self.key_points, "segments": self.segments,
            "reduction_ratio": self.centre_line_px / max(self.key_points, 1),
            "max_deviation_px": float(dev_px), "max_deviation_mm": float(dev_m * 1000.0),
            **{f"seconds_{k}": round(v, 4) for k, v in self.seconds.items()},
        }


def process(mask: np.ndarray, depth: np.ndarray, camera: Camera, options: StereoOptions = StereoOptions(),
            seconds: dict[str, float] | None = None) -> StereoResult:
    """Steps 2-5 on a binary mask (h, w) and a depth image (h, w) metres (NaN = none).

    The steps run on the mask's bounding box (4 px wider), seen by the camera shifted to it: every distance
    transform and filter of a 2.3-megapixel frame then covers the tree only; the result is in the frame."""
    if not mask.any():
        raise PrunevisError("segmentation found no branch pixels")
    rs, cs = mask_box(mask, 4)
    if (rs.stop - rs.start, cs.stop - cs.start) == mask.shape:
        return _process(mask, depth, camera, options, seconds)
    sub = replace(camera, cx=camera.cx - cs.start, cy=camera.cy - rs.start, width=cs.stop - cs.start,
                  height=rs.stop - rs.start)
    r = _process(mask[rs, cs], depth[rs, cs], sub, options, seconds)
    offset = np.array([rs.start, cs.start])

    def full(a: np.ndarray, fill: float | bool) -> np.ndarray:
        out = np.full(mask.shape, fill, dtype=a.dtype)
        out[rs, cs] = a
        return out

    def moved(p: FittedPiece) -> FittedPiece:
        return replace(p, piece=replace(p.piece, pixels=p.piece.pixels + offset))

    return replace(r, camera=camera, mask=full(r.mask, False), skeleton=full(r.skeleton, False),
                   measured=full(r.measured, np.nan),
                   pieces=[moved(p) for p in r.pieces], short_pieces=[moved(p) for p in r.short_pieces],
                   trunk=None if r.trunk is None else moved(r.trunk))


def _process(mask: np.ndarray, depth: np.ndarray, camera: Camera, options: StereoOptions,
             seconds: dict[str, float] | None) -> StereoResult:
    seconds = dict(seconds or {})
    t = time.perf_counter()
    filled = NearestDepth(depth, mask)  # the filled depth where a piece has none of its own
    skeleton, edt = centre_line(mask)  # thinning is the slow step: done on the mask's bounding box
    seconds["thinning"] = time.perf_counter() - t
    t = time.perf_counter()
    split, junctions = remove_junctions(skeleton, edt)
    ordered = order_pieces(split, edt)
    free = free_ends(ordered, skeleton, split)
    pieces, short = remove_short_shoots(ordered, options.min_length_to_radius, free)
    kept = {id(p) for p in pieces}
    all_free, free = free, free[[id(p) in kept for p in ordered]]
    seconds["pruning"] = time.perf_counter() - t
    t = time.perf_counter()
    fitted = [fit_piece(p, depth, filled, camera, options.tolerance_px, options.smooth_px, (bool(f[0]), bool(f[1])))
              for p, f in zip(pieces, free)]
    shorts = [(p, f) for p, f in zip(ordered, all_free) if id(p) not in kept
              and len(p.pixels) >= 2]
    short_fitted = [fit_piece(p, depth, filled, camera, options.tolerance_px, options.smooth_px,
                              (bool(f[0]), bool(f[1]))) for p, f in shorts]
    path = trunk_path(skeleton, edt)
    trunk = None if path is None else fit_piece(path, depth, filled, camera, options.tolerance_px,
                                                 2 * options.smooth_px + 1, (True, True), straighten=True)
    seconds["fitting"] = time.perf_counter() - t
    return StereoResult(camera, mask, skeleton, depth, fitted, junctions, short, seconds, trunk, short_fitted)


def run_rgbd(color: Path, depth: Path, intrinsics: Path, options: StereoOptions = StereoOptions()) -> StereoResult:
    """The route on an RGB-D frame: colour (alpha mask used when present), depth PNG in mm, intrinsics JSON."""
    camera = read_camera(intrinsics)
    rgb, alpha = read_color(color)
    z = read_depth_mm(depth)
    check_size(camera, rgb.shape, Path(color))
    check_size(camera, z.shape, Path(depth))
    t = time.perf_counter()
    mask = segment_branches(rgb, alpha, z, options.depth_range_m, options.colour, options.min_area_px)
    if alpha is None and options.depth_range_m is None:
        mask &= np.isfinite(z) | _near_valid(z)
    return process(mask, z, camera, options, {"segmentation": time.perf_counter() - t})


def _near_valid(depth: np.ndarray, radius_px: int = 3) -> np.ndarray:
    from scipy import ndimage

    return ndimage.binary_dilation(np.isfinite(depth), iterations=radius_px)


def run_binocular(left: Path, right: Path, calib: Path, options: StereoOptions = StereoOptions()) -> StereoResult:
    """The route on a rectified binocular pair: depth by StereoSGBM, segmentation of the left image."""
    camera = read_camera(calib, need_baseline=True)
    lrgb, lalpha = read_color(left)
    rrgb, _ = read_color(right)
    check_size(camera, lrgb.shape, Path(left))
    check_size(camera, rrgb.shape, Path(right))
    t = time.perf_counter()
    z = sgbm_depth(lrgb, rrgb, camera, options.max_disparity_px or camera.max_disparity_px or 128)
    seconds = {"stereo_matching": time.perf_counter() - t}
    t = time.perf_counter()
    mask = segment_branches(lrgb, lalpha, z, options.depth_range_m, options.colour, options.min_area_px)
    z = drop_background_depth(z, mask, camera)
    seconds["segmentation"] = time.perf_counter() - t
    return process(mask, z, camera, options, seconds)
