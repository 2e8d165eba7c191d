"""Synthetic rectified binocular pairs of a tree, with known calibration and truth (the citrus route's input).

Rendering is by ray casting with Open3D's RaycastingScene (CPU, no GL context needed): the tree's part
meshes are hit by one ray per pixel for each camera; bark is shaded (Lambert + ambient) with a procedural
texture fixed to the bark surface in 3D, so both views see the same texture. The distracting background
is a textured backdrop of foliage and sky colours 3.5 m behind the tree and a grass ground, hit by the
same rays (so it has its own, smaller disparity). Leaves and citrus fruit are optional. A Bumblebee2-like
pair: 12 cm baseline.

    out_dir/left.png, right.png     RGB, 8 bit
    out_dir/calib.json              fx fy cx cy width height baseline_m camera_to_tree max_disparity_px
    out_dir/truth/depth_left_mm.png 16-bit depth of the left view in mm (tree and background)
    out_dir/truth/mask_left.png     255 where the left view sees the tree
    out_dir/truth/tree/             the tree itself (canonical tree directory)
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..model import Tree, write_tree_dir
from ..model.atomic import atomic_directory
from ..model.frustum import circles_to_mesh
from ..model.images import encode_png

BASELINE_M = 0.12
BACKDROP_BEHIND_M = 3.5
BARK_RGB = np.array([0.45, 0.31, 0.20])
LEAF_RGB = np.array([0.22, 0.50, 0.14])
FRUIT_RGB = np.array([0.98, 0.55, 0.08])  # citrus orange: a hue close to bark's, much brighter and purer
FRUIT_RADIUS_M = 0.035
LEAF_SIZE_M = (0.06, 0.025)
LIGHT = np.array([0.45, -0.6, 0.66])


def _camera(tree: Tree, size: tuple[int, int], distance_m: float) -> tuple[dict, np.ndarray]:
    """Intrinsics framing the whole tree from the front (-y) and camera_to_tree (4, 4)."""
    pts = [tree.trunk.circles.centers] + [b.circles.centers for b in tree.branches]
    allp = np.concatenate(pts)
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    centre = 0.5 * (lo + hi)
    w, h = size
    eye = np.array([centre[0], lo[1] - distance_m, centre[2]])
    half = 0.55 * max(hi[2] - lo[2], (hi[0] - lo[0]) * h / w, 0.2)
    f = 0.5 * h / (half / (centre[1] - eye[1]))
    c2t = np.array([[1.0, 0, 0, eye[0]], [0, 0, 1.0, eye[1]], [0, -1.0, 0, eye[2]], [0, 0, 0, 1.0]])
    nearest = max(float(lo[1] - eye[1]) - 0.1, 0.3)
    calib = {"fx": f, "fy": f, "cx": (w - 1) / 2.0, "cy": (h - 1) / 2.0, "width": w, "height": h,
             "baseline_m": BASELINE_M, "camera_to_tree": c2t.tolist(),
             "max_disparity_px": int(np.ceil(f * BASELINE_M / nearest / 16.0) * 16)}
    return calib, c2t


def _texture(rng: np.random.Generator, n: int = 384) -> np.ndarray:
    """(n, n, 3) float foliage-and-sky backdrop texture, values 0..1."""
    from scipy import ndimage

    field = sum(ndimage.gaussian_filter(rng.normal(size=(n, n)), s) * s for s in (2, 6, 16))
    field = (field - field.mean()) / (field.std() + 1e-12)
    detail = ndimage.gaussian_filter(rng.normal(size=(n, n)), 1.0)
    palette = np.array([[0.62, 0.75, 0.90], [0.50, 0.55, 0.58], [0.35, 0.55, 0.22], [0.18, 0.36, 0.12],
                        [0.42, 0.50, 0.20]])
    idx = np.clip(((field + 2.0) / 4.0 * len(palette)).astype(int), 0, len(palette) - 1)
    return np.clip(palette[idx] * (1.0 + 0.25 * detail[..., None] / (detail.std() + 1e-12)), 0, 1)


def _bark_pattern(p: np.ndarray) -> np.ndarray:
    """(k,) bark brightness factor for surface points p (k, 3) metres: ridges along the axis plus grain."""
    s = np.sin(90.0 * p[:, 0] + 17.0 * p[:, 2]) * np.sin(70.0 * p[:, 1] - 23.0 * p[:, 2])
    g = np.sin(260.0 * p[:, 2] + 31.0 * p[:, 0]) * np.cos(210.0 * p[:, 0] - 190.0 * p[:, 1])
    return 0.8 + 0.16 * s + 0.1 * g


def _foliage(tree: Tree, rng: np.random.Generator, leaves: bool, fruit: bool
             ) -> tuple[tuple[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]:
    """Leaf and fruit meshes (vertices, faces) hung on the branches, vectorized (one mesh each)."""
    import open3d as o3d

    centres = np.concatenate([b.circles.centers for b in tree.branches]) if tree.branches else np.zeros((0, 3))
    radii = np.concatenate([b.circles.radii for b in tree.branches]) if tree.branches else np.zeros(0)
    empty = (np.zeros((0, 3)), np.zeros((0, 3), np.int64))
    out = []
    for wanted, count, make in ((leaves, 10, "leaf"), (fruit, 2, "fruit")):
        n = count * len(tree.branches) if wanted and len(centres) else 0
        if n == 0:
            out.append(empty)
            continue
        pick = rng.integers(0, len(centres), n)
        side = rng.normal(size=(n, 3))
        side /= np.linalg.norm(side, axis=1, keepdims=True)
        if make == "fruit":
            sphere = o3d.geometry.TriangleMesh.create_sphere(radius=FRUIT_RADIUS_M, resolution=8)
            tv, tf = np.asarray(sphere.vertices), np.asarray(sphere.triangles)
            at = centres[pick] + side * (radii[pick] + FRUIT_RADIUS_M + 0.005)[:, None]
            verts = (at[:, None, :] + tv[None]).reshape(-1, 3)
        else:  # a diamond leaf: 4 vertices, 2 triangles, random orientation
            length, width = LEAF_SIZE_M
            other = np.cross(side, rng.normal(size=(n, 3)))
            other /= np.linalg.norm(other, axis=1, keepdims=True)
            base = centres[pick] + side * radii[pick][:, None]
            verts = np.stack([base, base + side * length / 2 + other * width / 2, base + side * length,
                              base + side * length / 2 - other * width / 2], 1).reshape(-1, 3)
            tv, tf = np.zeros((4, 3)), np.array([[0, 1, 2], [0, 2, 3]])
        faces = (tf[None] + (np.arange(n) * len(tv))[:, None, None]).reshape(-1, 3)
        out.append((verts, faces))
    return out[0], out[1]


def _render(scene: object, tree: Tree, calib: dict, c2t: np.ndarray, offset_x: float, texture: np.ndarray | None,
            rng: np.random.Generator, n_tree: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """RGB (h, w, 3) uint8, depth along the optical axis (h, w) metres and tree mask (h, w) of one camera.

    Geometries 0 .. n_tree - 1 are the tree's parts, n_tree the leaves, n_tree + 1 the fruit."""
    import open3d as o3d

    w, h = calib["width"], calib["height"]
    cols, rows = np.meshgrid(np.arange(w), np.arange(h))
    dirs_cam = np.stack([(cols - calib["cx"]) / calib["fx"], (rows - calib["cy"]) / calib["fy"], np.ones((h, w))], -1)
    rot = c2t[:3, :3]
    origin = c2t[:3, 3] + rot[:, 0] * offset_x
    dirs = dirs_cam.reshape(-1, 3) @ rot.T
    rays = np.concatenate([np.broadcast_to(origin, dirs.shape), dirs], 1).astype(np.float32)
    hit = scene.cast_rays(o3d.core.Tensor(rays))  # type: ignore[attr-defined]
    t_hit = hit["t_hit"].numpy().astype(np.float64)  # in units of |dir|; dir has z_cam = 1 -> depth
    normals = hit["primitive_normals"].numpy().astype(np.float64)
    gid = hit["geometry_ids"].numpy().astype(np.int64)
    solid = np.isfinite(t_hit)
    on_tree = solid & (gid < n_tree)
    sky = np.array([0.80, 0.86, 0.93])
    colour = np.tile(sky, (len(dirs), 1))
    depth = np.where(solid, t_hit, np.inf)
    nrm_all = normals * np.where(np.sum(normals * dirs, 1) > 0, -1.0, 1.0)[:, None]
    lam_all = np.clip(nrm_all @ (LIGHT / np.linalg.norm(LIGHT)), 0.0, 1.0)
    for kind, rgb in ((n_tree, LEAF_RGB), (n_tree + 1, FRUIT_RGB)):
        sel = solid & (gid == kind)
        colour[sel] = rgb * (0.5 + 0.55 * lam_all[sel])[:, None]
    if texture is not None:
        # backdrop plane (depth = d_back) and grass ground (z = ground_z)
        d_back = BACKDROP_BEHIND_M + float(np.max(np.concatenate([b.circles.centers for b in tree.branches]
                                                                 + [tree.trunk.circles.centers])[:, 1] - origin[1]))
        with np.errstate(divide="ignore", invalid="ignore"):
            t_ground = (tree.ground_z - origin[2]) / dirs[:, 2]
        t_ground = np.where(t_ground > 0, t_ground, np.inf)
        ground = ~solid & (t_ground < d_back)
        back = ~solid & ~ground
        bp = origin + dirs[back] * d_back
        n = texture.shape[0]
        u = np.mod((bp[:, 0] + 5.0) / 10.0 * n, n).astype(int)
        v = np.mod((bp[:, 2] + 2.0) / 10.0 * n, n).astype(int)
        colour[back] = texture[v, u]
        depth[back] = d_back
        gp = origin + dirs[ground] * t_ground[ground, None]
        grass = 0.75 + 0.25 * np.sin(40 * gp[:, 0]) * np.sin(37 * gp[:, 1])
        colour[ground] = np.array([0.30, 0.45, 0.18]) * grass[:, None]
        depth[ground] = t_ground[ground]
    p = origin + dirs[on_tree] * t_hit[on_tree, None]
    colour[on_tree] = BARK_RGB * (0.45 + 0.6 * lam_all[on_tree])[:, None] * _bark_pattern(p)[:, None]
    img = np.clip(colour.reshape(h, w, 3) * 255.0 + rng.normal(0, 2.0, (h, w, 3)), 0, 255).astype(np.uint8)
    return img, depth.reshape(h, w), on_tree.reshape(h, w)


def write_stereo_pair(tree: Tree, out_dir: Path, seed: int = 0, background: bool = True,
                      size: tuple[int, int] = (768, 1024), distance_m: float = 2.5, leaves: bool = False,
                      fruit: bool = False) -> Path:
    """Render a rectified left/right pair of ``tree`` into ``out_dir`` (layout in the module docstring).

    size : (width, height) pixels; distance_m : from the camera to the tree's front; leaves, fruit: hang
    green leaves (10 per branch) and orange fruit (2 per branch, 7 cm) on the branches; they occlude the
    tree and are not part of its mask or truth. Returns ``out_dir``. The same arguments give the same files.
    """
    import open3d as o3d

    rng = np.random.default_rng(seed)
    calib, c2t = _camera(tree, size, distance_m)
    scene = o3d.t.geometry.RaycastingScene()
    parts = [tree.trunk.mesh or circles_to_mesh(tree.trunk.circles, 16)]
    parts += [b.mesh or circles_to_mesh(b.circles, 16) for b in tree.branches]
    for mesh in parts:
        scene.add_triangles(o3d.core.Tensor(mesh.vertices.astype(np.float32)),
                            o3d.core.Tensor(mesh.faces.astype(np.uint32)))
    for verts, faces in _foliage(tree, rng, leaves, fruit):  # always two geometries: ids stay fixed
        verts = verts if len(verts) else np.zeros((3, 3))
        faces = faces if len(faces) else np.array([[0, 1, 2]])  # degenerate: never hit
        scene.add_triangles(o3d.core.Tensor(verts.astype(np.float32)), o3d.core.Tensor(faces.astype(np.uint32)))
    texture = _texture(rng) if background else None
    left, depth, mask = _render(scene, tree, calib, c2t, 0.0, texture, rng, len(parts))
    right, _, _ = _render(scene, tree, calib, c2t, BASELINE_M, texture, rng, len(parts))
    out_dir = Path(out_dir)
    with atomic_directory(out_dir) as tmp:
        (tmp / "left.png").write_bytes(encode_png(left))
        (tmp / "right.png").write_bytes(encode_png(right))
        (tmp / "calib.json").write_text(json.dumps(calib, indent=1) + "\n")
        (tmp / "truth").mkdir()
        depth_mm = np.where(np.isfinite(depth), np.clip(depth * 1000.0, 0, 65535), 0).astype(np.uint16)
        (tmp / "truth" / "depth_left_mm.png").write_bytes(encode_png(depth_mm))
        (tmp / "truth" / "mask_left.png").write_bytes(encode_png((mask * 255).astype(np.uint8)))
        write_tree_dir(tree, tmp / "truth" / "tree")
    return out_dir
