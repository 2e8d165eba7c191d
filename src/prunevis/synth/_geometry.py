"""Small pure geometry used by the generator and its ground truth (metres, radians)."""

from __future__ import annotations

import numpy as np

from ..model.tree import Cylinder, StackedCircles


def branch_to_trunk_angle(trunk_direction: np.ndarray, axis: np.ndarray, union_point: np.ndarray,
                          far_end: np.ndarray) -> float:
    """The branch-to-trunk angle θ = arccos(d·N / (|d| |N|)), radians in [0, π].

    trunk_direction : (3,) d, the trunk centre line's direction at the union, pointing up;
    axis : (3,) N, the branch cylinder's axis, flipped where needed so that N·(c − u) > 0;
    union_point : (3,) u, metres, the union point on the trunk centre line;
    far_end : (3,) c, metres, the branch's far end (centroid of its mesh part).
    """
    d = np.asarray(trunk_direction, dtype=np.float64).reshape(3)
    n = np.asarray(axis, dtype=np.float64).reshape(3)
    outward = np.asarray(far_end, dtype=np.float64).reshape(3) - np.asarray(union_point, dtype=np.float64).reshape(3)
    if float(n @ outward) < 0.0:
        n = -n
    cos = float(d @ n) / (float(np.linalg.norm(d)) * float(np.linalg.norm(n)))
    return float(np.arccos(np.clip(cos, -1.0, 1.0)))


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


PARALLEL_LIMIT_RAD = np.radians(10.0)  # the engine's: an axis this close to the trunk gives a nearest-point union
TIE_M2 = 1e-14  # the engine's: squared distances (m^2) this close are a tie, the lower segment wins
TRUNK_DIRECTION_WINDOW_M = 0.10  # the engine's: d from the trunk circle centres within this height of u
TRUNK_DIRECTION_MIN_CIRCLES = 3  # ... or from the 3 nearest in height where fewer lie inside


def trunk_direction_near(trunk: StackedCircles, height: float) -> np.ndarray:
    """The trunk direction d at ``height`` (m, the circles' z) as the engine defines it: the principal
    direction (SVD of the centred points: the least-squares line) of the circle centres whose height lies
    within h of ``height``, h the larger of ``TRUNK_DIRECTION_WINDOW_M`` and the height distance of the 3rd
    nearest circle (all circles when there are fewer than 3); unit (3,), pointing up; +z when those centres
    coincide."""
    centers = np.asarray(trunk.centers, dtype=np.float64)
    dz = np.abs(centers[:, 2] - float(height))
    k = TRUNK_DIRECTION_MIN_CIRCLES
    reach = max(TRUNK_DIRECTION_WINDOW_M, float(np.sort(dz)[k - 1])) if len(dz) >= k else np.inf
    near = centers[dz <= reach]
    spread = near - near.mean(axis=0)
    if float(np.einsum("ij,ij->", spread, spread)) / len(near) <= 1e-20:
        return np.array([0.0, 0.0, 1.0])
    d = np.linalg.svd(spread, full_matrices=False)[2][0]
    return -d if d[2] < 0 else d


def union_on_centreline(trunk: StackedCircles, first_center: np.ndarray,
                        direction: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The union as the engine defines it, where the branch axis meets the trunk centre line.

    trunk : the trunk circles (centre line: the polyline of their centres, ordered by height);
    first_center : (3,) m, the branch's first circle centre; direction : (3,) the branch axis N (either sign,
    any length) or None. u (3,) is the centre-line point closest to the line through ``first_center`` along
    ``direction``: for each segment the closest approach with the segment parameter clamped to [0, 1], the
    segment nearest the line winning (squared distances within ``TIE_M2`` of the smallest: the lowest).
    Without a direction, or where the line makes less than ``PARALLEL_LIMIT_RAD`` with the winning segment,
    u is the centre-line point nearest ``first_center`` instead. Returns u and d (3,), the trunk direction
    at u (``trunk_direction_near`` at u's height), pointing up.
    """
    order = np.argsort(trunk.centers[:, 2], kind="stable")
    vertices = trunk.centers[order]
    if len(vertices) < 2:
        return vertices[0].copy(), np.array([0.0, 0.0, 1.0])
    p = np.asarray(first_center, dtype=np.float64).reshape(3)
    a, seg = vertices[:-1], np.diff(vertices, axis=0)
    len2 = np.einsum("ij,ij->i", seg, seg)
    w = p - a  # (s, 3)

    def pick(gap: np.ndarray) -> int:
        dist2 = np.einsum("ij,ij->i", gap, gap)
        return int(np.flatnonzero(dist2 <= dist2.min() + TIE_M2)[0])

    t_point = np.clip(np.einsum("ij,ij->i", w, seg) / np.maximum(len2, 1e-24), 0.0, 1.0)
    k, t = pick(w - t_point[:, None] * seg), t_point
    n = None if direction is None else np.asarray(direction, dtype=np.float64).reshape(3)
    if n is not None and float(np.linalg.norm(n)) > 1e-12:
        n = n / np.linalg.norm(n)
        w_perp = w - np.outer(w @ n, n)  # components across the line
        s_perp = seg - np.outer(seg @ n, n)
        cross2 = np.einsum("ij,ij->i", s_perp, s_perp)
        skew = cross2 > 1e-12 * len2
        t_line = np.where(skew, np.clip(np.einsum("ij,ij->i", w_perp, s_perp) / np.where(skew, cross2, 1.0),
                                        0.0, 1.0), t_point)
        k_line = pick(w_perp - t_line[:, None] * s_perp)
        if cross2[k_line] >= np.sin(PARALLEL_LIMIT_RAD) ** 2 * len2[k_line]:
            k, t = k_line, t_line
    union = a[k] + t[k] * seg[k]
    return union, trunk_direction_near(trunk, float(union[2]))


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
