"""Step 6 of the citrus route: frustum modules by the paper's transformation (equations 1-7).

A base module of height D (eq. 1) has its first circle in the XOZ plane centred on the origin and its
second circle centred on (0, D, 0). Row vectors of homogeneous points are transformed by
Y = Rx(phi) . Ry(theta) . T(P') (eq. 5): a rotation about X with cos phi = (y'' - y') / D (eq. 3), a
rotation about Y with cos theta = (z'' - z') / sqrt((x'' - x')^2 + (z'' - z')^2) and
sin theta = (x'' - x') / sqrt(...) (eq. 4), and a translation to P'. Then P' ring = P1 . Y (eq. 6) and
P'' ring = P2 . Y (eq. 7). ``paper_frustum_modules`` does this for all modules at once, from the rows
of every module's Y (``paper_axes``); ``paper_module`` is the one-module form with its own 4x4 matrices,
as the paper describes it (the per-module baseline of the Table 1 benchmark).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt


def paper_axes(p0: np.ndarray, p1: np.ndarray, dtype: npt.DTypeLike = np.float64
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The three rotated axes of eq. 5 (rows 0, 1, 2 of Y), each (m, 3), and the heights D (m,) of eq. 1.

    Row 0 is where the base module's X axis goes, row 1 its Y axis (the module's axis, P' -> P''), row 2
    its Z axis. When x'' = x' and z'' = z' theta is taken as 0. Computed in ``dtype``.
    """
    p0, p1 = np.asarray(p0, np.float64).reshape(-1, 3), np.asarray(p1, np.float64).reshape(-1, 3)
    d = (p1 - p0).astype(dtype, copy=False)
    height = np.sqrt(np.einsum("ij,ij->i", d, d))
    cphi = np.clip(d[:, 1] / np.where(height > 0, height, 1.0), -1.0, 1.0)
    cphi[height == 0] = 1.0
    sphi = np.sqrt(1.0 - cphi * cphi)
    h = np.hypot(d[:, 0], d[:, 2])
    flat = h > 0
    hh = np.where(flat, h, 1.0)
    ctheta, stheta = np.where(flat, d[:, 2] / hh, 1.0), np.where(flat, d[:, 0] / hh, 0.0)
    zero = np.zeros_like(ctheta)
    row0 = np.stack([ctheta, zero, -stheta], axis=1)
    row1 = np.stack([sphi * stheta, cphi, sphi * ctheta], axis=1)
    row2 = np.stack([cphi * stheta, -sphi, cphi * ctheta], axis=1)
    return row0, row1, row2, height


def paper_transforms(p0: np.ndarray, p1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Y (m, 4, 4) of eq. 5, Rx(phi) . Ry(theta) . T(P') for row vectors, and the heights D (m,)."""
    row0, row1, row2, height = paper_axes(p0, p1)
    y = np.zeros((len(height), 4, 4))
    y[:, 0, :3], y[:, 1, :3], y[:, 2, :3] = row0, row1, row2
    y[:, 3, :3], y[:, 3, 3] = np.asarray(p0, np.float64).reshape(-1, 3), 1.0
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


def paper_frustum_modules(p0: np.ndarray, r0: np.ndarray, p1: np.ndarray, r1: np.ndarray, sides: int = 12,
                          dtype: npt.DTypeLike = np.float64) -> tuple[np.ndarray, np.ndarray]:
    """All modules at once by eqs. 1-7: vertices (m * 2 * sides, 3) of ``dtype``, metres, and int32 faces
    (m * 2 * sides, 3), side walls winding outward.

    p0, p1 : (m, 3) metres; r0, r1 : (m,) metres. A row (R cos a, y, R sin a, 1) of P1 or P2 times Y is
    P' + R cos a * Y[0] + y * Y[1] + R sin a * Y[2], and y * Y[1] at y = D is P'' - P'; so eq. 6 (eq. 7)
    for all modules is one matrix product of the (m, 9) terms [R' Y0, R' Y2, P'] ([R'' Y0, R'' Y2, P''])
    with a fixed (9, 3 sides) matrix of cosines and sines. Ring order as in ``frustum_modules``: ring j of
    module i is vertices [(2 i + j) * sides, (2 i + j + 1) * sides).
    """
    row0, _, row2, height = paper_axes(p0, p1, dtype)
    m = len(height)
    ring = _ring_matrix(sides, dtype)
    verts = np.empty((m, 2, 3 * sides), dtype)
    terms = np.empty((m, 9), dtype)
    for j, (p, r) in enumerate(((p0, r0), (p1, r1))):
        r = np.asarray(r, dtype).reshape(-1, 1)
        terms[:, 0:3], terms[:, 3:6], terms[:, 6:9] = r * row0, r * row2, np.asarray(p).reshape(-1, 3)
        # one batched product per ring for all modules: (m, 1, 9) @ (9, 3 sides); numpy's own small-matrix
        # loop, where a single (m, 9) @ (9, 3 sides) BLAS call spins threads on shared cores
        np.matmul(terms[:, None, :], ring, out=verts[:, j, None, :])
    return verts.reshape(-1, 3), module_faces(m, sides)


def _ring_matrix(sides: int, dtype: npt.DTypeLike) -> np.ndarray:
    """(9, 3 * sides) matrix taking [R Y0, R Y2, P] to the ring's vertex coordinates (x, y, z per vertex)."""
    angle = 2.0 * np.pi * np.arange(sides) / sides
    mat = np.zeros((9, sides, 3))
    for d in range(3):
        mat[d, :, d], mat[3 + d, :, d], mat[6 + d, :, d] = np.cos(angle), np.sin(angle), 1.0
    return mat.reshape(9, -1).astype(dtype)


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
