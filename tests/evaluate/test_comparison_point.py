"""Diameters are compared 2.5 cm along the branch axis from the trunk surface, wherever a tree's first
circle lies."""

from __future__ import annotations

import numpy as np
import pytest

from prunevis.evaluate.metrics import evaluate
from prunevis.evaluate.truth import comparison_diameters
from prunevis.model import Branch, Cylinder, StackedCircles, Tree
from prunevis.pruning.measure import measure_tree

from ..conftest import simple_tree

TRUNK_R = 0.03  # simple_tree's trunk radius at the ground; 2.5 cm up it is 0.0298


def _from_surface(tree: Tree, taper: float) -> Tree:
    """``tree`` with each branch re-made to start on the trunk surface (r0 = 1.2 cm, shrinking by ``taper``
    metres of radius per metre), circles every centimetre."""
    branches = []
    for b in tree.branches:
        axis = b.cylinder.axis
        union = np.array([0.0, 0.0, b.circles.centers[0, 2] - (TRUNK_R + 0.025) * axis[2]])
        s = np.arange(0.0, 0.3, 0.01)
        surface = measure_tree(tree).arrays.trunk_diameter_at_union[b.id] / 2 / np.sqrt(1 - axis[2] ** 2)
        centres = union + (surface + s)[:, None] * axis
        circles = StackedCircles(centres, 0.012 - taper * s)
        branches.append(Branch(b.id, circles, Cylinder(centres[0], axis, 0.012, 0.2)))
    return Tree("from-surface", tree.trunk, tuple(branches))


def test_a_tree_starting_at_the_trunk_surface_is_measured_2_5_cm_out():
    tree = _from_surface(simple_tree(), taper=0.02)
    got = comparison_diameters(tree, measure_tree(tree))
    assert got == pytest.approx(2 * (0.012 - 0.02 * 0.025), abs=2e-5)  # not the 24 mm of the first circle


def test_first_circles_at_the_comparison_point_are_taken_as_they_are():
    tree = simple_tree()
    m = measure_tree(tree)
    assert np.array_equal(comparison_diameters(tree, m), m.arrays.diameter)


def test_evaluation_compares_at_the_same_point_on_both_trees():
    truth = _from_surface(simple_tree(), taper=0.04)
    recon = _from_surface(simple_tree(), taper=0.04)
    recon = Tree("later-start", recon.trunk, tuple(
        Branch(b.id, StackedCircles(b.circles.centers[1:], b.circles.radii[1:]), b.cylinder) for b in recon.branches))
    result = evaluate(recon, truth)  # recon starts 1 cm out, truth on the surface: both read at 2.5 cm
    assert result.summary["diameter_abs_err_mm_median"] == pytest.approx(0.0, abs=0.05)
