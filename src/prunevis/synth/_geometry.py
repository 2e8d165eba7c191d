"""Small pure geometry used by the generator (metres, radians); the ground truth is measured by the engine."""

from __future__ import annotations

import numpy as np

from ..model.tree import Cylinder, StackedCircles


def trunk_axis_at(trunk: StackedCircles, height: float) -> tuple[np.ndarray, np.ndarray, float]:
    """The trunk centre line at ``height`` (metres, same frame as the circles' z).

    Returns the point (3,) by linear interpolation of the circle centres in z, the unit direction (3,)
    pointing up (interpolated central-difference tangents, ``StackedCircles.plane_normals``) and the
    radius there (metres). Heights outside the trunk are clamped to its ends.
    """
    centers, radii = trunk.centers, trunk.radii
    z = centers[:, 2]
    if len(z) < 2 or np.any(np.diff(z) <= 0):
        raise ValueError("trunk circle centres must rise strictly in z")
    h = float(np.clip(height, z[0], z[-1]))
    point = np.array([np.interp(h, z, centers[:, k]) for k in range(3)])
    tangents = trunk.plane_normals()
    direction = np.array([np.interp(h, z, tangents[:, k]) for k in range(3)])
    direction /= np.linalg.norm(direction)
    if direction[2] < 0:
        direction = -direction
    return point, direction, float(np.interp(h, z, radii))


def trunk_diameter_at(trunk: StackedCircles, height_above_ground: float, ground_z: float = 0.0) -> float:
    """Trunk diameter (metres) ``height_above_ground`` metres above the ground, interpolated in z."""
    return 2.0 * float(np.interp(ground_z + height_above_ground, trunk.centers[:, 2], trunk.radii))


def fit_basal_cylinder(circles: StackedCircles, basal_length: float) -> Cylinder:
    """A cylinder on the basal part of a branch: the circles whose centres lie within ``basal_length``
    metres (along the chain) of the first one.

    Axis: least-squares line through those centres (principal direction), oriented from the first
    circle towards the last basal one; base: the first centre projected on that line; radius: the first
    circle's radius; height: the extent of the basal centres along the axis.
    """
    centers = circles.centers
    seg = np.linalg.norm(np.diff(centers, axis=0), axis=1)
    along = np.concatenate([[0.0], np.cumsum(seg)])
    basal = centers[along <= basal_length + 1e-9]
    if len(basal) < 2:
        basal = centers[:2]
    mean = basal.mean(axis=0)
    _, _, vt = np.linalg.svd(basal - mean, full_matrices=False)
    axis = vt[0]
    if float(axis @ (basal[-1] - basal[0])) < 0:
        axis = -axis
    t = (basal - mean) @ axis
    base = mean + t[0] * axis
    return Cylinder(base, axis, float(circles.radii[0]), float(t.max() - t[0]))


def perpendicular_frame(direction: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors (3,) perpendicular to the unit ``direction`` (3,) and to each other."""
    ref = np.array([1.0, 0.0, 0.0]) if abs(direction[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = np.cross(direction, ref)
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(direction, e1)


def exit_distance(trunk: StackedCircles, union_point: np.ndarray, direction: np.ndarray) -> float:
    """Distance (metres) along the unit ``direction`` from ``union_point`` (on the trunk centre line)
    to where the ray leaves the trunk surface, the trunk taken as its interpolated radius at each height
    and its local centre line (a few fixed-point steps; the trunk varies slowly)."""
    s = 0.0
    for _ in range(12):
        previous = s
        p = union_point + s * direction
        centre, axis, radius = trunk_axis_at(trunk, float(p[2]))
        offset = union_point - centre
        dir_perp = direction - (direction @ axis) * axis
        off_perp = offset - (offset @ axis) * axis
        a = float(dir_perp @ dir_perp)
        b = 2.0 * float(off_perp @ dir_perp)
        c = float(off_perp @ off_perp) - radius * radius
        s = (-b + np.sqrt(max(b * b - 4 * a * c, 0.0))) / (2 * a)
        if abs(s - previous) < 1e-10:
            break
    return float(s)


def radial_distance(trunk: StackedCircles, point: np.ndarray) -> tuple[float, float]:
    """(distance of ``point`` (3,) from the trunk centre line at its height, trunk radius there), metres."""
    centre, axis, radius = trunk_axis_at(trunk, float(point[2]))
    offset = np.asarray(point) - centre
    return float(np.linalg.norm(offset - (offset @ axis) * axis)), radius
