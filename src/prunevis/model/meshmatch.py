"""Register TreeViz mesh parts onto the circle model and match each cylinder to its part.

The meshes of a TreeViz directory are written in another frame than the circles (y-up, offset). We look
for the rigid transform and the cylinder-to-part assignment together: candidate up axes and turns about
the vertical, translation from the trunk, then alternate ``linear_sum_assignment`` on a cost of base
distance and axis angle with a least-squares rigid fit of the matched bases and axis points.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

import numpy as np

from .tree import Cylinder, Mesh, StackedCircles

if TYPE_CHECKING:
    from .treeviz_meshes import MeshParts

AXIS_WEIGHT = 0.10  # metres of base distance that one unit of (1 - cos angle) costs
MATCH_BASE_M = 0.06  # a matched part's base must lie within this of its cylinder's base (median)
MATCH_ANGLE_DEG = 35.0  # and its principal axis within this angle of the cylinder axis (median)


def rotation_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(3, 3) the smallest rotation taking unit vector ``a`` to unit vector ``b`` (Rodrigues)."""
    a = np.asarray(a, float) / np.linalg.norm(a)
    b = np.asarray(b, float) / np.linalg.norm(b)
    v = np.cross(a, b)
    c = float(a @ b)
    if c < -1 + 1e-12:  # opposite: turn half way about any perpendicular
        p = np.cross(a, np.eye(3)[int(np.argmin(np.abs(a)))])
        p /= np.linalg.norm(p)
        return 2 * np.outer(p, p) - np.eye(3)
    k = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + k + k @ k / (1 + c)


def up_axis(vertices: np.ndarray) -> int:
    """Index (0, 1, 2) of the coordinate along which ``vertices`` (n, 3) extend most: a trunk's up."""
    extent = vertices.max(axis=0) - vertices.min(axis=0)
    return int(np.argmax(extent))


def to_z_up(up: int) -> np.ndarray:
    """(3, 3) proper rotation taking coordinate axis ``up`` to +z (y-up: (x, y, z) -> (x, -z, y))."""
    return [np.array([[0, 1, 0], [0, 0, 1], [1, 0, 0]]), np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]]),
            np.eye(3)][up].astype(float)


@dataclass(frozen=True)
class Registration:
    """``x_circle = rotation @ x_mesh + translation``; ``assignment`` maps cylinder index -> part index."""

    rotation: np.ndarray
    translation: np.ndarray
    assignment: dict[int, int] = field(default_factory=dict)
    matched: bool = False
    reason: str = ""
    base_error_m: np.ndarray | None = None  # per matched cylinder (cylinder order), metres
    angle_error_deg: np.ndarray | None = None

    def apply_points(self, points: np.ndarray) -> np.ndarray:
        return points @ self.rotation.T + self.translation

    def apply(self, mesh: Mesh) -> Mesh:
        normals = None if mesh.normals is None else mesh.normals @ self.rotation.T
        return replace(mesh, vertices=self.apply_points(mesh.vertices), normals=normals)


def part_features(vertices: np.ndarray, trunk_axis_points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Base (3,) and unit principal axis (3,) of a branch part: the base is the mean of the part's
    vertices nearest the trunk centre line (``trunk_axis_points`` (k, 3)); the axis points away from it."""
    from scipy.spatial import cKDTree

    dist, _ = cKDTree(trunk_axis_points).query(vertices)
    near = vertices[dist <= dist.min() + 0.01]
    base = near.mean(axis=0)
    centred = vertices - vertices.mean(axis=0)
    axis = np.linalg.svd(centred, full_matrices=False)[2][0]
    if axis @ (vertices.mean(axis=0) - base) < 0:
        axis = -axis
    return base, axis


def _centre_line(vertices: np.ndarray, slices: int = 20) -> np.ndarray:
    """(k, 3) centroids of ``slices`` horizontal slabs of z-up trunk vertices."""
    z = vertices[:, 2]
    edges = np.linspace(z.min(), z.max(), slices + 1)
    which = np.clip(np.searchsorted(edges, z, side="right") - 1, 0, slices - 1)
    counts = np.bincount(which, minlength=slices)
    sums = np.stack([np.bincount(which, vertices[:, k], minlength=slices) for k in range(3)], axis=1)
    return sums[counts > 0] / counts[counts > 0, None]


def register_parts(parts: MeshParts, trunk: StackedCircles, cylinders: list[Cylinder | None],
                   ground_z: float) -> Registration:
    """Rough registration: up axis to +z, trunk bottom onto the lowest trunk circle, then assignment."""
    from scipy.optimize import linear_sum_assignment

    ref = parts.trunk.vertices if parts.trunk is not None else np.concatenate([m.vertices for m in parts.branches])
    rot = to_z_up(up_axis(ref))
    up = ref @ rot.T
    bottom = up[up[:, 2] <= up[:, 2].min() + 0.05].mean(axis=0)
    target = np.array([trunk.centers[0, 0], trunk.centers[0, 1], ground_z])
    reg = Registration(rot, target - bottom)
    line = _centre_line(reg.apply_points(ref))
    feats = [part_features(reg.apply_points(m.vertices), line) for m in parts.branches]
    have = [i for i, c in enumerate(cylinders) if c is not None]
    if not have:
        return replace(reg, assignment=dict(enumerate(range(min(len(cylinders), len(parts.branches))))),
                       reason="no cylinders")
    cb = np.array([cylinders[i].base for i in have])  # type: ignore[union-attr]
    ca = np.array([cylinders[i].axis for i in have])  # type: ignore[union-attr]
    pb = np.array([f[0] for f in feats])
    pa = np.array([f[1] for f in feats])
    dist = np.linalg.norm(cb[:, None] - pb[None], axis=2)
    cos = ca @ pa.T
    rows, cols = linear_sum_assignment(dist + AXIS_WEIGHT * (1 - cos))
    base_err = dist[rows, cols]
    ang_err = np.degrees(np.arccos(np.clip(cos[rows, cols], -1, 1)))
    ok = float(np.median(base_err)) <= MATCH_BASE_M and float(np.median(ang_err)) <= MATCH_ANGLE_DEG
    if ok:
        assignment = {have[r]: int(c) for r, c in zip(rows, cols)}
        return replace(reg, assignment=assignment, matched=True, base_error_m=base_err, angle_error_deg=ang_err)
    order = dict(enumerate(range(min(len(cylinders), len(parts.branches)))))
    reason = (f"median base distance {np.median(base_err) * 100:.1f} cm, median axis angle "
              f"{np.median(ang_err):.0f} deg")
    return replace(reg, assignment=order, reason=reason, base_error_m=base_err, angle_error_deg=ang_err)
