"""Where a reconstructed branch's first circle goes: 2.5 cm along its axis from the trunk surface.

The paper measures a branch by its first circle, and horticulture measures LCSA 2.5 cm from the union;
synthetic trees put their first circle exactly there (``model.tree.MEASURE_OFFSET_M``). A fitted stack
starts wherever the first layer had enough points, usually closer to the trunk (where the collar
widens the branch), so it is resampled: the circles nearer the trunk than that point are dropped and
one interpolated there takes their place.
"""

from __future__ import annotations

import numpy as np

from ..model.tree import MEASURE_OFFSET_M


def trunk_exit(point: np.ndarray, axis: np.ndarray, trunk_point: np.ndarray, trunk_axis: np.ndarray,
               trunk_radius: float) -> float:
    """Parameter t (m) along the unit ``axis`` from ``point`` where that line leaves the trunk cylinder
    (through ``trunk_point`` along unit ``trunk_axis``, ``trunk_radius`` m): the larger root of
    |P(point + t axis - trunk_point)| = radius, P the projection across the trunk axis. A line that
    misses the cylinder gets its closest approach to the trunk axis."""
    w = point - trunk_point
    wp = w - (w @ trunk_axis) * trunk_axis
    ap = axis - (axis @ trunk_axis) * trunk_axis
    a, b, c = float(ap @ ap), float(wp @ ap), float(wp @ wp) - trunk_radius**2
    if a < 1e-12:  # along the trunk: no crossing
        return 0.0
    disc = b * b - a * c
    return (-b + np.sqrt(disc)) / a if disc >= 0 else -b / a


def start_at_offset(centres: np.ndarray, radii: np.ndarray, axis: np.ndarray, surface_t: float,
                    offset_m: float = MEASURE_OFFSET_M) -> tuple[np.ndarray, np.ndarray]:
    """The stack (centres (m, 3), radii (m,)) starting ``offset_m`` along ``axis`` from the trunk surface,
    which lies at ``surface_t`` along ``axis`` from ``centres[0]``. Unchanged when the stack starts
    beyond that point or ends before it."""
    s = (centres - centres[0]) @ axis
    target = surface_t + offset_m
    beyond = np.flatnonzero(s > target)
    if target <= 0.0 or len(beyond) == 0:
        return centres, radii
    j = int(beyond[0])  # the first circle past the target; the one before it is nearer the trunk
    if np.any(np.diff(s[:j + 1]) <= 0):  # the basal centres do not run along the axis: leave them
        return centres, radii
    w = (target - s[j - 1]) / (s[j] - s[j - 1])
    first = centres[j - 1] + w * (centres[j] - centres[j - 1])
    r = radii[j - 1] + w * (radii[j] - radii[j - 1])
    return np.vstack([first, centres[j:]]), np.concatenate([[r], radii[j:]])
