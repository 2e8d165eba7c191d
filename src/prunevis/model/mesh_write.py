"""A tree as one mesh file with one part per branch: OBJ (an ``o`` object per part) or PLY (a part label
per face: ``part`` -1 for the trunk and the branch id for each branch)."""

from __future__ import annotations

import numpy as np

from .frustum import circles_to_mesh
from .obj import obj_text
from .tree import Mesh, Tree

TRUNK_PART = -1


def part_meshes(tree: Tree, sides: int = 16) -> dict[str, Mesh]:
    """``{"trunk": mesh, "branch_<id>": mesh, ...}``: each part's own mesh, else one built from its circles."""
    parts = {"trunk": tree.trunk.mesh or circles_to_mesh(tree.trunk.circles, sides)}
    for b in tree.branches:
        parts[f"branch_{b.id}"] = b.mesh or circles_to_mesh(b.circles, sides)
    return parts


def ply_bytes(tree: Tree, sides: int = 16) -> bytes:
    """Binary little-endian PLY: float64 vertices, triangles with an int32 ``part`` (-1 trunk, else branch id)."""
    parts = part_meshes(tree, sides)
    labels = [TRUNK_PART, *(b.id for b in tree.branches)]
    vertices, faces, part = [], [], []
    offset = 0
    for label, mesh in zip(labels, parts.values(), strict=True):
        vertices.append(mesh.vertices)
        faces.append(mesh.faces + offset)
        part.append(np.full(len(mesh.faces), label, dtype=np.int32))
        offset += len(mesh.vertices)
    v = np.vstack(vertices).astype("<f8")
    f = np.vstack(faces)
    face_rows = np.zeros(len(f), dtype=[("n", "u1"), ("i", "<i4", (3,)), ("part", "<i4")])
    face_rows["n"], face_rows["i"], face_rows["part"] = 3, f, np.concatenate(part)
    header = ("ply\nformat binary_little_endian 1.0\n"
              "comment prunevis tree: face property part = branch id, -1 for the trunk\n"
              f"element vertex {len(v)}\nproperty double x\nproperty double y\nproperty double z\n"
              f"element face {len(f)}\nproperty list uchar int vertex_indices\nproperty int part\nend_header\n")
    return header.encode("ascii") + v.tobytes() + face_rows.tobytes()


def obj_bytes(tree: Tree, sides: int = 16) -> bytes:
    return obj_text(part_meshes(tree, sides)).encode("utf-8")
