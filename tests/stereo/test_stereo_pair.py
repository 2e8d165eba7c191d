"""Synthetic stereo pairs: deterministic, with truth, leaves and fruit occluding but not in the mask."""

from __future__ import annotations

import json

import numpy as np
from PIL import Image

from prunevis.stereo.camera import read_camera
from prunevis.stereo.segment import segment_branches
from prunevis.synth.stereo_pair import write_stereo_pair
from tests.conftest import simple_tree


def test_same_seed_same_files_and_truth_depth_matches_disparity(tmp_path) -> None:
    tree = simple_tree()
    a = write_stereo_pair(tree, tmp_path / "a", seed=4, size=(120, 160))
    b = write_stereo_pair(tree, tmp_path / "b", seed=4, size=(120, 160))
    for name in ("left.png", "right.png", "calib.json", "truth/depth_left_mm.png", "truth/mask_left.png"):
        assert (a / name).read_bytes() == (b / name).read_bytes()
    cam = read_camera(a / "calib.json", need_baseline=True)
    depth = np.asarray(Image.open(a / "truth" / "depth_left_mm.png")) / 1000.0
    mask = np.asarray(Image.open(a / "truth" / "mask_left.png")) > 0
    assert mask.sum() > 100 and (a / "truth" / "tree" / "tree.json").is_file()
    # the tree's front is distance_m (2.5 m) from the camera (its trunk 0.4 m further), the backdrop behind
    assert depth[mask].min() > 2.45 and np.median(depth[mask]) < 3.0  # front circle centres at 2.5 m
    assert np.median(depth[~mask]) > np.median(depth[mask]) + 2.0
    assert cam.max_disparity_px is not None and cam.max_disparity_px >= cam.fx * cam.baseline_m / depth[mask].min()
    calib = json.loads((a / "calib.json").read_text())
    # the trunk base (tree origin) projects into the image, near the bottom centre
    c2t = np.asarray(calib["camera_to_tree"])
    base = np.linalg.inv(c2t) @ np.array([0, 0, 0.0, 1])
    col, row = cam.project(base[None, :3])[0]
    assert abs(col - cam.cx) < 5 and row > 0.8 * cam.height


def test_leaves_and_fruit_occlude_and_stay_out_of_the_mask(tmp_path) -> None:
    tree = simple_tree()
    plain = write_stereo_pair(tree, tmp_path / "plain", seed=2, size=(240, 360))
    dressed = write_stereo_pair(tree, tmp_path / "dressed", seed=2, size=(240, 360), leaves=True, fruit=True)
    m0 = np.asarray(Image.open(plain / "truth" / "mask_left.png")) > 0
    m1 = np.asarray(Image.open(dressed / "truth" / "mask_left.png")) > 0
    assert m1.sum() < m0.sum() and not (m1 & ~m0).any()  # occluded, never more tree
    rgb = np.asarray(Image.open(dressed / "left.png")).astype(int)
    orange = (rgb[..., 0] > 180) & (rgb[..., 1] > 60) & (rgb[..., 1] < 160) & (rgb[..., 2] < 60)
    assert orange.sum() > 50 and not (orange & m1).any()
    found = segment_branches(rgb.astype(np.uint8), min_area_px=20)
    iou = (found & m1).sum() / (found | m1).sum()
    assert iou > 0.8 and (found & orange).sum() < 0.02 * orange.sum()
