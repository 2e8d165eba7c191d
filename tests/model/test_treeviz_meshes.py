"""Mesh parts of TreeViz directories: the PLY fast path agrees with trimesh; odd files still read."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from prunevis.errors import TreeFormatError
from prunevis.model.treeviz_meshes import _ascii_triangles, name_number, read_mesh_parts, read_ply

HEADER = "ply\nformat ascii 1.0\ncomment made by hand\nelement vertex 4\nproperty float x\nproperty float y\n" \
         "property float z\n{extra}element face 2\nproperty list uchar int vertex_indices\nend_header\n"


def _ply(tmp_path: Path, body: str, extra: str = "", name: str = "part.ply") -> Path:
    path = tmp_path / name
    path.write_text(HEADER.format(extra=extra) + body)
    return path


def test_fast_ascii_path_equals_trimesh(tmp_path: Path) -> None:
    import trimesh

    body = "0 0 0 0 0 1\n1 0 0 0 0 1\n0 1 0 0 0 1\n5 5 5 0 0 1\n3 0 1 2\n3 2 1 0\n"
    path = _ply(tmp_path, body, "property float nx\nproperty float ny\nproperty float nz\n")
    fast = _ascii_triangles(path.read_bytes())
    assert fast is not None
    ref = trimesh.load(path, process=False)
    np.testing.assert_allclose(fast[0], ref.vertices)
    np.testing.assert_array_equal(fast[1], ref.faces)
    mesh = read_ply(path)
    assert len(mesh.vertices) == 3  # the unused vertex is dropped
    assert mesh.normals is not None and np.isfinite(mesh.normals).all()


@pytest.mark.parametrize("body", [
    "0 0 0\n1 0 0\n0 1 0\n1 1 0\n4 0 1 3 2\n3 0 1 2\n",  # a quad: trimesh triangulates it
    "0 0 0\n1 0 0\n0 1 0\n1 1 0\n3 0 1 2\n3 1 3 2\n",  # plain triangles
])
def test_other_ascii_files_still_read(tmp_path: Path, body: str) -> None:
    mesh = read_ply(_ply(tmp_path, body))
    assert len(mesh.faces) >= 2 and mesh.faces.max() < len(mesh.vertices)


def test_binary_ply_goes_through_trimesh(tmp_path: Path) -> None:
    import trimesh

    source = trimesh.Trimesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]], process=False)
    path = tmp_path / "bin.ply"
    path.write_bytes(source.export(file_type="ply", encoding="binary"))
    assert _ascii_triangles(path.read_bytes()) is None
    np.testing.assert_allclose(read_ply(path).vertices, source.vertices)


@pytest.mark.parametrize("body", ["0 0 0\n1 0 0\n0 1 0\n1 1 0\n3 0 1 9\n3 0 1 2\n", "0 0 0\n1 0 x\n"])
def test_broken_ply_names_the_file(tmp_path: Path, body: str) -> None:
    path = _ply(tmp_path, body)
    with pytest.raises(TreeFormatError) as info:
        read_ply(path)
    assert info.value.path == path


def test_ply_folder_order_and_names(tmp_path: Path) -> None:
    folder = tmp_path / "t" / "PLY"
    folder.mkdir(parents=True)
    tri = "0 0 0\n1 0 0\n0 1 0\n1 1 0\n3 0 1 2\n3 1 3 2\n"
    for name in ("cluster_10_mesh.ply", "cluster_2_mesh.ply", "trunk_points_mesh.ply"):
        _ply(folder, tri, name=name)
    parts = read_mesh_parts(tmp_path / "t")
    assert parts is not None and parts.trunk is not None
    assert parts.branch_names == ("cluster_2_mesh", "cluster_10_mesh")
    assert (name_number("b13t1"), name_number("cluster_4_mesh"), name_number("trunk")) == (13, 4, None)
