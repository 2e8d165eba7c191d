"""One synthetic primary branch: centre line, taper, curvature, droop, collar and secondary shoots."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model.frustum import circles_to_mesh
from ..model.tree import Mesh, StackedCircles
from ._geometry import perpendicular_frame

UP = np.array([0.0, 0.0, 1.0])
CIRCLE_SPACING_M = 0.03
SHOOT_SPACING_M = 0.14


@dataclass(frozen=True)
class BranchShape:
    """Everything random about one branch, drawn before it is placed (metres, radians).

    length : centre-line length from the first circle to the tip; basal_length : straight part from the
    first circle, where the cylinder is fitted; radius : at the first circle; tip_radius; taper_power :
    exponent of the radius profile; droop, bend : tip deflection per metre of direction (down, sideways);
    bend_turn : which side the sideways bend goes (radians about the axis).
    """

    length: float
    basal_length: float
    radius: float
    tip_radius: float
    taper_power: float
    droop: float
    bend: float
    bend_turn: float


def centre_line(start: np.ndarray, direction: np.ndarray, shape: BranchShape) -> tuple[np.ndarray, np.ndarray]:
    """Circle centres (n, 3) from the first circle at ``start`` to the tip, and their arc lengths (n,).

    Straight along the unit ``direction`` for ``basal_length``; beyond it the tangent turns smoothly
    (quadratically from zero) towards ``-z`` (droop) and sideways (bend).
    """
    n = max(6, int(np.ceil(shape.length / CIRCLE_SPACING_M))) + 1
    s = np.linspace(0.0, shape.length, n)
    e1, e2 = perpendicular_frame(direction)
    side = np.cos(shape.bend_turn) * e1 + np.sin(shape.bend_turn) * e2
    span = max(shape.length - shape.basal_length, 1e-6)
    w = np.clip((s - shape.basal_length) / span, 0.0, 1.0) ** 2
    tangent = direction[None, :] + w[:, None] * (shape.bend * side - shape.droop * UP)[None, :]
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    steps = 0.5 * (tangent[1:] + tangent[:-1]) * np.diff(s)[:, None]
    centers = start[None, :] + np.concatenate([np.zeros((1, 3)), np.cumsum(steps, axis=0)])
    return centers, s


def radius_profile(s: np.ndarray, shape: BranchShape) -> np.ndarray:
    """Radii (n,) metres along arc lengths ``s`` (n,): r0 at the first circle down to the tip radius."""
    frac = np.clip(s / shape.length, 0.0, 1.0)
    return shape.tip_radius + (shape.radius - shape.tip_radius) * (1.0 - frac) ** shape.taper_power


def clearance(centers: np.ndarray, radii: np.ndarray, others: np.ndarray, other_radii: np.ndarray) -> float:
    """Smallest surface gap (metres) between a chain of circles and other chains' circles (spheres)."""
    if len(others) == 0:
        return np.inf
    gap = np.linalg.norm(centers[:, None, :] - others[None, :, :], axis=2) - radii[:, None] - other_radii[None, :]
    return float(gap.min())


def shoot_circles(rng: np.random.Generator, centers: np.ndarray, s: np.ndarray, radii: np.ndarray,
                  shape: BranchShape) -> list[StackedCircles]:
    """Thin secondary shoots (water sprouts and spurs) along the branch beyond its basal part.

    Each starts inside the branch, leaves at 35-70 degrees, mostly upward, 4-25 cm long and at most
    3 mm in radius, tapering to under 1 mm. Returns one chain of 5 circles per shoot.
    """
    lo, hi = shape.basal_length + 0.04, shape.length - 0.05
    if hi <= lo:
        return []
    count = int(rng.poisson((hi - lo) / SHOOT_SPACING_M))
    if count == 0:
        return []
    where = np.sort(rng.uniform(lo, hi, count))
    tangent = np.gradient(centers, s, axis=0)
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    t = np.stack([np.interp(where, s, tangent[:, k]) for k in range(3)], axis=1)
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    base = np.stack([np.interp(where, s, centers[:, k]) for k in range(3)], axis=1)
    host_r = np.interp(where, s, radii)
    up = UP[None, :] - (t @ UP)[:, None] * t
    weak = np.linalg.norm(up, axis=1) < 1e-3
    up[weak] = np.cross(t[weak], [1.0, 0.0, 0.0])
    up /= np.linalg.norm(up, axis=1, keepdims=True)
    side = np.cross(t, up)
    twist = rng.uniform(-0.7, 0.7, count)
    out_dir = np.cos(twist)[:, None] * up + np.sin(twist)[:, None] * side
    tilt = rng.uniform(np.radians(35.0), np.radians(70.0), count)
    direction = np.cos(tilt)[:, None] * t + np.sin(tilt)[:, None] * out_dir
    length = rng.uniform(0.04, 0.25, count) * np.clip(host_r / 0.006, 0.5, 1.0)
    r0 = np.minimum(0.003, 0.45 * host_r)
    frac = np.linspace(0.0, 1.0, 5)
    rise = 0.15 * frac**2  # shoots curve gently upward
    chains = []
    for i in range(count):  # one small chain per shoot (5 circles), not per vertex
        bent = direction[i][None, :] + rise[:, None] * UP[None, :]
        bent /= np.linalg.norm(bent, axis=1, keepdims=True)
        pts = base[i] + np.cumsum(np.vstack([np.zeros(3), bent[1:] * length[i] / 4]), axis=0)
        chains.append(StackedCircles(pts, np.maximum(r0[i] * (1.0 - 0.75 * frac), 0.0006)))
    return chains


def branch_mesh(collar: StackedCircles, circles: StackedCircles, shoots: list[StackedCircles],
                sides: int) -> Mesh:
    """The branch's mesh part: collar + branch chain as one tube, shoots concatenated onto it."""
    chain = StackedCircles(np.vstack([collar.centers, circles.centers]), np.concatenate([collar.radii, circles.radii]))
    pieces = [circles_to_mesh(chain, sides)]
    shoot_sides = max(4, sides // 2)
    pieces += [circles_to_mesh(c, shoot_sides) for c in shoots]
    return concatenate_meshes(pieces)


def concatenate_meshes(pieces: list[Mesh]) -> Mesh:
    """One mesh from several (faces re-indexed); normals and uvs kept when every piece has them."""
    counts = np.cumsum([0] + [len(p.vertices) for p in pieces[:-1]])
    faces = np.concatenate([p.faces + off for p, off in zip(pieces, counts)])
    normals = np.concatenate([p.normals for p in pieces]) if all(p.normals is not None for p in pieces) else None
    uvs = np.concatenate([p.uvs for p in pieces]) if all(p.uvs is not None for p in pieces) else None
    return Mesh(np.concatenate([p.vertices for p in pieces]), faces, normals, uvs)
