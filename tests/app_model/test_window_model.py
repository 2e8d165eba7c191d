"""The window model without Qt: modes, sessions, hover, switches, overlay, applied criteria, training review,
and the view state the renderer draws; this process must never import Qt or OpenGL."""

from __future__ import annotations

import subprocess
import sys
from dataclasses import dataclass

import pytest

from prunevis.app.window_model import MODES, WindowEvent, WindowModel
from prunevis.pruning.criteria import Criteria
from prunevis.pruning.session import PruningSession
from tests.conftest import simple_tree


@pytest.fixture
def model() -> WindowModel:
    m = WindowModel()
    tree = simple_tree(6)
    for mode in ("manual", "automatic"):
        m.set_session(mode, PruningSession(tree))
    return m


def record(model: WindowModel) -> list[WindowEvent]:
    events: list[WindowEvent] = []
    model.events.connect(events.append)
    return events


def test_no_qt_or_gl_is_imported() -> None:
    """In a fresh interpreter (pytest's plugins here may load Qt themselves)."""
    code = ("import sys, prunevis.app.window_model; "
            "print([m for m in sys.modules if m.split('.')[0] in ('PySide6', 'OpenGL', 'superqt')])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_modes_switch_sessions_and_training_returns_to_the_last_pruning_mode(model: WindowModel) -> None:
    events = record(model)
    assert model.mode == "manual" and model.session is model.session_of("manual")
    model.set_mode("automatic")
    assert model.session is model.session_of("automatic") and events[-1] == WindowEvent("mode", "automatic")
    model.set_mode("training")
    assert model.session is None and model.pruning_mode == "automatic"
    model.set_session("training", PruningSession(simple_tree(3)))
    model.leave_training()
    assert model.mode == "automatic" and model.session_of("training") is None
    with pytest.raises(KeyError, match="unknown window mode 'expert'"):
        model.set_mode("expert")
    assert set(MODES) == {"manual", "automatic", "training"}


def test_session_events_pass_on_and_a_replaced_session_is_ignored(model: WindowModel) -> None:
    old = model.session_of("manual")
    assert old is not None
    model.set_session("manual", PruningSession(simple_tree(6)))
    events = record(model)
    old.select(1)
    assert events == []
    new = model.session_of("manual")
    assert new is not None
    new.select(2)
    assert events == [WindowEvent("session", "manual", "selection")]
    assert model.view_state().selected == (2,) and model.view_state().current == 2


def test_hover_is_dropped_when_the_hovered_branch_is_cut(model: WindowModel) -> None:
    session = model.session
    assert session is not None
    model.set_hover(3)
    assert model.hover == 3 and model.view_state().hover == 3
    events = record(model)
    session.select(3)
    session.cut_current()
    assert model.hover is None and model.view_state().hover is None
    assert WindowEvent("hover", "manual") in events
    model.set_hover(3)  # a cut branch cannot be hovered
    assert model.hover is None


def test_hover_resets_with_a_new_tree_and_a_new_mode(model: WindowModel) -> None:
    model.set_hover(1)
    model.set_session("manual", PruningSession(simple_tree(6)))
    assert model.hover is None
    model.set_hover(1)
    model.set_mode("automatic")
    assert model.hover is None


def test_switches_and_overlay(model: WindowModel) -> None:
    events = record(model)
    model.set_switch("analyze", True)
    model.set_switch("analyze", True)  # no echo
    assert events == [WindowEvent("switch", "manual", "analyze")] and model.view_state().analyze
    truth = simple_tree(4)
    model.set_truth(truth)
    assert model.switch("show_truth") and model.overlay is truth and model.view_state().overlay is truth
    model.set_switch("show_truth", False)
    assert model.overlay is None and model.view_state().overlay is None
    model.set_truth(None)
    assert not model.switch("show_truth")
    with pytest.raises(KeyError, match="unknown view switch"):
        model.set_switch("wireframe", True)


def apply_thickest(model: WindowModel) -> tuple[Criteria, list[int]]:
    model.set_mode("automatic")
    criteria = Criteria(diameter_cm=(1.0, 10.0))
    ids = model.apply_criteria(criteria)
    assert ids and model.applied_criteria is criteria
    return criteria, ids


def test_a_plan_is_criteria_made_only_while_the_criteria_choice_stands(model: WindowModel) -> None:
    criteria, ids = apply_thickest(model)
    session = model.session
    assert session is not None
    assert model.plan_rule(ids) == {"kind": "criteria", **criteria.to_dict()}
    session.cut_selected()
    assert model.plan_rule(session.cut) is not None
    session.undo()
    session.set_selection(ids[:1])
    session.cut_current()  # one of them, by hand
    assert model.plan_rule(session.cut) is None


def test_applied_criteria_reset_by_a_new_tree(model: WindowModel) -> None:
    _, ids = apply_thickest(model)
    model.set_session("automatic", PruningSession(simple_tree(6)))
    assert model.applied_criteria is None and model.plan_rule(ids) is None


def test_applied_criteria_reset_by_a_hand_cut_outside_them(model: WindowModel) -> None:
    _, ids = apply_thickest(model)
    session = model.session
    assert session is not None
    other = next(b for b in range(6) if b not in ids)
    session.select(other)
    session.cut_current()
    assert model.applied_criteria is None
    session.undo()
    session.set_selection(ids)  # the same branches again, but chosen by hand now
    assert model.plan_rule(ids) is None


def test_applied_criteria_reset_by_reset(model: WindowModel) -> None:
    _, ids = apply_thickest(model)
    session = model.session
    assert session is not None
    session.cut_selected()
    session.reset()
    assert model.applied_criteria is None


@dataclass
class FakeReview:
    trainee: tuple[int, ...]
    reference: frozenset[int]


def test_training_review_draws_the_whole_tree_in_review_colours(model: WindowModel) -> None:
    model.set_switch("highlight_rank", True)
    model.set_mode("training")
    session = PruningSession(simple_tree(6))
    model.set_session("training", session)
    session.select(1)
    session.cut_current()
    assert model.view_state().cut == frozenset({1}) and model.view_state().highlight_rank
    model.set_session("training", session, review=FakeReview((1,), frozenset({1, 2})))
    state = model.view_state()
    assert state.cut == frozenset() and state.selected == (1,) and state.reference == frozenset({1, 2})
    assert not state.highlight_rank and not state.analyze
    model.set_hover(1)  # drawn in the review, so it can be hovered
    assert model.hover == 1
    model.set_session("training", None)
    assert model.review is None


def test_messages_go_out_as_events(model: WindowModel) -> None:
    events = record(model)
    model.show_message("Training stopped")
    assert events == [WindowEvent("message", "manual", "Training stopped")]


def test_the_frame_figures_of_a_tree_from_an_rgbd_frame_are_read_once_per_tree(tmp_path) -> None:
    import json

    from prunevis.model import read_tree_dir, write_tree_dir

    figures = {"silhouette_iou": 0.7341, "mask_covered": 0.8339, "median_depth_error_m": 0.00548}
    framed = write_tree_dir(simple_tree(3), tmp_path / "framed",
                            extra={"reconstruction.json": json.dumps({"frame_fit": figures}).encode()})
    plain = write_tree_dir(simple_tree(3), tmp_path / "plain")
    m = WindowModel()
    tree = read_tree_dir(framed)
    assert m.frame_fit_of(tree) == {"record": "reconstruction.json", **figures}
    (framed / "reconstruction.json").unlink()
    assert m.frame_fit_of(tree)["silhouette_iou"] == 0.7341  # read once per tree
    assert m.frame_fit_of(read_tree_dir(framed)) is None  # a tree read again is read again
    assert m.frame_fit_of(read_tree_dir(plain)) is None and m.frame_fit_of(simple_tree(2)) is None
    assert m.frame_fit_of(None) is None
