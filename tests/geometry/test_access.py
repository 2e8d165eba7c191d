"""Tool access: every reachable cut's path checked independently against the meshes (Open3D), the
order that frees a blocked cut, a cut no direction reaches, and the greedy order against brute force."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from prunevis.access import access_table, plan_with_access
from prunevis.geometry.access import AccessTable, Tool, hemisphere_directions
from prunevis.geometry.obstacles import TreeObstacles
from prunevis.model.frustum import circles_to_mesh
from prunevis.pruning.plan import validate_plan_dict

from .access_trees import crowded_tree, shield_tree

TOOL = Tool(0.015, 0.30)


def sampled_path_distance(tree, standing, start, tip) -> float:
    """Smallest distance from 1 mm samples of start-tip to the meshes of ``standing`` parts (Open3D)."""
    import open3d as o3d

    scene = o3d.t.geometry.RaycastingScene()
    parts = {"trunk": tree.trunk.mesh or None, **{b.id: b.mesh for b in tree.branches}}
    circles = {"trunk": tree.trunk.circles, **{b.id: b.circles for b in tree.branches}}
    for key in standing:
        mesh = parts[key] if parts[key] is not None else circles_to_mesh(circles[key])
        scene.add_triangles(o3d.core.Tensor(mesh.vertices.astype(np.float32)),
                            o3d.core.Tensor(mesh.faces.astype(np.uint32)))
    n = int(np.ceil(np.linalg.norm(tip - start) / 0.001)) + 1
    pts = start + np.linspace(0, 1, n)[:, None] * (tip - start)
    return float(scene.compute_distance(o3d.core.Tensor(pts.astype(np.float32))).numpy().min())


def check_reachable_paths(tree, table: AccessTable, found) -> int:
    """Assert every reachable cut's path keeps R from every standing mesh; returns how many were checked."""
    gone, checked = [], 0
    keys = ["trunk", *tree.branch_ids]
    for c in found:
        if c.reachable:
            row = table.branch_ids.index(c.branch)
            start = table.points[row] - TOOL.standoff_m * c.direction
            tip = table.points[row] - TOOL.radius_m * c.direction
            standing = [k for k in keys if k != c.branch and k not in gone]
            assert sampled_path_distance(tree, standing, start, tip) >= TOOL.radius_m - 1e-5, c
            assert c.clearance_m >= 0 and not c.blocked_by
            gone.append(c.branch)
            checked += 1
    return checked


def test_a_blocked_cut_becomes_reachable_once_the_outer_branch_is_cut():
    tree = shield_tree()
    table = access_table(tree, [2, 1, 3], TOOL)
    ok, _, _, blocked = table.check(2)
    assert not ok and 1 in blocked  # the shield is in the way
    assert table.check(2, removed=[1])[0]
    naive = table.evaluate([2, 1, 3])
    assert [c.reachable for c in naive] == [False, True, False]
    found = table.cutting_order([2, 1, 3])
    assert [(c.branch, c.order, c.reachable) for c in found] == [(1, 1, True), (2, 2, True), (3, 3, False)]
    assert check_reachable_paths(tree, table, found) == 2


def test_a_cut_inside_the_trunk_is_reachable_from_no_direction():
    tree = shield_tree()
    table = access_table(tree, [3], TOOL)
    row = table.bounds[0]
    standing = [i for i, k in enumerate(table.obstacles.keys) if k != 3]
    assert (row[:, standing].min(axis=1) < TOOL.radius_m).all()  # every one of the 256 directions
    ok, clearance, _, blocked = table.check(3, removed=[1, 2])
    assert not ok and clearance < 0 and blocked == ("trunk",)


def test_the_plan_lists_cuts_in_cutting_order_with_access_blocks():
    tree = shield_tree()
    plan = plan_with_access(tree, [2, 1, 3], TOOL)
    doc = validate_plan_dict(plan.to_dict())
    assert doc["version"] == 2 and doc["tool"] == {"radius_m": 0.015, "standoff_m": 0.3}
    assert [c["branch"] for c in doc["cuts"]] == [1, 2, 3]
    assert [c["access"]["order"] for c in doc["cuts"]] == [1, 2, 3]
    assert doc["cuts"][2]["access"]["blocked_by"] == ["trunk"]
    for c in doc["cuts"]:
        assert np.isclose(np.linalg.norm(c["approach"]), 1.0, atol=1e-5)


def test_directions_cover_the_hemisphere_about_the_default_approach():
    d0 = np.array([0.6, -0.8, 0.0])
    dirs = hemisphere_directions(d0, 256)
    assert np.allclose(dirs[0], d0) and np.allclose(np.linalg.norm(dirs, axis=1), 1.0)
    cos = dirs @ d0
    assert (cos >= 0).all() and (np.diff(cos[1:]) <= 1e-12).all()  # ordered by angle from d0
    probe = np.random.default_rng(0).normal(size=(2000, 3))
    probe = probe / np.linalg.norm(probe, axis=1, keepdims=True)
    probe = probe[probe @ d0 >= 0]
    assert np.degrees(np.arccos(np.clip(probe @ dirs.T, -1, 1).max(axis=1))).max() < 10.0  # no wide gap


@pytest.mark.parametrize("seed", range(6))
def test_greedy_order_reaches_as_many_cuts_as_brute_force(seed):
    tree = crowded_tree(seed)
    ids = tree.branch_ids
    table = access_table(tree, ids, TOOL, n_directions=64)
    best = max(sum(c.reachable for c in table.evaluate(list(p))) for p in itertools.permutations(ids))
    found = table.cutting_order(ids)
    assert sum(c.reachable for c in found) == best
    check_reachable_paths(tree, table, found)


def test_removing_an_obstacle_never_lowers_a_clearance():
    tree = crowded_tree(3)
    table = access_table(tree, tree.branch_ids, TOOL, n_directions=32)
    for b in tree.branch_ids:
        others = [o for o in tree.branch_ids if o != b]
        assert table.check(b, others[:2])[1] >= table.check(b)[1]


def test_real_tree1_reachable_ltr_cuts_keep_the_tool_radius(tree1):
    from prunevis.model import load_tree
    from prunevis.pruning.algorithms import ltr_algorithm
    from prunevis.pruning.measure import measure_tree

    with pytest.warns(Warning):
        tree = load_tree(tree1)
    ids = ltr_algorithm(measure_tree(tree), 1.0)
    table = access_table(tree, ids, TOOL, obstacles=TreeObstacles(tree))
    found = table.cutting_order(ids)
    assert check_reachable_paths(tree, table, found) >= len(ids) // 2
