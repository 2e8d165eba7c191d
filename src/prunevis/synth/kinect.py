"""A Kinect v2 in software: ray-cast depth views of a tree whose truth is known, written as a capture.

The scene is the tree's part meshes (metres, +z up), a floor at ``tree.ground_z`` and the walls of a
square room centred on the trunk (5.8 m wide, or wider so the cameras stand 1 m inside it). Each
view is a camera on a circle round the trunk, looking at the tree's middle, far enough for the whole
tree to fit the 60 deg vertical field of view (1.2-4 m). Depth is the z distance in the camera
frame (OpenCV convention: x right, y down, z forward), written as uint16 mm. The capture directory
is described in docs/capture-format.md.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import PrunevisError
from ..model.atomic import atomic_directory
from ..model.frustum import circles_to_mesh
from ..model.images import encode_png
from ..model.tree import Mesh, Tree
from ._kinect_noise import apply_noise, noise_level

CAPTURE_FORMAT = "prunevis-capture"
CAPTURE_VERSION = 1
ROOM_HALF_M = 2.9
VIEW_AZIMUTH_DEG = {"front": -90.0, "back": 90.0, "left": 180.0, "right": 0.0}


@dataclass(frozen=True)
class KinectIntrinsics:
    """Pinhole intrinsics (pixels) and the working range (metres) of the depth camera."""

    width: int = 512
    height: int = 424
    fx: float = 365.5
    fy: float = 365.5
    cx: float = 256.0
    cy: float = 212.0
    min_depth_m: float = 0.5
    max_depth_m: float = 4.5

    @property
    def matrix(self) -> np.ndarray:
        return np.array([[self.fx, 0, self.cx], [0, self.fy, self.cy], [0, 0, 1.0]])

    def as_json(self) -> dict[str, float | int]:
        return {"width": self.width, "height": self.height, "fx": self.fx, "fy": self.fy,
                "cx": self.cx, "cy": self.cy}


def view_azimuth_deg(view: str) -> float:
    """Azimuth (deg, about +z from +x) of the camera position for a view name: front, back, left,
    right or ``azNNN``."""
    if view in VIEW_AZIMUTH_DEG:
        return VIEW_AZIMUTH_DEG[view]
    if view.startswith("az"):
        try:
            return float(view[2:])
        except ValueError:
            pass
    raise PrunevisError(f"unknown view {view!r}: use front, back, left, right or azNNN (degrees)")


def look_at(eye: np.ndarray, target: np.ndarray) -> np.ndarray:
    """4x4 camera-to-world pose of a camera at ``eye`` looking at ``target`` (OpenCV axes, +z world up)."""
    forward = target - eye
    forward = forward / np.linalg.norm(forward)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right = right / np.linalg.norm(right)
    down = np.cross(forward, right)
    pose = np.eye(4)
    pose[:3, :3] = np.column_stack([right, down, forward])
    pose[:3, 3] = eye
    return pose


def tree_meshes(tree: Tree, sides: int = 16) -> list[Mesh]:
    """Part meshes, trunk first then branches in order (built from circles where a part has none)."""
    parts = [tree.trunk.mesh or circles_to_mesh(tree.trunk.circles, sides)]
    parts += [b.mesh or circles_to_mesh(b.circles, sides) for b in tree.branches]
    return parts


MAX_VIEW_DISTANCE_M = 4.0  # the farthest stand: the tree's near half stays inside the 4.5 m range


def _extent(tree: Tree) -> tuple[np.ndarray, float, float]:
    """The trunk base (3,), half the tree's height above the ground and its reach from the trunk (m)."""
    pts = np.concatenate([m.vertices for m in tree_meshes(tree, 6)])
    base = tree.trunk.circles.centers[0]
    return base, 0.5 * (float(pts[:, 2].max()) - tree.ground_z), float(np.max(np.linalg.norm(
        pts[:, :2] - base[:2], axis=1)))


def needed_view_distance(tree: Tree, intr: KinectIntrinsics) -> float:
    """The distance (m) from the tree's middle at which the whole tree fits the vertical field of view,
    with a margin for its reach (``_framing`` keeps it within 1.2 m to ``MAX_VIEW_DISTANCE_M``)."""
    _, half_h, reach = _extent(tree)
    return _fit_distance(half_h, reach, intr)


def _fit_distance(half_h: float, reach: float, intr: KinectIntrinsics) -> float:
    return float(1.1 * half_h / np.tan(np.arctan2(intr.cy, intr.fy)) + 0.3 * reach)


def _framing(tree: Tree, intr: KinectIntrinsics) -> tuple[np.ndarray, float]:
    """The point the cameras look at (3,) and their distance from it (m): the whole tree fits the
    vertical field of view, 1.2 m to ``MAX_VIEW_DISTANCE_M`` away."""
    base, half_h, reach = _extent(tree)
    distance = float(np.clip(_fit_distance(half_h, reach, intr), 1.2, MAX_VIEW_DISTANCE_M))
    return np.array([base[0], base[1], tree.ground_z + half_h]), distance


def view_pose(tree: Tree, azimuth_deg: float, intr: KinectIntrinsics, offset_deg: float = 0.0) -> np.ndarray:
    """Camera-to-world pose for a view at ``azimuth_deg`` (+ ``offset_deg`` along a sweep)."""
    target, distance = _framing(tree, intr)
    az = np.radians(azimuth_deg + offset_deg)
    eye = target + distance * np.array([np.cos(az), np.sin(az), 0.0])
    return look_at(eye, target)


class _Scene:
    """An Open3D RaycastingScene of the tree, its floor and the room walls."""

    def __init__(self, tree: Tree) -> None:
        import open3d as o3d

        self.scene = o3d.t.geometry.RaycastingScene()
        self.part_ids: list[int] = [-1]  # geometry id -> branch id (-1 trunk); background is not listed
        for mesh in tree_meshes(tree):
            self._add(mesh.vertices, mesh.faces)
        self.part_ids += [b.id for b in tree.branches]
        self.n_parts = len(self.part_ids)  # trunk and branches; the floor and walls follow
        target, distance = _framing(tree, KinectIntrinsics())
        h, g = max(ROOM_HALF_M, distance + 1.0), tree.ground_z
        floor = np.array([[-h, -h, g], [h, -h, g], [h, h, g], [-h, h, g]]) + [target[0], target[1], 0.0]
        self._add(floor, np.array([[0, 1, 2], [0, 2, 3]]))
        for k in range(4):
            a = np.radians(90.0 * k)
            c, s = np.cos(a), np.sin(a)
            corners = np.array([[h, -h, g], [h, h, g], [h, h, g + 3.0], [h, -h, g + 3.0]])
            rot = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
            self._add(corners @ rot.T + [target[0], target[1], 0.0], np.array([[0, 1, 2], [0, 2, 3]]))

    def _add(self, vertices: np.ndarray, faces: np.ndarray) -> None:
        import open3d as o3d

        self.scene.add_triangles(o3d.core.Tensor(vertices.astype(np.float32)),
                                 o3d.core.Tensor(faces.astype(np.uint32)))

    def cast(self, pose: np.ndarray, intr: KinectIntrinsics) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Clean depth (h, w) metres (0 = out of range), incidence angle (h, w) rad, part index (h, w)
        (0 trunk, k branch k-1, -1 background)."""
        import open3d as o3d

        v, u = np.mgrid[0:intr.height, 0:intr.width].astype(np.float64)
        d_cam = np.stack([(u - intr.cx) / intr.fx, (v - intr.cy) / intr.fy, np.ones_like(u)], axis=-1)
        d_world = d_cam @ pose[:3, :3].T
        rays = np.concatenate([np.broadcast_to(pose[:3, 3], d_world.shape), d_world], axis=-1)
        hit = self.scene.cast_rays(o3d.core.Tensor(rays.astype(np.float32)))
        depth = hit["t_hit"].numpy().astype(np.float64)  # ray z-component is 1: t equals camera z
        geom = hit["geometry_ids"].numpy().astype(np.int64)
        normals = hit["primitive_normals"].numpy().astype(np.float64)
        unit = d_world / np.linalg.norm(d_world, axis=-1, keepdims=True)
        cos = np.abs(np.sum(normals * unit, axis=-1))
        theta = np.arccos(np.clip(cos, 0.0, 1.0))
        ok = np.isfinite(depth) & (depth >= intr.min_depth_m) & (depth <= intr.max_depth_m)
        depth = np.where(ok, depth, 0.0)
        part = np.where(ok & (geom < self.n_parts), geom, -1)
        return depth, np.where(ok, theta, 0.0), part


def _label_image(part: np.ndarray) -> np.ndarray:
    """(h, w, 3) uint8 colour-labelled parts: trunk brown, branch k a fixed hue, background black."""
    hues = (np.arange(256) * 0.618034) % 1.0
    palette = (255 * np.stack([np.abs(hues * 6 - 3) - 1, 2 - np.abs(hues * 6 - 2), 2 - np.abs(hues * 6 - 4)],
                              axis=1).clip(0, 1)).astype(np.uint8)
    palette[0] = (120, 80, 40)
    img = palette[np.clip(part, 0, 255)]
    img[part < 0] = 0
    return img


def _shaded_image(theta: np.ndarray, depth: np.ndarray) -> np.ndarray:
    grey = (40 + 200 * np.cos(theta)).clip(0, 255).astype(np.uint8)
    grey[depth <= 0] = 0
    return np.repeat(grey[:, :, None], 3, axis=2)


def render_depth(tree: Tree, pose: np.ndarray, noise: str = "default", seed: int = 0,
                 intr: KinectIntrinsics | None = None,
                 scene: _Scene | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One noisy Kinect v2 frame: depth (h, w) metres (0 = no return), clean incidence (h, w) rad and
    part index (h, w) (see ``_Scene.cast``)."""
    intr = intr or KinectIntrinsics()
    scene = scene or _Scene(tree)
    depth, theta, part = scene.cast(pose, intr)
    noisy = apply_noise(depth, theta, noise_level(noise), np.random.default_rng(seed))
    noisy[(noisy < intr.min_depth_m) | (noisy > intr.max_depth_m)] = 0.0
    return noisy, theta, part


def write_capture(tree: Tree, capture_dir: Path, views: list[str], fusion: int = 0, noise: str = "default",
                  seed: int = 0, fusion_method: str = "points") -> Path:
    """Simulate a Kinect v2 capture of ``tree`` and write it to ``capture_dir`` (atomically).

    One folder per view with depth.png (uint16 mm, single frame) or cloud.ply (``fusion`` > 1: that
    many frames along a 20 deg sweep, fused by ``fusion_method``: "points" averages every frame's
    returns in 2 mm cubes, "tsdf" integrates them in a 4 mm TSDF volume as KinectFusion does; in the
    view's camera frame, metres),
    intrinsics.json, pose.json (4x4 camera-to-world, world = the tree's frame), color.png (shaded) and
    labels.png (colour per part). capture.json records the sensor-to-tree transform (the first view's
    pose), the noise level, fusion and seed. Returns ``capture_dir``.
    """
    from ._kinect_fusion import FUSION_METHODS

    if not views:
        raise PrunevisError("write_capture needs at least one view")
    if fusion_method not in FUSION_METHODS:
        raise PrunevisError(f"unknown fusion method {fusion_method!r}; choose one of {', '.join(FUSION_METHODS)}")
    noise_level(noise)
    if fusion < 0:
        raise PrunevisError(f"--fusion must be 0 or a positive frame count, got {fusion}")
    intr = KinectIntrinsics()
    scene = _Scene(tree)
    files: dict[str, bytes] = {}
    poses = {}
    for vi, view in enumerate(views):
        az = view_azimuth_deg(view)
        pose = view_pose(tree, az, intr)
        poses[view] = pose
        frame_seed = [seed, vi, 0]
        depth, theta, part = render_depth(tree, pose, noise, np.random.default_rng(frame_seed).integers(2**31),
                                          intr, scene)
        files[f"{view}/intrinsics.json"] = json.dumps(intr.as_json(), indent=1).encode()
        files[f"{view}/pose.json"] = json.dumps({"camera_to_world": pose.tolist()}, indent=1).encode()
        files[f"{view}/color.png"] = encode_png(_shaded_image(theta, depth))
        files[f"{view}/labels.png"] = encode_png(_label_image(part))
        if fusion > 1:
            fuse = FUSION_METHODS[fusion_method]
            files[f"{view}/cloud.ply"] = fuse(tree, scene, az, fusion, noise, [seed, vi], intr)
        else:
            files[f"{view}/depth.png"] = encode_png(np.round(depth * 1000.0).astype(np.uint16))
    meta = {"format": CAPTURE_FORMAT, "version": CAPTURE_VERSION, "sensor": "kinect-v2 (simulated)",
            "views": list(views), "noise": noise, "fusion": int(fusion),
            "fusion_method": fusion_method if fusion > 1 else None, "seed": int(seed), "units": "m",
            "world": "tree frame, +z up", "sensor_to_tree": poses[views[0]].tolist(),
            "label_parts": scene.part_ids}
    capture_dir = Path(capture_dir)
    with atomic_directory(capture_dir) as tmp:
        for rel, data in files.items():
            (tmp / rel).parent.mkdir(parents=True, exist_ok=True)
            (tmp / rel).write_bytes(data)
        (tmp / "capture.json").write_text(json.dumps(meta, indent=1) + "\n")
    return capture_dir
