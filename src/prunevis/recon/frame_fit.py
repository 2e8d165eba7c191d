"""How well a model explains one RGB-D frame: its silhouette and depth ray-cast into the camera.

Both routes (``prunevis reconstruct`` on a frame's cloud, ``prunevis stereo --color``) report the same
three figures through ``frame_figures``: the silhouette IoU against the tree mask, the fraction of mask
pixels the model covers, and the median |model depth - measured depth| over mask pixels with depth.
Ray casting is Open3D's RaycastingScene (CPU), one ray per pixel of the 8 x 8 tiles the mask and the
model's projected triangles touch, through the pixel's centre at integer (col, row), as the frame's
points were projected.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np

from ..model.frustum import circles_to_mesh
from ..model.tree import Tree
from .depth import LevelledCloud


class Pinhole(Protocol):
    """A pinhole camera (e.g. ``stereo.camera.Camera``): focal lengths, principal point, size in pixels."""

    @property
    def fx(self) -> float: ...
    @property
    def fy(self) -> float: ...
    @property
    def cx(self) -> float: ...
    @property
    def cy(self) -> float: ...
    @property
    def width(self) -> int: ...
    @property
    def height(self) -> int: ...


@dataclass(frozen=True)
class FrameFigures:
    """iou, coverage in 0..1; depth_error_m the median absolute depth difference (m), None where no mask
    pixel with depth is hit; the pixel counts behind them."""

    iou: float
    coverage: float
    depth_error_m: float | None
    mask_px: int
    model_px: int
    depth_px: int

    def as_dict(self) -> dict[str, float | int | None]:
        return {"silhouette_iou": round(self.iou, 4), "mask_covered": round(self.coverage, 4),
                "median_depth_error_m": None if self.depth_error_m is None else round(self.depth_error_m, 5),
                "mask_px": self.mask_px, "model_px": self.model_px, "mask_px_with_depth": self.depth_px}


def tree_parts(tree: Tree, sides: int = 12) -> list[tuple[np.ndarray, np.ndarray]]:
    """(vertices (n, 3) metres, faces (m, 3)) of the trunk and every branch, in the tree's frame."""
    meshes = [tree.trunk.mesh or circles_to_mesh(tree.trunk.circles, sides)]
    meshes += [b.mesh or circles_to_mesh(b.circles, sides) for b in tree.branches]
    return [(m.vertices, m.faces) for m in meshes]


TILE_PX = 8


def model_depth(parts: Sequence[tuple[np.ndarray, np.ndarray]], sensor_to_tree: np.ndarray, camera: Pinhole,
                keep: np.ndarray | None = None) -> np.ndarray:
    """(height, width) depth along the optical axis (m) of the parts (tree frame) seen by ``camera``
    whose sensor frame ``sensor_to_tree`` (4, 4) maps into the tree's; inf where no part is hit.
    Rays are cast only in the 8 x 8 pixel tiles that a triangle's projected bounding box touches, and in
    those where ``keep`` (h, w) bool is set."""
    import open3d as o3d

    out = np.full((camera.height, camera.width), np.inf)
    if not parts:
        return out
    tree_to_sensor = np.linalg.inv(np.asarray(sensor_to_tree, dtype=np.float64))
    scene = o3d.t.geometry.RaycastingScene()
    moved = []
    for v, f in parts:
        vs = np.asarray(v, np.float64) @ tree_to_sensor[:3, :3].T + tree_to_sensor[:3, 3]
        moved.append((vs, np.asarray(f, np.int64)))
        scene.add_triangles(o3d.core.Tensor(vs.astype(np.float32)), o3d.core.Tensor(moved[-1][1].astype(np.uint32)))
    tiles = _tiles(moved, camera)
    if keep is not None:
        th, tw = tiles.shape
        pad = np.zeros((th * TILE_PX, tw * TILE_PX), bool)
        pad[:camera.height, :camera.width] = keep
        tiles |= pad.reshape(th, TILE_PX, tw, TILE_PX).any(axis=(1, 3))
    ti, tj = np.nonzero(tiles)
    if not len(ti):
        return out
    dr, dc = np.mgrid[0:TILE_PX, 0:TILE_PX]
    rows = (ti[:, None, None] * TILE_PX + dr[None]).reshape(-1)
    cols = (tj[:, None, None] * TILE_PX + dc[None]).reshape(-1)
    inside = (rows < camera.height) & (cols < camera.width)
    rows, cols = rows[inside], cols[inside]
    rays = np.zeros((len(rows), 6), np.float32)
    rays[:, 3] = (cols - camera.cx) / camera.fx
    rays[:, 4] = (rows - camera.cy) / camera.fy
    rays[:, 5] = 1.0  # unit z: the hit distance is the depth along the optical axis
    out[rows, cols] = scene.cast_rays(o3d.core.Tensor(rays))["t_hit"].numpy()
    return out


def _tiles(parts: list[tuple[np.ndarray, np.ndarray]], camera: Pinhole) -> np.ndarray:
    """(ceil(h / 8), ceil(w / 8)) bool: the tiles touched by the projected bounding box of a triangle (boxes
    summed into a difference image, any size); every tile where a triangle reaches behind the camera."""
    th, tw = -(-camera.height // TILE_PX), -(-camera.width // TILE_PX)
    count = np.zeros((th + 1, tw + 1), np.int64)
    for vs, f in parts:
        z = vs[:, 2]
        if (z[f] <= 1e-3).any():
            return np.ones((th, tw), bool)
        u = (vs[:, 0] / z * camera.fx + camera.cx)[f]
        w = (vs[:, 1] / z * camera.fy + camera.cy)[f]
        r0, r1 = np.floor(w.min(axis=1) / TILE_PX), np.floor(w.max(axis=1) / TILE_PX)
        c0, c1 = np.floor(u.min(axis=1) / TILE_PX), np.floor(u.max(axis=1) / TILE_PX)
        seen = (r1 >= 0) & (r0 < th) & (c1 >= 0) & (c0 < tw)
        r0, r1 = np.clip(r0[seen], 0, th - 1).astype(np.int64), np.clip(r1[seen], 0, th - 1).astype(np.int64) + 1
        c0, c1 = np.clip(c0[seen], 0, tw - 1).astype(np.int64), np.clip(c1[seen], 0, tw - 1).astype(np.int64) + 1
        for rr, cc, sign in ((r0, c0, 1), (r0, c1, -1), (r1, c0, -1), (r1, c1, 1)):
            np.add.at(count, (rr, cc), sign)
    return count.cumsum(axis=0).cumsum(axis=1)[:th, :tw] > 0


def frame_figures(parts: Sequence[tuple[np.ndarray, np.ndarray]], sensor_to_tree: np.ndarray, camera: Pinhole,
                  mask: np.ndarray, depth_m: np.ndarray) -> FrameFigures:
    """The three figures of a model (``tree_parts``, tree frame) against a frame: ``mask`` (h, w) bool,
    ``depth_m`` (h, w) metres (NaN or <= 0: no depth)."""
    mask = np.asarray(mask, bool)
    if mask.shape != (camera.height, camera.width) or np.shape(depth_m) != mask.shape:
        raise ValueError(f"mask {mask.shape} and depth {np.shape(depth_m)} must be {camera.height}x{camera.width}")
    z = model_depth(parts, sensor_to_tree, camera, keep=mask)
    model = np.isfinite(z)
    inter, union = int((model & mask).sum()), int((model | mask).sum())
    measured = np.asarray(depth_m, np.float64)
    with_depth = mask & np.isfinite(measured) & (measured > 0)
    both = with_depth & model
    error = float(np.median(np.abs(z[both] - measured[both]))) if both.any() else None
    return FrameFigures(inter / union if union else 0.0, inter / max(int(mask.sum()), 1), error,
                        int(mask.sum()), int(model.sum()), int(with_depth.sum()))


def sensor_to_tree(levelled: Sequence[LevelledCloud], merges: Sequence[dict], turn: np.ndarray | None = None,
                   back: np.ndarray | None = None) -> list[np.ndarray]:
    """Per view (4, 4): the input's sensor frame (metres; a cloud file's own axes) into the tree's frame.
    A cloud file's points are turned (``turn`` (3, 3), up to +z) and recentred, levelled
    (``LevelledCloud.transform``) and the tree turned ``back`` (3, 3) about +z and moved back by the
    recentring, which cancels; a capture's later views are merged (each merge's "transform")."""
    first, last = np.eye(4), np.eye(4)
    first[:3, :3] = np.eye(3) if turn is None else turn
    last[:3, :3] = np.eye(3) if back is None else back
    out = [last @ levelled[0].transform @ first]
    out += [np.asarray(m["transform"]) @ lv.transform for m, lv in zip(merges, levelled[1:])]
    return out


def recorded_frame_fit(folder: Path | None) -> dict | None:
    """The frame figures (``FrameFigures.as_dict``) recorded beside a reconstructed tree directory:
    reconstruction.json's or stereo_report.json's "frame_fit"; None where neither records them."""
    from ..model.textio import read_json

    for name in ("reconstruction.json", "stereo_report.json"):
        record = None if folder is None else Path(folder) / name
        doc = read_json(record) if record is not None and record.is_file() else None
        if isinstance(doc, dict) and isinstance(doc.get("frame_fit"), dict):
            return {"record": name, **doc["frame_fit"]}
    return None


def frame_fit_line(fit: dict) -> str:
    """One terminal line of the figures."""
    err = fit.get("median_depth_error_m")
    return (f"frame fit ({fit.get('record', 'this run')}): silhouette IoU {fit['silhouette_iou']:.2f}, "
            f"{100 * fit['mask_covered']:.0f}% of the mask covered, median depth error "
            f"{'-' if err is None else f'{1000 * err:.1f} mm'}")
