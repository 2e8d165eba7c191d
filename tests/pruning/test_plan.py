from __future__ import annotations

import csv
import io
import json

import numpy as np
import pytest

from prunevis.errors import PrunevisError, PruningError
from prunevis.model import GroundTruth, Tree
from prunevis.pruning.plan import apply_plan, make_plan, plan_schema, plan_to_csv, read_plan, write_plan
from prunevis.pruning.session import PruningSession
from tests.conftest import simple_tree


def test_round_trip_and_apply(tmp_path):
    tree = simple_tree(5)
    s = PruningSession(tree)
    s.set_selection([4, 2])
    s.cut_selected()
    plan = make_plan(tree, sorted(s.cut), measures=s.measures)
    assert plan.ltr_after == pytest.approx(s.ltr(), abs=1e-6) and plan.ltr_before > plan.ltr_after
    path = write_plan(plan, tmp_path / "plan.json")
    back = read_plan(path)
    assert back.branch_ids == [2, 4] and back.to_dict() == plan.to_dict()
    fresh = PruningSession(tree)
    assert apply_plan(fresh, back) == frozenset({2, 4})
    assert fresh.ltr() == pytest.approx(s.ltr())
    fresh.undo()
    assert fresh.cut == frozenset()


def test_cut_geometry_at_trunk_surface_and_first_circle():
    tree = simple_tree(4)
    at_circle = make_plan(tree, [1])
    on_surface = make_plan(tree, [1], cut_distance_m=0.0)
    further = make_plan(tree, [1], cut_distance_m=0.01)
    b = tree.branch(1)
    np.testing.assert_allclose(at_circle.cuts[0]["cut_point_m"], b.circles.centers[0], atol=1e-6)
    np.testing.assert_allclose(at_circle.cuts[0]["cut_normal"], b.cylinder.axis, atol=1e-6)
    p = np.array(on_surface.cuts[0]["cut_point_m"])
    trunk_r = 0.03 - 0.01 * p[2]  # trunk radius 0.03 -> 0.015 over z 0..1.5
    assert np.hypot(p[0], p[1]) == pytest.approx(trunk_r, abs=2e-4)  # the axis leaves the trunk here
    q = np.array(further.cuts[0]["cut_point_m"])
    assert np.linalg.norm(q - p) == pytest.approx(0.01, abs=1e-6)
    approach = np.array(at_circle.cuts[0]["approach"])
    assert approach[2] == 0 and np.linalg.norm(approach) == pytest.approx(1)
    assert approach @ np.array([*b.circles.centers[0][:2], 0]) < 0  # moving inward, toward the cut point


def test_frame_carries_sensor_to_tree():
    base = simple_tree(2)
    s2t = np.eye(4)
    s2t[:3, 3] = [1, 2, 3]
    tree = Tree(base.name, base.trunk, base.branches, truth=GroundTruth(sensor_to_tree=s2t))
    frame = make_plan(tree, [0]).frame
    assert frame["sensor_to_tree"][0][3] == 1 and frame["units"] == "m"
    assert make_plan(base, []).frame["sensor_to_tree"] is None


def test_csv_rows(tmp_path):
    tree = simple_tree(3)
    plan = make_plan(tree, [0, 2])
    rows = list(csv.DictReader(io.StringIO(plan_to_csv(plan))))
    assert [int(r["branch"]) for r in rows] == [0, 2]
    assert float(rows[1]["diameter_cm"]) == pytest.approx(1.6)
    write_plan(plan, tmp_path / "p.csv")
    assert (tmp_path / "p.csv").read_text().startswith("branch,diameter_cm")


@pytest.mark.parametrize("mutate, message", [
    (lambda d: d.pop("cuts"), "'cuts' is a required property"),
    (lambda d: d["cuts"][0].update(cut_point_m=[1, 2]), "cuts/0/cut_point_m"),
    (lambda d: d.update(format="other"), "format"),
])
def test_invalid_plans_are_refused(tmp_path, mutate, message):
    data = make_plan(simple_tree(3), [1]).to_dict()
    mutate(data)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    with pytest.raises(PrunevisError, match=message):
        read_plan(path)
    path.write_text("{")
    with pytest.raises(PrunevisError, match="invalid JSON"):
        read_plan(path)


def test_plan_for_another_tree_is_refused():
    plan = make_plan(simple_tree(3), [2])
    other = PruningSession(simple_tree(3, trunk_radius=0.03))
    with pytest.raises(PruningError, match="no branch|unknown"):
        apply_plan(PruningSession(simple_tree(2)), plan)
    thin = make_plan(simple_tree(3), [2]).to_dict()
    thin["cuts"][0]["diameter_cm"] = 9.0
    from prunevis.pruning.plan import plan_from_dict

    with pytest.raises(PruningError, match="does not fit"):
        apply_plan(other, plan_from_dict(thin))


def test_schema_is_published():
    schema = plan_schema()
    assert "cuts" in schema["required"]


def _one_branch_tree(start, direction):
    """simple_tree's vertical trunk (radius 0.03 -> 0.015 over z 0..1.5) with one straight branch."""
    from prunevis.model import Branch, Cylinder, StackedCircles

    d = np.asarray(direction, float) / np.linalg.norm(direction)
    circles = StackedCircles(np.asarray(start, float) + np.linspace(0, 0.4, 5)[:, None] * d, np.full(5, 0.01))
    return Tree("one", simple_tree().trunk, (Branch(0, circles, Cylinder(np.asarray(start, float), d, 0.01, 0.2)),))


def test_an_axis_that_never_leaves_the_trunk_surface_is_cut_at_the_first_circle():
    # the axis runs along +x 6 cm beside the centre line (trunk radius 1.8 cm there): it never meets the trunk
    beside = _one_branch_tree([0.0, 0.06, 1.2], [1, 0, 0])
    # a vertical shoot standing 6 cm off the trunk: its axis runs along the trunk
    along = _one_branch_tree([0.06, 0.0, 1.0], [0, 0, 1])
    for tree in (beside, along):
        first = tree.branch(0).circles.centers[0]
        for distance in (None, 0.0, 0.05):
            cut = make_plan(tree, [0], cut_distance_m=distance).cuts[0]
            np.testing.assert_allclose(cut["cut_point_m"], first, atol=1e-6)
    # a branch that does leave it is cut that far beyond the surface, not beyond the first circle
    through = _one_branch_tree([0.0431, 0.0, 1.0], [1, 0, 0])  # surface at x = 0.02, first circle 2.31 cm out
    cut = make_plan(through, [0], cut_distance_m=0.05).cuts[0]
    np.testing.assert_allclose(cut["cut_point_m"], [0.07, 0.0, 1.0], atol=1e-6)


@pytest.mark.parametrize("tilt_deg", [0.0, 1.0, 3.0, 4.9])
@pytest.mark.parametrize("tilt_azimuth_deg", [0.0, 90.0, 180.0, 270.0])
def test_approach_of_a_steep_branch_is_radial_and_does_not_swing(tilt_deg, tilt_azimuth_deg):
    # near-vertical shoots 6 cm out on +y, leaning a little in any direction: the tool comes in along -y
    t, a = np.radians(tilt_deg), np.radians(tilt_azimuth_deg)
    tree = _one_branch_tree([0.0, 0.06, 1.0], [np.sin(t) * np.cos(a), np.sin(t) * np.sin(a), np.cos(t)])
    approach = np.array(make_plan(tree, [0]).cuts[0]["approach"])
    np.testing.assert_allclose(approach, [0.0, -1.0, 0.0], atol=1e-6)


def test_approach_follows_the_branch_axis_and_falls_back_to_minus_x():
    # 30 deg above horizontal toward azimuth 60 deg, from a point on the far side: still along the axis
    a = np.radians(60.0)
    n = np.array([np.cos(a) * np.cos(np.radians(30)), np.sin(a) * np.cos(np.radians(30)), np.sin(np.radians(30))])
    tree = _one_branch_tree(np.array([0.0, 0.0, 1.0]) + 0.05 * n, n)
    approach = np.array(make_plan(tree, [0]).cuts[0]["approach"])
    np.testing.assert_allclose(approach, [-np.cos(a), -np.sin(a), 0.0], atol=1e-6)
    # straight up from 2 mm off the centre line: no horizontal axis, no radial direction worth the name
    up = _one_branch_tree([0.0, 0.002, 1.0], [0, 0, 1])
    np.testing.assert_allclose(make_plan(up, [0]).cuts[0]["approach"], [-1.0, 0.0, 0.0], atol=1e-9)


@pytest.mark.parametrize("offset", [(0.0005, 0.0), (-0.0005, 0.0), (0.0, 0.0005), (0.0003, -0.0004)])
def test_approach_of_a_cut_point_almost_above_the_union_follows_the_axis(offset):
    # 8 deg from vertical, leaning toward +x, its first circle within 0.5 mm of the centre line: the union is
    # the nearest centre-line point, right below the cut point; the approach still comes from the axis
    t = np.radians(8.0)
    tree = _one_branch_tree([offset[0], offset[1], 1.0], [np.sin(t), 0.0, np.cos(t)])
    cut = make_plan(tree, [0]).cuts[0]
    assert np.hypot(*(np.array(cut["cut_point_m"][:2]))) < 1e-3
    np.testing.assert_allclose(cut["approach"], [-1.0, 0.0, 0.0], atol=1e-6)
