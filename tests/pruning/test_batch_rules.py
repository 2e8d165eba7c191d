"""The rules are written once, for batches: the single-tree forms are the batch forms on a batch of one, and
the batch LTR algorithm holds the exact definition of LTR at the floating-point edge."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from prunevis.pruning.algorithms import batch_ltr_algorithm, batch_mld_algorithm, ltr_algorithm, mld_algorithm
from prunevis.pruning.criteria import Criteria, LtrRule, batch_criteria_mask, criteria_mask, select_by_criteria
from prunevis.pruning.measure import batch_ltr, ltr, measure_batch, measure_tree, stack_trees
from prunevis.synth.tree import generate_tree
from tests.pruning.test_properties import make_tree


def _edge_batch(n_trees: int = 400, seed: int = 3):
    """Trees whose TCSA is set so that cutting their k thickest leaves LTR exactly 1.0 (k random per tree):
    the total less the LCSA removed rounds to either side of that, the exact LTR does not. Returns (batch, k)."""
    rng = np.random.default_rng(seed)
    trees = [make_tree(list(rng.integers(30, 450, 14) / 10), seed=i) for i in range(n_trees)]
    bm = measure_batch(stack_trees(trees))
    rank = np.argsort(np.lexsort((bm.ids, -bm.diameter), axis=1), axis=1)  # place of each slot, thickest 0
    k = rng.integers(1, 13, n_trees)
    unit = dataclasses.replace(bm, tcsa=np.ones(n_trees))
    left = batch_ltr(unit, rank < k[:, None])  # the LCSA left after the k thickest, as LTR adds them (m^2)
    return dataclasses.replace(bm, tcsa=left), k


def test_the_batch_ltr_algorithm_holds_the_exact_definition_at_the_edge():
    bm, k = _edge_batch()
    cut = batch_ltr_algorithm(bm, 1.0)
    assert np.array_equal(cut.sum(axis=1), k)  # LTR after k cuts is exactly the target: k, not k + 1
    assert np.all(batch_ltr(bm, cut) <= 1.0)
    thinnest = np.where(cut, bm.diameter, np.inf).argmin(axis=1)
    one_fewer = cut.copy()
    one_fewer[np.arange(len(k)), thinnest] = False
    assert np.all(batch_ltr(bm, one_fewer) > 1.0)


def test_the_edge_holds_after_earlier_cuts():
    bm, k = _edge_batch(seed=8)
    first = np.zeros_like(bm.valid)
    first[np.arange(len(k)), np.argmax(bm.diameter, axis=1)] = True  # the thickest already cut
    cut = batch_ltr_algorithm(bm, 1.0, first)
    assert not np.any(cut & first)
    assert np.array_equal(cut.sum(axis=1), k - 1)
    assert np.all(batch_ltr(bm, cut | first) <= 1.0)


@pytest.mark.parametrize("target", [0.2, 0.7, 1.25, 3.0])
def test_single_tree_rules_are_the_batch_rules_on_each_tree(target):
    trees = [generate_tree(s, sides=5) for s in (0, 3)] + [make_tree([3.0, 12.5, 12.5, 40.0, 7.1], seed=2)]
    bm = measure_batch(stack_trees(trees))
    crit = Criteria(diameter_cm=(1.0, 3.0), angle_deg=(30.0, 80.0), ltr=LtrRule("mld", target), combine="or")
    for i, tree in enumerate(trees):
        m = measure_tree(tree)
        n = len(tree.branches)
        cut_ids = [tree.branches[-1].id]
        cut = np.zeros_like(bm.valid)
        cut[i, n - 1] = True
        assert ltr(m, cut_ids) == batch_ltr(bm, cut)[i]
        for single, batch in ((ltr_algorithm(m, target, cut_ids), batch_ltr_algorithm(bm, target, cut)),
                              (mld_algorithm(m, target, cut_ids=cut_ids), batch_mld_algorithm(bm, target, cut=cut)),
                              (select_by_criteria(m, crit, cut_ids), batch_criteria_mask(bm, crit, cut))):
            assert sorted(single) == sorted(bm.ids[i][batch[i]].tolist())
        assert np.array_equal(criteria_mask(m, crit, cut_ids), batch_criteria_mask(bm, crit, cut)[i, :n])
