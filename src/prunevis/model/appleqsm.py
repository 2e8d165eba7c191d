"""AppleQSM skeleton models of apple trees (JSON, centimetres), as docs/formats/appleqsm.md describes.

Fields used: ``trunk_radius`` (one value), ``trunk_points`` ((k, 3) trunk centre line, base first),
``branch_points`` (per primary branch, its skeleton points from the trunk centre line outward) and
``branch_points_radius`` (one radius per point). Other fields (angles, internode ratios) are ignored.

The trunk is a stack of circles of the one trunk radius on its centre line. A branch's points start on the
trunk centre line, so its measured circle lies ``trunk_radius + 2.5 cm`` along the skeleton from the first
point (2.5 cm from the trunk surface), with the radius interpolated there; further circles sit at the
skeleton points beyond it. Its Cylinder runs from the first point to the measured circle (the branch's
basal direction). Branch ids are 1..n in file order.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..errors import TreeFormatError
from .textio import read_json
from .tree import MEASURE_OFFSET_M, Branch, Cylinder, StackedCircles, Tree, Trunk

CM = 0.01
REQUIRED = ("trunk_radius", "trunk_points", "branch_points", "branch_points_radius")
MIN_STEP_M = 1e-9  # skeleton points closer than this to the previous one are repeats


def is_appleqsm(document: object) -> bool:
    """True for a parsed JSON object that names AppleQSM fields (the reader says which ones are missing)."""
    return isinstance(document, dict) and any(key in document for key in REQUIRED)


def detect(path: Path) -> bool:
    from .sniff import sniff

    return sniff(path) == "appleqsm"


def _points(value: object, path: Path, field: str, min_count: int = 1) -> np.ndarray:
    """(k, 3) finite coordinates in metres from a list of [x, y, z] in centimetres."""
    if not isinstance(value, list) or len(value) < min_count:
        raise TreeFormatError(path, f"{field}: expected a list of at least {min_count} [x, y, z] points")
    for k, point in enumerate(value):
        if not (isinstance(point, list) and len(point) == 3
                and all(isinstance(c, int | float) and not isinstance(c, bool) for c in point)):
            raise TreeFormatError(path, f"{field}[{k}]: expected [x, y, z] numbers, found {str(point)[:40]}")
    arr = np.array(value, dtype=np.float64) * CM
    bad = np.flatnonzero(~np.isfinite(arr).all(axis=1))
    if len(bad):
        raise TreeFormatError(path, f"{field}[{bad[0]}] is not finite")
    return arr


def _radii(value: object, count: int, path: Path, field: str) -> np.ndarray:
    """(count,) positive finite radii in metres from a list of centimetres."""
    if not isinstance(value, list) or len(value) != count or not all(
            isinstance(r, int | float) and not isinstance(r, bool) for r in value):
        raise TreeFormatError(path, f"{field}: expected {count} numbers (one per point)")
    arr = np.array(value, dtype=np.float64) * CM
    bad = np.flatnonzero(~(np.isfinite(arr) & (arr > 0)))
    if len(bad):
        raise TreeFormatError(path, f"{field}[{bad[0]}] must be a positive number, found {value[bad[0]]!r}")
    return arr


def skeleton_branch(branch_id: int, points: np.ndarray, radii: np.ndarray, offset: float) -> Branch:
    """A Branch from skeleton ``points`` (k, 3) m and ``radii`` (k,) m, measured ``offset`` m along it."""
    keep = np.concatenate([[True], np.linalg.norm(np.diff(points, axis=0), axis=1) > MIN_STEP_M])
    points, radii = points[keep], radii[keep]
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
    s_first = min(offset, float(arc[-1]))
    s = np.concatenate([[s_first], arc[arc > s_first + 1e-6]])
    k = np.clip(np.searchsorted(arc, s, side="right") - 1, 0, max(len(arc) - 2, 0))
    if len(points) == 1:
        centers = points.copy()
    else:
        step = points[k + 1] - points[k]
        seg = np.maximum(arc[k + 1] - arc[k], MIN_STEP_M)
        centers = points[k] + step * ((s - arc[k]) / seg)[:, None]
    circles = StackedCircles(centers, np.interp(s, arc, radii))
    basal = centers[0] - points[0]
    length = float(np.linalg.norm(basal))
    cylinder = Cylinder(points[0], basal, float(circles.radii[0]), length) if length > MIN_STEP_M else None
    return Branch(branch_id, circles, cylinder)


def read(path: Path) -> Tree:
    """Read an AppleQSM JSON file as a Tree (metres; trunk + one primary branch per ``branch_points``)."""
    path = Path(path)
    doc = read_json(path)
    if not isinstance(doc, dict):
        raise TreeFormatError(path, "expected a JSON object with the AppleQSM fields")
    missing = [key for key in REQUIRED if key not in doc]
    if missing:
        raise TreeFormatError(path, f"missing AppleQSM field(s) {', '.join(missing)}")
    radius = doc["trunk_radius"]
    if not isinstance(radius, int | float) or isinstance(radius, bool) or not (
            math.isfinite(radius) and radius > 0):
        raise TreeFormatError(path, f"trunk_radius must be a positive number (cm), found {radius!r}")
    trunk_points = _points(doc["trunk_points"], path, "trunk_points", 2)
    if np.all(np.linalg.norm(np.diff(trunk_points, axis=0), axis=1) <= MIN_STEP_M):
        raise TreeFormatError(path, "trunk_points: all points coincide")
    trunk = Trunk(StackedCircles(trunk_points, np.full(len(trunk_points), radius * CM)))
    lists, radii_lists = doc["branch_points"], doc["branch_points_radius"]
    if not isinstance(lists, list) or not isinstance(radii_lists, list) or len(lists) != len(radii_lists):
        raise TreeFormatError(path, "branch_points and branch_points_radius must be lists of the same length")
    branches = []
    for k, (points, radii) in enumerate(zip(lists, radii_lists, strict=True)):
        pts = _points(points, path, f"branch_points[{k}]")
        rad = _radii(radii, len(pts), path, f"branch_points_radius[{k}]")
        branches.append(skeleton_branch(k + 1, pts, rad, radius * CM + MEASURE_OFFSET_M))
    return Tree(path.stem, trunk, tuple(branches), float(trunk_points[0, 2]),
                source=f"AppleQSM JSON {path.name}", path=path,
                metadata={"format": "AppleQSM JSON", "trunk_radius_cm": float(radius)})
