"""Real inputs as they come: LAS/LAZ by default, extra columns and header lines in every format."""

from __future__ import annotations

import numpy as np
import pytest

from prunevis.errors import TreeFormatError
from prunevis.recon.clouds import read_cloud
from tests.conftest import real_path

RNG = np.random.default_rng(3)
PTS = np.round(RNG.uniform(-2, 2, (50, 3)), 4) + [512_000.0, 5_400_000.0, 30.0]  # UTM-sized coordinates


def _las(path, pts: np.ndarray) -> None:
    import laspy

    header = laspy.LasHeader(point_format=3, version="1.2")
    header.scales = [1e-4] * 3
    header.offsets = pts.min(axis=0)
    las = laspy.LasData(header)
    las.x, las.y, las.z = pts.T
    las.intensity = np.arange(len(pts), dtype=np.uint16)
    las.classification = np.full(len(pts), 4, np.uint8)
    las.red = las.green = las.blue = np.full(len(pts), 30000, np.uint16)
    las.write(str(path))


def test_las_and_laz_read_with_their_extra_dimensions(tmp_path) -> None:
    for name in ("a.las", "a.laz"):
        _las(tmp_path / name, PTS)
        assert np.allclose(read_cloud(tmp_path / name), PTS, atol=1e-4), name  # millimetres kept at UTM size


def test_real_las_reads_by_default() -> None:
    pts = read_cloud(real_path("clouds", "archi-tree1", "Tree_1_point_cloud.las"))
    assert pts.shape == (20198, 3) and 20 < np.ptp(pts[:, 2]) < 23  # PROVENANCE: 20,198 points, about 22 m


def test_broken_las_is_one_line(tmp_path) -> None:
    bad = tmp_path / "cut.las"
    _las(bad, PTS)
    bad.write_bytes(bad.read_bytes()[:300])
    with pytest.raises(TreeFormatError, match=r"cut.las: not a readable LAS/LAZ file") as info:
        read_cloud(bad)
    assert "\n" not in str(info.value)


def test_text_clouds_with_headers_and_extra_columns(tmp_path) -> None:
    rows = [f"{x} {y} {z} {i} {'trunk' if i % 2 else 'branch'} 12 200 34" for i, (x, y, z) in enumerate(PTS)]
    (tmp_path / "named.txt").write_text("X Y Z Intensity Label R G B\n" + "\n".join(rows) + "\n")
    (tmp_path / "count.pts").write_text(f"{len(PTS)}\n" + "\n".join(rows) + "\n")
    csv = [",".join(map(str, p)) + ",0.5" for p in PTS]
    (tmp_path / "cc.csv").write_text("//X,Y,Z,Scalar_field\n# exported\n" + "\n".join(csv) + "\n")
    (tmp_path / "semi.xyz").write_text("\n".join(";".join(map(str, p)) for p in PTS) + "\n")
    for name in ("named.txt", "count.pts", "cc.csv", "semi.xyz"):
        assert np.allclose(read_cloud(tmp_path / name), PTS), name


@pytest.mark.parametrize(("text", "line", "reason"), [
    ("1 2 3\n4 5\n", 2, "at least three numbers"),
    ("x y z\n1 2 3\n4 5 six\n", 3, "expected numbers"),
    ("1 2 3 a\n\n# c\n7 8 nan x\n1,2\n", 5, "at least three"),
    ("name\nanother\n", None, "no row of three numbers"),
])
def test_bad_text_rows_are_named_by_line(tmp_path, text: str, line: int | None, reason: str) -> None:
    bad = tmp_path / "bad.xyz"
    bad.write_text(text)
    where = f"bad.xyz:{line}" if line else "bad.xyz"
    with pytest.raises(TreeFormatError, match=rf"{where}: .*{reason}"):
        read_cloud(bad)


def test_ply_and_pcd_with_intensity_labels_and_colours(tmp_path) -> None:
    lines = [f"{x} {y} {z} 0.5 {i % 3} 10 20 30" for i, (x, y, z) in enumerate(PTS)]
    (tmp_path / "a.ply").write_text(
        f"ply\nformat ascii 1.0\nelement vertex {len(PTS)}\nproperty double x\nproperty double y\n"
        "property double z\nproperty float intensity\nproperty int label\nproperty uchar red\n"
        "property uchar green\nproperty uchar blue\nend_header\n" + "\n".join(lines) + "\n")
    (tmp_path / "a.pcd").write_text(
        "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z intensity label r g b\nSIZE 8 8 8 4 4 4 4 4\n"
        "TYPE F F F F I I I I\nCOUNT 1 1 1 1 1 1 1 1\n"
        f"WIDTH {len(PTS)}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {len(PTS)}\nDATA ascii\n"
        + "\n".join(lines) + "\n")
    for name in ("a.ply", "a.pcd"):
        assert np.allclose(read_cloud(tmp_path / name), PTS, atol=1e-6), name


def test_real_xyz_clouds() -> None:
    for name, n in (("tree1.xyz", 11855), ("tree7.xyz", 15130)):
        assert read_cloud(real_path("clouds", "adtree", name)).shape == (n, 3)


def test_comments_after_numbers_are_ignored_with_either_sign(tmp_path):
    from prunevis.recon.cloud_text import read_text_cloud

    rows = [f"{i} {2 * i} {3 * i}" for i in range(5)]
    (tmp_path / "hash.xyz").write_text("\n".join(r + " # note" for r in rows) + "\n")
    (tmp_path / "slash.xyz").write_text("\n".join(r + " // note" for r in rows) + "\n# end\n")
    expected = np.array([[i, 2 * i, 3 * i] for i in range(5)], float)
    assert np.array_equal(read_text_cloud(tmp_path / "hash.xyz"), expected)
    assert np.array_equal(read_text_cloud(tmp_path / "slash.xyz"), expected)
