"""An orbit camera about a target point, +z up: azimuth and elevation in degrees at the edges only."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from ..model import Tree


def _lookat(eye: np.ndarray, target: np.ndarray, up: np.ndarray) -> np.ndarray:
    f = target - eye
    f = f / max(np.linalg.norm(f), 1e-12)
    s = np.cross(f, up)
    if np.linalg.norm(s) < 1e-9:
        s = np.cross(f, np.array([0.0, 1.0, 0.0]))
    s /= np.linalg.norm(s)
    u = np.cross(s, f)
    m = np.eye(4)
    m[0, :3], m[1, :3], m[2, :3] = s, u, -f
    m[:3, 3] = -m[:3, :3] @ eye
    return m


def perspective(fov_y_rad: float, aspect: float, near: float, far: float) -> np.ndarray:
    """4x4 OpenGL perspective projection (right-handed eye space, clip z in -1..1)."""
    f = 1.0 / math.tan(fov_y_rad / 2.0)
    m = np.zeros((4, 4))
    m[0, 0], m[1, 1] = f / aspect, f
    m[2, 2] = (far + near) / (near - far)
    m[2, 3] = 2.0 * far * near / (near - far)
    m[3, 2] = -1.0
    return m


FIT_MARGIN = 0.05  # fraction of the half-view left free round a fitted box


@dataclass
class OrbitCamera:
    """Looks at ``target`` (3,) metres from ``distance`` metres; azimuth counter-clockwise from +x about +z
    (the eye's direction from the target, as ``Photo.azimuth_deg``), elevation above the horizon."""

    azimuth_deg: float = -90.0
    elevation_deg: float = 15.0
    distance: float = 3.0
    target: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 0.75]))
    fov_deg: float = 35.0
    _home: tuple | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        self.target = np.asarray(self.target, dtype=np.float64).reshape(3)
        self._home = self._snapshot()

    def _snapshot(self) -> tuple:
        return (self.azimuth_deg, self.elevation_deg, self.distance, self.target.copy(), self.fov_deg)

    # -- moves ----------------------------------------------------------------------------------
    def orbit(self, d_az_deg: float, d_el_deg: float) -> None:
        """Turn about the target; elevation is clamped to +-89 degrees, azimuth wrapped to [-180, 180)."""
        self.azimuth_deg = (self.azimuth_deg + d_az_deg + 180.0) % 360.0 - 180.0
        self.elevation_deg = float(np.clip(self.elevation_deg + d_el_deg, -89.0, 89.0))

    def zoom(self, factor: float) -> None:
        """Move closer by ``factor`` (> 1 zooms in, < 1 out)."""
        if factor <= 0:
            raise ValueError("zoom factor must be positive")
        self.distance = float(np.clip(self.distance / factor, 1e-3, 1e4))

    def pan(self, dx: float, dy: float) -> None:
        """Drag the scene with the pointer: it moves dx to the right and dy up, both in fractions of the
        view's height (so a mouse drag of (mx, my) pixels is ``pan(mx / height, -my / height)``)."""
        right, up = self._basis()[:2]
        span = 2.0 * self.distance * math.tan(math.radians(self.fov_deg) / 2.0)
        self.target = self.target - (dx * right + dy * up) * span

    def reset(self) -> None:
        """Back to the last ``fit`` (or the constructed view)."""
        assert self._home is not None
        self.azimuth_deg, self.elevation_deg, self.distance, target, self.fov_deg = self._home
        self.target = target.copy()

    def fit(self, bounds_min: np.ndarray, bounds_max: np.ndarray, aspect: float = 1.0) -> None:
        """Aim at the box centre from the nearest distance at which all eight corners of the box, seen from
        this azimuth and elevation, lie inside a view of width / height ``aspect`` with ``FIT_MARGIN`` to
        spare; this becomes the home view. bounds : (3,), (3,) metres."""
        lo, hi = np.asarray(bounds_min, np.float64), np.asarray(bounds_max, np.float64)
        self.target = (lo + hi) / 2.0
        corners = np.array(np.meshgrid(*zip(lo, hi), indexing="ij")).reshape(3, -1).T - self.target  # (8, 3)
        right, up, forward = self._basis()
        tan_y = math.tan(math.radians(self.fov_deg) / 2.0) * (1.0 - FIT_MARGIN)
        tan_x = tan_y * max(float(aspect), 1e-3)
        depth = corners @ forward  # a corner's depth beyond the target; it must satisfy |x| <= tan * (d + depth)
        need = np.maximum(np.abs(corners @ right) / tan_x, np.abs(corners @ up) / tan_y) - depth
        self.distance = max(float(need.max()), 1e-3)
        self._home = self._snapshot()

    # -- matrices -------------------------------------------------------------------------------
    def eye(self) -> np.ndarray:
        """(3,) metres: the eye position."""
        az, el = math.radians(self.azimuth_deg), math.radians(self.elevation_deg)
        d = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
        return self.target + self.distance * d

    def _basis(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        v = self.view_matrix()
        return v[0, :3], v[1, :3], -v[2, :3]

    def view_matrix(self) -> np.ndarray:
        """4x4 world-to-eye matrix."""
        return _lookat(self.eye(), self.target, np.array([0.0, 0.0, 1.0]))

    def near_far(self) -> tuple[float, float]:
        return max(self.distance * 0.02, 1e-3), self.distance * 20.0

    def projection_matrix(self, aspect: float) -> np.ndarray:
        """4x4 perspective projection for width / height ``aspect``."""
        near, far = self.near_far()
        return perspective(math.radians(self.fov_deg), aspect, near, far)

    def project(self, points: np.ndarray, width: int, height: int) -> np.ndarray:
        """(n, 2) pixel coordinates (x right, y down, origin at the top-left) of world points (n, 3)."""
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        mvp = self.projection_matrix(width / height) @ self.view_matrix()
        clip = np.column_stack([p, np.ones(len(p))]) @ mvp.T
        ndc = clip[:, :2] / clip[:, 3:4]
        return np.column_stack([(ndc[:, 0] + 1) * 0.5 * width, (1 - ndc[:, 1]) * 0.5 * height])


def tree_bounds(tree: Tree) -> tuple[np.ndarray, np.ndarray]:
    """(3,), (3,) metres: box around the trunk and branch meshes (or circles), down to the ground."""
    pts = [tree.trunk.mesh.vertices if tree.trunk.mesh is not None else tree.trunk.circles.centers]
    for b in tree.branches:
        pts.append(b.mesh.vertices if b.mesh is not None else b.circles.centers)
    allp = np.concatenate([p for p in pts if len(p)] or [np.zeros((1, 3))])
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    lo[2] = min(lo[2], tree.ground_z)
    return lo, hi


def default_camera(tree: Tree, azimuth_deg: float | None = None, elevation_deg: float | None = None,
                   aspect: float = 1.0) -> OrbitCamera:
    """A camera fitted to ``tree`` (its home view) for a view of width / height ``aspect``, turned to the
    given azimuth/elevation in degrees."""
    camera = OrbitCamera()
    if azimuth_deg is not None:
        camera.azimuth_deg = float(azimuth_deg)
    if elevation_deg is not None:
        camera.elevation_deg = float(np.clip(elevation_deg, -89.0, 89.0))
    camera.fit(*tree_bounds(tree), aspect=aspect)
    return camera
