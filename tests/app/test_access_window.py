"""Tool access in the window: the Automatic tab's Only reachable switch, View > Tool Access (T) marks (green
reachable, red blocked) and the current cut's tool, the access table built on a worker thread, Export
writing plan version 2 with access blocks."""

from __future__ import annotations

import numpy as np
from PySide6.QtCore import Qt

from prunevis.model import write_tree_dir
from prunevis.pruning.plan import read_plan
from prunevis.render.access_marks import BLOCKED, REACHABLE
from tests.geometry.access_trees import shield_tree

from .conftest import open_and_wait, wait_frame
from .test_manual import click_check


def _colour_near(image, xy, colour, radius=3) -> bool:
    x, y = (int(round(v)) for v in xy)
    for dy in range(-radius, radius + 1):
        for dx in range(-radius, radius + 1):
            c = image.pixelColor(x + dx, y + dy)
            if max(abs(c.red() - colour[0]), abs(c.green() - colour[1]), abs(c.blue() - colour[2])) < 40:
                return True
    return False


def test_only_reachable_marks_and_export(qtbot, make_window, tmp_path) -> None:  # noqa: ANN001
    path = write_tree_dir(shield_tree(), tmp_path / "shield")
    window = make_window()
    open_and_wait(qtbot, window, path)
    bar = window.tabs.tabBar()
    qtbot.mouseClick(bar, Qt.MouseButton.LeftButton, pos=bar.tabRect(1).center())
    panel = window.auto_panel
    click_check(qtbot, panel.ltr_check)
    panel.target.setValue(0.05)
    qtbot.mouseClick(panel.apply_button, Qt.MouseButton.LeftButton)
    session = window.auto.session
    assert set(session.selected) == {1, 3}  # thickest first until LTR <= 0.05
    click_check(qtbot, panel.only_reachable)
    qtbot.mouseClick(panel.apply_button, Qt.MouseButton.LeftButton)  # applied once the access table is built
    qtbot.waitUntil(lambda: list(session.selected) == [1, 2], timeout=60_000)  # 3 lies inside the trunk: skipped
    assert window.model.access == "ready"

    session.set_selection([1, 2, 3])
    window.action["show_access"].trigger()
    cuts, tool, _ = window.view.access_marks
    assert [(c["branch"], c["access"]["reachable"]) for c in cuts] == [(1, True), (2, True), (3, False)]
    wait_frame(qtbot, window)
    image = window.view.grab_frame()
    scale = image.width() / window.view.width()
    xy = window.view.project(np.array([c["cut_point_m"] for c in cuts])) * scale
    assert _colour_near(image, xy[0], REACHABLE) and _colour_near(image, xy[2], BLOCKED)

    assert window.export_plan(tmp_path / "plan.json")
    plan = read_plan(tmp_path / "plan.json")
    assert plan.to_dict()["version"] == 2 and plan.tool == {"radius_m": 0.015, "standoff_m": 0.3}
    assert [c["access"]["order"] for c in plan.cuts] == [1, 2, 3]
    window.action["show_access"].trigger()
    assert window.view.access_marks is None


def test_the_access_check_runs_on_the_worker_and_the_marks_follow(qtbot, make_window, tmp_path) -> None:  # noqa: ANN001
    path = write_tree_dir(shield_tree(), tmp_path / "shield")
    window = make_window()
    open_and_wait(qtbot, window, path)
    window.session.set_selection([1, 2, 3])
    states: list[str] = []
    window.model.events.connect(lambda e: states.append(e.detail) if e.kind == "access" else None)
    qtbot.keyClick(window.view, Qt.Key.Key_T)
    assert window.action["show_access"].isChecked()
    assert window.model.access == "checking" and window.view.access_marks is None  # the GUI thread went on
    assert "Checking tool access" in window.statusBar().currentMessage()
    qtbot.waitUntil(lambda: window.view.access_marks is not None, timeout=60_000)
    assert states == ["checking", "ready"] and not window.access.busy
    cuts, _, _ = window.view.access_marks
    assert [(c["branch"], c["access"]["reachable"]) for c in cuts] == [(1, True), (2, True), (3, False)]
    wait_frame(qtbot, window)
    image = window.view.grab_frame()
    xy = window.view.project(np.array([c["cut_point_m"] for c in cuts])) * (image.width() / window.view.width())
    assert _colour_near(image, xy[0], REACHABLE) and _colour_near(image, xy[2], BLOCKED)

    qtbot.keyClick(window.view, Qt.Key.Key_T)
    assert window.view.access_marks is None
    qtbot.keyClick(window.view, Qt.Key.Key_T)  # the table is kept: the marks come back at once
    assert window.view.access_marks is not None and states == ["checking", "ready"]


def test_export_while_the_check_runs_waits_for_it(qtbot, make_window, tmp_path) -> None:  # noqa: ANN001
    path = write_tree_dir(shield_tree(), tmp_path / "shield")
    window = make_window()
    open_and_wait(qtbot, window, path)
    window.session.set_selection([2, 1, 3])
    window.action["show_access"].trigger()
    assert window.model.access == "checking"
    assert window.export_plan(tmp_path / "plan.json")  # waits for the running check, does not start another
    assert window.model.access == "ready" and not window.access.busy
    plan = read_plan(tmp_path / "plan.json")
    assert [(c["branch"], c["access"]["reachable"]) for c in plan.cuts] == [(1, True), (2, True), (3, False)]
    assert window.view.access_marks is not None
