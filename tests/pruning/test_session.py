from __future__ import annotations

import pytest

from prunevis.errors import PruningError
from prunevis.pruning.criteria import Criteria, LtrRule
from prunevis.pruning.session import PruningSession
from prunevis.pruning.settings import Settings
from tests.conftest import simple_tree


@pytest.fixture
def session() -> PruningSession:
    return PruningSession(simple_tree(6))


def test_selection_order_and_current(session):
    events = []
    session.events.connect(events.append)
    session.select(2)
    session.toggle(4)
    session.toggle(1)
    assert session.selected == (2, 4, 1) and session.current == 1
    session.toggle(1)
    assert session.current == 4
    session.select(5)
    assert session.selected == (5,)
    session.clear_selection()
    assert session.current is None
    assert [e.kind for e in events] == ["selection"] * 6
    with pytest.raises(PruningError, match="no branch 99"):
        session.select(99)


def test_cuts_undo_redo_reset(session):
    full = session.ltr()
    session.set_selection([1, 3])
    assert session.cut_current() == frozenset({3})
    assert session.selected == (1,) and 3 not in session.visible_ids
    session.set_selection([0, 2])
    session.cut_selected()
    assert session.cut == frozenset({0, 2, 3})
    assert session.ltr() == pytest.approx(session.ltr_after([]))
    assert session.ltr() < full
    with pytest.raises(PruningError, match="already cut"):
        session.select(0)
    assert session.undo() == frozenset({0, 2})
    assert session.cut == frozenset({3}) and session.can_redo
    session.redo()
    assert session.cut == frozenset({0, 2, 3})
    session.undo()
    session.undo()
    assert not session.can_undo and session.cut == frozenset() and session.ltr() == full
    session.redo()
    session.reset()
    assert session.cut == frozenset() and not session.can_undo and not session.can_redo
    assert session.selected == () and session.ltr() == full


def test_new_cut_clears_redo_and_empty_cut_is_a_no_op(session):
    events = []
    session.events.connect(events.append)
    assert session.cut_current() == frozenset()
    assert not events
    session.cut_branches([1])
    session.undo()
    session.cut_branches([2])
    assert not session.can_redo


def test_blocker_and_disconnect(session):
    events = []
    session.events.connect(events.append)
    with session.events.blocker():
        session.select(1)
    assert events == []
    session.events.disconnect(events.append)
    session.select(2)
    assert events == []


def test_criteria_skip_cut_branches_and_band_follows_settings(session):
    session.cut_branches([5])
    ids = session.apply_criteria(Criteria(diameter_cm=(0, 100)))
    assert 5 not in ids and ids[0] == 4  # thickest remaining first
    assert session.current == ids[-1]
    low = PruningSession(simple_tree(6), Settings(target_ltr=0.1))
    assert low.band().name == "Not Pruned Enough"
    ids = low.apply_criteria(Criteria(ltr=LtrRule("ltr", 0.1)))
    low.cut_selected()
    assert low.ltr() <= 0.1 and low.band().name == "Well Pruned"
