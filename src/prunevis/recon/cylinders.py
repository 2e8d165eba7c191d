"""RANSAC cylinders for a branch's growing direction, and the per-branch stacked-circle model.

A branch's basal points get a RANSAC cylinder (hypotheses from two oriented points: axis = n1 x n2);
one circle on its base, seen along that axis, starts the stack, which then follows the branch's own
axis outwards (``recon.follow``): the first circle is the one nearest the trunk.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model.frustum import circles_to_mesh
from ..model.tree import Branch, Cylinder, StackedCircles
from .circles import ransac_circle
from .config import ReconConfig
from .depth import _rotation_between
from .first_circle import start_at_offset, trunk_exit
from .follow import follow_branch, off_trunk

MESH_SIDES = 16  # sides of the branch mesh parts (the writer's default for the trunk)
FOLLOWED_MAX_TURN_DEG = 60.0  # the growing direction from the followed centres, within this of the cylinder's
MEASURE_HALF_WIDTH_M = 0.015  # the measured circle is fitted to the points this far either side of it
MEASURE_REFERENCE_CIRCLES = 7  # the measured circle is held to the median radius of this many circles from it,
MEASURE_RADIUS_JUMP = 0.1  # within this fraction of it,
MEASURE_AXIS_LAYERS = 4.5  # and lies across the line through the circle centres of this many layers from it


@dataclass(frozen=True)
class CylinderFit:
    point: np.ndarray  # (3,) a point on the axis, metres
    axis: np.ndarray  # (3,) unit
    radius: float
    inliers: int


def estimate_normals(points: np.ndarray, neighbours: int = 12) -> np.ndarray:
    """(n, 3) unit normals from local PCA of the ``neighbours`` nearest points (Open3D)."""
    import open3d as o3d

    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    cloud.estimate_normals(o3d.geometry.KDTreeSearchParamKNN(neighbours))
    return np.asarray(cloud.normals)


def axis_distance(points: np.ndarray, point: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """(n,) distance of points (n, 3) from the line through ``point`` along unit ``axis``."""
    d = points - point
    return np.linalg.norm(d - (d @ axis)[:, None] * axis, axis=1)


def principal_axis(points: np.ndarray) -> np.ndarray:
    """(3,) unit direction of largest spread."""
    centred = points - points.mean(axis=0)
    return np.linalg.svd(centred, full_matrices=False)[2][0]


def ransac_cylinder(points: np.ndarray, normals: np.ndarray, rng: np.random.Generator, iterations: int = 300,
                    inlier_m: float = 0.003, radius_range: tuple[float, float] = (0.001, 0.15)) -> CylinderFit | None:
    """Best cylinder through oriented points (n, 3) + unit normals (n, 3), all hypotheses at once."""
    n = len(points)
    if n < 10:
        return None
    i, j = rng.integers(0, n, size=(2, iterations))
    axis = np.cross(normals[i], normals[j])
    length = np.linalg.norm(axis, axis=1)
    ok = length > 0.2
    i, j, axis = i[ok], j[ok], axis[ok] / length[ok, None]
    if len(axis) == 0:
        return None
    # plane perpendicular to each axis: u along n_i's projection, v = axis x u
    ni = normals[i] - np.sum(normals[i] * axis, 1)[:, None] * axis
    u = ni / np.maximum(np.linalg.norm(ni, axis=1), 1e-12)[:, None]
    v = np.cross(axis, u)
    pi, pj, nj = points[i], points[j], normals[j]
    pj2 = np.stack([np.sum((pj - pi) * u, 1), np.sum((pj - pi) * v, 1)], 1)
    nj2 = np.stack([np.sum(nj * u, 1), np.sum(nj * v, 1)], 1)
    # pi + t (1, 0) = pj2 + s nj2  ->  solve for s from the v component
    with np.errstate(divide="ignore", invalid="ignore"):
        s = -pj2[:, 1] / nj2[:, 1]
    centre2 = pj2 + s[:, None] * nj2
    radius = np.abs(centre2[:, 0])
    centre = pi + centre2[:, 0:1] * u
    good = np.isfinite(radius) & (radius >= radius_range[0]) & (radius <= radius_range[1])
    if not good.any():
        return None
    centre, axis, radius = centre[good], axis[good], radius[good]
    # squared distance from each axis, (hypotheses, n), as matrix products about the points' mean:
    # |p - c|^2 - ((p - c) . a)^2 with p, c taken from that mean (a few centimetres: no cancellation)
    mean = points.mean(axis=0)
    q, c = points - mean, centre - mean
    along = axis @ q.T
    along -= np.einsum("kc,kc->k", c, axis)[:, None]
    sq = np.einsum("nc,nc->n", q, q)[None, :] - 2.0 * (c @ q.T)
    sq += np.einsum("kc,kc->k", c, c)[:, None]
    sq -= along * along
    dist = np.sqrt(np.maximum(sq, 0.0, out=sq), out=sq)
    counts = (np.abs(dist - radius[:, None]) < inlier_m).sum(axis=1)
    best = int(np.argmax(counts))
    return CylinderFit(centre[best], axis[best], float(radius[best]), int(counts[best]))


def branch_direction(points: np.ndarray, attach: np.ndarray, cfg: ReconConfig,
                     rng: np.random.Generator) -> tuple[np.ndarray, CylinderFit | None]:
    """Unit growing direction (3,) of a branch from its basal points (within ``cylinder_length_m`` of
    the union), pointing away from the trunk; and the RANSAC cylinder when one was found."""
    basal = points[np.linalg.norm(points - attach, axis=1) < cfg.cylinder_length_m]
    if len(basal) < 10:
        basal = points
    pca = principal_axis(basal)
    fit = None
    if len(basal) >= 20:
        fit = ransac_cylinder(basal, estimate_normals(basal), rng, cfg.cylinder_iterations, cfg.cylinder_inlier_m)
    axis = pca
    if fit is not None and abs(float(fit.axis @ pca)) > np.cos(np.radians(25.0)):
        axis = fit.axis  # trust the cylinder unless it disagrees wildly with the spread of the points
    if float((basal.mean(axis=0) - attach) @ axis) < 0:
        axis = -axis
    return axis, fit


def refined_axis(centres: np.ndarray, axis: np.ndarray, length_m: float, max_turn_deg: float = 25.0) -> np.ndarray:
    """The growing direction (3,) through the circle centres (m, 3) of the first ``length_m`` metres
    (a least-squares line; the centres of circles fitted to both arcs are unbiased, unlike the one-sided
    surface normals the cylinder came from); ``axis`` itself when fewer than four centres or when the
    line turns more than ``max_turn_deg`` from it."""
    near = centres[np.linalg.norm(centres - centres[0], axis=1) <= length_m]
    if len(near) < 4:
        return axis
    line = principal_axis(near)
    if float(line @ axis) < 0:
        line = -line
    return line if float(line @ axis) >= np.cos(np.radians(max_turn_deg)) else axis


def measured_radius(points: np.ndarray, centre: np.ndarray, axis: np.ndarray, radius: float, cfg: ReconConfig,
                    rng: np.random.Generator, half_width_m: float = MEASURE_HALF_WIDTH_M,
                    jump: float | None = None) -> float:
    """The radius (m) of the circle where the branch is measured: one RANSAC circle, seen along the unit
    ``axis``, on all the branch's points (n, 3) within ``half_width_m`` of ``centre`` along it (several
    layers' worth: on sparse, noisy branches one layer's arc is a few points), held to the stack's
    ``radius`` (within ``jump``, a fraction; ``cfg.radius_jump`` when None) and centre as the layers are.
    ``radius`` itself when too few points or no circle agree."""
    rot = _rotation_between(axis, np.array([0.0, 0.0, 1.0]))
    local = (points - centre) @ rot.T
    window = cfg.window_radius_factor * radius + cfg.window_margin_m  # the layers' bounding window
    near = local[(np.abs(local[:, 2]) <= half_width_m) & (np.hypot(local[:, 0], local[:, 1]) < window)]
    if len(near) < 10:
        return radius
    prior = (np.zeros(2), radius, cfg.prior_weight)
    jump = cfg.radius_jump if jump is None else jump
    circle = ransac_circle(near[:, :2], rng, cfg.ransac_iterations, cfg.circle_inlier_m,
                           (radius * (1 - jump), radius * (1 + jump)), prior)
    if circle is None or circle.inliers < 10 or np.linalg.norm(circle.center) > cfg.centre_jump * radius:
        return radius
    return circle.radius


def model_branch(branch_id: int, points: np.ndarray, attach: np.ndarray, cfg: ReconConfig,
                 rng: np.random.Generator, max_radius: float = 0.08,
                 trunk: tuple[np.ndarray, np.ndarray, float] | None = None) -> Branch | None:
    """Stacked circles of one primary branch (points (n, 3), union point ``attach`` (3,)), or None when
    fewer than two layers give a circle. The circles follow the branch's main axis over its whole
    length (``recon.follow``), each across the axis where it is; the growing direction is the line
    through the centres of its first ``cfg.cylinder_length_m``. No circle is wider than ``max_radius`` (m; the pipeline
    passes the trunk's radius at the union: a branch is thinner than the trunk it grows from).
    ``trunk`` = (point on its axis (3,), unit axis (3,), radius m) at the union: the stack then starts
    2.5 cm along the branch axis from the trunk surface (``recon.first_circle``), where the branch is
    measured, and that circle's radius is fitted to the points of 3 cm round it (``measured_radius``)."""
    axis, fit = branch_direction(points, attach, cfg, rng)
    rot = _rotation_between(axis, np.array([0.0, 0.0, 1.0]))
    local = (points - attach) @ rot.T
    own = off_trunk(points, *trunk, cfg.trunk_clearance_m) if trunk is not None else np.ones(len(points), bool)
    if own.sum() >= 10:  # the start circle from the branch's own points, not the trunk's bark round the union
        local = local[own]
    basal = local[(local[:, 2] >= 0) & (local[:, 2] < 3 * cfg.branch_layer_m)]
    start_c = np.median(basal[:, :2], axis=0) if len(basal) else np.zeros(2)
    start_r = fit.radius if fit is not None and fit.radius < max_radius else min(0.01, 0.5 * max_radius)
    base = local[(local[:, 2] >= 0) & (local[:, 2] < cfg.branch_start_m)]
    # all basal points in one circle fit: front and back arcs together, several layers' worth of points
    span = (0.002, max_radius)
    if fit is not None and fit.radius < max_radius:  # two arcs of a sparse base fit a much wider circle too
        span = (0.5 * fit.radius, min(1.5 * fit.radius, max_radius))
    circle = ransac_circle(base[:, :2], rng, cfg.ransac_iterations, cfg.circle_inlier_m, span)
    trusted = circle is not None and circle.inliers >= 10
    if trusted:
        start_c, start_r = circle.center, circle.radius
    start = np.array([start_c[0], start_c[1], 0.5 * cfg.branch_layer_m]) @ rot + attach  # the first layer's middle
    # without a basal circle the cylinder's radius holds the first layer (a free circle on a sparse base is
    # anything from a twig to the trunk)
    held = trusted or (fit is not None and fit.radius < max_radius)
    stack = follow_branch(points, start, float(start_r), axis, cfg, rng, max_radius, trusted_start=held)
    if len(stack.radii) < 2:
        return None
    centres, radii, normals = stack.centres, stack.radii, stack.normals
    # the followed centres are the branch's own axis: trusted further from the basal cylinder than a
    # straight stack's (whose centres could only lie along the cylinder)
    axis = refined_axis(centres, axis, cfg.cylinder_length_m, FOLLOWED_MAX_TURN_DEG)
    mesh = None
    if trunk is not None:
        exit_t = trunk_exit(centres[0], axis, *trunk)
        surface = centres[0] + min(exit_t, 0.0) * axis
        kept = len(centres)
        centres, radii = start_at_offset(centres, radii, axis, exit_t)
        normals = normals[kept - len(centres):]  # start_at_offset keeps a tail and puts one circle before it
        radii = radii.copy()
        # held to the circles beyond it, not to the first one alone (which the seed from the collar holds wide;
        # a median over seven outlasts three wide circles of a shoot or bump), and across the branch where it
        # is measured: the line through 15 cm of centres is a chord of a curving branch, and a cut 30-60 deg
        # oblique fits an ellipse's wider circle (AppleQSM: +6 to +8 mm)
        reference = float(np.median(radii[:MEASURE_REFERENCE_CIRCLES]))
        across = refined_axis(centres, axis, MEASURE_AXIS_LAYERS * cfg.branch_layer_m, FOLLOWED_MAX_TURN_DEG)
        radii[0] = measured_radius(points[stack.on_axis & own], centres[0], across, reference, cfg, rng,
                                   jump=MEASURE_RADIUS_JUMP)
        normals = np.vstack([across, normals[1:]])  # the measured circle lies across the branch there
        # the mesh part reaches back to the trunk surface (the measured stack starts 2.5 cm out)
        collar = StackedCircles(np.vstack([surface, centres]), np.concatenate([radii[:1], radii]),
                                np.vstack([axis, normals]))
        mesh = circles_to_mesh(collar, MESH_SIDES)
    else:
        normals = np.vstack([axis, normals[1:]])
    circles = StackedCircles(centres, radii, normals)
    height = float(min(cfg.cylinder_length_m, np.linalg.norm(centres[-1] - centres[0])))
    cylinder = Cylinder(centres[0], axis, float(np.median(radii[:5])), max(height, cfg.branch_layer_m))
    return Branch(branch_id, circles, cylinder, mesh)
