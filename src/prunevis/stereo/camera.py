"""Cameras and the image files of the stereo route: intrinsics/calibration JSON, colour and depth images.

Calibration JSON (binocular, rectified pair)::

    {"fx": 800, "fy": 800, "cx": 320, "cy": 240, "width": 640, "height": 480,
     "baseline_m": 0.12, "camera_to_tree": [[...4x4...]]}   # camera_to_tree optional

``fx, fy, cx, cy`` may instead be given as ``"K": [[fx, 0, cx], [0, fy, cy], [0, 0, 1]]``. An intrinsics
file for RGB-D input is the same without ``baseline_m``. The camera frame is x right, y down, z forward.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import PrunevisError, TreeFormatError
from ..model.images import read_image
from ..model.textio import read_json

# camera (x right, y down, z forward) to a +z-up frame: x stays, forward becomes +y, down becomes -z
CAMERA_TO_ZUP = np.array([[1.0, 0, 0, 0], [0, 0, 1.0, 0], [0, -1.0, 0, 0], [0, 0, 0, 1.0]])


@dataclass(frozen=True)
class Camera:
    """A pinhole camera: focal lengths and principal point in pixels, image size in pixels.

    ``baseline_m`` is the distance between the two optical centres of a rectified pair (right camera at
    +x of the left one); ``camera_to_tree`` (4, 4) maps left-camera coordinates to the tree's +z-up frame;
    ``max_disparity_px`` is the pair's largest disparity where the calibration knows it.
    """

    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int
    baseline_m: float | None = None
    camera_to_tree: np.ndarray | None = None
    max_disparity_px: int | None = None

    @property
    def focal(self) -> float:
        """Mean focal length in pixels (radius conversion: r_m = r_px * z / focal)."""
        return 0.5 * (self.fx + self.fy)

    def back_project(self, rows: np.ndarray, cols: np.ndarray, z: np.ndarray) -> np.ndarray:
        """(k, 3) camera-frame points in metres of pixel rows/cols (k,) at depths z (k,) metres."""
        z = np.asarray(z, np.float64)
        x = (np.asarray(cols) - self.cx) * z / self.fx
        return np.column_stack([x, (np.asarray(rows) - self.cy) * z / self.fy, z])

    def project(self, points: np.ndarray) -> np.ndarray:
        """(k, 2) pixel (col, row) of camera-frame points (k, 3) metres with z > 0."""
        p = np.asarray(points, np.float64)
        return np.column_stack([self.fx * p[:, 0] / p[:, 2] + self.cx, self.fy * p[:, 1] / p[:, 2] + self.cy])

    def to_json(self) -> dict:
        out: dict = {"fx": self.fx, "fy": self.fy, "cx": self.cx, "cy": self.cy, "width": self.width,
                     "height": self.height}
        if self.baseline_m is not None:
            out["baseline_m"] = self.baseline_m
        if self.camera_to_tree is not None:
            out["camera_to_tree"] = np.asarray(self.camera_to_tree).tolist()
        if self.max_disparity_px is not None:
            out["max_disparity_px"] = self.max_disparity_px
        return out


def _number(data: dict, key: str, path: Path, positive: bool = True) -> float:
    value = data.get(key)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise TreeFormatError(path, f"{key} must be a finite number, found {value!r}")
    if positive and value <= 0:
        raise TreeFormatError(path, f"{key} must be positive, found {value!r}")
    return float(value)


def read_camera(path: Path, need_baseline: bool = False) -> Camera:
    """Read an intrinsics or calibration JSON file (see the module docstring); defects raise TreeFormatError."""
    path = Path(path)
    data = read_json(path)
    if not isinstance(data, dict):
        raise TreeFormatError(path, "calibration must be a JSON object")
    if "K" in data:
        k = np.asarray(data["K"], dtype=float) if isinstance(data["K"], list) else np.zeros(0)
        if k.shape != (3, 3) or not np.isfinite(k).all():
            raise TreeFormatError(path, "K must be a 3x3 matrix of numbers")
        data = {**data, "fx": float(k[0, 0]), "fy": float(k[1, 1]), "cx": float(k[0, 2]), "cy": float(k[1, 2])}
    fx, fy = _number(data, "fx", path), _number(data, "fy", path)
    cx, cy = _number(data, "cx", path, False), _number(data, "cy", path, False)
    width, height = int(_number(data, "width", path)), int(_number(data, "height", path))
    baseline = None
    if "baseline_m" in data or need_baseline:
        if "baseline_m" not in data:
            raise TreeFormatError(path, "a binocular calibration needs baseline_m (metres)")
        baseline = _number(data, "baseline_m", path)
    c2t = data.get("camera_to_tree")
    if c2t is not None:
        c2t = np.asarray(c2t, dtype=float) if isinstance(c2t, list) else np.zeros(0)
        if c2t.shape != (4, 4) or not np.isfinite(c2t).all():
            raise TreeFormatError(path, "camera_to_tree must be a 4x4 matrix of numbers")
    max_disp = int(_number(data, "max_disparity_px", path)) if "max_disparity_px" in data else None
    return Camera(fx, fy, cx, cy, width, height, baseline, c2t, max_disp)


def _read_rgba(path: Path) -> np.ndarray:
    """(h, w, 3 or 4) uint8 RGB(A) of an image file (grey repeated into RGB, 16 bits scaled to 8)."""
    arr = read_image(Path(path))
    if arr.ndim == 2:
        arr = np.repeat(arr[..., None], 3, axis=2)
    if arr.dtype != np.uint8:
        arr = (arr.astype(np.float64) * (255.0 / max(float(arr.max()), 1.0))).astype(np.uint8)
    if arr.shape[2] == 2:  # grey + alpha
        arr = np.concatenate([np.repeat(arr[..., :1], 3, axis=2), arr[..., 1:]], axis=2)
    if arr.shape[2] not in (3, 4):
        raise TreeFormatError(path, f"colour image must have 3 or 4 channels, found {arr.shape[2]}")
    return arr


def read_color(path: Path) -> tuple[np.ndarray, np.ndarray | None]:
    """(h, w, 3) uint8 RGB of an image file and its (h, w) bool alpha mask (None without alpha)."""
    arr = _read_rgba(path)
    if arr.shape[2] == 4:
        return np.ascontiguousarray(arr[..., :3]), arr[..., 3] > 127
    return arr, None


def read_alpha(path: Path) -> np.ndarray | None:
    """``read_color``'s alpha mask alone (no copy of the colours made)."""
    arr = _read_rgba(path)
    return arr[..., 3] > 127 if arr.shape[2] == 4 else None


def read_depth_mm(path: Path) -> np.ndarray:
    """(h, w) float64 depth in metres from a 16-bit PNG in millimetres; 0 (no depth) becomes NaN."""
    path = Path(path)
    arr = read_image(path)
    if arr.ndim != 2 or arr.dtype.kind not in "ui":
        raise TreeFormatError(path, f"depth must be a one-channel integer image in mm, found {arr.dtype} {arr.shape}")
    depth = arr.astype(np.float64) / 1000.0
    depth[arr <= 0] = np.nan
    return depth


def check_size(camera: Camera, shape: tuple[int, ...], path: Path) -> None:
    """Raise PrunevisError when an image of ``shape`` (h, w, ...) does not match the camera's size."""
    if (camera.height, camera.width) != tuple(shape[:2]):
        raise PrunevisError(f"{path}: image is {shape[1]}x{shape[0]} but the calibration says "
                            f"{camera.width}x{camera.height}")
