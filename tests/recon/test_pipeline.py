"""End to end: a synthetic tree seen by the simulated Kinect, reconstructed, compared with its truth;
and the real clouds run through."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from prunevis.cli import main
from prunevis.errors import PrunevisError
from prunevis.evaluate.match import match_trees
from prunevis.model import load_tree
from prunevis.recon.config import ReconConfig
from prunevis.recon.first_circle import trunk_exit
from prunevis.recon.pipeline import reconstruct, trunk_at_height
from prunevis.synth.kinect import write_capture
from tests.conftest import real_path


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory) -> tuple:
    from prunevis.synth.tree import generate_tree

    tree = generate_tree(5, n_branches=10, height_m=1.6)
    cap = write_capture(tree, tmp_path_factory.mktemp("cap") / "capture", ["front", "back"], seed=5)
    return tree, cap


def test_two_views_give_the_branches_and_their_diameters(synthetic) -> None:
    truth, cap = synthetic
    result = reconstruct(cap, ReconConfig(seed=1))
    tree = result.tree
    match = match_trees(tree, truth)
    assert match.recall >= 0.5, (match.recall, match.found_count)
    assert match.median_abs_diameter_error_m < 0.004
    assert np.degrees(match.median_axis_error_rad) < 10.0
    rc = tree.trunk.circles
    # each branch is measured where the truth is: its first circle 2.5 cm along its axis from the trunk surface
    offsets = [-trunk_exit(b.circles.centers[0], b.cylinder.axis, *trunk_at_height(rc.centers, rc.radii,
                                                                                    b.circles.centers[0, 2]))
               for b in tree.branches]
    assert np.median(offsets) == pytest.approx(0.025, abs=0.002) and min(offsets) > 0.015, offsets
    for b in tree.branches:  # ... while its mesh part still reaches back to the trunk surface
        point, axis, radius = trunk_at_height(rc.centers, rc.radii, b.circles.centers[0, 2])
        rel = b.mesh.vertices - point
        gap = np.linalg.norm(rel - np.outer(rel @ axis, axis), axis=1) - radius
        assert gap.min() < 0.003, (b.id, gap.min())
    d30 = 2 * np.interp(0.3, rc.centers[:, 2], rc.radii)
    assert abs(d30 - truth.truth.trunk_diameter_30cm) < 0.15 * truth.truth.trunk_diameter_30cm
    merge = result.provenance["merge"][0]
    assert merge["initial"] == "poses" and merge["residual_m"] < 0.01 and merge["overlap"] > 0.5
    assert np.allclose(merge["transform"], np.eye(4))  # exact poses are kept, not pulled off by the ICP
    again = reconstruct(cap, ReconConfig(seed=1)).tree  # seeded: the same run gives the same tree
    assert len(again.branches) == len(tree.branches)
    assert all(np.array_equal(a.circles.radii, b.circles.radii) for a, b in zip(again.branches, tree.branches))


def test_merge_without_poses_recovers_the_back_view(synthetic, tmp_path) -> None:
    _, cap = synthetic
    copy = tmp_path / "capture"
    shutil.copytree(cap, copy)
    poses = {v: np.array(json.loads((copy / v / "pose.json").read_text())["camera_to_world"])
             for v in ("front", "back")}
    for v in poses:
        (copy / v / "pose.json").unlink()
    result = reconstruct(copy, ReconConfig())
    merge = result.provenance["merge"][0]
    assert merge["initial"] == "skeleton"
    to0, to1 = (np.array(v["to_frame"]) for v in result.provenance["views"])
    est = np.linalg.inv(to0) @ np.array(merge["transform"]) @ to1
    err = np.linalg.inv(np.linalg.inv(poses["front"]) @ poses["back"]) @ est
    assert np.degrees(np.arccos(np.clip((np.trace(err[:3, :3]) - 1) / 2, -1, 1))) < 2.0
    assert np.linalg.norm(err[:3, 3]) < 0.04


def test_cli_writes_a_tree_directory_with_provenance(synthetic, tmp_path, capsys) -> None:
    _, cap = synthetic
    out = tmp_path / "tree"
    assert main(["reconstruct", str(cap), "--out", str(out), "--save-intermediate", "--seed", "2"]) == 0
    tree = load_tree(out)
    assert len(tree.branches) >= 3
    prov = json.loads((out / "reconstruction.json").read_text())
    assert prov["config"]["seed"] == 2 and set(prov["timings_s"]) == {"load", "clouds", "merge", "segment", "branches"}
    assert (out / "intermediate" / "merged.ply").is_file()
    assert "[5/5] branches" in capsys.readouterr().err
    assert main(["reconstruct", str(tmp_path / "missing"), "--out", str(out)]) == 2


def test_a_single_view_and_an_empty_scene(synthetic, tmp_path) -> None:
    _, cap = synthetic
    one = tmp_path / "one"
    shutil.copytree(cap / "front", one / "front")
    tree = reconstruct(one).tree
    assert len(tree.trunk.circles) > 10
    empty = tmp_path / "empty.xyz"
    empty.write_text("0 0 0\n0 0 0.001\n")
    with pytest.raises(PrunevisError):
        reconstruct(empty)


def test_real_treeviz_layer_slices_run_through() -> None:
    folder = real_path("treeviz", "tree1", "BranchCircles", "layers8")
    result = reconstruct(folder)
    circles = result.tree.trunk.circles
    assert result.provenance["slice_spacing_m"] == pytest.approx(0.03, abs=1e-3)
    assert len(circles) >= 6
    published = [float(Path(folder, f"paralayer_{k}.txt").read_text().split()[2]) for k in range(4)]
    assert abs(np.median(circles.radii[:4]) - np.median(published)) < 0.003


def test_real_datr_cloud_runs_through(tmp_path) -> None:
    cloud = real_path("datr-apple", "frame_00001_points.ply")
    assert main(["reconstruct", str(cloud), "--units", "mm", "--up", "-y", "--out", str(tmp_path / "datr")]) == 0
    tree = load_tree(tmp_path / "datr")
    assert 0.02 < tree.trunk.circles.radii[0] < 0.1 and len(tree.branches) >= 1


def test_icp_corrects_a_wrong_back_pose(synthetic, tmp_path) -> None:
    _, cap = synthetic
    copy = tmp_path / "capture"
    shutil.copytree(cap, copy)
    path = copy / "back" / "pose.json"
    pose = np.array(json.loads(path.read_text())["camera_to_world"])
    error = np.eye(4)
    c, s = np.cos(np.radians(4.0)), np.sin(np.radians(4.0))
    error[:3, :3] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    error[:3, 3] = [0.03, -0.02, 0.0]
    path.write_text(json.dumps({"camera_to_world": (error @ pose).tolist()}))
    merge = reconstruct(copy).provenance["merge"][0]
    left = np.array(merge["transform"]) @ error  # identity when the error is undone
    assert np.linalg.norm(left[:3, 3]) < 0.006
    assert abs(np.degrees(np.arctan2(left[1, 0], left[0, 0]))) < 3.0


def test_fused_capture_reconstructs(tmp_path) -> None:
    from prunevis.synth.tree import generate_tree

    truth = generate_tree(6, n_branches=8, height_m=1.5)
    cap = write_capture(truth, tmp_path / "capture", ["front", "back"], fusion=4, seed=6)
    assert (cap / "front" / "cloud.ply").is_file()
    result = reconstruct(cap)
    match = match_trees(result.tree, truth)
    assert match.recall >= 0.5 and match.median_abs_diameter_error_m < 0.005
