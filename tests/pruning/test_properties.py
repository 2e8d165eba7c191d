"""Hypothesis properties of the algorithms, the criteria and the session."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from prunevis.model import Branch, Cylinder, StackedCircles, Tree, Trunk
from prunevis.pruning.algorithms import batch_ltr_algorithm, ltr_algorithm, max_diameter_mm, mld_algorithm
from prunevis.pruning.criteria import Criteria, LtrRule, criteria_mask, select_by_criteria
from prunevis.pruning.measure import ltr, measure_batch, measure_tree, stack_trees
from prunevis.pruning.session import PruningSession

# diameters in whole tenths of a millimetre so that ties happen
diameters_mm = st.lists(st.integers(30, 450).map(lambda v: v / 10), min_size=1, max_size=14)


def make_tree(diam_mm: list[float], trunk_d_cm: float = 5.0, seed: int = 0) -> Tree:
    rng = np.random.default_rng(seed)
    z = np.linspace(0.0, 2.0, 11)
    r = trunk_d_cm / 200.0
    trunk = Trunk(StackedCircles(np.column_stack([np.zeros(11), np.zeros(11), z]), np.linspace(r, r * 0.6, 11)))
    branches = []
    for i, d in enumerate(diam_mm):
        az = rng.uniform(0, 2 * np.pi)
        elev = rng.uniform(-0.6, 1.2)
        direction = np.array([np.cos(az) * np.cos(elev), np.sin(az) * np.cos(elev), np.sin(elev)])
        start = np.array([0.0, 0.0, rng.uniform(0.3, 1.9)]) + direction * (r + 0.025)
        centers = start + np.linspace(0, 0.4, 4)[:, None] * direction
        radius = d / 2000.0
        branches.append(Branch(i, StackedCircles(centers, np.full(4, radius)), Cylinder(start, direction, radius, 0.1)))
    return Tree("prop", trunk, branches)


targets = st.floats(0.05, 3.0)


@settings(max_examples=60, deadline=None)
@given(diameters_mm, targets, st.integers(0, 5))
def test_ltr_algorithm_reaches_target_minimally_with_the_thickest(diam, target, seed):
    m = measure_tree(make_tree(diam, seed=seed))
    cuts = ltr_algorithm(m, target)
    assert ltr(m, cuts) <= target
    if cuts:
        assert ltr(m, cuts[:-1]) > target
        thinnest_cut = min(m.branches[c].diameter for c in cuts)
        kept = [b.diameter for i, b in m.branches.items() if i not in cuts]
        assert all(k <= thinnest_cut for k in kept)
    else:
        assert ltr(m) <= target
    assert cuts == ltr_algorithm(m, target)  # deterministic
    batch = batch_ltr_algorithm(measure_batch(stack_trees([m_tree := make_tree(diam, seed=seed)])), target)
    assert sorted(np.asarray(m_tree.branch_ids)[batch[0, :len(diam)]].tolist()) == sorted(cuts)


@settings(max_examples=60, deadline=None)
@given(diameters_mm, targets, st.floats(2.0, 10.0))
def test_mld_cuts_exactly_the_branches_thicker_than_md(diam, target, trunk_cm):
    m = measure_tree(make_tree(diam, trunk_cm))
    md = max_diameter_mm(m.tc, target)
    cuts = set(mld_algorithm(m, target))
    assert cuts == {i for i, b in m.branches.items() if b.diameter * 1000 > md}


@settings(max_examples=60, deadline=None)
@given(diameters_mm, st.tuples(st.floats(0, 5), st.floats(0, 5)), st.tuples(st.floats(0, 180), st.floats(0, 180)),
       st.tuples(st.floats(0, 2), st.floats(0, 2)), st.booleans(), targets)
def test_and_is_a_subset_of_or(diam, drange, arange, rrange, use_ltr, target):
    m = measure_tree(make_tree(diam))
    parts = {"diameter_cm": tuple(sorted(drange)), "angle_deg": tuple(sorted(arange)), "ratio": tuple(sorted(rrange)),
             "ltr": LtrRule("ltr", target) if use_ltr else None}
    and_ids = set(select_by_criteria(m, Criteria(**parts, combine="and")))
    or_ids = set(select_by_criteria(m, Criteria(**parts, combine="or")))
    assert and_ids <= or_ids
    singles = [set(np.asarray(m.ids)[criteria_mask(m, Criteria(**{k: v}))].tolist())
               for k, v in parts.items() if v is not None]
    assert and_ids == set.intersection(*singles) and or_ids == set.union(*singles)


@settings(max_examples=40, deadline=None)
@given(diameters_mm, st.lists(st.tuples(st.sampled_from(["cur", "sel", "undo", "redo"]),
                                        st.lists(st.integers(0, 13), max_size=4)), max_size=12))
def test_undo_everything_and_reset_restore_the_tree(diam, ops):
    s = PruningSession(make_tree(diam))
    full = s.ltr()
    for op, ids in ops:
        alive = [i for i in ids if i < len(diam) and i not in s.cut]
        if op == "cur" and alive:
            s.select(alive[0])
            s.cut_current()
        elif op == "sel":
            s.set_selection(alive)
            s.cut_selected()
        elif op == "undo":
            s.undo()
        else:
            s.redo()
        assert s.ltr() == ltr(s.measures, s.cut)
    state = (s.cut, s.ltr())
    steps = 0
    while s.can_undo:
        s.undo()
        steps += 1
    assert s.cut == frozenset() and s.ltr() == full
    for _ in range(steps):
        s.redo()
    assert (s.cut, s.ltr()) == state
    s.reset()
    assert s.cut == frozenset() and s.selected == () and not s.can_undo and not s.can_redo and s.ltr() == full
