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
        z = 0.4 + 0.2 * i  # each branch axis was drawn through the trunk axis at this height
        assert b.union_height == pytest.approx(z, abs=1e-12)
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
    # its axis (the line z = 1) meets the leaning centreline x = z at (1, 0, 1), not at the point nearest
    # the first circle, (1.025, 0, 1.025)
    np.testing.assert_allclose(measure_tree(lean).branches[2].union_point, [1.0, 0, 1.0], atol=1e-12)
    # the same branch on the other side, along -x, makes 135 deg
    other = _tree_with([_branch(3, [1.0 - 0.05, 0, 1.0], [-1, 0, 0], 0.01)], tilt=(1.0, 0.0))
    assert measure_tree(other).branches[3].angle == pytest.approx(3 * math.pi / 4)


def test_branch_without_cylinder_uses_first_circles():
    br = _branch(4, [0.05, 0, 0.8], [0, 1, 1], 0.012, cylinder=False)
    b = measure_tree(_tree_with([br])).branches[4]
    assert b.angle == pytest.approx(math.pi / 4)


def _trunk_radius(z: float) -> float:
    return 0.05 - 0.01 * z  # the default trunk of _tree_with: 0.05 at z = 0 to 0.03 at z = 2


@pytest.mark.parametrize("angle_deg", [30.0, 60.0, 90.0, 120.0])
def test_union_is_where_the_branch_axis_meets_the_trunk(angle_deg):
    junction = 1.0
    a = math.radians(angle_deg)
    d = np.array([math.sin(a), 0.0, math.cos(a)])
    start = np.array([0.0, 0.0, junction]) + (_trunk_radius(junction) / math.sin(a) + 0.025) * d
    b = measure_tree(_tree_with([_branch(1, start, d, 0.01)])).branches[1]
    assert b.union_height == pytest.approx(junction, abs=1e-12)
    np.testing.assert_allclose(b.union_point, [0, 0, junction], atol=1e-12)
    assert b.angle == pytest.approx(a, abs=1e-12)
    assert b.ratio == pytest.approx(0.02 / (2 * _trunk_radius(junction)), rel=1e-12)
    # the first circle's own height is off by (r / sin a + 2.5 cm) cos a: 5.6 cm at 30 deg, -3.1 cm at 120
    assert abs(start[2] - junction) == pytest.approx(abs((0.04 / math.sin(a) + 0.025) * math.cos(a)))


def test_union_of_an_axis_passing_beside_the_trunk_is_its_closest_approach():
    d = np.array([1.0, 0.0, 1.0]) / math.sqrt(2)
    start = np.array([0.0, 0.01, 1.2]) + 0.08 * d  # the axis passes 1 cm from the centreline, at z = 1.2
    b = measure_tree(_tree_with([_branch(1, start, d, 0.01)])).branches[1]
    np.testing.assert_allclose(b.union_point, [0, 0, 1.2], atol=1e-12)
    assert b.angle == pytest.approx(math.pi / 4)


def test_union_falls_back_to_the_nearest_point_for_axes_along_the_trunk_or_without_direction():
    start = np.array([0.06, 0.0, 1.0])
    steep = _branch(1, start, [math.sin(math.radians(5)), 0, math.cos(math.radians(5))], 0.01)
    fifteen = _branch(2, start + [0, 0, 0.3], [math.sin(math.radians(15)), 0, math.cos(math.radians(15))], 0.01)
    lone = Branch(3, StackedCircles(np.array([[0.06, 0.0, 0.5]]), np.array([0.01])), None)
    m = measure_tree(_tree_with([steep, fifteen, lone]))
    np.testing.assert_allclose(m.branches[1].union_point, [0, 0, 1.0], atol=1e-12)  # 5 deg < 10: nearest point
    # 15 deg: the axis, followed back 6 cm / sin 15 deg, meets the centreline 6 cm / tan 15 deg lower
    assert m.branches[2].union_height == pytest.approx(1.3 - 0.06 / math.tan(math.radians(15)), abs=1e-12)
    np.testing.assert_allclose(m.branches[3].union_point, [0, 0, 0.5], atol=1e-12)
    assert m.branches[3].angle == pytest.approx(math.pi / 2)  # N = far end - u


def test_batch_equals_single_tree_measures():
    along_and_beside = [_branch(1, [0.06, 0, 1.0], [0.05, 0, 1], 0.01), _branch(2, [0.05, 0.02, 0.6], [1, 0, 1], 0.01)]
    trees = [simple_tree(3), simple_tree(5, 0.04), _tree_with([_branch(9, [0.1, 0, 1.3], [1, 0, 0.2], 0.01)]),
             _tree_with(along_and_beside, tilt=(0.1, 0.0)),
             Tree("above", simple_tree().trunk, (_branch(5, [0.05, 0, 1.7], [1, 0, 0.5], 0.01),))]  # padded trunk
    bm = measure_batch(stack_trees(trees))
    for i, tree in enumerate(trees):
        single = measure_tree(tree)
        n = len(tree.branches)
        assert bm.valid[i].sum() == n
        np.testing.assert_allclose(bm.angle[i, :n], single.arrays.angle)
        np.testing.assert_allclose(bm.ratio[i, :n], single.arrays.ratio)
        np.testing.assert_allclose(bm.union_point[i, :n], single.arrays.union_point)
        assert bm.tcsa[i] == pytest.approx(single.tcsa)
    # above the trunk's top the axis comes closest to the top circle: the last real segment holds u, never the
    # zero-length padding after it
    assert bm.union_height[4, 0] == pytest.approx(1.5, abs=1e-12)
    assert bm.angle[4, 0] == pytest.approx(math.acos(0.5 / math.sqrt(1.25)), abs=1e-12)


def test_batches_larger_than_one_block_measure_like_single_trees(monkeypatch):
    """The union search runs over blocks of trees; block edges must not change any tree's result."""
    import prunevis.pruning.measure as measure

    monkeypatch.setattr(measure, "_BLOCK_SLOTS", 4)  # 2 trees of 2 branch slots per block
    rng = np.random.default_rng(3)
    trees = [_tree_with([_branch(j, [0.05, 0, h], rng.normal(size=3) + [0, 0, 0.5], 0.01)
                         for j, h in enumerate(rng.uniform(0.3, 1.8, 2))], tilt=tuple(rng.normal(0, 0.1, 2)))
             for _ in range(7)]
    bm = measure_batch(stack_trees(trees))
    for i, tree in enumerate(trees):
        single = measure_tree(tree)
        np.testing.assert_array_equal(bm.union_point[i], single.arrays.union_point)
        np.testing.assert_array_equal(bm.ratio[i], single.arrays.ratio)


def test_tree_without_branches_and_unknown_cut():
    tree = Tree("bare", simple_tree().trunk, ())
    m = measure_tree(tree)
    assert ltr(m) == 0.0
    with pytest.raises(PruningError, match="unknown branch"):
        ltr(measure_tree(simple_tree()), [42])


def _zigzag_trunk(spacing=0.03, wobble=0.012, n=60):
    """A vertical trunk whose circle centres alternate +-wobble in x: every segment leans atan(2 wobble /
    spacing) (39 deg here) one way or the other, the trunk as a whole stays vertical."""
    z = np.arange(n) * spacing
    x = np.where(np.arange(n) % 2 == 0, wobble, -wobble)
    return Trunk(StackedCircles(np.column_stack([x, np.zeros(n), z]), np.full(n, 0.03)))


def test_trunk_direction_is_the_least_squares_line_of_the_window_not_one_noisy_segment():
    trunk = _zigzag_trunk()
    # horizontal branches along +x at many heights: the angle to a vertical trunk is 90 deg wherever u falls
    branches = [_branch(i, [0.06, 0.0, 0.3 + 0.0137 * i], [1, 0, 0], 0.01) for i in range(60)]
    m = measure_tree(Tree("zigzag", trunk, branches))
    z = trunk.circles.centers[:, 2]
    for b in m.branches.values():
        dz = np.abs(z - b.union_point[2])
        inside = dz <= 0.10
        assert inside.sum() >= 6  # circles 3 cm apart: 6 or 7 in the +-10 cm window
        near = trunk.circles.centers[inside]
        ref = np.linalg.svd(near - near.mean(0))[2][0]
        np.testing.assert_allclose(m.arrays.trunk_direction[m.ids.index(b.id)], ref * np.sign(ref[2]), atol=1e-12)
    # the window averages the zigzag out: within 5 deg of 90 (an odd count leaves one side heavier: 4.1 deg),
    # where the tangent of the segment holding u
    # would give 51 or 129 deg
    angles = np.degrees(m.arrays.angle)
    assert np.abs(angles - 90.0).max() < 5.0
    seg = np.diff(trunk.circles.centers, axis=0)
    k = np.minimum(np.searchsorted(z, m.arrays.union_point[:, 2]) - 1, len(seg) - 1).clip(0)
    tangent = seg[k] / np.linalg.norm(seg[k], axis=1, keepdims=True)
    assert np.abs(np.degrees(np.arccos(np.abs(tangent[:, 0]))) - 90.0).min() > 35.0


def test_trunk_direction_widens_to_the_three_nearest_circles_and_ignores_padding():
    # circles 30 cm apart: no other circle within 10 cm, so d comes from the 3 nearest in height
    z = np.array([0.0, 0.3, 0.6, 0.9, 1.2])
    x = np.array([0.0, 0.0, 0.03, 0.06, 0.06])  # straight below 0.3, then 0.3 -> 0.9 leaning 5.7 deg, then straight
    trunk = Trunk(StackedCircles(np.column_stack([x, np.zeros(5), z]), np.full(5, 0.03)))
    br = _branch(1, [0.09, 0.0, 0.62], [1, 0, 0], 0.01)  # u on the segment 0.6 -> 0.9, near the circle at 0.6
    tree = Tree("sparse", trunk, (br,))
    d = measure_tree(tree).arrays.trunk_direction[0]
    near = trunk.circles.centers[1:4]  # z 0.3, 0.6, 0.9: the 3 nearest to u_z ~ 0.6
    ref = np.linalg.svd(near - near.mean(0))[2][0]
    np.testing.assert_allclose(d, ref * np.sign(ref[2]), atol=1e-12)
    assert d[2] > 0
    # stacked with a taller trunk, this one is padded by repeats of its top circle: the padding stays out of
    # the window, so the batch gives the same direction as the tree alone
    tall = _tree_with([_branch(2, [0.1, 0, 1.3], [1, 0, 0.2], 0.01)])
    top = Tree("top", trunk, (_branch(3, [0.09, 0.0, 1.15], [1, 0, 0], 0.01),))
    bm = measure_batch(stack_trees([tall, tree, top]))
    np.testing.assert_allclose(bm.trunk_direction[1, 0], d, atol=1e-12)
    near_top = trunk.circles.centers[2:]  # z 0.6, 0.9, 1.2: never the repeated top circle counted again
    ref_top = np.linalg.svd(near_top - near_top.mean(0))[2][0]
    np.testing.assert_allclose(bm.trunk_direction[2, 0], ref_top * np.sign(ref_top[2]), atol=1e-12)
    np.testing.assert_allclose(bm.trunk_direction[2, 0], measure_tree(top).arrays.trunk_direction[0], atol=1e-12)


def test_trunk_direction_of_tiny_trunks():
    two = Trunk(StackedCircles(np.array([[0.0, 0.0, 0.0], [0.1, 0.0, 1.0]]), np.array([0.03, 0.03])))
    d = measure_tree(Tree("two", two, (_branch(1, [0.1, 0, 0.5], [1, 0, 0], 0.01),))).arrays.trunk_direction[0]
    np.testing.assert_allclose(d, np.array([0.1, 0.0, 1.0]) / math.sqrt(1.01), atol=1e-12)  # both circles
    one = Trunk(StackedCircles(np.array([[0.0, 0.0, 0.2]]), np.array([0.03])))
    d1 = measure_tree(Tree("one", one, (_branch(1, [0.1, 0, 0.5], [1, 0, 0], 0.01),))).arrays.trunk_direction[0]
    np.testing.assert_allclose(d1, [0.0, 0.0, 1.0])
    same = Trunk(StackedCircles(np.array([[0.0, 0.0, 0.2]] * 3), np.full(3, 0.03)))
    d3 = measure_tree(Tree("same", same, (_branch(1, [0.1, 0, 0.5], [1, 0, 0], 0.01),))).arrays.trunk_direction[0]
    np.testing.assert_allclose(d3, [0.0, 0.0, 1.0])  # coincident centres: no direction, vertical
