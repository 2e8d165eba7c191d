"""The tree as one vertex buffer: every part's mesh with a per-vertex part index (vectorized).

Part 0 is the trunk, part i + 1 is ``tree.branches[i]``. Parts without a mesh are built from their
circles (``circles_to_mesh``). Bark texture coordinates are settled here, once per mesh, so the fragment
shader makes one texture fetch: a part with its own coordinates gets its seam split (a triangle running
across u = 0 gets copies of its vertices at u + 1); a part without them (tree4's OBJ) is mapped planarly
triangle by triangle onto the world plane its face is most parallel to (x: (y, z), y: (x, z), z: (x, y);
the CPU form of triplanar mapping), vertices shared by faces on different planes being duplicated.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model import Mesh, Tree
from ..model.frustum import circles_to_mesh

# interleaved vertex layout: position (3), normal (3), uv (2) as float32, then part (int32)
VERTEX_DTYPE = np.dtype([("position", np.float32, 3), ("normal", np.float32, 3), ("uv", np.float32, 2),
                         ("part", np.int32)])
TRIPLANAR_SCALE = 12.0  # bark texture repeats per metre where a mesh has no texture coordinates
_PLANES = np.array([[1, 2], [0, 2], [0, 1]])  # world axes (s, t) of the plane picked by the dominant normal axis


@dataclass(frozen=True, eq=False)
class TreeGeometry:
    """vertices : (n,) VERTEX_DTYPE; indices : (m * 3,) uint32; part_ids : (p,) branch id per part
    (-1 for the trunk); bounds : ((3,), (3,)) metres; part_lo, part_hi : (p, 3) metres, each part's box
    (NaN for a part without vertices); index_ranges : (p, 2) int64 [first, end) of each part's indices
    (parts lie one after the other, so visible parts are drawn as runs of the index buffer)."""

    vertices: np.ndarray
    indices: np.ndarray
    part_ids: np.ndarray
    bounds: tuple[np.ndarray, np.ndarray]
    part_lo: np.ndarray
    part_hi: np.ndarray
    index_ranges: np.ndarray

    @property
    def triangle_count(self) -> int:
        return len(self.indices) // 3


def part_meshes(tree: Tree, sides: int = 12) -> list[Mesh]:
    """Meshes of the trunk then each branch, built from circles where a part has no mesh."""
    parts = [tree.trunk.mesh if tree.trunk.mesh is not None else circles_to_mesh(tree.trunk.circles, sides)]
    parts += [b.mesh if b.mesh is not None else circles_to_mesh(b.circles, sides) for b in tree.branches]
    return [m.with_normals() for m in parts]


def split_uv_seam(mesh: Mesh) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(source vertex (k,), uvs (k, 2), faces (m, 3)) of ``mesh`` with its u seam split: the vertices of a
    face spanning more than half a turn of u get copies at u + 1 (u = 0..1 runs round the branch once)."""
    uvs = np.asarray(mesh.uvs, np.float64)
    faces = np.asarray(mesh.faces, np.int64).reshape(-1, 3)
    n = len(uvs)
    fu = uvs[faces, 0]
    wraps = (fu.max(axis=1) - fu.min(axis=1)) > 0.5
    lift = wraps[:, None] & (fu < 0.5)  # (m, 3) corners that take the copy at u + 1
    keys = faces + n * lift
    used, inverse = np.unique(keys.reshape(-1), return_inverse=True)
    source = used % n
    out = uvs[source].copy()
    out[:, 0] += used >= n
    return source, out, inverse.reshape(-1, 3)


def planar_uvs(mesh: Mesh, scale: float = TRIPLANAR_SCALE) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(source vertex (k,), uvs (k, 2), faces (m, 3)): each face textured on the world plane its normal
    is most parallel to, ``scale`` repeats per metre; a vertex is copied once per plane its faces use."""
    verts = np.asarray(mesh.vertices, np.float64)
    faces = np.asarray(mesh.faces, np.int64).reshape(-1, 3)
    tri = verts[faces]
    face_normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    axis = np.argmax(np.abs(face_normal), axis=1)  # (m,) 0, 1, 2
    keys = faces * 3 + axis[:, None]
    used, inverse = np.unique(keys.reshape(-1), return_inverse=True)
    source, plane = used // 3, used % 3
    uvs = np.take_along_axis(verts[source], _PLANES[plane], axis=1) * scale
    return source, uvs, inverse.reshape(-1, 3)


def build_geometry(tree: Tree, sides: int = 12, triplanar_scale: float = TRIPLANAR_SCALE) -> TreeGeometry:
    """All parts of ``tree`` in one interleaved vertex array and one index array (texture coordinates
    settled per part: see the module docstring)."""
    meshes = part_meshes(tree, sides)
    pieces = [split_uv_seam(m) if m.uvs is not None else planar_uvs(m, triplanar_scale) for m in meshes]
    counts = np.array([len(src) for src, _, _ in pieces], dtype=np.int64)
    total = int(counts.sum())
    vertices = np.zeros(total, dtype=VERTEX_DTYPE)
    if total:
        vertices["position"] = np.concatenate([m.vertices[src] for m, (src, _, _) in zip(meshes, pieces)])
        vertices["normal"] = np.concatenate([np.asarray(m.normals)[src] for m, (src, _, _) in zip(meshes, pieces)])
        vertices["uv"] = np.concatenate([uv for _, uv, _ in pieces])
        vertices["part"] = np.repeat(np.arange(len(meshes), dtype=np.int32), counts)
    offsets = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64)
    indices = np.concatenate([f.reshape(-1) + off for (_, _, f), off in zip(pieces, offsets)] or [np.zeros(0)])
    ends = np.cumsum([f.size for _, _, f in pieces]).astype(np.int64)
    index_ranges = np.column_stack([ends - [f.size for _, _, f in pieces], ends]).reshape(-1, 2)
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
    return TreeGeometry(vertices, indices.astype(np.uint32), part_ids, (lo, hi), part_lo, part_hi, index_ranges)


def visible_runs(index_ranges: np.ndarray, visible: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(first (r,), count (r,)) int64 of the index-buffer runs holding the ``visible`` (p,) bool parts,
    neighbouring parts merged into one run (so a whole tree is one draw)."""
    rows = np.asarray(index_ranges, np.int64).reshape(-1, 2)[np.asarray(visible, bool)]
    rows = rows[rows[:, 1] > rows[:, 0]]
    if not len(rows):
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    starts = np.concatenate([[True], rows[1:, 0] != rows[:-1, 1]])
    first = rows[starts, 0]
    last = np.concatenate([np.nonzero(starts)[0][1:] - 1, [len(rows) - 1]])
    return first, rows[last, 1] - first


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


def part_screen_boxes(lo: np.ndarray, hi: np.ndarray, view_proj: np.ndarray, width: int, height: int,
                      margin: float = 2.0) -> np.ndarray:
    """(p, 4) GL pixel rectangles (x0, y0, x1, y1), origin bottom-left, one per box ``lo``/``hi`` (p, 3)
    projected by ``view_proj``, grown by ``margin`` pixels: the whole view for a box reaching behind the eye,
    an empty one (NaN) for a part without vertices."""
    lo, hi = np.asarray(lo, np.float64).reshape(-1, 3), np.asarray(hi, np.float64).reshape(-1, 3)
    pick = np.array([[i >> k & 1 for k in range(3)] for i in range(8)], dtype=bool)
    corners = np.where(pick[None], hi[:, None, :], lo[:, None, :])  # (p, 8, 3)
    clip = np.concatenate([corners, np.ones(corners.shape[:2] + (1,))], axis=2) @ np.asarray(view_proj).T
    w = clip[..., 3]
    behind = (w <= 1e-6).any(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        x = (clip[..., 0] / w + 1.0) * 0.5 * width
        y = (clip[..., 1] / w + 1.0) * 0.5 * height
    boxes = np.column_stack([x.min(axis=1) - margin, y.min(axis=1) - margin,
                             x.max(axis=1) + margin, y.max(axis=1) + margin])
    boxes[behind] = (0.0, 0.0, float(width), float(height))
    boxes[~np.isfinite(lo).all(axis=1) | ~np.isfinite(hi).all(axis=1)] = np.nan
    return boxes
