"""The route end to end: a synthetic binary image of known branches, a synthetic stereo pair, the real frame."""

from __future__ import annotations

import json

import numpy as np
import pytest

from prunevis.cli import main
from prunevis.errors import PrunevisError
from prunevis.model import Branch, StackedCircles, Tree, Trunk, read_tree_dir
from prunevis.stereo.camera import Camera
from prunevis.stereo.pipeline import process
from prunevis.stereo.treebuild import build_tree
from tests.conftest import real_path, simple_tree

CAMERA = Camera(500.0, 500.0, 150.0, 100.0, 300, 200)
Z = 2.0


def _known_branches() -> tuple[np.ndarray, dict]:
    """A 200 x 300 mask: an upright trunk (radius 8.5 px) with a diagonal branch (3.3 px along its slanted
    edge) and, apart, a vertical shoot (4.5 px)."""
    rows, cols = np.mgrid[0:200, 0:300].astype(float)
    trunk = (np.abs(cols - 100) <= 8) & (rows >= 15) & (rows <= 192)
    d = np.array([-1.0, 1.0]) / np.sqrt(2)  # up and right from (120, 100)
    along = (rows - 120) * d[0] + (cols - 100) * d[1]
    across = np.abs((rows - 120) * d[1] - (cols - 100) * d[0])
    branch = (across <= 3.0) & (along >= 0) & (along <= 110)
    shoot = (np.abs(cols - 250) <= 4) & (rows >= 100) & (rows <= 160)
    return trunk | branch | shoot, {"trunk": 8.5, "branch": 3.3, "shoot": 4.5}


def test_known_branches_give_back_their_segments_and_radii() -> None:
    mask, radius_px = _known_branches()
    result = process(mask, np.full(mask.shape, Z), CAMERA)
    assert result.junctions > 0 and len(result.pieces) == 4
    found = {}
    for p in result.pieces:
        pix = p.piece.pixels
        if (np.abs(pix[:, 1] - 250) <= 1).all():
            name = "shoot"
        elif (np.abs(pix[:, 1] - 100) <= 1).all():
            name = "trunk"
        else:
            name = "branch"
        found.setdefault(name, []).append(p)
        expected = radius_px[name] * (Z + 0.0) / CAMERA.focal
        np.testing.assert_allclose(p.key_radii, expected, rtol=0.12)
        assert len(p.key_index) == 2  # straight pieces: one segment each
        assert p.deviation_px <= 1.5
        # key points on the axis: depth = surface depth + radius, and back-projected
        np.testing.assert_allclose(p.key_points[:, 2], Z + p.key_radii, atol=1e-9)
    assert sorted((k, len(v)) for k, v in found.items()) == [("branch", 1), ("shoot", 1), ("trunk", 2)]
    shoot = found["shoot"][0].key_points
    # within a pixel (skeletonize may run one pixel off the centre of a bar)
    np.testing.assert_allclose(shoot[:, 0], (250 - 150) * shoot[:, 2] / 500.0, atol=1.01 * Z / 500.0)
    assert abs(abs(shoot[0, 1] - shoot[1, 1]) - 60 * Z / 500) < 10 * Z / 500  # thinning eats about a radius
    branch = found["branch"][0].key_points
    direction = (branch[1] - branch[0]) / np.linalg.norm(branch[1] - branch[0])
    assert abs(abs(direction[0]) - abs(direction[1])) < 0.05 and abs(direction[2]) < 0.05
    report = result.report()
    assert report["key_points"] == 8 and report["centre_line_px"] > 20 * report["key_points"]
    assert report["max_deviation_px"] <= 1.5


def test_tree_and_obstacles_from_known_branches(tmp_path) -> None:
    mask, _ = _known_branches()
    result = process(mask, np.full(mask.shape, Z), CAMERA)
    tree, obstacles, mapping = build_tree(result, "known", 12)
    assert len(mapping["trunk_pieces"]) == 2  # the trunk path runs through the junction: both halves on it
    assert len(tree.branches) == 1 and len(mapping["secondary_pieces"]) == 1
    # the trunk path: bottom to top, straight through the junction, radius 8.5 px
    t = tree.trunk.circles
    assert 2 <= len(t) <= 5 and (np.diff(t.centers[:, 2]) > 0).all()
    assert t.centers[-1, 2] - t.centers[0, 2] == pytest.approx(170 * Z / 500, abs=12 * Z / 500)
    # on the column; the skeleton kinks by a few pixels towards the branch at the junction
    np.testing.assert_allclose(t.centers[:, 0], (100 - 150) * (Z + t.radii) / 500, atol=4 * Z / 500)
    np.testing.assert_allclose(t.radii, 8.5 * Z / 500, rtol=0.12)
    trunk_segments = sum(len(result.pieces[i].key_index) - 1 for i in mapping["trunk_pieces"])
    assert len(obstacles) == result.segments - trunk_segments + len(t) - 1
    # the branch starts at the limb: its first circle is the one nearest the trunk
    first, last = tree.branches[0].circles.centers[[0, -1]]
    assert first[2] < last[2]  # image up is +z
    # every key point is inside (or on) its own module: clearance 0
    dist, _ = obstacles.point_clearance(np.concatenate([obstacles.p0, obstacles.p1]))
    assert (dist < 1e-9).all()


def test_nothing_found_is_an_error() -> None:
    with pytest.raises(PrunevisError, match="no branch pixels"):
        process(np.zeros((50, 50), bool), np.ones((50, 50)), CAMERA)


def test_synthetic_pair_runs_through_the_binocular_route(tmp_path, capsys) -> None:
    from PIL import Image

    from prunevis.synth.stereo_pair import write_stereo_pair

    tree = simple_tree()
    pair = write_stereo_pair(tree, tmp_path / "pair", seed=1, size=(320, 480))
    calib = json.loads((pair / "calib.json").read_text())
    assert calib["baseline_m"] == 0.12 and np.asarray(calib["camera_to_tree"]).shape == (4, 4)
    left, right = (np.asarray(Image.open(pair / n)) for n in ("left.png", "right.png"))
    assert left.shape == (480, 320, 3) and not np.array_equal(left, right)
    out = tmp_path / "out"
    arm = tmp_path / "arm.txt"
    arm.write_text("# across the trunk at 30 cm\n-0.5 0 0.3\n0.5 0 0.3\n0.5 0.3 0.3\n")
    code = main(["stereo", "--left", str(pair / "left.png"), "--right", str(pair / "right.png"),
                 "--calib", str(pair / "calib.json"), "--out", str(out), "--sides", "8", "--arm-path", str(arm)])
    assert code == 0
    printed = capsys.readouterr().out
    assert "centre-line pixels ->" in printed and "HITS a branch" in printed
    arm.write_text("-0.5 -0.6 0.3\n0.5 -0.6 0.3\n")  # 60 cm in front of the trunk
    main(["stereo", "--left", str(pair / "left.png"), "--right", str(pair / "right.png"),
          "--calib", str(pair / "calib.json"), "--out", str(out), "--arm-path", str(arm)])
    assert "is clear" in capsys.readouterr().out
    got = read_tree_dir(out)
    report = json.loads((out / "stereo_report.json").read_text())
    truth_mask = np.asarray(Image.open(pair / "truth" / "mask_left.png")) > 0
    assert report["mask_px"] == pytest.approx(truth_mask.sum(), rel=0.15)
    # the trunk: radius 3 cm at the base tapering to 1.5 cm; found within tolerance, in the tree's frame
    t = got.trunk.circles
    assert 0.01 < np.median(t.radii) < 0.035
    assert np.abs(t.centers[:, :2]).max() < 0.06 and t.centers[:, 2].max() - t.centers[:, 2].min() > 0.8
    assert (out / "obstacles" / "obstacles.json").is_file() and (out / "centre_line.png").is_file()


def _planar_tree() -> Tree:
    """A trunk (radius 3 -> 1.5 cm, 1.5 m) with two branches in the camera's view plane (x-z), 1.2 cm
    radius tapering to 0.6 cm, 0.6 m long, rising at 30 degrees to the left and right."""
    z = np.linspace(0.0, 1.5, 16)
    trunk = Trunk(StackedCircles(np.column_stack([0 * z, 0 * z, z]), np.linspace(0.03, 0.015, 16)))
    branches = []
    for i, (side, height) in enumerate(((1.0, 0.6), (-1.0, 0.95))):
        d = np.array([side * np.cos(np.radians(30)), 0.0, np.sin(np.radians(30))])
        start = np.array([0, 0, height]) + d * 0.03
        t = np.linspace(0, 0.6, 7)[:, None]
        branches.append(Branch(i, StackedCircles(start + t * d, np.linspace(0.012, 0.006, 7))))
    return Tree("planar", trunk, branches)


def test_synthetic_pair_gives_back_branches_and_diameters(tmp_path) -> None:
    from prunevis.synth.stereo_pair import write_stereo_pair

    truth = _planar_tree()
    pair = write_stereo_pair(truth, tmp_path / "pair", seed=3, size=(360, 480))
    out = tmp_path / "out"
    assert main(["stereo", "--left", str(pair / "left.png"), "--right", str(pair / "right.png"),
                 "--calib", str(pair / "calib.json"), "--out", str(out)]) == 0
    got = read_tree_dir(out)
    assert len(got.branches) == 2
    for found, true in zip(got.branches, truth.branches):  # ids by union height, as the truth's
        first = found.circles.centers[0]
        assert first[0] * true.circles.centers[1, 0] > 0  # same side
        assert abs(first[2] - true.circles.centers[0, 2]) < 0.08  # union height within 8 cm
        # the first circle sits at the trunk's surface: compare with the truth's radius there
        true_r = np.interp(np.linalg.norm(first[[0, 2]] - true.circles.centers[0, [0, 2]]),
                           np.linspace(0, 0.6, 7), true.circles.radii)
        assert found.circles.radii[0] == pytest.approx(true_r, rel=0.35)
        length = np.linalg.norm(np.diff(found.circles.centers, axis=0), axis=1).sum()
        assert 0.35 < length < 0.75
    t = got.trunk.circles
    assert t.centers[:, 2].max() > 1.3 and np.median(t.radii) == pytest.approx(0.022, rel=0.35)


def test_real_rgbd_frame_runs_through(tmp_path) -> None:
    root = real_path("datr-apple")
    out = tmp_path / "real"
    code = main(["stereo", "--color", str(root / "frame_00001_color.png"), "--depth",
                 str(root / "frame_00001_depth_mm.png"), "--intrinsics", str(root / "frame_00001_intrinsics.json"),
                 "--out", str(out)])
    assert code == 0
    report = json.loads((out / "stereo_report.json").read_text())
    assert report["key_points"] < report["centre_line_px"] / 5
    assert report["max_deviation_px"] <= 1.5 + 1e-9
    tree = read_tree_dir(out)
    assert len(tree.branches) >= 1
    assert 0.005 < float(np.median(tree.trunk.circles.radii)) < 0.06  # a young apple trunk


def test_cli_refuses_mixed_inputs(tmp_path, capsys) -> None:
    code = main(["stereo", "--left", "a.png", "--color", "b.png", "--out", str(tmp_path / "x")])
    assert code == 2 and "either --left" in capsys.readouterr().err


def test_nearest_depth_gives_fill_depths_values_pixel_by_pixel():
    from prunevis.stereo.depth import NearestDepth, fill_depth

    rng = np.random.default_rng(7)
    mask = rng.random((40, 50)) < 0.6
    depth = np.where(rng.random((40, 50)) < 0.3, rng.uniform(1.0, 2.0, (40, 50)), np.nan)
    filled, nearest = fill_depth(depth, mask), NearestDepth(depth, mask)
    for row, col in rng.integers(0, (40, 50), size=(200, 2)):
        assert np.array_equal(nearest[row, col], filled[row, col], equal_nan=True)
    assert np.isnan(filled[~mask]).all() and np.isfinite(filled[mask]).all()


def test_read_alpha_is_read_colors_mask(tmp_path):
    from PIL import Image

    from prunevis.stereo.camera import read_alpha, read_color

    rng = np.random.default_rng(10)
    rgba = rng.integers(0, 256, size=(6, 7, 4), dtype=np.uint8)
    Image.fromarray(rgba, "RGBA").save(tmp_path / "a.png")
    Image.fromarray(rgba[..., :3], "RGB").save(tmp_path / "b.png")
    rgb, alpha = read_color(tmp_path / "a.png")
    assert np.array_equal(read_alpha(tmp_path / "a.png"), alpha) and np.array_equal(alpha, rgba[..., 3] > 127)
    assert np.array_equal(rgb, rgba[..., :3]) and rgb.flags.c_contiguous
    assert read_alpha(tmp_path / "b.png") is None
