"""A point cloud's pose: units from its extent, the up direction from its trunk, and recentring.

A cloud file carries no units or up axis; when the user gives none they are chosen here and said
in a warning. Units: the largest extent E of the cloud in its own numbers is a tree of E metres
when E < 100, E centimetres when 100 <= E < 1000, else E millimetres (a tree of 1 to 100 m in
metres, 1 to 10 m in centimetres, 1 m or more in millimetres). Up: of the cloud's three principal
axes, both ways, the one along which the lowest 10 % of the tree is narrowest against the whole
for the share of the points it holds (a trunk is a dense column; the top of a crown or its side
is wide or a few twig tips); then refined to the trunk's own line,
the centres of its points at 0-4 % and 10-14 % of the height (when within 30 degrees of that
axis). Every step is a function of the points alone, so a moved or turned cloud gets the same
frame; a turn about +z (``heading``) makes that hold for the horizontal too, and is undone on the
tree at the end. Clouds are recentred on their mean (a median per coordinate is not turned with
the cloud) before any float32 library (Open3D) sees them.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..model.tree import Branch, Mesh, StackedCircles, Tree
from .depth import _rotation_between


def guess_units(points: np.ndarray) -> str:
    """"m", "cm" or "mm" for a cloud (n, 3) in its own numbers (see the module docstring)."""
    extent = float(np.ptp(points, axis=0).max()) if len(points) else 0.0
    return "m" if extent < 100.0 else "cm" if extent < 1000.0 else "mm"


def _spread(points: np.ndarray, up: np.ndarray) -> np.ndarray:
    """(n,) distance of each point from the line along ``up`` through the points' mean."""
    d = points - points.mean(axis=0)
    return np.linalg.norm(d - np.outer(d @ up, up), axis=1)


def _narrow_base(points: np.ndarray, up: np.ndarray) -> float:
    """How much the lowest 10 % of the height along ``up`` looks like a trunk: the ratio of its
    median spread to the whole's, over the fraction of the points it holds (smaller is more so)."""
    h = points @ up
    low = points[h <= h.min() + 0.10 * np.ptp(h)]
    ratio = float(np.median(_spread(low, up)) / max(np.median(_spread(points, up)), 1e-12))
    return ratio / max(len(low) / len(points), 1e-12)


def trunk_line(points: np.ndarray, up: np.ndarray) -> np.ndarray:
    """``up`` (3,) refined to the line through the centres of the points at 0-4 % and 10-14 % of the
    height that lie near the base's own line (``up`` itself when that turns more than 30 degrees)."""
    h = points @ up
    h = h - h.min()
    top = np.ptp(h)
    base = points[h <= 0.04 * top]
    centre = base.mean(axis=0)
    reach = 3.0 * max(float(np.median(_spread(base, up))), 1e-6)
    d = points - centre
    near = np.linalg.norm(d - np.outer(d @ up, up), axis=1) < reach
    upper = points[near & (h >= 0.10 * top) & (h <= 0.14 * top)]
    lower = points[near & (h <= 0.04 * top)]
    if len(upper) < 10 or len(lower) < 10:
        return up
    line = upper.mean(axis=0) - lower.mean(axis=0)
    line /= max(np.linalg.norm(line), 1e-12)
    return line if float(line @ up) > np.cos(np.radians(30.0)) else up


def guess_up(points: np.ndarray) -> np.ndarray:
    """(3,) unit up direction of a tree cloud (n, 3) (see the module docstring)."""
    centred = points - points.mean(axis=0)
    axes = np.linalg.svd(centred[:: max(1, len(points) // 20000)], full_matrices=False)[2]
    candidates = [s * a for a in axes for s in (1.0, -1.0)]
    best = min(candidates, key=lambda u: _narrow_base(points, u))
    return trunk_line(points, best)


def up_matrix(up: np.ndarray) -> np.ndarray:
    """(3, 3) rotation taking unit ``up`` to +z."""
    return _rotation_between(np.asarray(up, dtype=np.float64), np.array([0.0, 0.0, 1.0]))


def recentre(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Points (n, 3) less their mean, and that origin (3,) (a function of the points alone, so a
    moved cloud's recentred points, and every grid laid over them, are the same)."""
    origin = points.mean(axis=0) if len(points) else np.zeros(3)
    return points - origin, origin


def heading(points: np.ndarray) -> np.ndarray:
    """(3, 3) turn about +z taking the points' (n, 3; +z up) main horizontal spread to +x, its
    heavier side to +x (so voxel grids and every later step see a turned cloud the same way)."""
    xy = points[:, :2] - points[:, :2].mean(axis=0)
    axis = np.linalg.svd(xy[:: max(1, len(xy) // 20000)], full_matrices=False)[2][0]
    if float(np.sum((xy @ axis) ** 3)) < 0:
        axis = -axis
    c, s = axis
    return np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])


def moved(tree: Tree, rotation: np.ndarray, offset: np.ndarray) -> Tree:
    """``tree`` with every point p taken to rotation (3, 3) @ p + offset (3,) metres (circles,
    cylinders, meshes; directions turned). ``rotation`` keeps +z (the ground stays level)."""
    def points(a: np.ndarray) -> np.ndarray:
        return a @ rotation.T + offset

    def directions(a: np.ndarray | None) -> np.ndarray | None:
        return None if a is None else a @ rotation.T

    def part(circles: StackedCircles, mesh: Mesh | None) -> tuple[StackedCircles, Mesh | None]:
        c = StackedCircles(points(circles.centers), circles.radii, directions(circles.normals))
        m = None if mesh is None else dataclasses.replace(mesh, vertices=points(mesh.vertices),
                                                          normals=directions(mesh.normals))
        return c, m

    circles, mesh = part(tree.trunk.circles, tree.trunk.mesh)
    trunk = dataclasses.replace(tree.trunk, circles=circles, mesh=mesh)
    branches = []
    for b in tree.branches:
        circles, mesh = part(b.circles, b.mesh)
        cyl = b.cylinder
        if cyl is not None:
            cyl = dataclasses.replace(cyl, base=points(cyl.base), axis=cyl.axis @ rotation.T)
        branches.append(Branch(b.id, circles, cyl, mesh))
    return dataclasses.replace(tree, trunk=trunk, branches=tuple(branches),
                               ground_z=tree.ground_z + float(offset[2]))
