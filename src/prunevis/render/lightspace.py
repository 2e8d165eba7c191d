"""Light-space geometry of the directional light: the shadow map's projection and the ground it can darken."""

from __future__ import annotations

import numpy as np

from .camera import _lookat


def ortho(half: float, near: float, far: float) -> np.ndarray:
    """4x4 orthographic projection of a square of half-size ``half`` (metres), depth near..far."""
    m = np.eye(4)
    m[0, 0] = m[1, 1] = 1.0 / half
    m[2, 2] = -2.0 / (far - near)
    m[2, 3] = -(far + near) / (far - near)
    return m


def light_view_proj(bounds: tuple[np.ndarray, np.ndarray], light_dir: np.ndarray) -> np.ndarray:
    """4x4 light-space matrix: an orthographic box round the bounding sphere, looking along -light_dir."""
    lo, hi = bounds
    center = (lo + hi) / 2.0
    radius = max(float(np.linalg.norm(hi - lo)) / 2.0, 1e-3)
    d = np.asarray(light_dir, np.float64) / np.linalg.norm(light_dir)
    up = np.array([0.0, 0.0, 1.0]) if abs(d[2]) < 0.99 else np.array([0.0, 1.0, 0.0])
    view = _lookat(center + d * 2.0 * radius, center, up)
    return ortho(radius, 0.5 * radius, 6.0 * radius) @ view


def shadow_rect(lo: np.ndarray, hi: np.ndarray, ground_z: float, light_dir: np.ndarray,
                square: np.ndarray) -> np.ndarray | None:
    """(x0, y0, x1, y1) metres of the ground plane z = ``ground_z`` inside ``square`` (same form) that the
    shadow of the box ``lo``/``hi`` (3,) can fall on: the box's footprint and its projection along the light
    (``light_dir`` (3,) towards the light), grown by 2 % of the box's diagonal; ``square`` itself for a light
    at or below the horizon, None when the shadow misses the square."""
    lo, hi = np.asarray(lo, np.float64), np.asarray(hi, np.float64)
    d = np.asarray(light_dir, np.float64)
    if d[2] <= 1e-3:
        return np.asarray(square, np.float64)
    corners = np.array([[x, y, c] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for c in (lo[2], hi[2])])
    shadow = corners[:, :2] - d[None, :2] * ((corners[:, 2] - ground_z) / d[2])[:, None]
    points = np.concatenate([corners[:, :2], shadow])
    margin = 0.02 * float(np.linalg.norm(hi - lo))
    rect = np.concatenate([points.min(axis=0) - margin, points.max(axis=0) + margin])
    rect = np.concatenate([np.maximum(rect[:2], square[:2]), np.minimum(rect[2:], square[2:])])
    return rect if (rect[2:] > rect[:2]).all() else None
