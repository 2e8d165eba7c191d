"""Selection criteria of the automatic mode: diameter [cm], angle [deg], diameter ratio and "LTR after
pruning" (algorithm and target), each on (a range or a rule) or off (None). ``combine="and"`` takes the
intersection of the criteria that are on, ``"or"`` their union (the original code's way round)."""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from ..errors import PruningError
from .algorithms import (
    Reachable,
    batch_ltr_algorithm,
    batch_mld_algorithm,
    check_target,
    in_thickness_order,
    ltr_algorithm,
    mld_algorithm,
)
from .measure import BatchMeasures, TreeMeasures, require_tcsa
from .settings import MldCoefficients

ALGORITHMS = ("ltr", "mld")
COMBINES = ("and", "or")


@dataclass(frozen=True)
class LtrRule:
    """The "LTR after pruning" criterion: ``algorithm`` "ltr" or "mld", ``target`` LTR (unitless) and the
    MLD coefficients (None: the paper's)."""

    algorithm: str = "ltr"
    target: float = 1.25
    coefficients: MldCoefficients | None = None

    def __post_init__(self) -> None:
        if self.algorithm not in ALGORITHMS:
            raise PruningError(f"unknown pruning algorithm {self.algorithm!r} (known: {', '.join(ALGORITHMS)})")
        check_target(self.target)


Range = tuple[float, float]


@dataclass(frozen=True)
class Criteria:
    """Ranges are inclusive [low, high]; None turns a criterion off."""

    diameter_cm: Range | None = None
    angle_deg: Range | None = None
    ratio: Range | None = None
    ltr: LtrRule | None = None
    combine: str = "and"

    def __post_init__(self) -> None:
        if self.combine not in COMBINES:
            raise PruningError(f"combine must be 'and' or 'or', got {self.combine!r}")
        for name in ("diameter_cm", "angle_deg", "ratio"):
            rng = getattr(self, name)
            if rng is None:
                continue
            try:
                lo, hi = (float(v) for v in rng)
            except (TypeError, ValueError):
                raise PruningError(f"{name}: expected a (min, max) pair, got {rng!r}") from None
            if math.isnan(lo) or math.isnan(hi) or lo > hi:
                raise PruningError(f"{name}: minimum {lo} is above maximum {hi}")
            object.__setattr__(self, name, (lo, hi))

    @property
    def enabled(self) -> list[str]:
        return [n for n in ("diameter_cm", "angle_deg", "ratio", "ltr") if getattr(self, n) is not None]

    def to_dict(self) -> dict:
        rule = self.ltr
        return {
            "diameter_cm": list(self.diameter_cm) if self.diameter_cm else None,
            "angle_deg": list(self.angle_deg) if self.angle_deg else None,
            "ratio": list(self.ratio) if self.ratio else None,
            "ltr": None if rule is None else {
                "algorithm": rule.algorithm, "target": rule.target,
                "mld_coefficients": None if rule.algorithm != "mld" else
                vars(rule.coefficients or MldCoefficients()).copy()},
            "combine": self.combine,
        }


def _in_range(values: np.ndarray, rng: Range) -> np.ndarray:
    return (values >= rng[0]) & (values <= rng[1])


def _range_masks(criteria: Criteria, diameter: np.ndarray, angle: np.ndarray, ratio: np.ndarray) -> list[np.ndarray]:
    """One bool mask (shape of the inputs) per range criterion that is on; diameter in m, angle in rad."""
    masks = []
    if criteria.diameter_cm is not None:
        masks.append(_in_range(diameter * 100.0, criteria.diameter_cm))
    if criteria.angle_deg is not None:
        masks.append(_in_range(np.degrees(angle), criteria.angle_deg))
    if criteria.ratio is not None:
        masks.append(_in_range(ratio, criteria.ratio))
    return masks


def _combine(masks: list[np.ndarray], combine: str) -> np.ndarray:
    if not masks:
        raise PruningError("no selection criterion is on")
    out = masks[0].copy()
    for m in masks[1:]:
        out = (out & m) if combine == "and" else (out | m)
    return out


def criteria_mask(measures: TreeMeasures, criteria: Criteria, cut_ids: Iterable[int] = (),
                  reachable: Reachable | None = None) -> np.ndarray:
    """(n,) bool over ``measures.arrays`` (tree order): the remaining branches the criteria pick;
    ``batch_criteria_mask`` on the tree as a batch of one (``reachable``: the LTR / MLD rule skips
    branches the tool cannot reach)."""
    gone = [int(c) for c in cut_ids]
    return _one_tree(measures, criteria, gone, reachable)


def select_by_criteria(measures: TreeMeasures, criteria: Criteria, cut_ids: Iterable[int] = (),
                       reachable: Reachable | None = None) -> list[int]:
    """Ids of the remaining branches the criteria pick, thickest first (ties: smaller id first)."""
    gone = [int(c) for c in cut_ids]
    return in_thickness_order(measures, _one_tree(measures, criteria, gone, reachable), measures.cut_mask(gone))


def _one_tree(measures: TreeMeasures, criteria: Criteria, gone: list[int], reachable: Reachable | None = None
              ) -> np.ndarray:
    cut = measures.cut_mask(gone)
    if criteria.ltr is not None and not cut.all():
        require_tcsa(measures)  # one tree: a zero TCSA is an error, not a NaN LTR
    if reachable is None or criteria.ltr is None:
        return batch_criteria_mask(measures.batch, criteria, cut)[0]
    rule, arr = criteria.ltr, measures.arrays
    ids = (ltr_algorithm(measures, rule.target, gone, reachable) if rule.algorithm == "ltr"
           else mld_algorithm(measures, rule.target, rule.coefficients, gone, reachable))
    picked = np.zeros(len(arr), dtype=bool)
    picked[arr.index_of(ids)] = True
    return _combine(_range_masks(criteria, arr.diameter, arr.angle, arr.ratio) + [picked], criteria.combine) & ~cut[0]


def batch_criteria_mask(bm: BatchMeasures, criteria: Criteria, cut: np.ndarray | None = None) -> np.ndarray:
    """(T, B) bool: the criteria over every tree of a batch at once."""
    keep = bm.remaining_mask(cut)
    masks = _range_masks(criteria, bm.diameter, bm.angle, bm.ratio)
    if criteria.ltr is not None:
        rule = criteria.ltr
        masks.append(batch_ltr_algorithm(bm, rule.target, cut) if rule.algorithm == "ltr"
                     else batch_mld_algorithm(bm, rule.target, rule.coefficients, cut))
    return _combine(masks, criteria.combine) & keep
