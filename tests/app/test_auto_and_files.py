"""Automatic mode, settings that persist, broken directories, pruning plans, screenshots, photos."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
from PySide6.QtCore import QPoint, Qt, QTimer
from PySide6.QtWidgets import QApplication, QDialogButtonBox

from prunevis.model import Photo

from .conftest import open_and_wait
from .test_manual import click_check


def test_automatic_ltr_target_selects_what_the_engine_selects(qtbot, make_window, treeviz_small, tmp_path) -> None:  # noqa: ANN001
    from prunevis.pruning.algorithms import ltr_algorithm

    window = make_window()
    open_and_wait(qtbot, window, treeviz_small)
    bar = window.tabs.tabBar()
    qtbot.mouseClick(bar, Qt.MouseButton.LeftButton, pos=bar.tabRect(1).center())
    assert window.active is window.auto and window.tables.currentWidget() is window.auto_table
    panel = window.auto_panel
    click_check(qtbot, panel.ltr_check)
    assert panel.ltr_check.isChecked()
    panel.algorithm.setCurrentIndex(panel.algorithm.findData("ltr"))
    panel.target.clear()
    qtbot.keyClicks(panel.target, "1.25")
    assert panel.target.value() == 1.25
    qtbot.mouseClick(panel.apply_button, Qt.MouseButton.LeftButton)
    session = window.auto.session
    expected = ltr_algorithm(session.measures, 1.25)
    assert expected and set(session.selected) == set(expected)
    assert window.view.state.selected == session.selected
    assert window.manual.session.selected == ()

    cut_button = next(b for b in panel.findChildren(type(panel.apply_button)) if b.text().startswith("Cut All"))
    qtbot.mouseClick(cut_button, Qt.MouseButton.LeftButton)
    assert session.cut == frozenset(expected) and session.ltr() <= 1.25
    assert panel.severity.ltr_label.text() == f"LTR {session.ltr():.2f} - {session.band().name}"
    assert window.manual.session.cut == frozenset(), "manual mode keeps its own cuts"
    assert window.manual_panel.severity.ltr_label.text() != panel.severity.ltr_label.text()

    # a diameter range combined with AND narrows the choice; the engine decides which qualify
    from prunevis.pruning.criteria import Criteria, LtrRule, select_by_criteria

    reset = next(b for b in panel.findChildren(type(panel.apply_button)) if b.text() == "Reset")
    qtbot.mouseClick(reset, Qt.MouseButton.LeftButton)
    assert session.cut == frozenset()
    click_check(qtbot, panel.diameter.check)
    low, high = panel.diameter.slider.minimum(), panel.diameter.slider.maximum()
    panel.diameter.set_values(low, (low + high) / 2)
    qtbot.mouseClick(panel.apply_button, Qt.MouseButton.LeftButton)
    crit = Criteria(diameter_cm=panel.diameter.value(), ltr=LtrRule("ltr", 1.25), combine="and")
    assert list(session.selected) == select_by_criteria(session.measures, crit)
    assert set(session.selected) <= set(expected)

    from prunevis.pruning.plan import read_plan

    assert window.export_plan(tmp_path / "auto-plan.json")  # nothing cut: the selection is the plan
    plan = read_plan(tmp_path / "auto-plan.json")
    assert plan.branch_ids == list(session.selected) and plan.rule["kind"] == "criteria"
    assert plan.rule["ltr"]["target"] == 1.25 and plan.rule["combine"] == "and"


def _accept_dialog_later(qtbot, edit) -> None:  # noqa: ANN001
    """Edit the modal dialog once it is up, then press its OK button."""
    def act() -> None:
        dialog = QApplication.activeModalWidget()
        if dialog is None:
            QTimer.singleShot(50, act)
            return
        edit(dialog)
        ok = dialog.findChild(QDialogButtonBox).button(QDialogButtonBox.StandardButton.Ok)
        qtbot.mouseClick(ok, Qt.MouseButton.LeftButton)
    QTimer.singleShot(50, act)


def test_severity_ranges_and_mld_persist_across_restart(qtbot, make_window, tmp_path, treeviz_small) -> None:  # noqa: ANN001
    settings = tmp_path / "config" / "settings.json"
    window = make_window(settings)
    open_and_wait(qtbot, window, treeviz_small)
    _accept_dialog_later(qtbot, lambda d: d.set_range(1.5, 0.9, 1.4))
    window.action["severity"].trigger()
    assert json.loads(settings.read_text())["target_ltr"] == 1.5
    session = window.manual.session
    assert session.settings.target_ltr == 1.5
    assert window.auto_panel.target.value() == 1.5, "the automatic target follows the settings"
    texts = [t.text() for _, t in window.manual_panel.severity.band_labels]
    assert texts == ["Severely Pruned: LTR < 0.90", "Well Pruned: 0.90 <= LTR <= 1.40", "Not Pruned Enough: LTR > 1.40"]
    assert session.band().name in window.manual_panel.severity.ltr_label.text()

    _accept_dialog_later(qtbot, lambda d: d.spins["a"].setValue(-0.87))
    window.action["mld"].trigger()
    window.close()

    again = make_window(settings)
    assert again.settings.target_ltr == 1.5 and again.settings.mld.a == -0.87
    open_and_wait(qtbot, again, treeviz_small)
    assert [t.text() for _, t in again.auto_panel.severity.band_labels] == texts
    assert again.auto_panel.target.value() == 1.5
    assert again.auto_panel.criteria().ltr is None
    click_check(qtbot, again.auto_panel.ltr_check)
    assert again.auto_panel.criteria().ltr.coefficients.a == -0.87


def test_broken_directory_shows_one_dialog_and_keeps_the_tree(qtbot, make_window, dialogs, tmp_path,
                                                              treeviz_small) -> None:  # noqa: ANN001
    window = make_window()
    tree = open_and_wait(qtbot, window, treeviz_small)
    window.manual.session.select(tree.branch_ids[0])
    broken = tmp_path / "broken"
    (broken / "trunk").mkdir(parents=True)
    (broken / "tree.json").write_text('{"format": "prunevis-tree", "version": 1, "branches": [0]')
    with qtbot.waitSignal(window.loadFailed, timeout=20_000) as failed:
        window.open_tree(broken)
    assert [c[0] for c in dialogs.calls] == ["critical"]
    assert "tree.json" in dialogs.calls[0][2] and "tree.json" in failed.args[0]
    assert window.tree is tree and window.manual.session.selected == (tree.branch_ids[0],)
    assert window.view.tree is tree and window.manual_table.model().rowCount() == len(tree.branches)
    assert str(broken.resolve()) not in window.recent()
    assert window.recent()[0] == str(treeviz_small.resolve())

    empty = tmp_path / "empty"
    empty.mkdir()
    with qtbot.waitSignal(window.loadFailed, timeout=20_000):
        window.open_tree(empty)
    assert len(dialogs.calls) == 2 and window.tree is tree


def test_plan_export_and_open_and_screenshot(qtbot, make_window, tmp_path, treeviz_small) -> None:  # noqa: ANN001
    from prunevis.pruning.plan import read_plan

    window = make_window()
    open_and_wait(qtbot, window, treeviz_small)
    session = window.manual.session
    ids = sorted(session.measures.branches)[:2]
    session.set_selection(ids)
    window.action["cut_selected"].trigger()
    plan_path = tmp_path / "plan.json"
    assert window.export_plan(plan_path)
    plan = read_plan(plan_path)
    assert sorted(plan.branch_ids) == ids and plan.rule["kind"] == "manual"
    assert abs(plan.ltr_after - session.ltr()) < 1e-5

    window.action["reset"].trigger()
    assert session.cut == frozenset()
    assert window.open_plan(plan_path)
    assert session.cut == frozenset(ids)
    window.action["undo"].trigger()
    assert session.cut == frozenset()

    shot = tmp_path / "shot.png"
    assert window.save_screenshot(shot)
    from PIL import Image

    image = np.asarray(Image.open(shot))
    w, h = window.view.pixel_size()
    assert image.shape[:2] == (h, w) and image.std() > 5


def test_photo_pane_follows_the_camera(qtbot, make_window, tmp_path, tree4) -> None:  # noqa: ANN001
    from PIL import Image

    window = make_window()
    tree = open_and_wait(qtbot, window, tree4)
    assert not window.photo.isVisible()
    photos = []
    for i, az in enumerate((0.0, 90.0, 180.0, 270.0)):
        path = tmp_path / f"new{i:03d}.png"
        Image.new("RGB", (40, 30), (60 * i, 80, 200 - 40 * i)).save(path)
        photos.append(Photo(path, az))
    window.set_tree(replace(tree, photos=tuple(photos)))
    assert window.photo.isVisible()
    camera = window.view.camera
    camera.orbit(-camera.azimuth_deg + 85.0, 0.0)  # start at 85 degrees: nearest photo is the 90 one
    window.view.cameraChanged.emit(camera.azimuth_deg)
    assert window.photo.current_index == 1
    start = QPoint(window.view.width() // 2, window.view.height() // 2)
    qtbot.mousePress(window.view, Qt.MouseButton.LeftButton, pos=start)
    for step in range(1, 11):  # drag 250 px left: the camera turns +100 degrees
        qtbot.mouseMove(window.view, start + QPoint(-25 * step, 0))
    qtbot.mouseRelease(window.view, Qt.MouseButton.LeftButton, pos=start + QPoint(-250, 0))
    assert abs(((camera.azimuth_deg - 185.0) + 180) % 360 - 180) < 1.0
    assert window.photo.current_index == 2 and "new002" in window.photo.caption.text()
    assert window.manual.session.selected == (), "a drag is not a click"


def test_a_plan_claims_the_criteria_only_while_they_made_the_choice(qtbot, make_window, tmp_path) -> None:  # noqa: ANN001
    from prunevis.model import write_tree_dir
    from prunevis.pruning.plan import read_plan
    from prunevis.synth.tree import generate_tree

    first = write_tree_dir(generate_tree(5, n_branches=12), tmp_path / "a")
    second = write_tree_dir(generate_tree(6, n_branches=10), tmp_path / "b")
    window = make_window()
    open_and_wait(qtbot, window, first)
    window.tabs.setCurrentIndex(1)
    panel = window.auto_panel
    panel.ltr_check.setChecked(True)
    panel.target.setValue(0.3)
    qtbot.mouseClick(panel.apply_button, Qt.MouseButton.LeftButton)
    session = window.auto.session
    chosen = list(session.selected)
    assert chosen and window.applied_criteria is not None
    window.action["cut_selected"].trigger()
    assert window.export_plan(tmp_path / "criteria.json")
    assert read_plan(tmp_path / "criteria.json").rule["kind"] == "criteria"

    other = next(b for b in session.tree.branch_ids if b not in chosen)  # a cut by hand besides them
    session.select(other)
    window.action["cut_current"].trigger()
    assert window.export_plan(tmp_path / "by-hand.json")
    assert read_plan(tmp_path / "by-hand.json").rule["kind"] == "manual"

    window.action["undo"].trigger()  # back to the criteria's cuts, but the criteria are gone
    qtbot.mouseClick(panel.apply_button, Qt.MouseButton.LeftButton)
    open_and_wait(qtbot, window, second)  # another tree: nothing of it was chosen by those criteria
    window.auto.session.set_selection(window.auto.session.tree.branch_ids[:2])
    assert window.applied_criteria is None
    assert window.export_plan(tmp_path / "other-tree.json")
    assert read_plan(tmp_path / "other-tree.json").rule["kind"] == "manual"
