"""Step 6 of the citrus route: frustum modules by the paper's transformation (equations 1-7).

A base module of height D (eq. 1) has its first circle in the XOZ plane centred on the origin and its
second circle centred on (0, D, 0). Row vectors of homogeneous points are transformed by
Y = Rx(phi) . Ry(theta) . T(P') (eq. 5): a rotation about X with cos phi = (y'' - y') / D (eq. 3), a
rotation about Y with cos theta = (z'' - z') / sqrt((x'' - x')^2 + (z'' - z')^2) and
sin theta = (x'' - x') / sqrt(...) (eq. 4), and a translation to P'. Then P' ring = P1 . Y (eq. 6) and
P'' ring = P2 . Y (eq. 7). ``paper_frustum_modules`` does this for all modules at once (one (m, 4, 4)
stack of Y and one batched product); ``paper_module`` is the one-module form the paper describes.
"""

from __future__ import annotations

import numpy as np


def paper_transforms(p0: np.ndarray, p1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Y (m, 4, 4) of eq. 5 for modules from p0 (m, 3) to p1 (m, 3) metres, and their heights D (m,).

    When the axis is vertical in the paper's sense (x'' = x' and z'' = z') theta is taken as 0.
    """
    p0, p1 = np.asarray(p0, np.float64).reshape(-1, 3), np.asarray(p1, np.float64).reshape(-1, 3)
    d = p1 - p0
    height = np.linalg.norm(d, axis=1)
    safe = np.maximum(height, 1e-300)
    cphi = np.clip(np.where(height > 0, d[:, 1] / safe, 1.0), -1.0, 1.0)
    sphi = np.sqrt(1.0 - cphi * cphi)
    h = np.hypot(d[:, 0], d[:, 2])
    ctheta = np.where(h > 0, d[:, 2] / np.maximum(h, 1e-300), 1.0)
    stheta = np.where(h > 0, d[:, 0] / np.maximum(h, 1e-300), 0.0)
    m = len(p0)
    y = np.zeros((m, 4, 4))
    # Rx(phi) . Ry(theta) for row vectors, multiplied out; the last row is the translation to P'
    y[:, 0, 0], y[:, 0, 2] = ctheta, -stheta
    y[:, 1, 0], y[:, 1, 1], y[:, 1, 2] = sphi * stheta, cphi, sphi * ctheta
    y[:, 2, 0], y[:, 2, 1], y[:, 2, 2] = cphi * stheta, -sphi, cphi * ctheta
    y[:, 3, :3], y[:, 3, 3] = p0, 1.0
    return y, height


def base_rings(r0: np.ndarray, r1: np.ndarray, height: np.ndarray, sides: int) -> np.ndarray:
    """P1 and P2 of eq. 2 for every module: (m, 2, sides, 4) homogeneous rows, ring k in the XOZ plane
    at y = 0 (radius r0) and at y = D (radius r1)."""
    angle = 2.0 * np.pi * np.arange(sides) / sides
    c, s = np.cos(angle), np.sin(angle)
    m = len(height)
    rings = np.empty((m, 2, sides, 4))
    rings[:, 0, :, 0], rings[:, 1, :, 0] = r0[:, None] * c, r1[:, None] * c
    rings[:, 0, :, 1], rings[:, 1, :, 1] = 0.0, height[:, None]
    rings[:, 0, :, 2], rings[:, 1, :, 2] = r0[:, None] * s, r1[:, None] * s
    rings[..., 3] = 1.0
    return rings


def module_faces(m: int, sides: int) -> np.ndarray:
    """(m * 2 * sides, 3) int32 side-wall triangles of m modules whose two rings follow each other."""
    k = np.arange(sides, dtype=np.int32)
    a, b = k, (k + 1) % sides
    one = np.concatenate([np.stack([a, b + sides, b], 1), np.stack([a, a + sides, b + sides], 1)])
    return (one[None] + (np.arange(m, dtype=np.int32) * 2 * sides)[:, None, None]).reshape(-1, 3)


def paper_frustum_modules(p0: np.ndarray, r0: np.ndarray, p1: np.ndarray, r1: np.ndarray,
                          sides: int = 12) -> tuple[np.ndarray, np.ndarray]:
    """All modules at once by eqs. 1-7: vertices (m * 2 * sides, 3) metres and faces (m * 2 * sides, 3).

    p0, p1 : (m, 3) metres; r0, r1 : (m,) metres. Ring order as in ``frustum_modules``: ring j of
    module i is vertices [(2 i + j) * sides, (2 i + j + 1) * sides). Faces wind outward.
    """
    y, height = paper_transforms(p0, p1)
    r0, r1 = np.asarray(r0, np.float64).reshape(-1), np.asarray(r1, np.float64).reshape(-1)
    rings = base_rings(r0, r1, height, sides).reshape(len(height), 2 * sides, 4)
    verts = np.matmul(rings, y)[..., :3]
    return verts.reshape(-1, 3), module_faces(len(height), sides)


def paper_module(p0: np.ndarray, r0: float, p1: np.ndarray, r1: float, sides: int = 12) -> np.ndarray:
    """One module the paper's way, with its own 4x4 matrices: (2 * sides, 3) vertices, metres.

    The per-module baseline of the Table 1 benchmark; equal to one module of ``paper_frustum_modules``.
    """
    d = np.asarray(p1, float) - np.asarray(p0, float)
    height = float(np.sqrt(d @ d))
    cphi = d[1] / height if height > 0 else 1.0
    sphi = np.sqrt(max(0.0, 1.0 - cphi * cphi))
    h = float(np.hypot(d[0], d[2]))
    ctheta, stheta = (d[2] / h, d[0] / h) if h > 0 else (1.0, 0.0)
    rx = np.array([[1, 0, 0, 0], [0, cphi, sphi, 0], [0, -sphi, cphi, 0], [0, 0, 0, 1.0]])
    ry = np.array([[ctheta, 0, -stheta, 0], [0, 1, 0, 0], [stheta, 0, ctheta, 0], [0, 0, 0, 1.0]])
    t = np.eye(4)
    t[3, :3] = p0
    y = rx @ ry @ t
    angle = 2.0 * np.pi * np.arange(sides) / sides
    ones, zeros = np.ones(sides), np.zeros(sides)
    ring1 = np.column_stack([r0 * np.cos(angle), zeros, r0 * np.sin(angle), ones])
    ring2 = np.column_stack([r1 * np.cos(angle), np.full(sides, height), r1 * np.sin(angle), ones])
    return np.concatenate([ring1 @ y, ring2 @ y])[:, :3]
