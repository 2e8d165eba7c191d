"""``prunevis synth OUT --from TREE``: a tree that prunevis reads as the scene of a simulated capture, with
the truth the engine measures on it."""

from __future__ import annotations

import json

import numpy as np
import pytest
from PIL import Image

from prunevis.cli import main
from prunevis.evaluate.align import translate_tree
from prunevis.evaluate.metrics import evaluate
from prunevis.model import load_tree, write_tree_dir
from prunevis.model.tree import MEASURE_OFFSET_M, Branch, StackedCircles, Tree, Trunk
from prunevis.pruning.measure import measure_tree
from prunevis.synth.from_tree import check_in_view, scene_tree
from prunevis.synth.tree import generate_tree

from ..conftest import real_path

UTM = np.array([512_345.6, 5_123_456.7, 231.0])  # a tree in map coordinates, far from the origin
TRUNK_R0, TRUNK_TAPER = 0.035, 0.01  # trunk radius (m) at the ground, loss per metre of height


def skeleton_tree(n: int = 5, angles_deg: tuple[float, ...] = (40.0, 60.0, 75.0, 90.0, 110.0)) -> Tree:
    """A skeleton model as QSM tools give it: straight tapering branches whose circles start on the trunk's
    axis, no cylinders, no meshes; in map coordinates (ground at UTM z)."""
    z = np.linspace(0.0, 2.0, 41)
    trunk = StackedCircles(np.column_stack([np.zeros_like(z), np.zeros_like(z), z]) + UTM,
                           TRUNK_R0 - TRUNK_TAPER * z)
    branches = []
    for i in range(n):
        az, tilt = 2.4 * i, np.radians(angles_deg[i])
        d = np.array([np.sin(tilt) * np.cos(az), np.sin(tilt) * np.sin(az), np.cos(tilt)])
        s = np.linspace(0.0, 0.6, 21)[:, None]
        centres = UTM + [0.0, 0.0, 0.5 + 0.25 * i] + s * d
        branches.append(Branch(10 + i, StackedCircles(centres, 0.012 - 0.01 * s[:, 0])))
    return Tree("skeleton", Trunk(trunk), branches, ground_z=float(UTM[2]))


def test_first_circles_sit_at_the_measure_point_and_truth_is_the_engines() -> None:
    source = skeleton_tree()
    tree = scene_tree(source)
    assert np.allclose(tree.trunk.circles.centers[0], 0.0) and tree.ground_z == 0.0  # placed at the origin
    m = measure_tree(tree)
    for k, b in enumerate(tree.branches):
        tilt = np.radians((40.0, 60.0, 75.0, 90.0, 110.0)[k])
        union_z = 0.5 + 0.25 * k
        assert m.branches[b.id].union_height == pytest.approx(union_z, abs=1e-9)
        assert m.branches[b.id].angle == pytest.approx(tilt, abs=1e-9)
        # 2.5 cm along the axis beyond the trunk's surface (a cylinder of the trunk's radius at the union)
        along = (TRUNK_R0 - TRUNK_TAPER * union_z) / np.sin(tilt) + MEASURE_OFFSET_M
        assert np.linalg.norm(b.circles.centers[0] - m.branches[b.id].union_point) == pytest.approx(along, abs=1e-9)
        assert b.diameter == pytest.approx(2 * (0.012 - 0.01 * along), abs=1e-9)
        assert b.cylinder is not None and b.mesh is not None
        # the mesh reaches into the trunk, so the scanned branch meets the trunk's surface
        assert np.min(np.linalg.norm(b.mesh.vertices[:, :2], axis=1)) < TRUNK_R0 - TRUNK_TAPER * union_z
        truth = tree.truth.branches[b.id]
        assert (truth.diameter, truth.union_height, truth.angle) == (
            m.branches[b.id].diameter, m.branches[b.id].union_height, m.branches[b.id].angle)
    assert tree.truth.trunk_diameter_30cm == m.trunk_diameter_30cm


def test_the_same_tree_anywhere_gives_the_same_truth() -> None:
    a = scene_tree(skeleton_tree())
    b = scene_tree(translate_tree(skeleton_tree(), np.array([-3e5, 2e6, -200.0])))
    assert a.truth.trunk_diameter_30cm == pytest.approx(b.truth.trunk_diameter_30cm, abs=1e-9)
    for bid, ta in a.truth.branches.items():
        tb = b.truth.branches[bid]
        assert ta.diameter == pytest.approx(tb.diameter, abs=1e-7)
        assert ta.angle == pytest.approx(tb.angle, abs=1e-7)
        assert ta.union_height == pytest.approx(tb.union_height, abs=1e-7)


def test_a_generated_tree_keeps_its_own_truth() -> None:
    source = generate_tree(5, n_branches=8, height_m=1.6, sides=8)
    tree = scene_tree(translate_tree(source, UTM))
    for bid, want in source.truth.branches.items():
        got = tree.truth.branches[bid]
        assert got.diameter == pytest.approx(want.diameter, abs=1e-7)
        assert got.union_height == pytest.approx(want.union_height, abs=1e-6)
        assert got.angle == pytest.approx(want.angle, abs=1e-6)


def test_cli_writes_tree_truth_and_a_seeded_capture(tmp_path, capsys) -> None:
    src = write_tree_dir(skeleton_tree(), tmp_path / "src")
    runs = {}
    for name, seed in (("a", 4), ("b", 4), ("c", 5)):
        assert main(["synth", str(tmp_path / name), "--from", str(src), "--seed", str(seed), "--views", "front"]) == 0
        runs[name] = (tmp_path / name / "capture" / "front" / "depth.png").read_bytes()
    assert runs["a"] == runs["b"] != runs["c"]  # the seed is the sensor noise's
    meta = json.loads((tmp_path / "a" / "capture" / "capture.json").read_text())
    assert meta["seed"] == 4 and meta["views"] == ["front"]
    # the tree, given in map coordinates, stands in front of the camera: trunk and every branch are seen
    parts = np.asarray(Image.open(tmp_path / "a" / "capture" / "front" / "labels.png")).reshape(-1, 3)
    assert len({tuple(c) for c in parts[parts.sum(axis=1) > 0]}) == 1 + 5
    out = load_tree(tmp_path / "a")
    assert "--from" in out.source and out.truth is not None
    m = measure_tree(out)  # what the engine measures on the written tree is its truth.json
    truth = json.loads((tmp_path / "a" / "truth.json").read_text())
    assert truth["trunk_diameter_30cm_m"] == pytest.approx(m.trunk_diameter_30cm, abs=1e-12)
    for entry in truth["branches"]:
        got = m.branches[entry["id"]]
        assert entry["diameter_m"] == pytest.approx(got.diameter, abs=1e-12)
        assert entry["union_height_m"] == pytest.approx(got.union_height, abs=1e-12)
        assert entry["angle_deg"] == pytest.approx(np.degrees(got.angle), abs=1e-9)
    perfect = evaluate(out, out).summary  # a perfect reconstruction measures its truth exactly
    assert perfect["recall"] == 1.0 and perfect["diameter_abs_err_mm_median"] == pytest.approx(0.0, abs=1e-9)
    assert perfect["angle_abs_err_deg_median"] == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize("flags", [["--branches", "12"], ["--height", "2"], ["--branches", "3", "--height", "2"]])
def test_shape_flags_with_from_are_one_line_errors(tmp_path, capsys, flags) -> None:
    src = write_tree_dir(skeleton_tree(), tmp_path / "src")
    assert main(["synth", str(tmp_path / "out"), "--from", str(src), "--seed", "1", *flags]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--from" in err and flags[0] in err
    assert not (tmp_path / "out").exists()


def test_bad_source_and_too_large_trees_are_one_line_errors(tmp_path, capsys) -> None:
    assert main(["synth", str(tmp_path / "out"), "--from", str(tmp_path / "missing"), "--seed", "1"]) == 2
    assert "missing" in capsys.readouterr().err
    big = skeleton_tree()
    big = Tree("big", Trunk(StackedCircles(big.trunk.circles.centers * [1, 1, 3.0] - [0, 0, 2 * UTM[2]],
                                           big.trunk.circles.radii)), big.branches, big.ground_z)
    src = write_tree_dir(big, tmp_path / "big")
    assert main(["synth", str(tmp_path / "out"), "--from", str(src), "--seed", "1"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "too large" in err and "6.00 m tall" in err
    assert not (tmp_path / "out").exists()


def test_a_tree_without_branches_is_a_one_line_error(tmp_path, capsys) -> None:
    bare = skeleton_tree()
    src = write_tree_dir(Tree("bare", bare.trunk, (), bare.ground_z), tmp_path / "bare")
    assert main(["synth", str(tmp_path / "out"), "--from", str(src), "--seed", "1"]) == 2
    assert "no primary branches" in capsys.readouterr().err and not (tmp_path / "out").exists()


def test_real_treeqsm_tree_is_too_large_for_the_sensor(capsys, tmp_path) -> None:
    path = real_path("qsm", "Tree_1_TreeQSM.txt")  # a 22 m tree: no Kinect sees it whole
    assert main(["synth", str(tmp_path / "out"), "--from", str(path), "--seed", "1"]) == 2
    assert "too large for the simulated Kinect v2" in capsys.readouterr().err


def test_real_treeviz_tree_measures_its_truth(tmp_path) -> None:
    tree = scene_tree(load_tree(real_path("treeviz", "tree4")))
    m = measure_tree(tree)
    assert np.allclose(tree.trunk.circles.centers[0, :2], 0.0) and tree.ground_z == 0.0
    assert {bid: t.diameter for bid, t in tree.truth.branches.items()} == {
        bid: b.diameter for bid, b in m.branches.items()}
    summary = evaluate(tree, tree).summary
    assert summary["recall"] == 1.0 and summary["within_5mm_fraction"] == 1.0


@pytest.mark.parametrize("name", ["tree1.json", "tree5.json"])
def test_real_appleqsm_trees_fit_the_sensor_and_measure_their_truth(name) -> None:
    source = load_tree(real_path("apple-qsm-trees", name))  # 45 and 28 primaries, about 3 m tall
    tree = scene_tree(source)
    check_in_view(tree)
    assert np.allclose(tree.trunk.circles.centers[0, :2], 0.0) and tree.ground_z == 0.0
    assert len(tree.branches) == len(source.branches) and all(b.mesh is not None for b in tree.branches)
    m = measure_tree(tree)
    a = m.arrays
    # the first circles lie 2.5 cm along their axes beyond the trunk's surface: within 1 mm, but where the
    # union jumps between two segments of the trunk's kinked centre line as the cut moves (the closer kept)
    along = np.einsum("ij,ij->i", a.first_center - a.union_point, a.direction)
    miss = np.abs(along - 0.5 * a.trunk_diameter_at_union / np.sin(a.angle) - MEASURE_OFFSET_M)
    assert np.mean(miss <= 0.001) >= 0.95 and miss.max() < 0.01
    summary = evaluate(tree, tree).summary
    assert summary["recall"] == 1.0 and summary["within_5mm_fraction"] == 1.0
    assert summary["diameter_abs_err_mm_median"] == 0.0
