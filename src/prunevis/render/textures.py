"""Procedural images made by our own code: bark (tileable fBm noise) and the sky cube map gradient."""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from . import colors


def periodic_value_noise(size: int, cells: tuple[int, int], rng: np.random.Generator) -> np.ndarray:
    """(size, size) smooth value noise in 0..1 that tiles: ``cells`` (rows, cols) lattice, wrapped."""
    rows, cols = cells
    lattice = rng.random((rows, cols))
    y = np.arange(size) * rows / size
    x = np.arange(size) * cols / size
    y0, x0 = np.floor(y).astype(int), np.floor(x).astype(int)
    fy, fx = y - y0, x - x0
    sy, sx = fy * fy * (3 - 2 * fy), fx * fx * (3 - 2 * fx)  # smoothstep
    y1, x1 = (y0 + 1) % rows, (x0 + 1) % cols
    a = lattice[y0][:, x0]
    b = lattice[y0][:, x1]
    c = lattice[y1][:, x0]
    d = lattice[y1][:, x1]
    top = a + (b - a) * sx[None, :]
    bottom = c + (d - c) * sx[None, :]
    return top + (bottom - top) * sy[:, None]


@lru_cache(maxsize=4)
def bark_texture(size: int = 256, seed: int = 7) -> np.ndarray:
    """(size, size, 3) uint8 tileable bark: furrows running along t (the branch), fine grain on top.

    Columns (s) go round the branch, rows (t) along it. Deterministic for a given ``seed``.
    """
    rng = np.random.default_rng(seed)
    # furrows: many cells across (s), few along (t); ridged so the cracks are thin and dark
    furrow = sum(periodic_value_noise(size, (2 * k, 12 * k), rng) / k for k in (1, 2, 4)) / 1.75
    ridged = 1.0 - np.abs(2.0 * furrow - 1.0)
    grain = sum(periodic_value_noise(size, (16 * k, 32 * k), rng) / k for k in (1, 2)) / 1.5
    blotch = periodic_value_noise(size, (4, 4), rng)
    value = np.clip(0.15 + 0.75 * ridged ** 2.2 + 0.18 * (grain - 0.5) + 0.15 * (blotch - 0.5), 0.0, 1.0)
    dark, light = np.array(colors.BARK_DARK), np.array(colors.BARK_LIGHT)
    rgb = dark + (light - dark) * value[..., None]
    rgb *= 1.0 + 0.12 * (blotch[..., None] - 0.5) * np.array([1.0, 0.6, 0.2])  # warm/cool patches
    return (np.clip(rgb, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)


def _face_directions(size: int) -> np.ndarray:
    """(6, size, size, 3) unit directions of every texel of a GL cube map (+x, -x, +y, -y, +z, -z)."""
    c = (np.arange(size) + 0.5) / size * 2.0 - 1.0
    t, s = np.meshgrid(c, c, indexing="ij")  # rows: t (downwards in GL's face convention), cols: s
    one = np.ones_like(s)
    faces = np.stack([
        np.stack([one, -t, -s], -1),  # +x
        np.stack([-one, -t, s], -1),  # -x
        np.stack([s, one, t], -1),  # +y
        np.stack([s, -one, -t], -1),  # -y
        np.stack([s, -t, one], -1),  # +z
        np.stack([-s, -t, -one], -1),  # -z
    ])
    return faces / np.linalg.norm(faces, axis=-1, keepdims=True)


@lru_cache(maxsize=2)
def sky_cube_faces(size: int = 64) -> np.ndarray:
    """(6, size, size, 3) uint8 cube-map faces of a smooth gradient on world +z (zenith to nadir)."""
    z = _face_directions(size)[..., 2:3]
    top, horizon, bottom = (np.array(c) for c in (colors.SKY_TOP, colors.SKY_HORIZON, colors.SKY_BOTTOM))
    up = np.clip(z, 0.0, 1.0) ** 0.6
    down = np.clip(-z, 0.0, 1.0) ** 0.5
    rgb = np.where(z >= 0, horizon + (top - horizon) * up, horizon + (bottom - horizon) * down)
    return (np.clip(rgb, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)
