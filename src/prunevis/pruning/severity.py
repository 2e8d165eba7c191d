"""Pruning severity: three LTR bands relative to the target LTR, each with a colour and always a name.

Defaults (as the original tool shows them, target 1.25): Severely Pruned below 0.6 x target, Well Pruned from
0.6 x target up to and including the target, Not Pruned Enough above the target.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..errors import PruningError

NOT_PRUNED_ENOUGH = "Not Pruned Enough"
WELL_PRUNED = "Well Pruned"
SEVERELY_PRUNED = "Severely Pruned"

RED = (0.86, 0.20, 0.18)
GREEN = (0.20, 0.66, 0.29)
YELLOW = (0.95, 0.80, 0.15)

BAND_COLORS: dict[str, tuple[float, float, float]] = {
    NOT_PRUNED_ENOUGH: RED,
    WELL_PRUNED: GREEN,
    SEVERELY_PRUNED: YELLOW,
}


@dataclass(frozen=True)
class Band:
    """A severity band: its name, its colour (r, g, b in 0..1) and its LTR bounds [low, high]
    (``low`` exclusive except for Well Pruned; ``high`` is inf for Not Pruned Enough)."""

    name: str
    color_rgb: tuple[float, float, float]
    low: float
    high: float

    @property
    def color_hex(self) -> str:
        return "#" + "".join(f"{round(c * 255):02x}" for c in self.color_rgb)


def band_bounds(target: float, well_low_factor: float = 0.6, well_high_factor: float = 1.0) -> tuple[float, float]:
    """(low, high) LTR bounds of the Well Pruned band for ``target`` (unitless)."""
    if not (math.isfinite(target) and target > 0):
        raise PruningError(f"target LTR must be a positive number, got {target}")
    if not (0 <= well_low_factor < well_high_factor):
        raise PruningError(f"severity bands need 0 <= low factor < high factor, got {well_low_factor}, "
                           f"{well_high_factor}")
    return well_low_factor * target, well_high_factor * target


def bands(target: float, well_low_factor: float = 0.6, well_high_factor: float = 1.0) -> tuple[Band, Band, Band]:
    """The three bands, from the most pruned to the least."""
    low, high = band_bounds(target, well_low_factor, well_high_factor)
    return (Band(SEVERELY_PRUNED, BAND_COLORS[SEVERELY_PRUNED], 0.0, low),
            Band(WELL_PRUNED, BAND_COLORS[WELL_PRUNED], low, high),
            Band(NOT_PRUNED_ENOUGH, BAND_COLORS[NOT_PRUNED_ENOUGH], high, math.inf))


def classify(ltr_value: float, target: float, well_low_factor: float = 0.6, well_high_factor: float = 1.0) -> Band:
    """The band of an LTR value: below ``low`` severely pruned, ``low..high`` well pruned, above not enough."""
    severe, well, not_enough = bands(target, well_low_factor, well_high_factor)
    if ltr_value < well.low:
        return severe
    if ltr_value <= well.high:
        return well
    return not_enough
