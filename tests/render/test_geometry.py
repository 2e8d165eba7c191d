"""Vertex arrays built on the CPU (no GL): bark coordinates per mesh, draw runs of visible parts."""

from __future__ import annotations

import numpy as np

from prunevis.model import Mesh, StackedCircles
from prunevis.model.frustum import circles_to_mesh
from prunevis.render.geometry import build_geometry, planar_uvs, split_uv_seam, visible_runs
from tests.conftest import simple_tree


def _tube() -> Mesh:
    z = np.linspace(0.0, 1.0, 5)
    return circles_to_mesh(StackedCircles(np.column_stack([np.zeros(5), np.zeros(5), z]), np.full(5, 0.1)), 12)


def test_split_uv_seam_leaves_no_face_spanning_the_seam():
    mesh = _tube()
    source, uvs, faces = split_uv_seam(mesh)
    fu = uvs[faces, 0]
    assert (fu.max(axis=1) - fu.min(axis=1)).max() <= 0.5  # before the split some faces spanned 11/12 of a turn
    assert np.array_equal(uvs[:, 1], mesh.uvs[source, 1])  # t untouched
    assert np.allclose(np.mod(uvs[:, 0], 1.0), np.mod(mesh.uvs[source, 0], 1.0))  # u only shifted by whole turns
    assert np.array_equal(mesh.vertices[source][faces], mesh.vertices[mesh.faces])  # same triangles in space
    assert len(source) > len(mesh.vertices)  # the seam's vertices were copied


def test_planar_uvs_map_each_face_on_its_most_parallel_world_plane():
    # a box-like pair of faces: one facing +x, one facing +z
    vertices = np.array([[0, 0, 0], [0, 1, 0], [0, 0, 1], [1, 0, 0], [1, 1, 0]], float)
    faces = np.array([[0, 1, 2], [0, 3, 4]])
    source, uvs, out = planar_uvs(Mesh(vertices, faces), scale=2.0)
    assert np.array_equal(vertices[source][out], vertices[faces])
    x_face = uvs[out[0]]  # normal along x: (y, z) * scale
    assert np.allclose(x_face, vertices[faces[0]][:, [1, 2]] * 2.0)
    z_face = uvs[out[1]]  # normal along z: (x, y) * scale
    assert np.allclose(z_face, vertices[faces[1]][:, [0, 1]] * 2.0)
    assert len(source) == 6  # vertex 0 is shared by faces on two planes: copied once per plane


def test_build_geometry_index_ranges_cover_each_part_in_order():
    tree = simple_tree()
    g = build_geometry(tree)
    ranges = g.index_ranges
    assert ranges.shape == (len(tree.branches) + 1, 2)
    assert ranges[0, 0] == 0 and ranges[-1, 1] == len(g.indices)
    assert np.array_equal(ranges[1:, 0], ranges[:-1, 1])
    parts = g.vertices["part"][g.indices]
    for k, (a, b) in enumerate(ranges):
        assert (parts[a:b] == k).all()


def test_visible_runs_merge_neighbours_and_skip_hidden_parts():
    ranges = np.array([[0, 30], [30, 60], [60, 60], [60, 90], [90, 120]])
    first, count = visible_runs(ranges, np.array([True, True, True, False, True]))
    assert first.tolist() == [0, 90] and count.tolist() == [60, 30]
    first, count = visible_runs(ranges, np.zeros(5, bool))
    assert len(first) == 0 and len(count) == 0
