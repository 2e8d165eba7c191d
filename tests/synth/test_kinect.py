"""The simulated Kinect v2: capture layout, depth range, noise model, point and TSDF fusion."""

from __future__ import annotations

import json

import numpy as np
import pytest
from PIL import Image

from prunevis.errors import PrunevisError
from prunevis.synth._kinect_noise import NOISE_LEVELS, apply_noise, axial_sigma_m
from prunevis.synth.kinect import KinectIntrinsics, view_pose, write_capture
from tests.conftest import simple_tree


def test_capture_layout_depth_and_truth(tmp_path) -> None:
    tree = simple_tree()
    cap = write_capture(tree, tmp_path / "capture", ["front", "back"], seed=3)
    meta = json.loads((cap / "capture.json").read_text())
    assert meta["views"] == ["front", "back"] and np.array(meta["sensor_to_tree"]).shape == (4, 4)
    for view in ("front", "back"):
        intr = json.loads((cap / view / "intrinsics.json").read_text())
        assert intr == {"width": 512, "height": 424, "fx": 365.5, "fy": 365.5, "cx": 256.0, "cy": 212.0}
        depth = np.asarray(Image.open(cap / view / "depth.png"))
        assert depth.dtype == np.uint16 and depth.shape == (424, 512)
        valid = depth[depth > 0]
        assert valid.min() >= 500 and valid.max() <= 4500
        labels = np.asarray(Image.open(cap / view / "labels.png"))
        assert (labels.sum(axis=2) > 0).mean() > 0.005  # the tree is in the picture
    pose = np.array(json.loads((cap / "front" / "pose.json").read_text())["camera_to_world"])
    assert np.allclose(pose, meta["sensor_to_tree"])
    # the trunk's axis projects near the image centre column of the front view
    base = np.append(tree.trunk.circles.centers[3], 1.0)
    cam = np.linalg.inv(pose) @ base
    assert abs(365.5 * cam[0] / cam[2] + 256 - 256) < 5
    again = write_capture(tree, tmp_path / "again", ["front", "back"], seed=3)
    assert (again / "front" / "depth.png").read_bytes() == (cap / "front" / "depth.png").read_bytes()


def test_noise_grows_with_depth_and_levels() -> None:
    assert axial_sigma_m(np.array([4.0]), np.zeros(1)) > 2 * axial_sigma_m(np.array([1.0]), np.zeros(1))
    depth = np.full((200, 200), 1.5)
    theta = np.zeros_like(depth)
    spreads = []
    for name in ("default", "hard", "harder"):
        noisy = apply_noise(depth, theta, NOISE_LEVELS[name], np.random.default_rng(0))
        spreads.append(np.std(noisy[noisy > 0] - 1.5))
    assert spreads[0] < spreads[1] < spreads[2]
    grazing = apply_noise(depth, np.full_like(depth, np.radians(85.0)), NOISE_LEVELS["default"],
                          np.random.default_rng(0))
    assert (grazing == 0).mean() > 0.5  # returns drop at grazing angles


def test_flying_pixels_at_depth_edges() -> None:
    depth = np.full((50, 50), 3.0)
    depth[:, :25] = 1.0
    out = apply_noise(depth, np.zeros_like(depth), NOISE_LEVELS["harder"], np.random.default_rng(0))
    edge = out[:, 24]
    assert np.mean((edge > 1.05) & (edge < 2.95)) > 0.5


def test_fusion_drops_flying_pixels_but_keeps_thin_branches() -> None:
    from prunevis.synth._kinect_fusion import drop_unsupported

    depth = np.full((40, 40), 3.0)
    depth[:, 10:13] = 1.0  # a branch three pixels wide
    depth[5, 13] = 2.0  # a flying pixel beside it
    depth[20, 30] = 0.0  # a dropout
    out = drop_unsupported(depth)
    assert out[5, 13] == 0.0 and out[20, 30] == 0.0
    assert np.all(out[:, 10:13] == 1.0)  # every pixel of the branch, edges included, is kept
    assert np.count_nonzero(out) == np.count_nonzero(depth) - 1
    far = np.zeros((5, 5))
    far[2, 1:4] = [3.0, 3.025, 3.05]  # a slanted branch 3 m away: steps of 2.5 cm are noise, not flying
    assert np.count_nonzero(drop_unsupported(far)) == 3


def test_fusion_writes_one_cloud_per_side(tmp_path) -> None:
    from prunevis.recon.clouds import read_cloud

    tree = simple_tree()
    cap = write_capture(tree, tmp_path / "capture", ["front"], fusion=3, seed=1)
    pts = read_cloud(cap / "front" / "cloud.ply")
    pose = view_pose(tree, -90.0, KinectIntrinsics())
    world = pts @ pose[:3, :3].T + pose[:3, 3]
    near_trunk = np.hypot(world[:, 0], world[:, 1]) < 0.035
    assert near_trunk.sum() > 500 and not (cap / "front" / "depth.png").exists()


def _fused_world(tree, tmp_path, method: str) -> tuple[np.ndarray, dict]:
    from prunevis.recon.clouds import read_cloud

    cap = write_capture(tree, tmp_path / method, ["front"], fusion=4, seed=1, fusion_method=method)
    pose = np.array(json.loads((cap / "front" / "pose.json").read_text())["camera_to_world"])
    meta = json.loads((cap / "capture.json").read_text())
    return read_cloud(cap / "front" / "cloud.ply") @ pose[:3, :3].T + pose[:3, 3], meta


@pytest.mark.parametrize("method, trunk_mm, branch_bias_mm", [("points", 1.2, 0.6), ("tsdf", 2.0, 2.5)])
def test_fused_clouds_lie_on_the_true_surfaces(tmp_path, method, trunk_mm, branch_bias_mm) -> None:
    """Fused points against the exact trunk (r = 3 cm - 1 cm/m z) and a 2 cm branch: point fusion keeps
    each return's own ray, so the thin branch keeps its width; the TSDF's silhouettes follow the pixel grid."""
    tree = simple_tree()
    world, meta = _fused_world(tree, tmp_path, method)
    assert meta["fusion"] == 4 and meta["fusion_method"] == method
    z = world[:, 2]
    res = np.hypot(world[:, 0], world[:, 1]) - (0.03 - 0.01 * z)
    trunk = (z > 0.1) & (z < 0.35) & (np.abs(res) < 0.01)
    assert trunk.sum() > 1000 and np.median(np.abs(res[trunk])) < trunk_mm * 1e-3
    branch = tree.branches[3]
    rel = world - branch.circles.centers[0]
    along = rel @ branch.cylinder.axis
    perp = np.linalg.norm(rel - along[:, None] * branch.cylinder.axis, axis=1)
    surface = perp - np.interp(along, np.linspace(0, 0.4, 6), branch.circles.radii)
    near = (along > 0) & (along < 0.2) & (np.abs(surface) < 0.008)
    assert near.sum() > 150 and abs(np.median(surface[near])) < branch_bias_mm * 1e-3


def test_bad_arguments() -> None:
    with pytest.raises(PrunevisError, match="unknown view"):
        write_capture(simple_tree(), "unused", ["top"])
    with pytest.raises(PrunevisError, match="noise"):
        write_capture(simple_tree(), "unused", ["front"], noise="loud")
    with pytest.raises(PrunevisError, match="fusion method 'icp'"):
        write_capture(simple_tree(), "unused", ["front"], fusion=3, fusion_method="icp")


def test_ray_average_merges_the_frames_on_one_surface_only() -> None:
    from prunevis.synth._kinect_fusion import ray_average

    rng = np.random.default_rng(4)
    n = 20000  # about 50 returns within 3 mm across the rays of each one, from 8 frames
    xy = rng.uniform(-0.05, 0.05, (n, 2))
    frame = rng.integers(0, 8, n)
    z = np.where(xy[:, 0] < 0, 2.0, 2.5) + rng.normal(0, 0.004, n)  # two walls 50 cm apart, 4 mm noise
    points = np.column_stack([xy * z[:, None] / 2.0, z])  # lateral positions on the rays through xy
    out = ray_average(points, frame, np.full(n, 0.004))
    near = xy[:, 0] < 0
    assert np.std(out[near, 2] - 2.0) < 0.6 * np.std(z[near] - 2.0)  # several frames per patch averaged
    assert abs(np.mean(out[~near, 2]) - 2.5) < 0.001 and np.all(np.abs(out[~near, 2] - 2.5) < 0.05)
    ratio = out[:, :2] / out[:, 2:]
    assert np.allclose(ratio, points[:, :2] / points[:, 2:])  # each point stays on its own ray
    alone = ray_average(points, np.zeros(n, dtype=int), np.full(n, 0.004))
    assert np.array_equal(alone, points)  # one frame: nothing to average
