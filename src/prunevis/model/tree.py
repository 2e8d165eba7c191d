"""The tree model: a trunk and its primary branches as stacked circles, cylinders and part meshes.

Everything is in metres, in the tree's own frame with +z up (readers convert other frames on load).
Arrays are float64 unless stated otherwise.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import numpy.typing as npt

from .fit import TreeFit

# Where a primary branch is measured: this far along its axis from the trunk surface (horticulture's LCSA
# point, 2.5 cm from the union). Synthetic trees put their first circle there, reconstructions cut their
# stacks there, the QSM reader interpolates there and the evaluation compares diameters there.
MEASURE_OFFSET_M = 0.025


def _as_array(value: object, shape_tail: tuple[int, ...], dtype: npt.DTypeLike = np.float64) -> np.ndarray:
    arr = np.asarray(value, dtype=dtype)
    if arr.ndim != len(shape_tail) + 1 or arr.shape[1:] != shape_tail:
        raise ValueError(f"expected shape (n, {', '.join(map(str, shape_tail))}), got {arr.shape}")
    return arr


@dataclass(frozen=True, eq=False)
class StackedCircles:
    """Circles stacked along a trunk or branch.

    centers : (n, 3) float, metres; radii : (n,) float, metres.
    normals : (n, 3) unit vectors of the circle planes, or None (then taken from the centre line).
    For a branch the first circle is the one nearest the trunk; for the trunk the lowest one.
    """

    centers: np.ndarray
    radii: np.ndarray
    normals: np.ndarray | None = None

    def __post_init__(self) -> None:
        centers = _as_array(self.centers, (3,))
        radii = np.asarray(self.radii, dtype=np.float64).reshape(-1)
        if len(radii) != len(centers):
            raise ValueError(f"{len(centers)} centres but {len(radii)} radii")
        object.__setattr__(self, "centers", centers)
        object.__setattr__(self, "radii", radii)
        if self.normals is not None:
            normals = _as_array(self.normals, (3,))
            if len(normals) != len(centers):
                raise ValueError(f"{len(centers)} centres but {len(normals)} normals")
            object.__setattr__(self, "normals", normals)

    def __len__(self) -> int:
        return len(self.radii)

    def plane_normals(self) -> np.ndarray:
        """(n, 3) unit normals: the stored ones, else the centre line's direction (central differences)."""
        if self.normals is not None:
            return self.normals
        n = len(self)
        if n < 2:
            return np.tile([0.0, 0.0, 1.0], (n, 1))
        tangent = np.gradient(self.centers, axis=0)
        length = np.linalg.norm(tangent, axis=1, keepdims=True)
        fallback = np.array([0.0, 0.0, 1.0])
        return np.where(length > 1e-12, tangent / np.maximum(length, 1e-12), fallback)


@dataclass(frozen=True, eq=False)
class Cylinder:
    """A cylinder fitted to a branch's basal part.

    base : (3,) metres, centre of the lower circle; axis : (3,) unit growing direction;
    radius, height : metres.
    """

    base: np.ndarray
    axis: np.ndarray
    radius: float
    height: float

    def __post_init__(self) -> None:
        base = np.asarray(self.base, dtype=np.float64).reshape(3)
        axis = np.asarray(self.axis, dtype=np.float64).reshape(3)
        scale = float(np.max(np.abs(axis)))  # scale first: components near 1e308 must not overflow the norm
        if not np.isfinite(scale) or scale == 0.0:
            raise ValueError("cylinder axis has zero length or is not finite")
        axis = axis / scale
        norm = float(np.linalg.norm(axis))
        object.__setattr__(self, "base", base)
        object.__setattr__(self, "axis", axis / norm)
        object.__setattr__(self, "radius", float(self.radius))
        object.__setattr__(self, "height", float(self.height))

    @property
    def top(self) -> np.ndarray:
        return self.base + self.axis * self.height


@dataclass(frozen=True, eq=False)
class Mesh:
    """A triangle mesh of one part.

    vertices : (n, 3) float, metres; faces : (m, 3) int64 indices into vertices;
    normals : (n, 3) unit per-vertex normals or None; uvs : (n, 2) texture coordinates or None.
    """

    vertices: np.ndarray
    faces: np.ndarray
    normals: np.ndarray | None = None
    uvs: np.ndarray | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "vertices", _as_array(self.vertices, (3,)))
        object.__setattr__(self, "faces", _as_array(self.faces, (3,), np.int64))
        if self.normals is not None:
            object.__setattr__(self, "normals", _as_array(self.normals, (3,)))
        if self.uvs is not None:
            object.__setattr__(self, "uvs", _as_array(self.uvs, (2,)))

    @property
    def centroid(self) -> np.ndarray:
        return self.vertices.mean(axis=0) if len(self.vertices) else np.zeros(3)

    def with_normals(self) -> Mesh:
        """This mesh with area-weighted vertex normals computed where they are missing."""
        if self.normals is not None:
            return self
        return replace(self, normals=vertex_normals(self.vertices, self.faces))


def vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(n, 3) area-weighted unit vertex normals of a triangle mesh (vectorized)."""
    tri = vertices[faces]
    face_n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    acc = np.zeros_like(vertices)
    for k in range(3):
        np.add.at(acc, faces[:, k], face_n)
    length = np.linalg.norm(acc, axis=1, keepdims=True)
    return np.where(length > 1e-20, acc / np.maximum(length, 1e-20), np.array([0.0, 0.0, 1.0]))


@dataclass(frozen=True, eq=False)
class Branch:
    """A primary branch. ``id`` is stable (for a TreeViz tree it is N of ``layersN``)."""

    id: int
    circles: StackedCircles
    cylinder: Cylinder | None = None
    mesh: Mesh | None = None

    @property
    def diameter(self) -> float:
        """Branch diameter in metres: twice the radius of the first circle (the paper's rule)."""
        return 2.0 * float(self.circles.radii[0])

    @property
    def far_end(self) -> np.ndarray:
        """(3,) metres: the centroid of the mesh part, or of the circle centres."""
        if self.mesh is not None and len(self.mesh.vertices):
            return self.mesh.centroid
        return self.circles.centers.mean(axis=0)


@dataclass(frozen=True, eq=False)
class Trunk:
    circles: StackedCircles
    mesh: Mesh | None = None


@dataclass(frozen=True)
class Photo:
    """A photo of the real tree taken at ``azimuth_deg`` (degrees about +z, counter-clockwise from +x)."""

    path: Path
    azimuth_deg: float


@dataclass(frozen=True)
class BranchTruth:
    """What is known for certain about one branch: diameter (m) 2.5 cm from the union, union height
    above the ground (m) and branch-to-trunk angle (rad), computed as the engine computes it."""

    diameter: float
    union_height: float | None = None
    angle: float | None = None


@dataclass(frozen=True)
class GroundTruth:
    """Ground truth of a tree: trunk diameter 30 cm above the ground (m), per-branch truth by id,
    and the sensor-to-tree transform (4x4) where a capture exists."""

    trunk_diameter_30cm: float | None = None
    branches: dict[int, BranchTruth] = field(default_factory=dict)
    sensor_to_tree: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class Tree:
    """A trunk and its primary branches, in metres with +z up; ``ground_z`` is the ground's height.

    ``metadata`` holds what the source tool itself reported (e.g. TreeQSM's DBH), units in the key names.
    """

    name: str
    trunk: Trunk
    branches: tuple[Branch, ...]
    ground_z: float = 0.0
    source: str = ""
    photos: tuple[Photo, ...] = ()
    truth: GroundTruth | None = None
    path: Path | None = None
    warnings: tuple[str, ...] = ()
    metadata: Mapping[str, object] = field(default_factory=dict)
    fit: TreeFit | None = None  # how well it explains the cloud it was made from (model/fit.py)

    def __post_init__(self) -> None:
        object.__setattr__(self, "branches", tuple(self.branches))
        object.__setattr__(self, "photos", tuple(self.photos))
        object.__setattr__(self, "warnings", tuple(self.warnings))
        ids = [b.id for b in self.branches]
        if len(set(ids)) != len(ids):
            raise ValueError(f"branch ids are not unique: {ids}")

    @property
    def branch_ids(self) -> list[int]:
        return [b.id for b in self.branches]

    def branch(self, branch_id: int) -> Branch:
        for b in self.branches:
            if b.id == branch_id:
                return b
        raise KeyError(branch_id)
