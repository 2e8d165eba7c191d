"""Write a reconstruction as a canonical tree directory with its provenance (and intermediates)."""

from __future__ import annotations

import io
import json
from pathlib import Path

import numpy as np

from ..model.cloud_header import ply_bytes
from ..model.treedir import write_tree_dir
from .pipeline import ReconResult

PROVENANCE = "reconstruction.json"


def write_reconstruction(result: ReconResult, out: Path, save_intermediate: bool = False, sides: int = 16) -> Path:
    """Write ``result.tree`` to ``out`` (atomically) with ``reconstruction.json`` (parameters, residuals,
    timings) and, when asked, ``intermediate/<name>.ply`` clouds and skeletons (metres, the tree's frame)."""
    extra = {PROVENANCE: (json.dumps(result.provenance, indent=1) + "\n").encode()}
    if save_intermediate:
        for name, pts in result.intermediates.items():
            extra[f"intermediate/{name}.ply"] = ply_bytes(pts)
        if result.segmentation:  # point labels (0 none, 1 trunk, 2 + k branch k) and the voxel graph
            buffer = io.BytesIO()
            np.savez_compressed(buffer, allow_pickle=False, **result.segmentation)  # type: ignore[arg-type]
            extra["intermediate/segmentation.npz"] = buffer.getvalue()
    return write_tree_dir(result.tree, Path(out), sides=sides, extra=extra)
