"""Mesh parts of a TreeViz directory, in the frame they were written in (not yet registered).

``tree.obj`` holds objects ``trunk`` and ``bNtM``; ``PLY/`` holds ``trunk*.ply`` and one file per branch
(``bNtM.ply`` or ``cluster_N_mesh.ply``). The OBJ wins where both exist.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import TreeFormatError
from .cloud_header import check_ply
from .obj import read_obj
from .tree import Mesh

MAX_PLY_BYTES = 256 * 1024 * 1024
_NUMBER = re.compile(r"(\d+)")


@dataclass(frozen=True)
class MeshParts:
    """Raw parts: ``trunk`` (or None), ``branches`` in file order with their names, and the source file(s)."""

    trunk: Mesh | None
    branch_names: tuple[str, ...]
    branches: tuple[Mesh, ...]
    source: Path


def name_number(name: str) -> int | None:
    """The first integer in a part name (``b13t1`` -> 13, ``cluster_4_mesh`` -> 4), or None."""
    m = _NUMBER.search(name)
    return int(m.group(1)) if m else None


def _ascii_triangles(data: bytes) -> tuple[np.ndarray, np.ndarray] | None:
    """Vertices (n, 3) and faces (m, 3) of the common ASCII PLY (a vertex element of scalar properties
    including x, y, z, then a face element of one list property, all triangles), parsed at once with
    numpy; None for anything else (trimesh then reads it)."""
    head, sep, body = data.partition(b"end_header")
    if not sep or not head.startswith(b"ply") or b"format ascii" not in head:
        return None
    elements: list[tuple[str, int, list[list[str]]]] = []
    for line in head.decode("ascii", "replace").splitlines()[1:]:
        words = line.split()
        if words[:1] == ["element"] and len(words) == 3 and words[2].isdigit():
            elements.append((words[1], int(words[2]), []))
        elif words[:1] == ["property"] and elements:
            elements[-1][2].append(words[1:])
    if [e[0] for e in elements] != ["vertex", "face"] or len(elements[1][2]) != 1 or elements[1][2][0][0] != "list":
        return None
    (_, n_vertices, vprops), (_, n_faces, _) = elements
    names = [p[-1] for p in vprops]
    if any(p[0] == "list" for p in vprops) or not {"x", "y", "z"} <= set(names):
        return None
    try:
        numbers = np.array(body.split(), dtype=np.float64)
    except ValueError:
        return None
    width = len(names)
    if numbers.size != n_vertices * width + n_faces * 4:
        return None
    vertices = numbers[: n_vertices * width].reshape(-1, width)[:, [names.index(c) for c in "xyz"]]
    faces = numbers[n_vertices * width:].reshape(-1, 4)
    if not (faces[:, 0] == 3).all() or (faces[:, 1:] % 1 != 0).any():
        return None
    faces = faces[:, 1:].astype(np.int64)
    if faces.size and (faces.min() < 0 or faces.max() >= n_vertices):
        return None
    return vertices, faces


def read_ply(path: Path) -> Mesh:
    """One PLY part (ASCII or binary); unused vertices are dropped, normals computed.

    The common ASCII triangle layout is parsed with numpy; anything else goes through trimesh."""
    if not path.is_file():
        raise TreeFormatError(path, "expected a mesh file, found a folder or a device")
    check_ply(path)
    size = path.stat().st_size
    if size > MAX_PLY_BYTES:
        raise TreeFormatError(path, f"mesh is {size / 1e6:.0f} MB, larger than the {MAX_PLY_BYTES / 1e6:.0f} MB limit")
    fast = _ascii_triangles(path.read_bytes())
    if fast is not None:
        vertices, faces = fast
    else:
        vertices, faces = _trimesh_ply(path)
    if len(faces) == 0:
        raise TreeFormatError(path, "mesh part has no faces")
    if not np.isfinite(vertices).all():
        raise TreeFormatError(path, "mesh has non-finite vertex coordinates")
    if faces.min() < 0 or faces.max() >= len(vertices):
        raise TreeFormatError(path, f"face index out of range (0..{len(vertices) - 1})")
    used, local = np.unique(faces, return_inverse=True)
    return Mesh(vertices[used], local.reshape(-1, 3)).with_normals()


def _trimesh_ply(path: Path) -> tuple[np.ndarray, np.ndarray]:
    import trimesh

    try:
        loaded = trimesh.load(path, file_type="ply", process=False)
    except Exception as exc:  # trimesh raises many kinds on junk
        raise TreeFormatError(path, f"not a readable PLY mesh ({type(exc).__name__}: {str(exc)[:80]})") from None
    vertices = np.asarray(getattr(loaded, "vertices", np.zeros((0, 3))), dtype=np.float64)
    faces = np.asarray(getattr(loaded, "faces", np.zeros((0, 3))), dtype=np.int64).reshape(-1, 3)
    return vertices, faces


def read_mesh_parts(root: Path) -> MeshParts | None:
    """The parts in ``tree.obj``, else in ``PLY/``, else None. Junk files raise TreeFormatError."""
    obj = root / "tree.obj"
    if obj.exists():
        parts = read_obj(obj)
        trunk = parts.pop("trunk", None)
        obj_names = tuple(parts)
        return MeshParts(trunk, obj_names, tuple(parts[n] for n in obj_names), obj)
    folder = root / "PLY"
    if not folder.is_dir():
        return None
    files = sorted(folder.glob("*.ply"), key=lambda p: (name_number(p.stem) is None, name_number(p.stem) or 0, p.name))
    if not files:
        return None
    trunk = None
    names: list[str] = []
    meshes: list[Mesh] = []
    for f in files:
        if f.stem.lower().startswith("trunk"):
            trunk = read_ply(f)
        else:
            names.append(f.stem)
            meshes.append(read_ply(f))
    return MeshParts(trunk, tuple(names), tuple(meshes), folder)
