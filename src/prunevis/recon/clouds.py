"""Point-cloud files: readers keyed by extension, and the conversion to metres with +z up.

PLY and PCD go through Open3D (fields other than x y z are ignored), XYZ, TXT, PTS and CSV through
numpy (recon/cloud_text.py: header lines, comments and extra columns are skipped), LAS/LAZ through laspy
with its lazrs backend (both in the ``recon`` extra). A directory is read as the union of the cloud
files directly inside it (names starting with ``outlier`` are skipped: TreeViz keeps copies of its
slices under that name).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from ..errors import PrunevisError, TreeFormatError
from ..model.cloud_header import check_pcd, check_ply
from .cloud_text import read_text_cloud

MAX_CLOUD_BYTES = 8 * 1024**3
UNITS = {"m": 1.0, "cm": 0.01, "mm": 0.001}
UP_AXES = {"+x": (0, 1.0), "-x": (0, -1.0), "+y": (1, 1.0), "-y": (1, -1.0), "+z": (2, 1.0), "-z": (2, -1.0)}


def _read_open3d(path: Path) -> np.ndarray:
    import open3d as o3d

    (check_ply if path.suffix.lower() == ".ply" else check_pcd)(path)
    cloud = o3d.io.read_point_cloud(str(path))
    pts = np.asarray(cloud.points, dtype=np.float64)
    if len(pts) == 0:
        raise TreeFormatError(path, "no points could be read (empty or not a point cloud)")
    return pts


def _read_las(path: Path) -> np.ndarray:
    try:
        import laspy
    except ModuleNotFoundError:
        raise PrunevisError(f"{path}: reading LAS/LAZ needs the laspy package (pip install 'laspy[lazrs]', "
                            "part of prunevis[recon])") from None
    try:
        las = laspy.read(str(path))
    except laspy.errors.LazError as exc:
        raise PrunevisError(f"{path}: reading LAZ needs a LAZ backend (pip install lazrs): {exc}") from None
    except Exception as exc:  # laspy raises its own error types
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise TreeFormatError(path, f"not a readable LAS/LAZ file: {reason}") from None
    if len(las.points) == 0:
        raise TreeFormatError(path, "no points")
    return np.column_stack([las.x, las.y, las.z]).astype(np.float64)  # scaled and offset: metres


READERS: dict[str, Callable[[Path], np.ndarray]] = {
    ".ply": _read_open3d, ".pcd": _read_open3d, ".xyz": read_text_cloud, ".txt": read_text_cloud,
    ".pts": read_text_cloud, ".csv": read_text_cloud,
    ".las": _read_las, ".laz": _read_las,
}


def is_cloud_file(path: Path) -> bool:
    return Path(path).is_file() and Path(path).suffix.lower() in READERS


def read_cloud(path: Path) -> np.ndarray:
    """(n, 3) float64 points of a cloud file (or a directory of them), in the file's own units/axes."""
    path = Path(path)
    if path.is_dir():
        files = sorted(p for p in path.iterdir() if is_cloud_file(p) and not p.name.startswith("outlier")
                       and p.suffix.lower() != ".txt")
        if not files:
            raise TreeFormatError(path, "no point-cloud files (.ply .pcd .xyz .las) in this directory")
        return np.concatenate([read_cloud(p) for p in files])
    if not path.exists():
        raise TreeFormatError(path, "no such file")
    if not path.is_file():
        raise TreeFormatError(path, "expected a point-cloud file, found a folder or a device")
    if path.stat().st_size > MAX_CLOUD_BYTES:
        raise TreeFormatError(path, f"file is larger than the {MAX_CLOUD_BYTES // 1024**3} GB limit")
    reader = READERS.get(path.suffix.lower())
    if reader is None:
        raise TreeFormatError(path, f"unknown point-cloud extension {path.suffix!r} (known: {' '.join(READERS)})")
    if reader is read_text_cloud:
        from ..model.sniff import refuse_tree_model

        refuse_tree_model(path)  # a QSM table is a model, not a cloud
    pts = reader(path)
    finite = np.isfinite(pts).all(axis=1)
    if not finite.any():
        raise TreeFormatError(path, "no finite points")
    return pts[finite]


def up_rotation(up: str) -> np.ndarray:
    """(3, 3) rotation taking the axis named by ``up`` (+x -x +y -y +z -z) to +z (right-handed)."""
    if up not in UP_AXES:
        raise PrunevisError(f"unknown up axis {up!r}; use one of {' '.join(UP_AXES)}")
    axis, sign = UP_AXES[up]
    new_z = np.zeros(3)
    new_z[axis] = sign
    new_x = np.eye(3)[0] if axis != 0 else np.eye(3)[1]
    new_y = np.cross(new_z, new_x)
    return np.stack([new_x, new_y, new_z])


def to_metres_z_up(points: np.ndarray, units: str = "m", up: str = "+z") -> np.ndarray:
    """(n, 3) points scaled to metres and rotated so ``up`` becomes +z."""
    if units not in UNITS:
        raise PrunevisError(f"unknown units {units!r}; use one of {' '.join(UNITS)}")
    return (np.asarray(points, dtype=np.float64) * UNITS[units]) @ up_rotation(up).T
