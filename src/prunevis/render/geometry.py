"""The tree as one vertex buffer: every part's mesh with a per-vertex part index (vectorized).

Part 0 is the trunk, part i + 1 is ``tree.branches[i]``. Parts without a mesh are built from their
circles (``circles_to_mesh``). Vertices of parts without texture coordinates get ``has_uv = 0`` and
are textured triplanarly in the shader.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model import Mesh, Tree
from ..model.frustum import circles_to_mesh

# interleaved vertex layout: position (3), normal (3), uv (2), has_uv (1) as float32, then part (int32)
VERTEX_DTYPE = np.dtype([("position", np.float32, 3), ("normal", np.float32, 3), ("uv", np.float32, 2),
                         ("has_uv", np.float32), ("part", np.int32)])


@dataclass(frozen=True, eq=False)
class TreeGeometry:
    """vertices : (n,) VERTEX_DTYPE; indices : (m * 3,) uint32; part_ids : (p,) branch id per part
    (-1 for the trunk); bounds : ((3,), (3,)) metres; part_lo, part_hi : (p, 3) metres, each part's box
    (NaN for a part without vertices)."""

    vertices: np.ndarray
    indices: np.ndarray
    part_ids: np.ndarray
    bounds: tuple[np.ndarray, np.ndarray]
    part_lo: np.ndarray
    part_hi: np.ndarray

    @property
    def triangle_count(self) -> int:
        return len(self.indices) // 3


def part_meshes(tree: Tree, sides: int = 12) -> list[Mesh]:
    """Meshes of the trunk then each branch, built from circles where a part has no mesh."""
    parts = [tree.trunk.mesh if tree.trunk.mesh is not None else circles_to_mesh(tree.trunk.circles, sides)]
    parts += [b.mesh if b.mesh is not None else circles_to_mesh(b.circles, sides) for b in tree.branches]
    return [m.with_normals() for m in parts]


def build_geometry(tree: Tree, sides: int = 12) -> TreeGeometry:
    """All parts of ``tree`` in one interleaved vertex array and one index array."""
    meshes = part_meshes(tree, sides)
    counts = np.array([len(m.vertices) for m in meshes])
    total = int(counts.sum())
    vertices = np.zeros(total, dtype=VERTEX_DTYPE)
    if total:
        vertices["position"] = np.concatenate([m.vertices for m in meshes])
        vertices["normal"] = np.concatenate([m.normals for m in meshes if m.normals is not None])
        vertices["uv"] = np.concatenate([m.uvs if m.uvs is not None else np.zeros((len(m.vertices), 2))
                                         for m in meshes])
        vertices["has_uv"] = np.repeat([0.0 if m.uvs is None else 1.0 for m in meshes], counts)
        vertices["part"] = np.repeat(np.arange(len(meshes), dtype=np.int32), counts)
    offsets = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64)
    indices = np.concatenate([m.faces.reshape(-1) + off for m, off in zip(meshes, offsets)] or [np.zeros(0)])
    part_ids = np.array([-1] + [b.id for b in tree.branches], dtype=np.int64)
    part_lo = np.full((len(meshes), 3), np.nan)
    part_hi = np.full((len(meshes), 3), np.nan)
    if total:
        pos = vertices["position"].astype(np.float64)
        lo, hi = pos.min(axis=0), pos.max(axis=0)
        full = counts > 0
        part_lo[full] = np.minimum.reduceat(pos, offsets[full], axis=0)
        part_hi[full] = np.maximum.reduceat(pos, offsets[full], axis=0)
    else:
        lo, hi = np.zeros(3), np.ones(3)
    lo[2] = min(lo[2], tree.ground_z)
    return TreeGeometry(vertices, indices.astype(np.uint32), part_ids, (lo, hi), part_lo, part_hi)


def screen_rect(lo: np.ndarray, hi: np.ndarray, view_proj: np.ndarray, width: int, height: int,
                margin: float = 4.0) -> tuple[float, float, float, float]:
    """GL pixel rectangle (x0, y0, x1, y1), origin bottom-left, holding the boxes ``lo``/``hi`` (k, 3)
    projected by ``view_proj`` (4x4), grown by ``margin`` pixels; the whole view when a box is behind the eye."""
    lo, hi = np.asarray(lo, np.float64).reshape(-1, 3), np.asarray(hi, np.float64).reshape(-1, 3)
    keep = np.isfinite(lo).all(axis=1) & np.isfinite(hi).all(axis=1)
    lo, hi = lo[keep], hi[keep]
    if not len(lo):
        return (0.0, 0.0, -1.0, -1.0)
    pick = np.array([[i >> k & 1 for k in range(3)] for i in range(8)], dtype=bool)  # (8, 3) corner masks
    corners = np.where(pick[None], hi[:, None, :], lo[:, None, :]).reshape(-1, 3)
    clip = np.column_stack([corners, np.ones(len(corners))]) @ np.asarray(view_proj, np.float64).T
    if (clip[:, 3] <= 1e-6).any():
        return (0.0, 0.0, float(width), float(height))
    ndc = clip[:, :2] / clip[:, 3:4]
    x = (ndc[:, 0] + 1.0) * 0.5 * width
    y = (ndc[:, 1] + 1.0) * 0.5 * height
    return (float(x.min() - margin), float(y.min() - margin), float(x.max() + margin), float(y.max() + margin))
