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


def read_ply(path: Path) -> Mesh:
    """One PLY part (ASCII or binary) with trimesh; unused vertices are dropped, normals computed."""
    import trimesh

    size = path.stat().st_size
    if size > MAX_PLY_BYTES:
        raise TreeFormatError(path, f"mesh is {size / 1e6:.0f} MB, larger than the {MAX_PLY_BYTES / 1e6:.0f} MB limit")
    try:
        loaded = trimesh.load(path, file_type="ply", process=False)
    except Exception as exc:  # trimesh raises many kinds on junk
        raise TreeFormatError(path, f"not a readable PLY mesh ({type(exc).__name__}: {str(exc)[:80]})") from None
    vertices = np.asarray(getattr(loaded, "vertices", np.zeros((0, 3))), dtype=np.float64)
    faces = np.asarray(getattr(loaded, "faces", np.zeros((0, 3))), dtype=np.int64).reshape(-1, 3)
    if len(faces) == 0:
        raise TreeFormatError(path, "mesh part has no faces")
    if not np.isfinite(vertices).all():
        raise TreeFormatError(path, "mesh has non-finite vertex coordinates")
    used, local = np.unique(faces, return_inverse=True)
    return Mesh(vertices[used], local.reshape(-1, 3)).with_normals()


def read_mesh_parts(root: Path) -> MeshParts | None:
    """The parts in ``tree.obj``, else in ``PLY/``, else None. Junk files raise TreeFormatError."""
    obj = root / "tree.obj"
    if obj.exists():
        parts = read_obj(obj)
        trunk = parts.pop("trunk", None)
        names = tuple(parts)
        return MeshParts(trunk, names, tuple(parts[n] for n in names), obj)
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
