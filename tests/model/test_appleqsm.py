"""AppleQSM JSON: the five real apple trees in shared/real/apple-qsm-trees and hand-made files."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from prunevis.errors import TreeFormatError
from prunevis.model import load_tree
from prunevis.model.layouts import detect_layout
from prunevis.pruning.measure import measure_tree

from ..conftest import real_path


def _doc(shift=(0.0, 0.0, 0.0)) -> dict:
    """A vertical trunk (radius 3 cm, 1 m) and two branches leaving its centre line along +x and +y."""
    s = np.asarray(shift)
    trunk = [list(np.array([0, 0, z]) + s) for z in np.linspace(0, 100, 11)]
    b1 = [list(np.array([x, 0, 40]) + s) for x in np.arange(0, 31, 2.0)]
    b2 = [list(np.array([0, y, 70]) + s) for y in np.arange(0, 21, 4.0)]
    return {"trunk_radius": 3.0, "trunk_points": trunk, "branch_points": [b1, b2],
            "branch_points_radius": [list(np.linspace(1.5, 0.5, len(b1))), [1.0] * len(b2)],
            "branch_angle": [90.0, 90.0]}


def _write(tmp_path: Path, doc: dict, name: str = "apple.json") -> Path:
    path = tmp_path / name
    path.write_text(json.dumps(doc))
    return path


def test_hand_made_tree_measures_2_5_cm_from_the_trunk_surface(tmp_path):
    tree = load_tree(_write(tmp_path, _doc()))
    assert detect_layout(tmp_path / "apple.json").name == "appleqsm"
    assert tree.branch_ids == [1, 2]
    np.testing.assert_allclose(tree.trunk.circles.radii, 0.03)
    b1 = tree.branch(1)
    # 3 cm trunk radius + 2.5 cm from the first point (on the centre line); radius linear along the points
    np.testing.assert_allclose(b1.circles.centers[0], [0.055, 0, 0.40], atol=1e-12)
    assert b1.diameter == pytest.approx(2 * 0.01 * (1.5 - 5.5 / 30))
    np.testing.assert_allclose(b1.circles.centers[1:, 0], np.arange(0.06, 0.31, 0.02), atol=1e-12)
    m = measure_tree(tree)
    assert m.trunk_diameter_30cm == pytest.approx(0.06)
    np.testing.assert_allclose(m.arrays.union_point[0], [0, 0, 0.40], atol=1e-12)
    np.testing.assert_allclose(np.degrees(m.arrays.angle), [90, 90])


def test_moved_tree_measures_the_same(tmp_path):
    a = measure_tree(load_tree(_write(tmp_path, _doc(), "a.json")))
    b = measure_tree(load_tree(_write(tmp_path, _doc((120.0, -40.0, 7.5)), "b.json")))
    np.testing.assert_allclose(a.arrays.diameter, b.arrays.diameter, atol=1e-12)
    np.testing.assert_allclose(a.arrays.union_height, b.arrays.union_height, atol=1e-9)
    np.testing.assert_allclose(a.arrays.angle, b.arrays.angle, atol=1e-9)


@pytest.mark.parametrize("n", [1, 2, 3, 4, 5])
def test_real_apple_trees_open(n):
    path = real_path("apple-qsm-trees", f"tree{n}.json")
    doc = json.loads(path.read_text())
    tree = load_tree(path)
    assert len(tree.branches) == len(doc["branch_points"])
    m = measure_tree(tree)
    assert m.trunk_diameter_30cm == pytest.approx(2 * doc["trunk_radius"] / 100, rel=1e-12)
    for b, points, radii in zip(tree.branches, doc["branch_points"], doc["branch_points_radius"], strict=True):
        pts = np.asarray(points) / 100
        arc = np.concatenate([[0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
        target = min(doc["trunk_radius"] / 100 + 0.025, arc[-1])
        k = int(np.searchsorted(arc, target, side="right")) - 1
        k = min(k, len(pts) - 2)
        # the measured circle lies on the skeleton, trunk radius + 2.5 cm along it, radius within the points'
        expected = pts[k] + (pts[k + 1] - pts[k]) * (target - arc[k]) / (arc[k + 1] - arc[k])
        np.testing.assert_allclose(b.circles.centers[0], expected, atol=1e-9)
        assert min(radii) / 100 - 1e-12 <= b.diameter / 2 <= max(radii) / 100 + 1e-12
    assert (m.arrays.union_height > 0).all() and (m.arrays.union_height < 3.5).all()


def test_real_tree_through_info_json(capsys):
    from prunevis.cli import main

    path = real_path("apple-qsm-trees", "tree1.json")
    assert main(["info", str(path), "--json", "-"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert len(doc["branches"]) == 45
    assert doc["trunk"]["diameter_cm"] == pytest.approx(2 * 2.925211865, abs=1e-4)
    assert doc["metadata"]["format"] == "AppleQSM JSON"


@pytest.mark.parametrize(("edit", "reason"), [
    (lambda d: d.pop("trunk_points"), "missing AppleQSM field(s) trunk_points"),
    (lambda d: d.update(trunk_radius=-1), "trunk_radius must be a positive number"),
    (lambda d: d.update(trunk_radius="3"), "trunk_radius must be a positive number"),
    (lambda d: d["branch_points_radius"][1].pop(), "branch_points_radius[1]: expected 6 numbers"),
    (lambda d: d["branch_points_radius"][0].__setitem__(3, 0.0), "branch_points_radius[0][3] must be a positive"),
    (lambda d: d["branch_points"][1].__setitem__(2, [1, 2]), "branch_points[1][2]: expected [x, y, z]"),
    (lambda d: d["trunk_points"].__setitem__(0, [0, 0, True]), "trunk_points[0]: expected [x, y, z]"),
    (lambda d: d["branch_points"].pop(), "must be lists of the same length"),
    (lambda d: d.update(trunk_points=[[0, 0, 0]] * 3), "trunk_points: all points coincide"),
])
def test_bad_files_name_the_file_and_field(tmp_path, edit, reason):
    doc = _doc()
    edit(doc)
    path = _write(tmp_path, doc)
    with pytest.raises(TreeFormatError) as err:
        load_tree(path)
    assert reason in str(err.value) and str(path) in str(err.value)


def test_broken_json_names_the_line_and_other_json_is_not_a_tree(tmp_path):
    path = tmp_path / "apple.json"
    path.write_text('{"trunk_radius": 3,\n "trunk_points": [[0, 0, 0],\n')
    with pytest.raises(TreeFormatError, match=r"apple.json:3: invalid JSON"):
        load_tree(path)
    other = _write(tmp_path, {"width": 640, "height": 480}, "intrinsics.json")
    with pytest.raises(TreeFormatError, match="not a tree"):
        load_tree(other)
