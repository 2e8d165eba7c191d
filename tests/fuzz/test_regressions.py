"""Cases the fuzz campaign found, kept as regression tests."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from prunevis.errors import PrunevisError
from prunevis.model.images import read_image
from prunevis.model.textio import read_json
from prunevis.pruning.plan import read_plan


def test_a_plan_that_is_a_link_to_an_endless_device_is_refused(tmp_path: Path) -> None:
    link = tmp_path / "plan.json"
    link.symlink_to("/dev/zero")
    with pytest.raises(PrunevisError, match="expected a file"):
        read_plan(link)


def test_json_with_bad_utf8_names_the_line(tmp_path: Path) -> None:
    bad = tmp_path / "intrinsics.json"
    bad.write_bytes(b'{"fx": 1,\n"fy": \xff}')
    with pytest.raises(PrunevisError, match=r"intrinsics.json:2: not valid UTF-8"):
        read_json(bad)


def test_deeply_nested_json_is_an_error_not_a_crash(tmp_path: Path) -> None:
    deep = tmp_path / "plan.json"
    deep.write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(PrunevisError):
        read_json(deep)


def test_a_broken_png_is_an_image_error(tmp_path: Path) -> None:
    from PIL import Image

    good = tmp_path / "depth.png"
    Image.new("I;16", (64, 48)).save(good)
    data = bytearray(good.read_bytes())
    data[40:48] = b"\xe1\xc2\r\x9a\x00\x00\x00\x00"
    good.write_bytes(bytes(data))
    with pytest.raises(PrunevisError, match="depth.png: not a readable image"):
        read_image(good)


def test_a_gigapixel_header_is_refused_before_decoding(tmp_path: Path) -> None:
    import struct
    import zlib

    def chunk(kind: bytes, body: bytes) -> bytes:
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))

    header = struct.pack(">IIBBBBB", 100_000, 100_000, 8, 0, 0, 0, 0)
    bomb = tmp_path / "photo.png"
    bomb.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IEND", b""))
    with pytest.raises(PrunevisError, match="photo.png: image.* refused"):
        read_image(bomb)


def test_a_pcd_header_declaring_a_trillion_points_allocates_nothing(tmp_path: Path) -> None:
    from prunevis.recon.clouds import read_cloud

    cloud = tmp_path / "layer.pcd"
    cloud.write_text("VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 1000000000000\n"
                     "HEIGHT 1\nPOINTS 1000000000000\nDATA ascii\n0 0 0\n")
    with pytest.raises(PrunevisError, match="layer.pcd: header declares 1000000000000 points"):
        read_cloud(cloud)


def test_a_ply_header_declaring_more_than_the_file_holds(tmp_path: Path) -> None:
    from prunevis.recon.clouds import read_cloud

    cloud = tmp_path / "points.ply"
    cloud.write_bytes(b"ply\nformat binary_little_endian 1.0\nelement vertex 4294967295\nproperty double x\n"
                      b"property double y\nproperty double z\nend_header\n" + b"\x00" * 48)
    with pytest.raises(PrunevisError, match="points.ply: header declares elements"):
        read_cloud(cloud)


@pytest.mark.parametrize("name", ["points.xyz", "layer.pcd"])
def test_a_cloud_that_is_a_link_to_an_endless_device_is_refused(tmp_path: Path, name: str) -> None:
    from prunevis.recon.clouds import read_cloud

    link = tmp_path / name
    link.symlink_to("/dev/zero")
    with pytest.raises(PrunevisError, match="found a folder or a device"):
        read_cloud(link)


def test_capture_intrinsics_in_the_wrong_encoding(tmp_path: Path) -> None:
    from PIL import Image

    from prunevis.recon.capture import read_capture

    view = tmp_path / "front"
    view.mkdir()
    Image.new("I;16", (8, 6)).save(view / "depth.png")
    (view / "intrinsics.json").write_bytes('{"width": 8, "name": "caméra"}'.encode("cp1252"))
    with pytest.raises(PrunevisError, match="intrinsics.json:1: not valid UTF-8"):
        read_capture(tmp_path)


def test_a_cylinder_axis_near_the_float_limit_reads_as_a_direction(tmp_path: Path) -> None:
    from prunevis.model import load_tree, write_tree_dir
    from tests.conftest import simple_tree

    target = write_tree_dir(simple_tree(2), tmp_path / "t")
    (target / "branches" / "1" / "cylinder.txt").write_text("base 0 0 0.5\naxis 1e308 1e308 0\nradius 0.01\n"
                                                            "height 0.2\n")
    axis = load_tree(target).branch(1).cylinder.axis
    np.testing.assert_allclose(axis, [2**-0.5, 2**-0.5, 0.0])


def test_a_mat_file_with_damaged_compressed_data_is_one_line(tmp_path: Path) -> None:
    import scipy.io

    from prunevis.model import load_tree

    good = tmp_path / "good.mat"
    scipy.io.savemat(good, {"OptQSM": {"cylinder": {"radius": np.ones(50)}}}, do_compression=True)
    data = bytearray(good.read_bytes())
    for i in range(200, min(len(data), 260)):  # inside the zlib stream (the campaign's zlib.error)
        data[i] ^= 0x5A
    bad = tmp_path / "bad.mat"
    bad.write_bytes(bytes(data))
    with pytest.raises(PrunevisError, match="bad.mat: not a readable MATLAB file") as err:
        load_tree(bad)
    assert "\n" not in str(err.value)
