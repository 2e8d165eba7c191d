"""Groups of shared primaries across references, and the statistics of the spread."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from prunevis.evaluate.spread import group_branches, value_stats
from prunevis.evaluate.truth import tree_side

from ..conftest import simple_tree
from .helpers import renumbered, without

TREE = simple_tree(6)  # unions 0.2 m apart on the 1.5 m trunk: twice the gate


@settings(max_examples=30, deadline=None)
@given(st.lists(st.sets(st.integers(0, 5), max_size=5), min_size=1, max_size=4), st.integers(0, 2**31 - 1))
def test_each_branch_of_each_reference_is_in_one_group_with_its_own_kind(dropped, seed):
    """References made of the same tree with branches dropped and ids renamed: a group per branch present
    in any of them, holding exactly the references that kept it."""
    rng = np.random.default_rng(seed)
    names = [dict(zip(range(6), (rng.permutation(6) + 100 * k).tolist())) for k in range(len(dropped))]
    sides = [tree_side(renumbered(without(TREE, drop), name)) for drop, name in zip(dropped, names)]
    groups = group_branches(sides)
    kept = [sorted(set(range(6)) - drop) for drop in dropped]
    present = sorted(set().union(*map(set, kept)))
    assert len(groups) == len(present)
    for k, ids in enumerate(kept):  # every branch in exactly one group
        members = sorted(g.ids[k] for g in groups if g.ids[k] is not None)
        assert members == sorted(names[k][i] for i in ids)
    for g in groups:  # a group is one original branch, in every reference that kept it
        original = {next(i for i, n in names[k].items() if n == bid) for k, bid in enumerate(g.ids) if bid is not None}
        assert len(original) == 1
        (branch,) = original
        assert [bid is not None for bid in g.ids] == [branch in ids for ids in kept]
    heights = [g.opener.union_height for g in groups]
    assert heights == sorted(heights)


def test_value_stats_skips_the_unknown_and_keeps_integers():
    assert value_stats([14, 18, 19]) == {"values": [14, 18, 19], "n": 3, "mean": 17.0, "min": 14.0,
                                         "max": 19.0, "std": pytest.approx(2.160247, abs=1e-6)}
    doc = value_stats([0.0123, None, math.nan, 0.0153], 1e3)
    assert doc["values"] == [12.3, None, None, 15.3] and doc["n"] == 2
    assert doc["mean"] == pytest.approx(13.8) and doc["std"] == pytest.approx(1.5)
    assert value_stats([None]) == {"values": [None], "n": 0, "mean": None, "min": None, "max": None, "std": None}
