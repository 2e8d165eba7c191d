"""RANSAC cylinders and the per-branch model (rotate to z, layered circles, rotate back)."""

from __future__ import annotations

import numpy as np

from prunevis.recon.config import ReconConfig
from prunevis.recon.cylinders import model_branch, ransac_cylinder


def _cylinder_points(axis: np.ndarray, radius: float, length: float, n: int, noise: float,
                     rng: np.random.Generator, origin: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    axis = axis / np.linalg.norm(axis)
    u = np.cross(axis, [0.0, 0.0, 1.0] if abs(axis[2]) < 0.9 else [1.0, 0.0, 0.0])
    u /= np.linalg.norm(u)
    v = np.cross(axis, u)
    t = rng.uniform(0, 2 * np.pi, n)
    s = rng.uniform(0, length, n)
    radial = np.cos(t)[:, None] * u + np.sin(t)[:, None] * v
    origin = np.zeros(3) if origin is None else origin
    pts = origin + s[:, None] * axis + radius * radial + rng.normal(0, noise, (n, 3))
    return pts, radial


def test_noisy_cylinder_gives_its_radius_and_axis_back() -> None:
    rng = np.random.default_rng(3)
    axis = np.array([1.0, 0.5, 0.4])
    pts, normals = _cylinder_points(axis, 0.012, 0.2, 1500, 0.0006, rng)
    fit = ransac_cylinder(pts, normals, np.random.default_rng(0), 300, 0.002)
    assert fit is not None
    assert abs(fit.radius - 0.012) < 0.0015
    assert abs(abs(fit.axis @ axis) / np.linalg.norm(axis) - 1) < 0.01


def test_branch_model_first_circle_nearest_the_trunk_and_radius() -> None:
    rng = np.random.default_rng(4)
    axis = np.array([0.8, 0.0, 0.6])
    origin = np.array([0.04, 0.0, 0.5])
    pts, _ = _cylinder_points(axis, 0.01, 0.3, 3000, 0.0005, rng, origin)
    branch = model_branch(7, pts, origin, ReconConfig(), np.random.default_rng(0))
    assert branch is not None and branch.id == 7
    c = branch.circles
    assert np.linalg.norm(c.centers[0] - origin) < 0.03
    assert np.linalg.norm(c.centers[-1] - origin) > 0.2  # the stack runs out along the branch
    assert abs(branch.diameter - 0.02) < 0.003
    assert branch.cylinder is not None and branch.cylinder.axis @ axis / np.linalg.norm(axis) > 0.99


def test_the_measured_circle_uses_the_points_of_several_layers() -> None:
    from prunevis.recon.cylinders import measured_radius

    rng = np.random.default_rng(8)
    axis = np.array([1.0, 0.0, 0.2]) / np.hypot(1.0, 0.2)
    centre = np.array([0.1, 0.0, 1.0])
    # a sparse, noisy 2 cm branch (about 8 points per 1 cm layer), seen from two sides
    pts, _ = _cylinder_points(axis, 0.01, 0.12, 100, 0.0015, rng, origin=centre - 0.06 * axis)
    cfg = ReconConfig()
    got = measured_radius(pts, centre, axis, 0.0085, cfg, np.random.default_rng(0))  # the stack said 1.7 cm
    assert abs(got - 0.01) < 0.0008
    assert measured_radius(pts[:5], centre, axis, 0.0085, cfg, np.random.default_rng(0)) == 0.0085  # too few


def test_a_branch_bending_beyond_its_union_is_measured_across_its_base() -> None:
    """A 2 cm branch leaves a 6 cm trunk along +x and bends 60 deg 3 cm beyond its measuring point: the line
    through its first 15 cm of centres is a chord 53 deg off its base (cut across it, the measured circle
    was 22.7 mm), the line through the few centres beside the measuring point is nearer its base."""
    rng = np.random.default_rng(5)
    start = np.array([0.03, 0.0, 0.5])
    bend = np.array([np.cos(np.radians(60.0)), np.sin(np.radians(60.0)), 0.0])
    base, _ = _cylinder_points(np.array([1.0, 0.0, 0.0]), 0.01, 0.06, 1200, 0.0005, rng, start)
    beyond, _ = _cylinder_points(bend, 0.01, 0.2, 4000, 0.0005, rng, start + [0.06, 0.0, 0.0])
    pts = np.vstack([base, beyond])
    trunk = (np.array([0.0, 0.0, 0.5]), np.array([0.0, 0.0, 1.0]), 0.03)
    branch = model_branch(0, pts, start, ReconConfig(), np.random.default_rng(0), max_radius=0.03, trunk=trunk)
    assert branch is not None
    assert abs(branch.diameter - 0.02) < 0.002
    assert abs(branch.circles.normals[0][0]) > np.cos(np.radians(35.0))  # nearer across the base than the chord
