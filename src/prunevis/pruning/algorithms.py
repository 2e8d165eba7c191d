"""The two severity algorithms (paper section 3.3): LTR (cut the thickest until LTR <= target) and MLD
(cut every branch thicker than MD = a + b TC + c LTR, TC in cm, MD in mm). Each rule is written once, for a
batch of trees; the single-tree forms run it on the tree as a batch of one (``TreeMeasures.batch``)."""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence

import numpy as np

from ..errors import PruningError
from .measure import BatchMeasures, TreeMeasures, batch_ltr, ltr, require_tcsa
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
    cut = measures.cut_mask(cut_ids)
    return in_thickness_order(measures, ~cut[0], cut)


def in_thickness_order(measures: TreeMeasures, chosen: np.ndarray, cut: np.ndarray) -> list[int]:
    """Ids of the branches marked in ``chosen`` ((n,) bool, tree order), thickest first (ties: smaller id);
    ``cut`` is the (1, n) cut mask (``TreeMeasures.cut_mask``)."""
    order = batch_thickness_rank(measures.batch, cut)[0]
    return [int(b) for b in measures.arrays.ids[order[chosen[order]]]]


def ltr_algorithm(measures: TreeMeasures, target: float, cut_ids: Iterable[int] = (),
                  reachable: Reachable | None = None) -> list[int]:
    """Ids to cut, thickest first, so that LTR after them is <= ``target`` and LTR with the last of them kept
    is > ``target`` (empty when LTR is already at or below the target). ``cut_ids`` are already gone.
    ``batch_ltr_algorithm`` on the tree as a batch of one. With ``reachable``, a branch the tool cannot
    reach (given those gone and those chosen before it) is skipped and the next thickest is taken; the
    target may then stay out of reach."""
    target = check_target(target)
    if reachable is not None:
        gone = [int(c) for c in cut_ids]
        chosen: list[int] = []
        for b in thickness_order(measures, gone):
            if ltr(measures, gone + chosen) <= target:
                break
            if reachable(b, gone + chosen):
                chosen.append(b)
        return chosen
    cut = measures.cut_mask(cut_ids)
    if not cut.all():
        require_tcsa(measures)
    return in_thickness_order(measures, batch_ltr_algorithm(measures.batch, target, cut)[0], cut)


def _md_mm(tc_m: float | np.ndarray, target: float, coefficients: MldCoefficients | None) -> float | np.ndarray:
    """Paper equation 3, MD = a + b TC + c LTR, for one TC or an array of them (metres in, mm out)."""
    c = coefficients or MldCoefficients()
    return c.a + c.b * (tc_m * 100.0) + c.c * check_target(target)


def max_diameter_mm(tc_m: float, target: float, coefficients: MldCoefficients | None = None) -> float:
    """MD in mm (paper equation 3) for a trunk circumference ``tc_m`` (metres; the equation takes cm)."""
    return float(_md_mm(tc_m, target, coefficients))


def mld_algorithm(measures: TreeMeasures, target: float, coefficients: MldCoefficients | None = None,
                  cut_ids: Iterable[int] = (), reachable: Reachable | None = None) -> list[int]:
    """Ids of every remaining branch thicker than MD (diameter in mm > MD), thickest first;
    ``batch_mld_algorithm`` on the tree as a batch of one. With ``reachable``, only those the tool reaches
    (given those gone and those chosen before)."""
    gone = [int(c) for c in cut_ids]
    cut = measures.cut_mask(gone)
    thick = in_thickness_order(measures, batch_mld_algorithm(measures.batch, target, coefficients, cut)[0], cut)
    if reachable is None:
        return thick
    chosen: list[int] = []
    for b in thick:
        if reachable(b, gone + chosen):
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
    kept = np.take_along_axis(keep, order, axis=1)  # the remaining branches come first in ``order``
    k = np.count_nonzero(kept & (before > (target * bm.tcsa)[:, None]), axis=1)  # cut the k thickest
    rank = np.empty_like(order)
    np.put_along_axis(rank, order, np.arange(order.shape[1])[None, :], axis=1)  # (T, B) place in ``order``
    k = _exact_edge(bm, target, cut, rank, k, kept.sum(axis=1))
    return keep & (rank < k[:, None])


def _exact_edge(bm: BatchMeasures, target: float, cut: np.ndarray | None, rank: np.ndarray, k: np.ndarray,
                n_kept: np.ndarray) -> np.ndarray:
    """(T,) k moved to the exact definition of LTR (``batch_ltr``) where the running sums round across the
    target: the fewest thickest branches whose removal leaves LTR <= target."""
    gone = np.zeros(rank.shape, dtype=bool) if cut is None else cut

    def after(j: np.ndarray) -> np.ndarray:  # (T,) LTR after cutting the j thickest remaining
        return batch_ltr(bm, gone | (rank < j[:, None]))

    while (more := (k < n_kept) & (after(k) > target)).any():
        k = k + more
    while (fewer := (k > 0) & (after(k - 1) <= target)).any():
        k = k - fewer
    return k


def batch_mld_algorithm(bm: BatchMeasures, target: float, coefficients: MldCoefficients | None = None,
                        cut: np.ndarray | None = None) -> np.ndarray:
    """(T, B) bool: the branches thicker than each tree's MD."""
    md = np.asarray(_md_mm(bm.tc, target, coefficients))
    return bm.remaining_mask(cut) & (bm.diameter * 1000.0 > md[:, None])
