"""Write a reconstruction as a canonical tree directory with its provenance (and intermediates)."""

from __future__ import annotations

import io
import json
from pathlib import Path

import numpy as np

from ..model.treedir import write_tree_dir
from .pipeline import ReconResult

PROVENANCE = "reconstruction.json"


def ply_bytes(points: np.ndarray) -> bytes:
    """Binary little-endian PLY of (n, 3) points (float32, metres)."""
    pts = np.ascontiguousarray(points, dtype="<f4").reshape(-1, 3)
    header = (f"ply\nformat binary_little_endian 1.0\nelement vertex {len(pts)}\n"
              "property float x\nproperty float y\nproperty float z\nend_header\n").encode()
    buf = io.BytesIO()
    buf.write(header)
    buf.write(pts.tobytes())
    return buf.getvalue()


def write_reconstruction(result: ReconResult, out: Path, save_intermediate: bool = False, sides: int = 16) -> Path:
    """Write ``result.tree`` to ``out`` (atomically) with ``reconstruction.json`` (parameters, residuals,
    timings) and, when asked, ``intermediate/<name>.ply`` clouds and skeletons (metres, the tree's frame)."""
    extra = {PROVENANCE: (json.dumps(result.provenance, indent=1) + "\n").encode()}
    if save_intermediate:
        for name, pts in result.intermediates.items():
            extra[f"intermediate/{name}.ply"] = ply_bytes(pts)
    return write_tree_dir(result.tree, Path(out), sides=sides, extra=extra)
