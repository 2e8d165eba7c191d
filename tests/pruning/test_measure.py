"""Measurements against values worked out by hand for exact geometry."""

from __future__ import annotations

import math

import numpy as np
import pytest

from prunevis.errors import PruningError
from prunevis.model import Branch, Cylinder, StackedCircles, Tree, Trunk
from prunevis.pruning.measure import ltr, measure_batch, measure_tree, stack_trees
from tests.conftest import simple_tree


def _tree_with(branches: list[Branch], trunk_z=(0.0, 2.0), trunk_r=(0.05, 0.03), ground_z=0.0,
               tilt=(0.0, 0.0)) -> Tree:
    z = np.linspace(*trunk_z, 21)
    x = tilt[0] * (z - trunk_z[0])
    y = tilt[1] * (z - trunk_z[0])
    trunk = Trunk(StackedCircles(np.column_stack([x, y, z]), np.linspace(*trunk_r, 21)))
    return Tree("t", trunk, branches, ground_z=ground_z)


def _branch(i: int, start, direction, r: float, cylinder: bool = True) -> Branch:
    d = np.asarray(direction, float)
    d = d / np.linalg.norm(d)
    t = np.linspace(0, 0.5, 6)[:, None]
    circles = StackedCircles(np.asarray(start) + t * d, np.full(6, r))
    return Branch(i, circles, Cylinder(start, d, r, 0.3) if cylinder else None)


def test_simple_tree_by_hand():
    m = measure_tree(simple_tree())
    # trunk radius 0.03 -> 0.015 linearly over z 0..1.5: r(0.3) = 0.027
    assert m.trunk_diameter_30cm == pytest.approx(0.054)
    assert m.tcsa == pytest.approx(math.pi * 0.054**2 / 4)
    assert m.tc == pytest.approx(math.pi * 0.054)
    expected_angle = math.acos(0.3 / math.sqrt(1.09))
    for i, b in m.branches.items():
        assert b.diameter == pytest.approx(0.008 + 0.004 * i)
        assert b.lcsa == pytest.approx(math.pi * b.diameter**2 / 4)
        assert b.angle == pytest.approx(expected_angle)
        z = 0.4 + 0.2 * i + 0.055 * 0.3 / math.sqrt(1.09)
        assert b.union_height == pytest.approx(z)
        np.testing.assert_allclose(b.union_point, [0, 0, z], atol=1e-12)
        assert b.ratio == pytest.approx(b.diameter / (2 * (0.03 - 0.01 * z)))
    assert ltr(m) == pytest.approx(sum(b.lcsa for b in m.branches.values()) / m.tcsa)
    assert ltr(m, [3]) == pytest.approx(sum(m.branches[i].lcsa for i in range(3)) / m.tcsa)


def test_ground_offset_and_interpolation():
    br = _branch(7, [0.1, 0, 1.3], [1, 0, 0], 0.01)
    m = measure_tree(_tree_with([br], trunk_z=(1.0, 3.0), ground_z=1.0))
    # radius 0.05 at z=1 -> 0.03 at z=3: at 0.3 m above ground r = 0.047
    assert m.trunk_diameter_30cm == pytest.approx(0.094)
    b = m.branches[7]
    assert b.union_height == pytest.approx(0.3)
    assert b.angle == pytest.approx(math.pi / 2)
    assert b.ratio == pytest.approx(0.02 / 0.094)


def test_direction_is_oriented_away_from_trunk_and_trunk_direction_follows_centreline():
    # cylinder axis stored pointing into the trunk: the angle must still be measured outward
    d = np.array([1.0, 0, 1.0]) / math.sqrt(2)
    start = np.array([0.05, 0, 1.0])
    circles = StackedCircles(start + np.linspace(0, 0.5, 6)[:, None] * d, np.full(6, 0.01))
    inward = Branch(1, circles, Cylinder(start, -d, 0.01, 0.3))
    assert measure_tree(_tree_with([inward])).branches[1].angle == pytest.approx(math.pi / 4)
    # a leaning trunk (dx/dz = 1, i.e. 45 deg): a horizontal branch along +x makes 45 deg with it
    lean = _tree_with([_branch(2, [1.0 + 0.05, 0, 1.0], [1, 0, 0], 0.01)], tilt=(1.0, 0.0))
    assert measure_tree(lean).branches[2].angle == pytest.approx(math.pi / 4)
    # the same branch on the other side, along -x, makes 135 deg
    other = _tree_with([_branch(3, [1.0 - 0.05, 0, 1.0], [-1, 0, 0], 0.01)], tilt=(1.0, 0.0))
    assert measure_tree(other).branches[3].angle == pytest.approx(3 * math.pi / 4)


def test_branch_without_cylinder_uses_first_circles():
    br = _branch(4, [0.05, 0, 0.8], [0, 1, 1], 0.012, cylinder=False)
    b = measure_tree(_tree_with([br])).branches[4]
    assert b.angle == pytest.approx(math.pi / 4)


def test_batch_equals_single_tree_measures():
    trees = [simple_tree(3), simple_tree(5, 0.04), _tree_with([_branch(9, [0.1, 0, 1.3], [1, 0, 0.2], 0.01)])]
    bm = measure_batch(stack_trees(trees))
    for i, tree in enumerate(trees):
        single = measure_tree(tree)
        n = len(tree.branches)
        assert bm.valid[i].sum() == n
        np.testing.assert_allclose(bm.angle[i, :n], single.arrays.angle)
        np.testing.assert_allclose(bm.ratio[i, :n], single.arrays.ratio)
        assert bm.tcsa[i] == pytest.approx(single.tcsa)


def test_tree_without_branches_and_unknown_cut():
    tree = Tree("bare", simple_tree().trunk, ())
    m = measure_tree(tree)
    assert ltr(m) == 0.0
    with pytest.raises(PruningError, match="unknown branch"):
        ltr(measure_tree(simple_tree()), [42])
