"""Synthetic dormant tall-spindle apple trees with exact ground truth.

``generate_tree(seed)`` gives the same tree for the same seed (and NumPy's random stream). The tree's
frame: metres, +z up, ground at z = 0, trunk base at the origin. Branch ids run 0..n-1 from the
lowest union to the highest. Ground truth per branch (``GroundTruth.branches``): the diameter at the
first circle (2.5 cm along the branch axis from the trunk surface), the union height above the ground,
and the branch-to-trunk angle, measured by the pruning engine itself (``truth_of``) from the stored
cylinder, the trunk circles and the mesh part; plus the trunk diameter 30 cm above the ground.
"""

from __future__ import annotations

import numpy as np

from ..errors import PrunevisError
from ..model.frustum import circles_to_mesh
from ..model.tree import MEASURE_OFFSET_M, Branch, BranchTruth, GroundTruth, StackedCircles, Tree, Trunk
from ..pruning.measure import measure_tree
from ._branch import BranchShape, branch_mesh, centre_line, clearance, radius_profile, shoot_circles
from ._geometry import exit_distance, fit_basal_cylinder, perpendicular_frame, trunk_axis_at, trunk_diameter_at

__all__ = ["generate_tree", "truth_of", "LCSA_OFFSET_M"]

LCSA_OFFSET_M = MEASURE_OFFSET_M  # the first circle sits this far along the branch axis from the trunk surface
TRUNK_SPACING_M = 0.05
GOLDEN_ANGLE = np.radians(137.5)
ANGLE_RANGE_DEG = (30.0, 120.0)
DIAMETER_RANGE_M = (0.006, 0.04)
TRUNK_D30_RANGE_M = (0.03, 0.09)
HEIGHT_LIMITS_M = (0.8, 5.0)
MAX_BRANCHES = 60
# azimuth offsets tried, in order, when a branch would come within 3 cm of one already placed
AZIMUTH_TRIES = np.radians([0.0, 25.0, -25.0, 50.0, -50.0, 75.0, -75.0, 100.0, -100.0, 130.0, -130.0, 160.0, -160.0])


def _check(seed: int, n_branches: int | None, height_m: float | None, sides: int) -> None:
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise PrunevisError(f"synthetic tree: seed must be a non-negative integer, got {seed!r}")
    if n_branches is not None and not 1 <= n_branches <= MAX_BRANCHES:
        raise PrunevisError(f"synthetic tree: branches must be 1-{MAX_BRANCHES}, got {n_branches}")
    if height_m is not None and not (HEIGHT_LIMITS_M[0] <= height_m <= HEIGHT_LIMITS_M[1]):
        raise PrunevisError(f"synthetic tree: height must be {HEIGHT_LIMITS_M[0]:g}-{HEIGHT_LIMITS_M[1]:g} m, "
                            f"got {height_m!r}")
    if sides < 3:
        raise PrunevisError(f"synthetic tree: sides must be at least 3, got {sides}")


def _trunk(rng: np.random.Generator, height: float) -> StackedCircles:
    """Trunk circles every 5 cm from the ground to the leader's tip: slight lean and bend, taper, flare."""
    d30 = float(np.clip(0.02 + 0.015 * height + rng.normal(0.0, 0.006), *TRUNK_D30_RANGE_M))
    n = int(round(height / TRUNK_SPACING_M)) + 1
    z = np.linspace(0.0, height, n)
    lean = np.tan(np.radians(rng.uniform(0.0, 3.0)))
    bend = np.tan(np.radians(rng.uniform(0.0, 3.0))) / (2.0 * height)
    az_lean, az_bend = rng.uniform(0.0, 2 * np.pi, 2)
    dir_lean = np.array([np.cos(az_lean), np.sin(az_lean), 0.0])
    dir_bend = np.array([np.cos(az_bend), np.sin(az_bend), 0.0])
    centers = (lean * z)[:, None] * dir_lean + (bend * z**2)[:, None] * dir_bend
    centers[:, 2] = z
    r_top = 0.004
    power = rng.uniform(0.7, 1.0)
    flare = 1.0 + 0.12 * np.exp(-z / 0.06)
    shape = (1.0 - z / height) ** power * flare
    shape30 = (1.0 - 0.3 / height) ** power * (1.0 + 0.12 * np.exp(-0.3 / 0.06))
    r_base = (0.5 * d30 - r_top) / shape30
    return StackedCircles(centers, r_top + r_base * shape)


def _union_heights(rng: np.random.Generator, height: float, n: int) -> np.ndarray:
    """Sorted union heights (n,): evenly spread with jitter from the first scaffold to below the top."""
    lo = min(rng.uniform(0.40, 0.55), 0.3 * height)
    hi = height - max(0.25, 0.12 * height)
    slots = (np.arange(n) + 0.5 + rng.uniform(-0.35, 0.35, n)) / n
    return lo + (hi - lo) * slots


def _angles(rng: np.random.Generator, n: int) -> np.ndarray:
    """Initial branch-to-trunk angles (n,) radians, stratified so every tree spans 30-120 degrees."""
    lo, hi = ANGLE_RANGE_DEG
    edges = np.linspace(lo + 1.0, hi - 1.0, n + 1)
    strata = edges[:-1] + (edges[1:] - edges[:-1]) * rng.uniform(0.0, 1.0, n)
    return np.radians(rng.permutation(strata))


def _shape(rng: np.random.Generator, trunk_d: float, max_length: float) -> BranchShape:
    """Random size of one branch: diameter from the trunk's there, length growing with diameter."""
    lo, hi = DIAMETER_RANGE_M
    diameter = float(np.clip(trunk_d * rng.uniform(0.3, 0.7), lo, min(hi, max(lo, 0.85 * trunk_d))))
    length = float(np.clip(26.0 * diameter * rng.uniform(0.85, 1.15), 0.15, max_length))
    radius = 0.5 * diameter
    return BranchShape(
        length=length, basal_length=min(0.12, 0.3 * length), radius=radius,
        tip_radius=max(0.0012, 0.2 * radius), taper_power=rng.uniform(0.8, 1.3),
        droop=rng.uniform(0.1, 0.6) * length, bend=rng.uniform(-0.25, 0.25) * length,
        bend_turn=rng.uniform(0.0, 2 * np.pi))


def _direction(trunk_dir: np.ndarray, angle: float, azimuth: float) -> np.ndarray:
    e1, e2 = perpendicular_frame(trunk_dir)
    radial = np.cos(azimuth) * e1 + np.sin(azimuth) * e2
    return np.cos(angle) * trunk_dir + np.sin(angle) * radial


def _above_ground(centers: np.ndarray, s: np.ndarray, shape: BranchShape) -> BranchShape:
    """The shape shortened so that its centre line stays 10 cm above the ground."""
    low = np.flatnonzero(centers[:, 2] < 0.10)
    if len(low) == 0:
        return shape
    length = max(float(s[low[0]]) * 0.95, shape.basal_length + 0.03)
    return BranchShape(length, min(shape.basal_length, 0.3 * length), shape.radius, shape.tip_radius,
                       shape.taper_power, shape.droop * length / shape.length, shape.bend * length / shape.length,
                       shape.bend_turn)


def generate_tree(seed: int, n_branches: int | None = None, height_m: float | None = None,
                  secondary_shoots: bool = True, sides: int = 16, name: str | None = None) -> Tree:
    """A plausible tall-spindle apple tree and its exact ground truth.

    seed : non-negative integer (same seed, same tree); n_branches : primary branches (default 10-40,
    about 10 per metre of height); height_m : tree height in metres (default 1.5-3.0);
    secondary_shoots : thin shoots on the branches (part of each branch's mesh, not branches);
    sides : transverse precision of the meshes. Raises PrunevisError on bad parameters.
    """
    _check(seed, n_branches, height_m, sides)
    rng = np.random.default_rng(int(seed))
    height = float(height_m) if height_m is not None else float(rng.uniform(1.5, 3.0))
    n = int(n_branches) if n_branches is not None else int(np.clip(round(height * rng.uniform(8.0, 13.0)), 10, 40))
    trunk_circles = _trunk(rng, height)
    heights = _union_heights(rng, height, n)
    angles = _angles(rng, n)
    phase = rng.uniform(0.0, 2 * np.pi)
    placed_c: list[np.ndarray] = []
    placed_r: list[np.ndarray] = []
    branches = []
    for i in range(n):
        union, trunk_dir, _ = trunk_axis_at(trunk_circles, float(heights[i]))
        shape = _shape(rng, trunk_diameter_at(trunk_circles, float(heights[i])), 0.35 * height + 0.6)
        azimuth0 = phase + i * GOLDEN_ANGLE + rng.uniform(-0.25, 0.25)
        shoot_rng = np.random.default_rng(rng.integers(0, 2**63))
        others_c = np.concatenate(placed_c) if placed_c else np.zeros((0, 3))
        others_r = np.concatenate(placed_r) if placed_r else np.zeros(0)
        best = None
        for offset in AZIMUTH_TRIES:
            direction = _direction(trunk_dir, float(angles[i]), azimuth0 + offset)
            start = union + (exit_distance(trunk_circles, union, direction) + LCSA_OFFSET_M) * direction
            centers, s = centre_line(start, direction, shape)
            fitted = _above_ground(centers, s, shape)
            if fitted is not shape:
                centers, s = centre_line(start, direction, fitted)
            radii = radius_profile(s, fitted)
            gap = clearance(centers, radii, others_c, others_r)
            if best is None or gap > best[0]:
                best = (gap, direction, start, centers, s, radii, fitted)
            if gap > 0.03:
                break
        assert best is not None
        _, direction, start, centers, s, radii, fitted = best
        placed_c.append(centers)
        placed_r.append(radii)
        circles = StackedCircles(centers, radii)
        surface = exit_distance(trunk_circles, union, direction)
        inner = max(0.0, 0.9 * (surface - fitted.radius * abs(float(direction @ trunk_dir))))
        collar = StackedCircles(np.stack([union + inner * direction, union + surface * direction]),
                                np.array([fitted.radius * 1.1, fitted.radius * 1.12]))
        shoots = shoot_circles(shoot_rng, centers, s, radii, fitted) if secondary_shoots else []
        cylinder = fit_basal_cylinder(circles, fitted.basal_length)
        branches.append(Branch(i, circles, cylinder, branch_mesh(collar, circles, shoots, sides)))
    trunk = Trunk(trunk_circles, circles_to_mesh(trunk_circles, sides))
    source = f"prunevis synth --seed {int(seed)} --branches {n} --height {height!r} --sides {sides}"
    tree = Tree(name or f"synth-{int(seed)}", trunk, tuple(branches), 0.0,
                source + ("" if secondary_shoots else " --no-shoots"))
    return Tree(tree.name, tree.trunk, tree.branches, tree.ground_z, tree.source, truth=truth_of(tree))


def truth_of(tree: Tree) -> GroundTruth:
    """Ground truth recomputed from a tree's stored geometry by the pruning engine itself
    (``prunevis.pruning.measure.measure_tree``), so that a perfect reconstruction measures its truth exactly.

    Per branch: diameter = 2 r of the first circle; union height = u_z - ground_z with u where the branch
    axis meets the trunk centre line; the branch-to-trunk angle (only for branches with a cylinder, whose
    axis is the branch direction). Trunk diameter 30 cm above the ground. Definitions: docs/pruning.md.
    """
    m = measure_tree(tree)
    out = {}
    for b in tree.branches:
        bm = m.branches[b.id]
        angle = None if b.cylinder is None else bm.angle
        out[b.id] = BranchTruth(b.diameter, bm.union_height, angle)
    return GroundTruth(m.trunk_diameter_30cm, out)
