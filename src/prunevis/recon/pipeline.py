"""The reconstruction pipeline: capture (or point cloud) -> stacked-circle tree.

Stages: load -> clouds (depth to points, background, flying pixels, floor) -> merge (skeleton
features + ICP) -> segment (trunk circles, branch pieces) -> branches (RANSAC cylinder, layered
circles). ``reconstruct`` returns the tree, a provenance record and the intermediate clouds.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import PrunevisError
from ..model.tree import StackedCircles, Tree, Trunk
from .branches import fit_branches
from .capture import find_capture, read_capture
from .clouds import read_cloud, to_metres_z_up, up_rotation
from .config import ReconConfig
from .depth import LevelledCloud, clip_range, depth_to_points, level_cloud, thin, thin_and_denoise
from .fit_figures import reconstruction_fit
from .frame_fit import sensor_to_tree
from .merge import merge_views, skeleton
from .orient import moved
from .segment import noise_scaled, segment_tree, trunk_seed
from .topology import segment_by_topology
from .woody import require_woody

STAGES = ("load", "clouds", "merge", "segment", "branches")
Progress = Callable[[int, int, str], None]


@dataclass(frozen=True, eq=False)
class InputView:
    """points : (n, 3) metres in the view's own frame; camera : whether that is a depth camera frame
    (range clipping applies); pose : (4, 4) camera-to-world or None."""

    name: str
    points: np.ndarray
    camera: bool
    pose: np.ndarray | None


@dataclass(eq=False)
class ReconResult:
    tree: Tree
    provenance: dict[str, Any]
    intermediates: dict[str, np.ndarray] = field(default_factory=dict)
    segmentation: dict[str, np.ndarray] = field(default_factory=dict)  # point labels and the graph


def load_input(source: Path, units: str | None = None, up: str | None = None
               ) -> tuple[list[InputView], str, dict[str, Any]]:
    """Views of a capture directory, a tree directory holding ``capture/``, or a point-cloud file or
    directory of cloud files. A cloud is scaled to metres (``units``, or ``recon.orient.guess_units``),
    recentred on its median (``meta["origin_m"]``, in the turned frame) and turned so up is +z (``up``,
    one of +x .. -z, or ``recon.orient.guess_up``); what was guessed is in ``meta["chosen"]``.
    Returns views, kind, metadata."""
    from .orient import guess_units, guess_up, heading, recentre, up_matrix

    source = Path(source)
    if not source.exists():
        raise PrunevisError(f"{source}: no such file or directory")
    capture = find_capture(source) if source.is_dir() else None
    if capture is not None:
        views, meta = read_capture(capture)
        out = []
        for v in views:
            if v.cloud is not None:
                out.append(InputView(v.name, v.cloud, True, v.pose))
            else:
                assert v.depth is not None and v.intrinsics is not None
                out.append(InputView(v.name, depth_to_points(v.depth, v.intrinsics), True, v.pose))
        return out, "capture", meta
    raw = read_cloud(source)
    chosen = {}
    if units is None:
        units = chosen["units"] = guess_units(raw)
    points, origin = recentre(to_metres_z_up(raw, units, "+z"))
    if up is None and slice_spacing(points) is not None:  # horizontal slices (TreeViz layers) say +z
        up = chosen["up"] = "+z"
    if up is None:
        direction = guess_up(points)
        chosen["up"] = "(" + " ".join(f"{c:+.3f}" for c in direction) + ")"
        turn = up_matrix(direction)
        turn = heading(points @ turn.T) @ turn
    else:
        turn = up_rotation(up)
    meta = {"origin_m": origin @ turn.T, "chosen": chosen, "units": units, "turn": turn,
            "heading": np.eye(3) if up else turn @ up_matrix(direction).T}
    return [InputView(source.stem or "cloud", points @ turn.T, False, None)], "cloud", meta


def slice_spacing(points: np.ndarray, max_slices: int = 200) -> float | None:
    """The spacing (m) of a cloud made of horizontal slices (every point of a slice at one height, as
    TreeViz writes its layer_K.pcd files), or None for an ordinary cloud."""
    levels = np.unique(np.round(points[:, 2], 4))
    if len(levels) < 2 or len(levels) > max_slices or len(points) < 10 * len(levels):
        return None
    gaps = np.diff(levels)
    return float(np.median(gaps)) if gaps.min() > 0.004 else None


def trunk_at_height(centres: np.ndarray, radii: np.ndarray, z: float) -> tuple[np.ndarray, np.ndarray, float]:
    """The trunk at height ``z``: a point on its axis (3,), its unit direction (3,) as the pruning engine
    takes it (``pruning.trunk_direction``: the least-squares line of the circle centres (m, 3) within
    10 cm in height, at least the three nearest, pointing up) and its radius (m), interpolated by height."""
    from ..pruning.trunk_direction import trunk_directions

    point = np.array([np.interp(z, centres[:, 2], centres[:, k]) for k in range(2)] + [z])
    axis = trunk_directions(centres[None], np.array([len(centres)]), np.array([[z]]))[0, 0]
    return point, axis, float(np.interp(z, centres[:, 2], radii))


def _camera(view: InputView, lv: LevelledCloud) -> np.ndarray | None:
    """(3,) the depth camera's position in the levelled frame (None for a cloud file)."""
    return lv.transform[:3, 3].copy() if view.camera else None


def reconstruct(source: Path, cfg: ReconConfig | None = None, units: str | None = None, up: str | None = None,
                progress: Progress | None = None, name: str | None = None) -> ReconResult:
    """Run every stage on ``source``; see the module docstring. Deterministic for a given ``cfg.seed``.
    ``units``/``up`` of a cloud file: None chooses them (``load_input``); the tree is in the cloud's
    own frame (recentring is internal)."""
    import open3d as o3d

    cfg = cfg or ReconConfig()
    if cfg.merge_initial not in ("auto", "poses", "skeleton"):
        raise PrunevisError(f"merge_initial must be auto, poses or skeleton, not {cfg.merge_initial!r}")
    o3d.utility.random.seed(cfg.seed)
    rng = np.random.default_rng(cfg.seed)
    timings: dict[str, float] = {}
    inter: dict[str, np.ndarray] = {}

    def stage(i: int) -> float:
        if progress is not None:
            progress(i + 1, len(STAGES), STAGES[i])
        return time.perf_counter()

    t = stage(0)
    views, kind, meta = load_input(source, units, up)
    timings["load"] = time.perf_counter() - t

    t = stage(1)
    camera_up = up_rotation("-y")  # a depth camera without a pose: image rows point down
    levelled = []
    for v in views:
        pts = clip_range(v.points, cfg) if v.camera else v.points
        spacing = None if v.camera else slice_spacing(pts)
        if spacing is not None:  # pre-cut slices (TreeViz layer_K.pcd): no floor, no walls
            ground = float(pts[:, 2].min()) - 0.5 * spacing - cfg.trunk_start_m
            lv = LevelledCloud(pts, ground, False, np.eye(4))
        else:
            lv = level_cloud(thin(pts, cfg.voxel_m, cfg.max_points), v.pose, camera_up if v.camera else np.eye(3), cfg)
        if len(lv.points) < 50:
            raise PrunevisError(f"view {v.name!r}: only {len(lv.points)} points left after removing the "
                                "background, floor and walls")
        levelled.append(lv)
        inter[f"view_{v.name}"] = lv.points
    timings["clouds"] = time.perf_counter() - t

    t = stage(2)
    use_poses = all(v.pose is not None for v in views) and cfg.merge_initial != "skeleton"
    if cfg.merge_initial == "poses" and not use_poses:
        raise PrunevisError("merge_initial is 'poses' but not every view has a pose.json")
    merges = []
    merged = levelled[0].points
    ground_z = levelled[0].ground_z
    if len(views) > 1:
        ref = skeleton(levelled[0].points, ground_z, cfg, rng, _camera(views[0], levelled[0]))
        inter[f"skeleton_{views[0].name}"] = ref.samples
        parts = [merged]
        for v, lv in zip(views[1:], levelled[1:]):
            mov = skeleton(lv.points, lv.ground_z, cfg, rng, _camera(v, lv))
            inter[f"skeleton_{v.name}"] = mov.samples
            m = merge_views(ref, mov, use_poses, cfg)
            parts.append(lv.points @ m.transform[:3, :3].T + m.transform[:3, 3])
            merges.append({"view": v.name, "initial": m.initial, "residual_m": m.residual_m,
                           "overlap": m.overlap, "matched_nodes": m.matched, "transform": m.transform.tolist()})
        merged = thin_and_denoise(np.concatenate(parts), cfg, std=4.0)
    inter["merged"] = merged
    timings["merge"] = time.perf_counter() - t
    not_woody: PrunevisError | None = None
    if spacing is None:  # a house or a wall gets one line here; a capture only if its segmentation fails
        try:  # too (a young tree's low branches widen the base band the check looks at)
            require_woody(merged, source, cfg.seed)
        except PrunevisError as exc:
            if kind != "capture":
                raise
            not_woody = exc

    t = stage(3)
    if spacing is not None:  # one layer per slice
        cfg = cfg.replace(trunk_layer_m=spacing, max_missed_layers=max(cfg.max_missed_layers, 1))
    if kind == "capture":  # background beyond the trunk's reach (walls, a backdrop) is not the tree
        centre, _ = trunk_seed(merged, ground_z, cfg, np.random.default_rng([cfg.seed, 1]))
        merged = merged[np.linalg.norm(merged[:, :2] - centre, axis=1) < cfg.max_radius_m]
    segmentation: dict[str, np.ndarray] = {}
    if spacing is not None:  # pre-cut slices hold no topology to follow: the trunk column and its pieces
        seg = segment_tree(merged, ground_z, cfg, rng)
    else:
        try:
            seg, graph, cfg = segment_by_topology(merged, ground_z, cfg)
        except PrunevisError:
            if not_woody is None:
                raise
            raise not_woody from None
        assert seg.labels is not None
        segmentation = {"points": merged, "labels": seg.labels, "voxel_centres": graph.centres,
                        "voxel_of_point": graph.voxel_of_point, "edges": graph.edges,
                        "geodesic_distance": graph.distance, "predecessor": graph.predecessor}
    inter["trunk_points"] = merged[seg.trunk_mask]
    timings["segment"] = time.perf_counter() - t

    t = stage(4)
    branch_cfg = noise_scaled(cfg, cfg.noise_inlier_factor * seg.noise).replace(
        branch_layer_m=max(cfg.branch_layer_m, cfg.branch_spacing_factor * seg.spacing))
    branches, branch_points = fit_branches(seg, branch_cfg)
    for b, pts in zip(branches, branch_points):
        inter[f"branch_{b.id}"] = pts
    timings["branches"] = time.perf_counter() - t

    trunk = Trunk(StackedCircles(seg.trunk.centers, seg.trunk.radii))
    tree_name = name or (Path(source).name if kind == "capture" and Path(source).name != "capture"
                         else Path(source).stem)
    tree = Tree(tree_name, trunk, tuple(branches), ground_z, source=f"reconstructed from {source}")
    tree, fit_doc = reconstruction_fit(tree, views, levelled, merged, cfg)  # in the frame of its points
    if kind == "cloud":  # back from the recentred frame to the cloud's own
        back = meta["heading"].T  # the turn about +z undone: the cloud's own frame, turned up
        tree = moved(tree, back, back @ levelled[0].transform[:3, :3] @ meta["origin_m"])
    sensors = sensor_to_tree(levelled, merges, meta.get("turn"), meta["heading"].T if kind == "cloud" else None)
    provenance = {
        "format": "prunevis-reconstruction", "version": 1, "input": str(source), "input_kind": kind,
        "units": meta.get("units", "m"), "up": up if kind == "cloud" and up else
        meta.get("chosen", {}).get("up", "capture"), "chosen": meta.get("chosen", {}),
        "origin_m": np.asarray(meta.get("origin_m", np.zeros(3))).tolist(),
        "views": [{"name": v.name, "points_in": int(len(v.points)), "points_kept": int(len(lv.points)),
                   "pose": v.pose is not None, "floor_found": lv.floor_found, "ground_z_m": lv.ground_z,
                   "to_frame": lv.transform.tolist(), "sensor_to_tree": s2t.tolist()}
                  for v, lv, s2t in zip(views, levelled, sensors)],
        "sensor_to_tree": sensors[0].tolist(),
        "capture": {k: meta[k] for k in ("sensor", "noise", "fusion", "fusion_method", "seed") if k in meta},
        "merge": merges, "config": cfg.as_dict(), "timings_s": timings,
        "slice_spacing_m": spacing, "surface_noise_m": seg.noise, "point_spacing_m": seg.spacing,
        "result": {"trunk_circles": len(trunk.circles), "branch_pieces": len(seg.branch_points),
                   "branches": len(branches), "merged_points": int(len(merged))},
    }
    provenance["fit"] = fit_doc
    return ReconResult(tree, provenance, inter, segmentation)
