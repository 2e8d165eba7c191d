"""The two severity algorithms (paper section 3.3): LTR (cut the thickest until LTR <= target) and MLD
(cut every branch thicker than MD = a + b TC + c LTR, TC in cm, MD in mm). Single-tree and batch forms."""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence

import numpy as np

from ..errors import PruningError
from .measure import BatchMeasures, TreeMeasures, ltr
from .settings import MldCoefficients

# reachable(branch_id, ids_gone) -> can the tool reach that branch's cut once ``ids_gone`` are cut
Reachable = Callable[[int, Sequence[int]], bool]


def check_target(target: float) -> float:
    if isinstance(target, bool) or not isinstance(target, (int, float)) or not math.isfinite(target) \
            or target <= 0:
        raise PruningError(f"target LTR must be a positive number, got {target!r}")
    return float(target)


def thickness_order(measures: TreeMeasures, cut_ids: Iterable[int] = ()) -> list[int]:
    """Ids of the remaining branches, thickest first (ties: smaller id first)."""
    arr = measures.arrays
    keep = arr.remaining_mask(cut_ids)
    order = np.lexsort((arr.ids, -arr.diameter))
    return [int(arr.ids[i]) for i in order if keep[i]]


def ltr_algorithm(measures: TreeMeasures, target: float, cut_ids: Iterable[int] = (),
                  reachable: Reachable | None = None) -> list[int]:
    """Ids to cut, thickest first, so that LTR after them is <= ``target`` and LTR with the last of them kept
    is > ``target`` (empty when LTR is already at or below the target). ``cut_ids`` are already gone.
    With ``reachable``, a branch the tool cannot reach (given those gone and those chosen before it) is
    skipped and the next thickest is taken; the target may then stay out of reach."""
    target = check_target(target)
    cut = [int(c) for c in cut_ids]
    order = thickness_order(measures, cut)
    if reachable is not None:
        chosen: list[int] = []
        for b in order:
            if ltr(measures, cut + chosen) <= target:
                break
            if reachable(b, cut + chosen):
                chosen.append(b)
        return chosen
    if not order:
        return []
    arr = measures.arrays
    lcsa = arr.lcsa[arr.index_of(order)]
    start = ltr(measures, cut) * measures.tcsa
    remaining = start - np.concatenate([[0.0], np.cumsum(lcsa)])  # remaining[k]: after k removals
    k = int(np.count_nonzero(remaining[:-1] > target * measures.tcsa))
    # guard the floating-point edge against the exact definition of LTR
    while k < len(order) and ltr(measures, cut + order[:k]) > target:
        k += 1
    while k > 0 and ltr(measures, cut + order[:k - 1]) <= target:
        k -= 1
    return order[:k]


def _md_mm(tc_m: float | np.ndarray, target: float, coefficients: MldCoefficients | None) -> float | np.ndarray:
    """Paper equation 3, MD = a + b TC + c LTR, for one TC or an array of them (metres in, mm out)."""
    c = coefficients or MldCoefficients()
    return c.a + c.b * (tc_m * 100.0) + c.c * check_target(target)


def max_diameter_mm(tc_m: float, target: float, coefficients: MldCoefficients | None = None) -> float:
    """MD in mm (paper equation 3) for a trunk circumference ``tc_m`` (metres; the equation takes cm)."""
    return float(_md_mm(tc_m, target, coefficients))


def mld_algorithm(measures: TreeMeasures, target: float, coefficients: MldCoefficients | None = None,
                  cut_ids: Iterable[int] = (), reachable: Reachable | None = None) -> list[int]:
    """Ids of every remaining branch thicker than MD (diameter in mm > MD), thickest first; with
    ``reachable``, only those the tool reaches (given those gone and those chosen before)."""
    md = max_diameter_mm(measures.tc, target, coefficients)
    arr = measures.arrays
    cut = [int(c) for c in cut_ids]
    order = thickness_order(measures, cut)
    diam_mm = arr.diameter[arr.index_of(order)] * 1000.0
    thick = [b for b, d in zip(order, diam_mm) if d > md]
    if reachable is None:
        return thick
    chosen: list[int] = []
    for b in thick:
        if reachable(b, cut + chosen):
            chosen.append(b)
    return chosen


def batch_thickness_rank(bm: BatchMeasures, cut: np.ndarray | None = None) -> np.ndarray:
    """(T, B) int positions sorted thickest first per tree (ties: smaller id; padding and cut last)."""
    keep = bm.remaining_mask(cut)
    key = np.where(keep, bm.diameter, -np.inf)
    return np.lexsort((bm.ids, -key), axis=-1)


def batch_ltr_algorithm(bm: BatchMeasures, target: float, cut: np.ndarray | None = None) -> np.ndarray:
    """(T, B) bool: the branches the LTR algorithm cuts in each tree of a batch."""
    target = check_target(target)
    keep = bm.remaining_mask(cut)
    order = batch_thickness_rank(bm, cut)
    lcsa = np.take_along_axis(np.where(keep, bm.lcsa, 0.0), order, axis=1)
    total = lcsa.sum(axis=1, keepdims=True)
    before = total - np.concatenate([np.zeros((len(lcsa), 1)), np.cumsum(lcsa, axis=1)[:, :-1]], axis=1)
    need = before > (target * bm.tcsa)[:, None]  # still above the target before removing position j
    chosen = np.zeros_like(keep)
    np.put_along_axis(chosen, order, need, axis=1)
    return chosen & keep


def batch_mld_algorithm(bm: BatchMeasures, target: float, coefficients: MldCoefficients | None = None,
                        cut: np.ndarray | None = None) -> np.ndarray:
    """(T, B) bool: the branches thicker than each tree's MD."""
    md = np.asarray(_md_mm(bm.tc, target, coefficients))
    return bm.remaining_mask(cut) & (bm.diameter * 1000.0 > md[:, None])
