"""Hand-made reconstructions of the conftest tree: shifted diameters, dropped, added and renumbered branches."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from prunevis.model import Branch, BranchTruth, GroundTruth, StackedCircles, Tree


def with_diameter_offsets(tree: Tree, offsets_m: dict[int, float]) -> Tree:
    """``tree`` with each listed branch's circles widened by ``offsets_m[id] / 2`` in radius (metres)."""
    branches = [replace(b, circles=replace(b.circles, radii=b.circles.radii + offsets_m.get(b.id, 0.0) / 2))
                for b in tree.branches]
    return replace(tree, branches=tuple(branches), name="recon")


def without(tree: Tree, ids: set[int]) -> Tree:
    return replace(tree, branches=tuple(b for b in tree.branches if b.id not in ids), name="recon")


def with_spurious(tree: Tree, new_id: int = 99, diameter_m: float = 0.015) -> Tree:
    """``tree`` plus a branch pointing straight down (-y) from the trunk at 1.3 m: far from every other."""
    start = np.array([0.0, -0.05, 1.3])
    t = np.linspace(0, 0.3, 5)[:, None]
    extra = Branch(new_id, StackedCircles(start + t * np.array([0.0, -1.0, 0.0]), np.full(5, diameter_m / 2)))
    return replace(tree, branches=(*tree.branches, extra), name="recon")


def renumbered(tree: Tree, mapping: dict[int, int]) -> Tree:
    """``tree`` with ids renamed by ``mapping`` and the branch order reversed."""
    return replace(tree, branches=tuple(replace(b, id=mapping[b.id]) for b in reversed(tree.branches)),
                   name="recon")


def with_truth(tree: Tree, diameters_m: dict[int, float], trunk_m: float) -> Tree:
    return replace(tree, truth=GroundTruth(trunk_m, {i: BranchTruth(d) for i, d in diameters_m.items()}))


def low_branch(tree: Tree, new_id: int = 99) -> Tree:
    """``tree`` plus a 15 mm branch at 0.2 m, below every other, growing along -x."""
    start = np.array([-0.055, 0.0, 0.2])
    t = np.linspace(0, 0.3, 5)[:, None]
    extra = Branch(new_id, StackedCircles(start + t * np.array([-1.0, 0.0, 0.0]), np.full(5, 0.0075)))
    return replace(tree, branches=(*tree.branches, extra))
