"""The ground as an obstacle: the tool's capsule keeps R above z = ground_z of the tree."""

from __future__ import annotations

import dataclasses

import numpy as np

from prunevis.access import access_table, plan_with_access
from prunevis.geometry.access import HORIZON_M, Tool
from prunevis.model import Branch, Tree, Trunk
from prunevis.pruning.plan import validate_plan_dict

from .access_trees import straight

TOOL = Tool(0.015, 0.30)


def low_tree(height_m: float, ground_z: float) -> Tree:
    """A trunk and one thin horizontal branch (id 1) along +x at ``height_m`` above z = 0."""
    trunk = Trunk(straight([0, 0, 0], [0, 0, 1], 1.5, 0.05, 16))
    branch = Branch(1, straight([0.05, 0.0, height_m], [1, 0, 0], 0.5, 0.005))
    return Tree("low", trunk, (branch,), ground_z)


def lowest_above_ground(table, row: int) -> np.ndarray:
    """(n,) metres: the height of each direction's axis path above the ground, computed here."""
    start = table.points[row] - TOOL.standoff_m * table.directions[row]
    tip = table.points[row] - TOOL.radius_m * table.directions[row]
    return np.minimum(start[:, 2], tip[:, 2]) - table.ground_z


def test_paths_from_below_the_ground_meet_it_and_the_chosen_path_keeps_the_radius():
    tree = low_tree(0.10, 0.0)
    table = access_table(tree, [1], TOOL, cut_distance_m=0.05)
    height = lowest_above_ground(table, 0)
    assert np.allclose(table.ground[0], np.clip(height, 0.0, HORIZON_M))
    assert (height < 0).any() and (table.ground[0][height < 0] == 0).all()  # from under the ground
    ok, clearance, best, blocked = table.check(1)
    assert ok and not blocked and height[best] >= TOOL.radius_m


def test_a_cut_near_the_ground_has_less_room_than_without_it():
    near = access_table(low_tree(0.02, 0.0), [1], TOOL, cut_distance_m=0.05)
    free = access_table(low_tree(0.02, -10.0), [1], TOOL, cut_distance_m=0.05)
    ok, clearance, best, _ = near.check(1)
    assert ok and lowest_above_ground(near, 0)[best] >= TOOL.radius_m
    assert clearance <= free.check(1)[1] - 0.005  # the ground, 2 cm below the cut, is the nearest obstacle
    assert clearance <= lowest_above_ground(near, 0).max() - TOOL.radius_m + 1e-4


def test_a_cut_under_the_ground_is_blocked_by_the_ground_in_the_plan():
    tree = dataclasses.replace(low_tree(0.10, 0.0), ground_z=0.2)
    plan = plan_with_access(tree, [1], TOOL, cut_distance_m=0.05)
    doc = validate_plan_dict(plan.to_dict())
    access = doc["cuts"][0]["access"]
    assert not access["reachable"] and access["blocked_by"] == ["ground"]
