"""Frustum modules: circles to triangle meshes, vectorized (no Python loop per vertex or module).

A module joins two circles (P', R') and (P'', R'') with an n-sided conical frustum ("transverse
precision" n). ``circles_to_mesh`` shares the rings of a stacked-circle chain; ``frustum_modules``
builds independent modules, as the citrus paper's obstacle model does.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from .tree import Mesh, StackedCircles


def ring_frames(normals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two (m, 3) unit vectors u, v spanning each plane with unit normal ``normals`` (m, 3).

    The reference direction is the world axis least aligned with the mean normal, projected on each
    plane, so neighbouring rings of a smooth chain get nearly the same frame (little twist).
    """
    normals = np.asarray(normals, dtype=np.float64)
    mean = np.abs(normals.mean(axis=0)) if len(normals) else np.array([0.0, 0.0, 1.0])
    ref = np.eye(3)[int(np.argmin(mean))]
    u = ref - (normals @ ref)[:, None] * normals
    length = np.linalg.norm(u, axis=1, keepdims=True)
    bad = length[:, 0] < 1e-6
    if bad.any():  # a normal parallel to ref: use the next axis
        alt = np.eye(3)[(int(np.argmin(mean)) + 1) % 3]
        u[bad] = alt - (normals[bad] @ alt)[:, None] * normals[bad]
        length[bad] = np.linalg.norm(u[bad], axis=1, keepdims=True)
    u = u / length
    v = np.cross(normals, u)
    return u, v


def _rings(centers: np.ndarray, radii: np.ndarray, normals: np.ndarray, sides: int) -> tuple[np.ndarray, ...]:
    """Ring vertices (m, sides, 3) and their outward directions (m, sides, 3)."""
    u, v = ring_frames(normals)
    angle = np.linspace(0.0, 2.0 * np.pi, sides, endpoint=False)
    cos, sin = np.cos(angle)[None, :, None], np.sin(angle)[None, :, None]
    radial = cos * u[:, None, :] + sin * v[:, None, :]
    return centers[:, None, :] + radii[:, None, None] * radial, radial


def _side_faces(rings: int, sides: int) -> np.ndarray:
    """(rings - 1) * sides * 2 triangles joining consecutive rings of ``sides`` vertices each."""
    k = np.arange(sides)
    a = np.arange(rings - 1)[:, None] * sides + k[None, :]
    b = np.arange(rings - 1)[:, None] * sides + (k[None, :] + 1) % sides
    c, d = a + sides, b + sides
    return np.stack([np.stack([a, b, d], -1), np.stack([a, d, c], -1)], axis=2).reshape(-1, 3)


def circles_to_mesh(circles: StackedCircles, sides: int = 12, caps: bool = True) -> Mesh:
    """A closed mesh through every circle of a chain, with normals and bark texture coordinates.

    u runs once round each ring (0..1), v along the chain in units of the mean circumference, so
    bark texels stay roughly square. Caps close both ends (centre vertex + fan).
    """
    if sides < 3:
        raise ValueError("a frustum needs at least 3 sides")
    centers, radii = circles.centers, circles.radii
    n = len(centers)
    if n == 0:
        return Mesh(np.zeros((0, 3)), np.zeros((0, 3), np.int64))
    normals = circles.plane_normals()
    ring_v, radial = _rings(centers, radii, normals, sides)
    vertices = ring_v.reshape(-1, 3)
    vnormals = radial.reshape(-1, 3)
    seg = np.linalg.norm(np.diff(centers, axis=0), axis=1)
    along = np.concatenate([[0.0], np.cumsum(seg)]) / max(2 * np.pi * float(radii.mean()), 1e-9)
    uvs = np.stack(
        [np.tile(np.arange(sides) / sides, n), np.repeat(along, sides)], axis=1
    )
    faces = _side_faces(n, sides) if n > 1 else np.zeros((0, 3), np.int64)
    if caps:
        base = len(vertices)
        cap_v = np.stack([centers[0], centers[-1]])
        cap_n = np.stack([-normals[0], normals[-1]])
        k = np.arange(sides)
        bottom = np.stack([np.full(sides, base), (k + 1) % sides, k], axis=1)
        top_ring = (n - 1) * sides
        top = np.stack([np.full(sides, base + 1), top_ring + k, top_ring + (k + 1) % sides], axis=1)
        vertices = np.concatenate([vertices, cap_v])
        vnormals = np.concatenate([vnormals, cap_n])
        uvs = np.concatenate([uvs, [[0.5, 0.0], [0.5, along[-1]]]])
        faces = np.concatenate([faces, bottom, top])
    return Mesh(vertices, faces.astype(np.int64), vnormals, uvs)


def frustum_modules(
    p0: np.ndarray, r0: np.ndarray, p1: np.ndarray, r1: np.ndarray, sides: int = 12,
    dtype: npt.DTypeLike = np.float64,
) -> tuple[np.ndarray, np.ndarray]:
    """Independent frusta from circles (p0, r0) to (p1, r1), all at once.

    p0, p1 : (m, 3) metres; r0, r1 : (m,) metres. Returns vertices (m * 2 * sides, 3) of ``dtype`` and
    faces (m * 2 * sides, 3) int32, side walls only. Each module's two rings are perpendicular to its
    own axis p1 - p0; ring k of module i is vertices [(2 i + k) * sides, (2 i + k + 1) * sides).
    """
    p0, p1 = np.asarray(p0, np.float64).reshape(-1, 3), np.asarray(p1, np.float64).reshape(-1, 3)
    r0, r1 = np.asarray(r0, np.float64).reshape(-1), np.asarray(r1, np.float64).reshape(-1)
    m = len(p0)
    axis = p1 - p0
    length = np.linalg.norm(axis, axis=1, keepdims=True)
    axis = np.where(length > 1e-12, axis / np.maximum(length, 1e-12), np.array([0.0, 0.0, 1.0]))
    u, v = _module_frames(axis)
    angle = np.linspace(0.0, 2.0 * np.pi, sides, endpoint=False).astype(dtype)
    radial = np.cos(angle)[None, :, None] * u[:, None, :] + np.sin(angle)[None, :, None] * v[:, None, :]
    verts = np.empty((m, 2, sides, 3), dtype=dtype)
    verts[:, 0] = p0[:, None, :] + r0[:, None, None] * radial
    verts[:, 1] = p1[:, None, :] + r1[:, None, None] * radial
    k = np.arange(sides, dtype=np.int32)
    a, b = k, (k + 1) % sides
    one = np.concatenate([np.stack([a, b, b + sides], 1), np.stack([a, b + sides, a + sides], 1)])
    faces = (one[None, :, :] + (np.arange(m, dtype=np.int32) * 2 * sides)[:, None, None]).reshape(-1, 3)
    return verts.reshape(-1, 3), faces


def _module_frames(axis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-module orthonormal (u, v) perpendicular to each unit ``axis`` (m, 3), independent of others."""
    ref = np.where(np.abs(axis[:, 2:3]) < 0.9, np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0]))
    u = np.cross(ref, axis)
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    return u, np.cross(axis, u)
