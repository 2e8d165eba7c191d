"""Point-cloud readers (PLY, PCD, XYZ, LAS), units and up axes; the capture reader's errors."""

from __future__ import annotations

import json
import sys

import numpy as np
import pytest

from prunevis.errors import PrunevisError, TreeFormatError
from prunevis.model.cloud_header import ply_bytes
from prunevis.recon.capture import find_capture, read_capture
from prunevis.recon.clouds import read_cloud, to_metres_z_up, up_rotation
from prunevis.recon.depth import depth_to_points

PTS = np.array([[0.0, 1.0, 2.0], [3.0, -4.0, 5.5], [0.25, 0.5, 0.75]])


def test_ply_pcd_xyz_read_back(tmp_path) -> None:
    (tmp_path / "a.ply").write_bytes(ply_bytes(PTS))
    (tmp_path / "a.xyz").write_text("# x y z\n" + "\n".join(" ".join(map(str, p)) + " 7" for p in PTS) + "\n")
    header = ("# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 3\nHEIGHT 1\n"
              "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 3\nDATA ascii\n")
    (tmp_path / "a.pcd").write_text(header + "\n".join(" ".join(map(str, p)) for p in PTS) + "\n")
    for name in ("a.ply", "a.xyz", "a.pcd"):
        assert np.allclose(read_cloud(tmp_path / name), PTS, atol=1e-6), name
    assert len(read_cloud(tmp_path)) == 9  # a directory is the union of its clouds


def test_bad_clouds_name_the_file(tmp_path) -> None:
    bad = tmp_path / "bad.xyz"
    bad.write_text("1 2 3\n1 two 3\n")
    with pytest.raises(TreeFormatError, match=r"bad.xyz:2"):
        read_cloud(bad)
    with pytest.raises(TreeFormatError, match="unknown point-cloud extension"):
        (tmp_path / "a.obj").write_text("v 0 0 0\n")
        read_cloud(tmp_path / "a.obj")


def test_las_without_laspy_is_one_clear_error(tmp_path, monkeypatch) -> None:
    (tmp_path / "a.las").write_bytes(b"LASF")
    monkeypatch.setitem(sys.modules, "laspy", None)  # as on an install without the recon extra
    with pytest.raises(PrunevisError, match="needs the laspy package"):
        read_cloud(tmp_path / "a.las")


def test_units_and_up_axes() -> None:
    for up in ("+x", "-x", "+y", "-y", "+z", "-z"):
        rot = up_rotation(up)
        assert np.allclose(rot @ rot.T, np.eye(3)) and np.isclose(np.linalg.det(rot), 1.0)
    # the DATR cloud: millimetres, y down -> a point 1000 mm "above" (y = -1000) is 1 m up
    out = to_metres_z_up(np.array([[0.0, -1000.0, 1500.0]]), "mm", "-y")
    assert np.isclose(out[0, 2], 1.0) and np.isclose(np.linalg.norm(out), np.hypot(1.0, 1.5))
    with pytest.raises(PrunevisError):
        to_metres_z_up(PTS, "furlong")


def test_depth_back_projection() -> None:
    depth = np.zeros((4, 6))
    depth[2, 5] = 2.0
    pts = depth_to_points(depth, {"fx": 2.0, "fy": 4.0, "cx": 3.0, "cy": 1.0, "width": 6, "height": 4})
    assert np.allclose(pts, [[2.0, 0.5, 2.0]])


def _view(folder, pose=None) -> None:
    from PIL import Image

    folder.mkdir(parents=True)
    (folder / "intrinsics.json").write_text(json.dumps({"width": 8, "height": 6, "fx": 5, "fy": 5, "cx": 4, "cy": 3}))
    Image.fromarray(np.full((6, 8), 1500, np.uint16)).save(folder / "depth.png")
    if pose is not None:
        (folder / "pose.json").write_text(json.dumps({"camera_to_world": pose}))


def test_capture_reader_and_its_errors(tmp_path) -> None:
    cap = tmp_path / "tree" / "capture"
    _view(cap / "front", np.eye(4).tolist())
    _view(cap / "back")
    assert find_capture(tmp_path / "tree") == cap
    views, meta = read_capture(cap)
    assert [v.name for v in views] == ["back", "front"] and meta == {}
    assert np.allclose(views[0].depth, 1.5) and views[0].pose is None and np.allclose(views[1].pose, np.eye(4))
    (cap / "back" / "pose.json").write_text(json.dumps([[2, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]))
    with pytest.raises(TreeFormatError, match="not a rotation"):
        read_capture(cap)
    (cap / "back" / "pose.json").unlink()
    (cap / "back" / "intrinsics.json").write_text(json.dumps({"width": 8, "height": 6, "fx": 5, "fy": 5, "cx": 4}))
    with pytest.raises(TreeFormatError, match="'cy'"):
        read_capture(cap)
    (cap / "capture.json").write_text(json.dumps({"views": ["front", "side"]}))
    with pytest.raises(TreeFormatError, match="side"):
        read_capture(cap)
