"""The depth route on one view with its frame (recon.silhouette, recon.single_view.reconstruct_frame): one-sided
sections of ray-cast cylinders, a synthetic frame end to end through the CLI, and the real DATR frames."""

from __future__ import annotations

import json

import numpy as np
import pytest

from prunevis.cli import main
from prunevis.model import Branch, Cylinder, StackedCircles, Tree, Trunk
from prunevis.model.cloud_header import ply_bytes
from prunevis.recon.frame_fit import model_depth, tree_parts
from prunevis.recon.silhouette import cloud_depth, cross_sections
from prunevis.stereo.camera import Camera

from ..conftest import real_path

# camera 1.5 m in front of the tree (tree +y), looking along +y: x right, y down (= -z), z forward
SENSOR_TO_TREE = np.array([[1.0, 0, 0, 0], [0, 0, 1.0, -1.5], [0, -1.0, 0, 0.6], [0, 0, 0, 1.0]])


def Cam() -> Camera:
    """The test camera (the project's own pinhole camera)."""
    return Camera(fx=1200.0, fy=1200.0, cx=200.0, cy=300.0, width=400, height=600)


def _tree() -> Tree:
    """A 1 m trunk (2.5 cm radius, tapering) with three laterals (8, 6, 5 mm radius) across the view."""
    z = np.linspace(0.0, 1.0, 11)
    trunk = Trunk(StackedCircles(np.column_stack([0 * z, 0 * z, z]), np.linspace(0.025, 0.015, 11)))
    branches = []
    for i, (h, side, r) in enumerate([(0.35, 1, 0.008), (0.55, -1, 0.006), (0.75, 1, 0.005)]):
        t = np.linspace(0.0, 0.3, 7)[:, None]
        d = np.array([side * 0.94, 0.0, 0.34])
        start = np.array([0.0, 0.0, h])
        circles = StackedCircles(start + t * d, np.linspace(r, 0.6 * r, 7))
        branches.append(Branch(i + 1, circles, Cylinder(start, d, r, 0.1)))
    return Tree("t", trunk, tuple(branches))


def _sensor_points(depth: np.ndarray, cam: Camera) -> np.ndarray:
    rows, cols = np.nonzero(np.isfinite(depth))
    z = depth[rows, cols]
    return np.column_stack([(cols - cam.cx) * z / cam.fx, (rows - cam.cy) * z / cam.fy, z])


def _noisy(depth: np.ndarray, sigma_m: float, seed: int = 0) -> np.ndarray:
    """Depth with Gaussian noise, rounded to whole millimetres as the sensor's PNG holds it."""
    rng = np.random.default_rng(seed)
    return np.round((depth + rng.normal(0.0, sigma_m, depth.shape)) * 1000.0) / 1000.0


def test_the_cloud_depth_image_puts_each_point_back_on_its_pixel() -> None:
    cam = Cam()
    depth = model_depth(tree_parts(_tree(), 24), SENSOR_TO_TREE, cam)
    back = cloud_depth(_sensor_points(depth, cam), cam)
    assert np.array_equal(np.isfinite(back), np.isfinite(depth))
    assert np.allclose(back[np.isfinite(depth)], depth[np.isfinite(depth)])


@pytest.mark.parametrize("radius", [0.005, 0.02])
def test_a_section_seen_from_one_side_gets_its_radius_and_axis_depth(radius: float) -> None:
    cam = Cam()
    z = np.linspace(0.0, 1.0, 3)
    post = Tree("p", Trunk(StackedCircles(np.column_stack([0 * z, 0 * z, z]), np.full(3, radius))), ())
    depth = model_depth(tree_parts(post, 48), SENSOR_TO_TREE, cam)
    mask = np.isfinite(depth)
    noisy = np.where(mask, _noisy(depth, 0.002), np.nan)
    row = 300
    cols = np.flatnonzero(mask[row])
    centre = np.array([[0.5 * (cols[0] + cols[-1]), row]])
    sec = cross_sections(centre, np.array([[0.0, 1.0]]), np.array([0.5 * len(cols)]), noisy, mask, cam)
    pixel_m = 1.5 / cam.fx
    assert abs(sec.radius_m[0] - radius) <= pixel_m  # within a pixel, whatever the 2 mm depth noise
    assert abs(sec.axis_depth_m[0] - 1.5) <= 0.003  # the axis behind the near surface, by the profile
    assert sec.points[0] >= 3 * len(cols)


def _frame_files(tmp_path, shift_m: float = 0.0) -> list[str]:  # noqa: ANN001
    """A synthetic frame of ``_tree`` (40 % of the mask without depth, 1.5 mm noise in whole millimetres):
    the reconstruct arguments of its cloud (moved ``shift_m`` along x) and its colour, depth, intrinsics."""
    from prunevis.model.images import encode_png

    cam = Cam()
    depth = model_depth(tree_parts(_tree(), 24), SENSOR_TO_TREE, cam)
    mask = np.isfinite(depth)
    noisy = np.where(mask, _noisy(depth, 0.0015), np.nan)
    keep = np.random.default_rng(1).random(mask.shape) > 0.4
    noisy[~keep] = np.nan
    (tmp_path / "f_points.ply").write_bytes(ply_bytes((_sensor_points(noisy, cam) + [shift_m, 0, 0]) * 1000.0))
    rgba = np.zeros((cam.height, cam.width, 4), np.uint8)
    rgba[..., :3], rgba[..., 3] = 120, np.where(mask, 255, 0)
    (tmp_path / "f_color.png").write_bytes(encode_png(rgba))
    (tmp_path / "f_depth_mm.png").write_bytes(encode_png(np.rint(np.nan_to_num(noisy * 1000.0)).astype(np.uint16)))
    (tmp_path / "f_intrinsics.json").write_text(json.dumps({"fx": cam.fx, "fy": cam.fy, "cx": cam.cx, "cy": cam.cy,
                                                            "width": cam.width, "height": cam.height}))
    return [str(tmp_path / "f_points.ply"), "--units", "mm", "--up=-y", "--color", str(tmp_path / "f_color.png"),
            "--depth", str(tmp_path / "f_depth_mm.png"), "--intrinsics", str(tmp_path / "f_intrinsics.json")]


def test_a_synthetic_frame_through_the_cli_gives_the_tree_within_a_pixel(tmp_path) -> None:
    cam = Cam()
    out = tmp_path / "t"
    assert main(["reconstruct", *_frame_files(tmp_path), "--out", str(out)]) == 0
    assert main(["info", str(out), "--json", str(tmp_path / "info.json")]) == 0
    info = json.loads((tmp_path / "info.json").read_text())
    prov = json.loads((out / "reconstruction.json").read_text())
    assert info["frame_fit"]["silhouette_iou"] == prov["frame_fit"]["silhouette_iou"]  # info shows the figures
    assert prov["result"]["branches"] == 3 and prov["plausibility"]["thicker_than_trunk"] == 0
    assert prov["frame_fit"]["silhouette_iou"] >= 0.8 and prov["frame_fit"]["median_depth_error_m"] < 0.004
    got = sorted(prov_branch["diameter_m"] for prov_branch in _branches(out))
    pixel_m = 1.5 / cam.fx
    assert np.allclose(got, [0.010, 0.012, 0.016], atol=2 * pixel_m)  # the silhouette decides, not the arc


def test_a_cloud_that_misses_its_frame_is_one_clear_line_and_writes_nothing(tmp_path, capsys) -> None:
    out = tmp_path / "t"
    assert main(["reconstruct", *_frame_files(tmp_path, shift_m=5.0), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert "f_points.ply: none of the cloud's points falls on the tree mask" in err[-1]
    assert not out.exists()
    assert main(["reconstruct", *_frame_files(tmp_path), "--set", "voxel_m=0.01", "--out", str(out)]) == 2
    assert "--set tunes the cloud pipeline" in capsys.readouterr().err and not out.exists()  # not ignored


def _branches(out) -> list[dict]:
    from prunevis.model.treedir import read_tree_dir

    tree = read_tree_dir(out)
    return [{"diameter_m": 2.0 * float(b.circles.radii[0])} for b in tree.branches]


DATR = ("datr-apple",)


@pytest.mark.parametrize("frame", ["00001", "00025"])
def test_real_frame_by_the_depth_route_meets_the_single_view_targets(tmp_path, frame: str) -> None:
    color, depth, intr = (str(real_path(*DATR, f"frame_{frame}_{k}"))
                          for k in ("color.png", "depth_mm.png", "intrinsics.json"))
    out = tmp_path / "t"
    assert main(["reconstruct", str(real_path(*DATR, f"frame_{frame}_points.ply")), "--units", "mm", "--up=-y",
                 "--out", str(out), "--color", color, "--depth", depth, "--intrinsics", intr]) == 0
    prov = json.loads((out / "reconstruction.json").read_text())
    fit, plaus = prov["frame_fit"], prov["plausibility"]
    assert fit["silhouette_iou"] >= 0.6 and fit["mask_covered"] >= 0.7 and fit["median_depth_error_m"] < 0.01
    assert plaus["thicker_than_trunk"] == 0 and plaus["shorter_than_5cm"] == 0 and plaus["primaries"] >= 10
    assert prov["single_view"]["detached_pieces"] == 0
    from prunevis.model.treedir import read_tree_dir

    radii = read_tree_dir(out).trunk.circles.radii
    assert np.all(np.diff(radii) <= 0) and 0.01 < radii[0] < 0.05  # a leader tapering from a 2-10 cm base


def test_the_frame_beside_a_cloud_is_found_unless_told_not_to(tmp_path, capsys) -> None:
    """``reconstruct NAME_points.ply`` alone uses NAME_color.png, NAME_depth_mm.png and NAME_intrinsics.json
    when all three are beside it (and says so); ``--no-frame`` fits the cloud alone."""
    cloud = _frame_files(tmp_path)[0]
    out = tmp_path / "t"
    assert main(["reconstruct", cloud, "--units", "mm", "--up=-y", "--out", str(out)]) == 0
    note = "using the frame beside the cloud (f_color.png, f_depth_mm.png, f_intrinsics.json)"
    assert note in capsys.readouterr().err
    prov = json.loads((out / "reconstruction.json").read_text())
    assert prov["frame_fit"]["silhouette_iou"] >= 0.8 and "single_view" in prov
    alone = tmp_path / "alone"
    main(["reconstruct", cloud, "--units", "mm", "--up=-y", "--no-frame", "--out", str(alone)])
    assert "beside the cloud" not in capsys.readouterr().err
    assert not alone.exists() or "frame_fit" not in json.loads((alone / "reconstruction.json").read_text())
