"""The frame figures (recon.frame_fit): exact on a ray-cast model, the same in a moved frame, and on the
real DATR frames by both routes."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from prunevis.cli import main
from prunevis.model import StackedCircles, Tree, Trunk
from prunevis.recon.frame_fit import frame_figures, model_depth, tree_parts
from prunevis.stereo.camera import Camera

from ..conftest import real_path


def Cam() -> Camera:
    """The test camera (the project's own pinhole camera)."""
    return Camera(fx=600.0, fy=600.0, cx=160.0, cy=120.0, width=320, height=240)


# the camera 1.5 m in front of the tree (tree +y), looking along +y: x right, y down (= -z), z forward
SENSOR_TO_TREE = np.array([[1.0, 0, 0, 0], [0, 0, 1.0, -1.5], [0, -1.0, 0, 0.5], [0, 0, 0, 1.0]])


def _trunk(radius: float = 0.04) -> Tree:
    z = np.linspace(0.0, 1.0, 6)
    return Tree("t", Trunk(StackedCircles(np.column_stack([0 * z, 0 * z, z]), np.full(6, radius))), ())


def test_a_model_explains_its_own_rendering_exactly() -> None:
    parts = tree_parts(_trunk(), 32)
    z = model_depth(parts, SENSOR_TO_TREE, Cam())
    mask = np.isfinite(z)
    fig = frame_figures(parts, SENSOR_TO_TREE, Cam(), mask, np.where(mask, z, np.nan))
    assert fig.iou == 1.0 and fig.coverage == 1.0 and fig.depth_error_m == 0.0
    width_px = mask[120].sum()  # a 8 cm trunk 1.46 m away (front surface): 2 r f / d pixels wide
    assert abs(width_px - 0.08 * 600 / 1.5) <= 2
    assert abs(np.nanmin(z) - 1.46) < 2e-3


def test_a_thinner_model_scores_by_its_overlap_and_a_shifted_depth_by_its_shift() -> None:
    cam = Cam()
    truth = np.isfinite(model_depth(tree_parts(_trunk(0.04), 32), SENSOR_TO_TREE, cam))
    thin = tree_parts(_trunk(0.02), 32)
    z_thin = model_depth(thin, SENSOR_TO_TREE, cam)
    fig = frame_figures(thin, SENSOR_TO_TREE, cam, truth, np.where(truth, z_thin + 0.01, np.nan))
    assert fig.iou == pytest.approx(np.isfinite(z_thin).sum() / truth.sum())
    assert 0.4 < fig.coverage < 0.6 and fig.iou == fig.coverage
    assert fig.depth_error_m == pytest.approx(0.01, abs=1e-5)
    assert fig.mask_px == truth.sum() and fig.depth_px == np.isfinite(z_thin).sum()


def test_a_moved_tree_with_its_moved_sensor_gives_the_same_figures() -> None:
    cam = Cam()
    parts = tree_parts(_trunk(), 16)
    mask = np.isfinite(model_depth(tree_parts(_trunk(0.03), 16), SENSOR_TO_TREE, cam))
    depth = np.where(mask, 1.47, np.nan)
    move = np.eye(4)
    move[:3, :3] = Rotation.from_euler("xyz", [0.3, -0.2, 1.1]).as_matrix()
    move[:3, 3] = [2.0, -1.0, 0.4]
    moved = [(v @ move[:3, :3].T + move[:3, 3], f) for v, f in parts]
    a = frame_figures(parts, SENSOR_TO_TREE, cam, mask, depth)
    b = frame_figures(moved, move @ SENSOR_TO_TREE, cam, mask, depth)
    # the ray-cast is float32: a ray grazing a triangle's edge may flip, so a few silhouette pixels may differ
    assert abs(a.model_px - b.model_px) <= 0.001 * a.model_px and a.iou == pytest.approx(b.iou, abs=1e-3)
    assert a.depth_error_m == pytest.approx(b.depth_error_m, abs=1e-5)


def test_nothing_in_view_scores_zero_and_a_wrong_size_is_refused() -> None:
    cam = Cam()
    mask = np.zeros((240, 320), bool)
    mask[100:140, 150:170] = True
    fig = frame_figures(tree_parts(_trunk(), 8), _lift(5.0), cam, mask, np.full(mask.shape, np.nan))
    assert fig.iou == 0.0 and fig.coverage == 0.0 and fig.depth_error_m is None
    with pytest.raises(ValueError, match="must be 240x320"):
        frame_figures([], SENSOR_TO_TREE, cam, mask[:10], mask[:10])


def _lift(z: float) -> np.ndarray:
    m = np.eye(4)
    m[2, 3] = z  # the camera above the 1 m trunk, looking up: it sees nothing
    return m


DATR = ("datr-apple",)


def _frame(n: str) -> list[str]:
    return [str(real_path(*DATR, f"frame_{n}_{k}")) for k in ("color.png", "depth_mm.png", "intrinsics.json")]


def test_real_frame_by_the_image_route_reports_figures_and_its_camera(tmp_path) -> None:
    color, depth, intr = _frame("00025")
    assert main(["stereo", "--color", color, "--depth", depth, "--intrinsics", intr, "--out", str(tmp_path / "t")]) == 0
    report = json.loads((tmp_path / "t" / "stereo_report.json").read_text())
    s2t = np.array(report["sensor_to_tree"])
    assert s2t.shape == (4, 4) and np.allclose(s2t[:3, :3] @ s2t[:3, :3].T, np.eye(3))
    for key in ("frame_fit", "frame_fit_obstacles"):
        fit = report[key]
        assert 0.3 < fit["silhouette_iou"] <= 1.0 and fit["median_depth_error_m"] < 0.02
        assert fit["mask_px_with_depth"] == 51103  # the frame's points, one per pixel with depth
    assert report["frame_fit"]["silhouette_iou"] >= 0.6 and report["frame_fit"]["mask_covered"] >= 0.7  # targets
    plaus = report["plausibility"]
    assert plaus["thicker_than_trunk"] == 0 and plaus["shorter_than_5cm"] == 0 and plaus["primaries"] >= 5
    assert main(["prune", str(tmp_path / "t"), "--diameter", "0", "100", "--json", str(tmp_path / "plan.json")]) == 0
    plan = json.loads((tmp_path / "plan.json").read_text())
    assert np.allclose(plan["frame"]["sensor_to_tree"], s2t)  # a robot maps the cuts back into its camera
    assert main(["info", str(tmp_path / "t"), "--json", str(tmp_path / "info.json")]) == 0
    info = json.loads((tmp_path / "info.json").read_text())
    assert info["frame_fit"]["silhouette_iou"] == report["frame_fit"]["silhouette_iou"]


def test_real_frame_by_the_depth_route_reports_figures_and_its_camera(tmp_path) -> None:
    color, depth, intr = _frame("00001")
    cloud = str(real_path(*DATR, "frame_00001_points.ply"))
    out = tmp_path / "t"
    assert main(["reconstruct", cloud, "--units", "mm", "--up=-y", "--out", str(out), "--color", color,
                 "--depth", depth, "--intrinsics", intr]) == 0
    prov = json.loads((out / "reconstruction.json").read_text())
    s2t = np.array(prov["sensor_to_tree"])
    assert np.allclose(s2t, prov["views"][0]["sensor_to_tree"])
    fit = prov["frame_fit"]
    assert prov["plausibility"]["primaries"] == prov["result"]["branches"]
    assert fit["silhouette_iou"] > 0.05  # a misplaced camera would put the model out of the mask, metres off
    assert fit["median_depth_error_m"] < 0.05
