"""Put a TreeViz directory's mesh parts into the trunk-circle frame and give each branch its part."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .meshmatch import Registration, fit_trunk, register_parts, to_z_up, up_axis
from .tree import Cylinder, Mesh
from .treeviz_meshes import MeshParts

GROUND_Z = 0.0  # the circle frame's z of the ground when no trunk mesh says otherwise (metres)


@dataclass(frozen=True)
class PlacedMeshes:
    """Meshes in the circle frame: the trunk's (or None) and each branch's by id."""

    trunk: Mesh | None = None
    branches: dict[int, Mesh] = field(default_factory=dict)
    registration: Registration | None = None


def place_meshes(parts: MeshParts | None, ids: list[int], cylinders: dict[int, Cylinder],
                 trunk_index: np.ndarray, trunk_rows: np.ndarray, n_layers: int,
                 warn: Callable[[str], None]) -> PlacedMeshes:
    """Register ``parts`` onto the cylinders (assignment by geometry); when that fails, place the trunk
    mesh on the trunk circles, keep the file order and ``warn`` once, naming the mesh file."""
    if parts is None or (not parts.branches and parts.trunk is None):
        return PlacedMeshes()
    have = [bid for bid in ids if bid in cylinders]
    trunk_v = parts.trunk.vertices if parts.trunk is not None else None
    foot = np.array([trunk_rows[0, 0], trunk_rows[0, 1], GROUND_Z])
    reg = None
    if parts.branches and have:
        bases = np.array([cylinders[b].base for b in have])
        axes = np.array([cylinders[b].axis for b in have])
        heights = np.array([cylinders[b].height for b in have])
        reg = register_parts([m.vertices for m in parts.branches], trunk_v, bases, axes, heights, foot)
    if reg is not None and reg.matched:
        assignment = {have[i]: j for i, j in reg.assignment.items()}
    else:
        reason = reg.reason if reg is not None else "no cylinders to match"
        if parts.branches:
            warn(f"{parts.source}: mesh parts could not be matched to the cylinders by geometry ({reason}); "
                 f"branches take the parts in file order")
        reg = _fallback(trunk_v, trunk_index, trunk_rows, n_layers, parts)
        assignment = {bid: j for bid, j in zip(ids, range(len(parts.branches)))}
    trunk = reg.apply(parts.trunk) if parts.trunk is not None else None
    branches = {bid: reg.apply(parts.branches[j]) for bid, j in assignment.items()}
    return PlacedMeshes(trunk, branches, reg)


def _fallback(trunk_v: np.ndarray | None, index: np.ndarray, rows: np.ndarray, n_layers: int,
              parts: MeshParts) -> Registration:
    """The trunk mesh fitted onto the trunk circles (heights from the mesh's own length), else only the
    up axis turned to +z when the parts are not z-up already."""
    if trunk_v is not None:
        frame = to_z_up(up_axis(trunk_v))
        up = trunk_v @ frame.T
        height = float(up[:, 2].max() - up[:, 2].min())
        z = GROUND_Z + index * height / max(n_layers - 1, 1)
        return fit_trunk(trunk_v, np.column_stack([rows[:, :2], z]))
    return Registration(np.eye(3), np.zeros(3))
