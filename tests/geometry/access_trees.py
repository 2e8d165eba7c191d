"""Constructed trees for the access tests: exact cylinders, meshes built from the circles."""

from __future__ import annotations

import numpy as np

from prunevis.model import Branch, StackedCircles, Tree, Trunk


def straight(start, direction, length, radius, n=8) -> StackedCircles:
    d = np.asarray(direction, float) / np.linalg.norm(direction)
    t = np.linspace(0.0, length, n)[:, None]
    return StackedCircles(np.asarray(start, float) + t * d, np.full(n, radius))


def shield_tree() -> Tree:
    """Trunk r 5 cm; branch 1 a thick 'shield' (r 7 cm) along +x at z 1 m that wraps the cut point of the
    thin branch 2 (3 cm inside its end cap, 3.5 cm off its axis): 2 is reachable only once 1 is cut.
    Branch 3's first circle lies inside the trunk: no direction reaches it."""
    trunk = Trunk(straight([0, 0, 0], [0, 0, 1], 1.5, 0.05, 16))
    shield = Branch(1, straight([0.06, 0.0, 1.0], [1, 0, 0], 0.24, 0.07))
    inner = Branch(2, straight([0.09, 0.035, 1.0], [1, 0, 0], 0.4, 0.008))
    buried = Branch(3, straight([-0.02, 0.0, 0.6], [-1, 0, 0.2], 0.4, 0.02))
    return Tree("shield", trunk, (shield, inner, buried))


def crowded_tree(seed: int, n: int = 5) -> Tree:
    """A trunk with ``n`` branches crowded into a quarter of the azimuths and 30 cm of height."""
    rng = np.random.default_rng(seed)
    trunk = Trunk(straight([0, 0, 0], [0, 0, 1], 1.5, 0.04, 16))
    branches = []
    for i in range(n):
        az = rng.uniform(0, np.pi / 2)
        up = rng.uniform(-0.2, 0.8)
        d = np.array([np.cos(az), np.sin(az), up])
        d /= np.linalg.norm(d)
        base = np.array([0, 0, rng.uniform(0.6, 0.9)])
        start = base + 0.065 * np.array([np.cos(az), np.sin(az), 0.0])
        branches.append(Branch(i + 1, straight(start, d, rng.uniform(0.3, 0.6), rng.uniform(0.006, 0.02))))
    return Tree(f"crowded{seed}", trunk, branches)
