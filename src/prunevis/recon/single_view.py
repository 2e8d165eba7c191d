"""A tree from one view: the depth route given its frame (``reconstruct_frame``), and its plausibility.

A branch seen from one side can come out wider than its trunk (an arc fitted to one side, noise across
a thin branch) or as a stub cut off at a junction. ``plausibility`` counts both where the pruning
measures take them: the branch diameter (its first circle) over the trunk's diameter at the union
(``pruning.measure``), and the primary's length along its circle centres.
"""

from __future__ import annotations

import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from ..errors import PrunevisError
from ..model.tree import Tree

MIN_PRIMARY_LENGTH_M = 0.05


def plausibility(tree: Tree) -> dict[str, float | int | None]:
    """{"primaries", "thicker_than_trunk" (count with diameter ratio > 1), "max_diameter_ratio",
    "shorter_than_5cm" (count), "shortest_primary_m"}; ratios and lengths None without branches."""
    from ..pruning.measure import measure_tree

    if not tree.branches:
        return {"primaries": 0, "thicker_than_trunk": 0, "max_diameter_ratio": None, "shorter_than_5cm": 0,
                "shortest_primary_m": None}
    ratio = measure_tree(tree).arrays.ratio
    lengths = np.array([float(np.linalg.norm(np.diff(b.circles.centers, axis=0), axis=1).sum())
                        for b in tree.branches])
    return {"primaries": len(tree.branches), "thicker_than_trunk": int((ratio > 1.0).sum()),
            "max_diameter_ratio": round(float(ratio.max()), 4),
            "shorter_than_5cm": int((lengths < MIN_PRIMARY_LENGTH_M).sum()),
            "shortest_primary_m": round(float(lengths.min()), 4)}


def plausibility_line(p: dict) -> str:
    """One terminal line of ``plausibility``."""
    if not p["primaries"]:
        return "plausibility: no primary branches"
    return (f"plausibility: {p['primaries']} primaries, {p['thicker_than_trunk']} thicker than the trunk where "
            f"they join (largest ratio {p['max_diameter_ratio']:.2f}), {p['shorter_than_5cm']} shorter than 5 cm "
            f"(shortest {100 * p['shortest_primary_m']:.1f} cm)")


def reconstruct_frame(source: Path, camera, mask: np.ndarray, units: str | None = None, up: str | None = None,
                      name: str | None = None):
    """The depth route on one camera-frame cloud file with its frame (``recon.silhouette``): the tree in the
    cloud's own frame turned up (``up``, default -y: image rows point down), metres, and its provenance.

    camera : ``stereo.camera.Camera`` of the frame; mask : (height, width) bool, the tree's silhouette.
    Returns a ``recon.pipeline.ReconResult`` (provenance "sensor_to_tree", "single_view", "timings_s")."""
    from ..stereo.pipeline import StereoOptions, process
    from ..stereo.segment import segment_branches
    from ..stereo.treebuild import build_tree
    from .clouds import UNITS, read_cloud, up_rotation
    from .orient import guess_units
    from .pipeline import ReconResult
    from .silhouette import cloud_depth, one_sided_pieces

    t0 = time.perf_counter()
    raw = read_cloud(Path(source))
    chosen = {} if units else {"units": guess_units(raw)}
    units = units or chosen["units"]
    points = raw * UNITS[units]
    s2t = np.eye(4)
    s2t[:3, :3] = up_rotation(up or "-y")
    timings = {"load": time.perf_counter() - t0}
    t = time.perf_counter()
    depth = cloud_depth(points, camera)
    options = StereoOptions()
    mask = segment_branches(alpha=np.asarray(mask, bool), min_area_px=options.min_area_px)
    if not (mask & np.isfinite(depth)).any():
        raise PrunevisError(f"{source}: none of the cloud's points falls on the tree mask with these intrinsics "
                            "(is the cloud in the camera's frame, in the units given?)")
    result = process(mask, depth, replace(camera, camera_to_tree=s2t), options)
    timings["centre_line"] = time.perf_counter() - t
    t = time.perf_counter()
    fitted = list(result.pieces) + list(result.short_pieces) + ([] if result.trunk is None else [result.trunk])
    fitted, sec = one_sided_pieces(fitted, depth, mask, camera)
    n, m = len(result.pieces), len(result.short_pieces)
    result = replace(result, pieces=fitted[:n], short_pieces=fitted[n:n + m],
                     trunk=None if result.trunk is None else fitted[-1])
    timings["sections"] = time.perf_counter() - t
    t = time.perf_counter()
    tree, _, mapping = build_tree(result, name or Path(source).stem)
    tree = replace(tree, source=f"reconstructed from {source} (one view, with its frame)")
    timings["tree"] = time.perf_counter() - t
    used, arcs = sec.points, sec.arc_m
    provenance = {
        "format": "prunevis-reconstruction", "version": 1, "input": str(source), "input_kind": "frame",
        "units": units, "up": up or "-y", "chosen": chosen,
        "views": [{"name": Path(source).stem, "points_in": int(len(raw)), "sensor_to_tree": s2t.tolist()}],
        "sensor_to_tree": s2t.tolist(), "merge": [], "timings_s": timings,
        "single_view": {"key_points": int(len(used)), "with_cloud_section": int((used > 0).sum()),
                        "with_arc": int(np.isfinite(arcs).sum()), "pieces": len(result.pieces),
                        "short_pieces": len(result.short_pieces), "junction_px": result.junctions,
                        **{k: len(v) for k, v in mapping.items()}},
        "result": {"trunk_circles": len(tree.trunk.circles), "branches": len(tree.branches),
                   "points": int(len(raw))},
    }
    return ReconResult(tree, provenance)
