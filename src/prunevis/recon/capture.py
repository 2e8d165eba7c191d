"""Reader of the capture directory (docs/capture-format.md): one folder per view.

    capture.json            optional: views (order), sensor, noise, sensor_to_tree, ...
    <view>/depth.png        uint16 depth in millimetres (0 = no return), or
    <view>/cloud.ply        a ready cloud in the view's camera frame, metres
    <view>/intrinsics.json  width, height, fx, fy, cx, cy (pixels); needed with depth.png
    <view>/pose.json        optional: {"camera_to_world": 4x4} (or a bare 4x4 list)
    <view>/color.png        optional colour image
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import TreeFormatError
from ..model.images import read_image
from ..model.textio import read_json

INTRINSIC_KEYS = ("width", "height", "fx", "fy", "cx", "cy")


@dataclass(frozen=True, eq=False)
class View:
    """One view of a capture. depth : (h, w) float metres (0 = none) or None; cloud : (n, 3) metres in
    the camera frame or None; pose : (4, 4) camera-to-world or None."""

    name: str
    path: Path
    intrinsics: dict[str, float] | None
    depth: np.ndarray | None
    cloud: np.ndarray | None
    pose: np.ndarray | None


def _json(path: Path) -> Any:
    return read_json(path)


def is_view_dir(path: Path) -> bool:
    return (path / "depth.png").is_file() or (path / "cloud.ply").is_file()


def is_capture_dir(path: Path) -> bool:
    path = Path(path)
    return path.is_dir() and ((path / "capture.json").is_file()
                              or any(is_view_dir(p) for p in path.iterdir() if p.is_dir()))


def find_capture(path: Path) -> Path | None:
    """``path`` if it is a capture directory, ``path/capture`` if that is one, else None."""
    path = Path(path)
    if is_capture_dir(path):
        return path
    if is_capture_dir(path / "capture"):
        return path / "capture"
    return None


def _intrinsics(path: Path) -> dict[str, float]:
    data = _json(path)
    if not isinstance(data, dict):
        raise TreeFormatError(path, "intrinsics must be a JSON object")
    out = {}
    for key in INTRINSIC_KEYS:
        value = data.get(key)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value) or value <= 0:
            raise TreeFormatError(path, f"intrinsics need a positive number {key!r}, found {value!r}")
        out[key] = float(value)
    return out


def _pose(path: Path) -> np.ndarray:
    data = _json(path)
    if isinstance(data, dict):
        data = data.get("camera_to_world")
    try:
        pose = np.asarray(data, dtype=np.float64)
    except (TypeError, ValueError):
        raise TreeFormatError(path, "pose must be a 4x4 list of numbers") from None
    if pose.shape != (4, 4) or not np.isfinite(pose).all():
        raise TreeFormatError(path, f"pose must be a finite 4x4 matrix, found shape {pose.shape}")
    rot = pose[:3, :3]
    if not np.allclose(rot @ rot.T, np.eye(3), atol=1e-4) or np.linalg.det(rot) < 0:
        raise TreeFormatError(path, "pose rotation is not a rotation (orthonormal, det +1)")
    return pose


def _depth_png(path: Path, intrinsics: dict[str, float]) -> np.ndarray:
    depth = read_image(path)
    if depth.ndim != 2 or depth.dtype.kind not in "ui":
        raise TreeFormatError(path, f"depth must be a single-channel 16-bit image, found {depth.dtype} {depth.shape}")
    if depth.shape != (int(intrinsics["height"]), int(intrinsics["width"])):
        raise TreeFormatError(path, f"depth is {depth.shape[1]}x{depth.shape[0]} but intrinsics say "
                              f"{int(intrinsics['width'])}x{int(intrinsics['height'])}")
    return depth.astype(np.float64) / 1000.0


def read_view(folder: Path) -> View:
    from .clouds import read_cloud

    folder = Path(folder)
    intr_path = folder / "intrinsics.json"
    intrinsics = _intrinsics(intr_path) if intr_path.is_file() else None
    pose = _pose(folder / "pose.json") if (folder / "pose.json").is_file() else None
    depth = cloud = None
    if (folder / "cloud.ply").is_file():
        cloud = read_cloud(folder / "cloud.ply")
    elif (folder / "depth.png").is_file():
        if intrinsics is None:
            raise TreeFormatError(intr_path, "depth.png needs intrinsics.json beside it")
        depth = _depth_png(folder / "depth.png", intrinsics)
    else:
        raise TreeFormatError(folder, "a view needs depth.png (with intrinsics.json) or cloud.ply")
    return View(folder.name, folder, intrinsics, depth, cloud, pose)


def read_capture(path: Path) -> tuple[list[View], dict[str, Any]]:
    """The views of a capture directory (in capture.json's order, else sorted by name) and its metadata."""
    path = Path(path)
    meta_path = path / "capture.json"
    meta = _json(meta_path) if meta_path.is_file() else {}
    if not isinstance(meta, dict):
        raise TreeFormatError(meta_path, "capture.json must be a JSON object")
    names = meta.get("views")
    if names is None:
        names = sorted(p.name for p in path.iterdir() if p.is_dir() and is_view_dir(p))
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
        raise TreeFormatError(meta_path, "views must be a list of folder names")
    if not names:
        raise TreeFormatError(path, "capture holds no views (folders with depth.png or cloud.ply)")
    views = []
    for name in names:
        folder = path / name
        if not folder.is_dir():
            raise TreeFormatError(folder, f"view {name!r} is listed in capture.json but its folder is missing")
        views.append(read_view(folder))
    return views, meta
