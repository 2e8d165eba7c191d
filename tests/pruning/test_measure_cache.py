"""Measures are kept per Tree instance: a tree opened once is measured once, however many parts ask."""

from __future__ import annotations

import gc

import pytest

import prunevis.pruning.measure as measure
from prunevis.model import read_tree_dir, write_tree_dir
from prunevis.pruning.plan import make_plan
from prunevis.pruning.session import PruningSession
from prunevis.synth.tree import generate_tree
from prunevis.training.score import ReferenceSpec, reference_cuts
from tests.conftest import simple_tree


@pytest.fixture
def count(monkeypatch):
    """The number of trees measured so far (calls of ``measure_batch`` through ``measure_tree``)."""
    calls = []
    real = measure.measure_batch

    def counting(batch):  # noqa: ANN001, ANN202
        calls.append(len(batch.ground_z))
        return real(batch)

    monkeypatch.setattr(measure, "measure_batch", counting)
    return calls


def test_a_tree_is_measured_once_by_all_its_users(count, tmp_path):
    folder = write_tree_dir(generate_tree(4, n_branches=12, sides=5), tmp_path / "t")  # measured for its truth
    count.clear()
    tree = read_tree_dir(folder)
    first = measure.measure_tree(tree)  # the loader checks it can be measured
    manual, automatic = PruningSession(tree), PruningSession(tree)  # the window's two modes
    training = reference_cuts(tree, ReferenceSpec("ltr"))
    plan = make_plan(tree, training.cuts)
    assert count == [1]
    assert manual.measures is first and automatic.measures is first
    assert plan.branch_ids == list(training.cuts)


def test_another_tree_is_measured_anew_and_a_dropped_one_is_forgotten(count):
    a, b = simple_tree(), simple_tree()
    assert measure.measure_tree(a) is measure.measure_tree(a)
    assert measure.measure_tree(b) is not measure.measure_tree(a)
    assert count == [1, 1]
    held = len(measure._MEASURED)
    del a
    gc.collect()
    assert len(measure._MEASURED) == held - 1


def test_cached_measures_cannot_be_changed_in_place():
    m = measure.measure_tree(simple_tree())
    with pytest.raises(ValueError):
        m.arrays.diameter[0] = 1.0
    for name in ("lcsa", "tcsa", "valid", "union_point"):
        with pytest.raises(ValueError):
            getattr(m.batch, name)[0] = 0
    with pytest.raises(TypeError):
        m.branches[0] = None  # type: ignore[index]
