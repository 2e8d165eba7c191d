"""The frame figures of the citrus route's models (``recon.frame_fit``), as ``stereo_report.json`` holds them."""

from __future__ import annotations

import numpy as np

from ..model.tree import Tree
from ..recon.frame_fit import frame_figures, frame_fit_line, tree_parts
from ..recon.single_view import plausibility, plausibility_line
from .obstacle import ObstacleModel
from .pipeline import StereoResult


def frame_report(result: StereoResult, tree: Tree, obstacles: ObstacleModel, sensor_to_tree: np.ndarray,
                 sides: int = 12) -> dict:
    """{"sensor_to_tree": 4x4 (camera metres -> the tree directory's frame), "frame_fit": the figures of the
    tree directory's model (trunk + primaries), "frame_fit_obstacles": those of the obstacle model (every
    piece), "plausibility": ``recon.single_view.plausibility``} against the segmented mask and the measured depth."""
    tree_fit = frame_figures(tree_parts(tree, sides), sensor_to_tree, result.camera, result.mask, result.measured)
    obstacle_fit = frame_figures([obstacles.mesh(sides)] if len(obstacles) else [], sensor_to_tree, result.camera,
                                 result.mask, result.measured)
    return {"sensor_to_tree": np.asarray(sensor_to_tree, dtype=float).tolist(), "frame_fit": tree_fit.as_dict(),
            "frame_fit_obstacles": obstacle_fit.as_dict(), "plausibility": plausibility(tree)}


def frame_line(report: dict) -> str:
    """The figures of both models, for the terminal."""
    tree = plausibility_line(report["plausibility"]) + "\n" + frame_fit_line({"record": "tree", **report["frame_fit"]})
    return tree + "; " + frame_fit_line({"record": "obstacle model", **report["frame_fit_obstacles"]})[10:]
