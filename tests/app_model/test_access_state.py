"""The window model's tool-access state, without Qt: "none" -> "checking" -> "ready" (or "failed"), each
change one "access" event, a text going to the status bar, unknown states refused."""

from __future__ import annotations

import pytest

from prunevis.app.window_model import ACCESS_STATES, WindowEvent, WindowModel


def test_access_state_changes_are_events_and_texts_reach_the_status_bar() -> None:
    model = WindowModel()
    events: list[WindowEvent] = []
    model.events.connect(events.append)
    assert model.access == "none"
    model.set_access("checking", "Checking tool access of tree1 ...")
    model.set_access("checking")  # no change: no event
    model.set_access("ready")
    assert model.access == "ready"
    assert [(e.kind, e.detail) for e in events] == [
        ("access", "checking"), ("message", "Checking tool access of tree1 ..."), ("access", "ready")]
    model.set_access("failed", "cannot check tool access: MemoryError")
    assert model.access == "failed" and events[-1] == WindowEvent("message", "manual",
                                                                  "cannot check tool access: MemoryError")


def test_an_unknown_access_state_is_refused() -> None:
    model = WindowModel()
    with pytest.raises(KeyError, match="unknown access state 'busy'"):
        model.set_access("busy")
    assert model.access == "none" and "checking" in ACCESS_STATES
