"""Obstacle-model files: the frusta as parameters (JSON) and as a mesh (OBJ), and the strict reader."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..errors import TreeFormatError
from ..model import Mesh
from ..model.textio import read_json
from .obstacle import ObstacleModel

FORMAT = "prunevis-obstacles"


def obstacle_files(model: ObstacleModel, sides: int = 12, camera_to_frame: np.ndarray | None = None
                   ) -> dict[str, bytes]:
    """{"obstacles.json": ..., "obstacles.obj": ...}: the frusta as parameters and as one OBJ mesh per piece.

    JSON: {"format": FORMAT, "version": 1, "units": "m", "frame", "sides", "camera_to_frame",
    "modules": {"piece": [m], "p0": [[x, y, z]] * m, "r0": [m], "p1": ..., "r1": ...}}; piece -1 is the
    trunk's chain (it repeats the trunk pieces' modules and bridges the gaps between them).
    """
    from ..model.obj import obj_text

    doc = {"format": FORMAT, "version": 1, "units": "m", "frame": model.frame, "sides": sides,
           "camera_to_frame": None if camera_to_frame is None else np.asarray(camera_to_frame).tolist(),
           "modules": {"piece": model.piece.tolist(), "p0": np.round(model.p0, 6).tolist(),
                       "r0": np.round(model.r0, 6).tolist(), "p1": np.round(model.p1, 6).tolist(),
                       "r1": np.round(model.r1, 6).tolist()}}
    v, f = model.mesh(sides)
    per = 2 * sides
    parts = {}
    for pid in np.unique(model.piece):
        idx = np.flatnonzero(model.piece == pid)
        verts = v.reshape(len(model), per, 3)[idx].reshape(-1, 3)
        faces = f[: len(idx) * per]
        parts["trunk_chain" if pid < 0 else f"piece_{pid}"] = Mesh(verts, faces.astype(np.int64))
    return {"obstacles.json": (json.dumps(doc) + "\n").encode(), "obstacles.obj": obj_text(parts).encode()}


def read_obstacles(path: Path) -> ObstacleModel:
    """Read ``obstacles.json`` (or the folder holding it); any defect raises TreeFormatError."""
    path = Path(path)
    if path.is_dir():
        path = path / "obstacles.json"
    doc = read_json(path)
    if not isinstance(doc, dict) or doc.get("format") != FORMAT or doc.get("version") != 1:
        raise TreeFormatError(path, f"not a {FORMAT} version 1 file")
    mods = doc.get("modules")
    if not isinstance(mods, dict):
        raise TreeFormatError(path, "modules must be an object of columns")
    try:
        cols = {k: np.asarray(mods[k], dtype=float) for k in ("p0", "r0", "p1", "r1", "piece")}
    except (KeyError, TypeError, ValueError) as exc:
        raise TreeFormatError(path, f"modules column missing or not numbers: {exc}") from None
    m = len(cols["r0"])
    shapes_ok = cols["p0"].shape == (m, 3) and cols["p1"].shape == (m, 3) and all(
        cols[k].shape == (m,) for k in ("r1", "piece"))
    if not shapes_ok and m:
        raise TreeFormatError(path, "modules columns differ in length or p0/p1 are not [x, y, z] rows")
    if m and not all(np.isfinite(c).all() for c in cols.values()):
        raise TreeFormatError(path, "modules hold a value that is not finite")
    if m and (cols["r0"].min() < 0 or cols["r1"].min() < 0):
        raise TreeFormatError(path, "a module radius is negative")
    return ObstacleModel(cols["p0"], cols["r0"], cols["p1"], cols["r1"], cols["piece"].astype(np.int64),
                         str(doc.get("frame", "tree")))
