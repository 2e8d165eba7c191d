"""Kinect v2 depth noise: depth-dependent axial noise, flying pixels at depth edges, dropouts.

The axial model follows the published Kinect v2 characterisation (Fankhauser et al., 2015):
sigma_z(z, theta) = 1.5 mm - 0.5 mm/m z + 0.3 mm/m^2 z^2 + 0.1 mm theta^2 / (pi/2 - theta)^2,
z in metres, theta the angle between the ray and the surface normal. The three levels scale it and
raise the rate of flying pixels and dropouts.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import PrunevisError


@dataclass(frozen=True)
class NoiseLevel:
    """One noise level. sigma_scale multiplies sigma_z; flying_fraction is the share of edge pixels that
    fly; edge_jump_m the depth step that makes an edge; grazing_deg the incidence angle above which
    returns start to drop (all dropped at 89 deg); random_dropout the share of pixels lost at random."""

    name: str
    sigma_scale: float
    flying_fraction: float
    edge_jump_m: float
    grazing_deg: float
    random_dropout: float


NOISE_LEVELS: dict[str, NoiseLevel] = {
    "none": NoiseLevel("none", 0.0, 0.0, 0.03, 90.0, 0.0),
    "default": NoiseLevel("default", 1.0, 0.3, 0.03, 75.0, 0.002),
    "hard": NoiseLevel("hard", 2.0, 0.6, 0.03, 70.0, 0.01),
    "harder": NoiseLevel("harder", 4.0, 0.9, 0.02, 62.0, 0.03),
}


def noise_level(name: str) -> NoiseLevel:
    try:
        return NOISE_LEVELS[name]
    except KeyError:
        raise PrunevisError(f"unknown noise level {name!r}; choose one of {', '.join(NOISE_LEVELS)}") from None


def axial_sigma_m(z: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """Axial standard deviation (metres) for depth ``z`` (metres) and incidence angle ``theta`` (rad)."""
    theta = np.minimum(theta, np.radians(88.0))
    mm = 1.5 - 0.5 * z + 0.3 * z**2 + 0.1 * theta**2 / (np.pi / 2 - theta) ** 2
    return np.maximum(mm, 0.5) * 1e-3


def apply_noise(depth: np.ndarray, theta: np.ndarray, level: NoiseLevel, rng: np.random.Generator) -> np.ndarray:
    """Noisy copy of a clean depth image.

    depth : (h, w) float metres, 0 where nothing was hit; theta : (h, w) incidence angle in radians.
    Returns (h, w) float metres with 0 for missing returns.
    """
    out = depth.copy()
    valid = depth > 0
    if level.sigma_scale > 0:
        sigma = level.sigma_scale * axial_sigma_m(depth, theta)
        out = np.where(valid, out + rng.standard_normal(depth.shape) * sigma, 0.0)
    if level.flying_fraction > 0:
        out = _flying_pixels(out, depth, level, rng)
    if level.grazing_deg < 89.0:
        ramp = np.clip((np.degrees(theta) - level.grazing_deg) / (89.0 - level.grazing_deg), 0.0, 1.0)
        out[valid & (rng.random(depth.shape) < ramp)] = 0.0
    if level.random_dropout > 0:
        out[rng.random(depth.shape) < level.random_dropout] = 0.0
    return out


def _flying_pixels(out: np.ndarray, clean: np.ndarray, level: NoiseLevel, rng: np.random.Generator) -> np.ndarray:
    """Pixels on the near side of a depth edge get a depth between foreground and background."""
    far = np.where(clean > 0, clean, 8.0)
    pad = np.pad(far, 1, mode="edge")
    neighbours = np.stack([pad[:-2, 1:-1], pad[2:, 1:-1], pad[1:-1, :-2], pad[1:-1, 2:]])
    deepest = neighbours.max(axis=0)
    edge = (clean > 0) & (deepest - clean > level.edge_jump_m)
    fly = edge & (rng.random(clean.shape) < level.flying_fraction)
    # a return mixed with the background: anywhere between the two surfaces (capped at 0.5 m behind)
    mix = rng.random(clean.shape)
    behind = np.minimum(deepest - clean, 0.5)
    out = out.copy()
    out[fly] = clean[fly] + mix[fly] * behind[fly]
    return out
