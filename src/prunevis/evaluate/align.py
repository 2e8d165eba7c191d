"""Bringing a reconstruction into the truth's frame when the two were made in different ones.

Only a translation: the trunk base (the lowest trunk circle's centre, horizontally, and the ground height,
vertically) of the reconstruction is moved onto the truth's. Rotation about the trunk is not estimated:
a tool that hands over trees in another orientation must be rotated before evaluating.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..model.tree import Mesh, StackedCircles, Tree


def trunk_base(tree: Tree) -> np.ndarray:
    """(3,) metres: the lowest trunk circle's centre in x, y and the ground height in z."""
    centers = tree.trunk.circles.centers
    low = centers[int(np.argmin(centers[:, 2]))]
    return np.array([low[0], low[1], tree.ground_z])


def translate_tree(tree: Tree, offset: np.ndarray) -> Tree:
    """``tree`` moved by ``offset`` (3,) metres: circles, cylinders, meshes and the ground height."""
    offset = np.asarray(offset, dtype=float).reshape(3)

    def circles(c: StackedCircles) -> StackedCircles:
        return replace(c, centers=c.centers + offset)

    def mesh(m: Mesh | None) -> Mesh | None:
        return None if m is None else replace(m, vertices=m.vertices + offset)

    branches = tuple(replace(b, circles=circles(b.circles), mesh=mesh(b.mesh),
                             cylinder=None if b.cylinder is None else replace(b.cylinder,
                                                                              base=b.cylinder.base + offset))
                     for b in tree.branches)
    trunk = replace(tree.trunk, circles=circles(tree.trunk.circles), mesh=mesh(tree.trunk.mesh))
    return replace(tree, trunk=trunk, branches=branches, ground_z=tree.ground_z + float(offset[2]), path=None)


def align_by_trunk_base(recon: Tree, truth: Tree) -> Tree:
    """``recon`` translated so that its trunk base lies on ``truth``'s."""
    return translate_tree(recon, trunk_base(truth) - trunk_base(recon))
