"""Training mode as a trainee and a trainer use it: start an exercise from the menu, click and cut branches on
the 3D view, check, read the score, see the review outlines, go on to the next tree, finish, class summary."""

from __future__ import annotations

import json

import numpy as np
import pytest
from PySide6.QtCore import QPoint, QPointF, Qt, QTimer
from PySide6.QtGui import QWheelEvent
from PySide6.QtWidgets import QApplication, QDialogButtonBox

from .conftest import LOAD_TIMEOUT_MS, click_view, wait_frame
from .reference import ReferencePicker


@pytest.fixture
def exercise_dir(tmp_path):
    """Two synthetic trees: the first against the LTR algorithm at 0.5, the second against an expert's plan."""
    from prunevis.model import write_tree_dir
    from prunevis.pruning.plan import make_plan, write_plan
    from prunevis.synth.tree import generate_tree
    from prunevis.training.exercise import Exercise, ExerciseItem, write_exercise
    from prunevis.training.score import ReferenceSpec

    folder = tmp_path / "week1"
    a = write_tree_dir(generate_tree(5, n_branches=10, height_m=1.6, name="orchard-a"), folder / "trees" / "a")
    tree_b = generate_tree(3, n_branches=8, name="orchard-b")
    b = write_tree_dir(tree_b, folder / "trees" / "b")
    plan = write_plan(make_plan(tree_b, [1, 0]), folder / "plans" / "b.json")
    write_exercise(Exercise("Week 1", (ExerciseItem(a, ReferenceSpec("ltr", 0.5), "thin the five thickest"),
                                       ExerciseItem(b, ReferenceSpec("plan", plan_path=str(plan))))), folder)
    return folder


def points_of(window, ids):  # noqa: ANN001, ANN201
    """{id: QPoint} of the branches of ``ids`` with a pixel where they are frontmost (CPU reference)."""
    w, h = window.view.pixel_size()
    ref = ReferencePicker(window.tree, window.view.camera, w, h, frozenset(window.session.cut))
    found = {}
    for bid in ids:
        p = ref.clear_point(bid, margin_px=2)
        if p is not None and 0 <= p[0] < window.view.width() and 0 <= p[1] < window.view.height():
            found[bid] = QPoint(*p)
    return found


def wheel(qtbot, window, notches: int) -> None:  # noqa: ANN001
    """Turn the mouse wheel over the middle of the 3D view (positive: zoom in)."""
    centre = QPointF(window.view.width() / 2, window.view.height() / 2)
    for _ in range(notches):
        event = QWheelEvent(centre, QPointF(window.view.mapToGlobal(centre.toPoint())), QPoint(0, 0), QPoint(0, 120),
                            Qt.MouseButton.NoButton, Qt.KeyboardModifier.NoModifier, Qt.ScrollPhase.NoScrollPhase,
                            False)
        QApplication.sendEvent(window.view, event)
    wait_frame(qtbot, window)


def fill_start_dialog(qtbot, trainee: str, exercise: str, records: str) -> None:  # noqa: ANN001
    """Type into the modal Start training dialog and press OK, as a trainer would."""
    from prunevis.app.training_dialogs import StartTrainingDialog

    dialog = QApplication.activeModalWidget()
    assert isinstance(dialog, StartTrainingDialog)
    dialog.source_box.setCurrentIndex(0)
    qtbot.keyClicks(dialog.trainee_edit, trainee)
    dialog.exercise_edit.setText(exercise)
    dialog.records_edit.setText(records)
    qtbot.mouseClick(dialog.buttons.button(QDialogButtonBox.StandardButton.Ok), Qt.MouseButton.LeftButton)


def frame_array(window) -> np.ndarray:  # noqa: ANN001
    image = window.view.grab_frame().convertToFormat(window.view.grab_frame().Format.Format_RGB888)
    arr = np.frombuffer(image.constBits(), dtype=np.uint8, count=image.sizeInBytes())
    return arr.reshape(image.height(), image.bytesPerLine())[:, : image.width() * 3].reshape(
        image.height(), image.width(), 3).copy()


def count_near(frame: np.ndarray, pos: QPoint, rgb, radius: int = 12) -> int:  # noqa: ANN001
    y, x = pos.y(), pos.x()
    patch = frame[max(y - radius, 0):y + radius + 1, max(x - radius, 0):x + radius + 1].astype(float)
    return int((np.linalg.norm(patch - np.array(rgb) * 255.0, axis=-1) < 60).sum())


def test_a_whole_exercise(qtbot, make_window, dialogs, exercise_dir, tmp_path) -> None:  # noqa: ANN001
    from prunevis.app.training_dialogs import ClassSummaryDialog
    from prunevis.render import colors
    from prunevis.training.score import score_cuts

    window = make_window()
    training = window.training
    panel = training.panel
    assert not training.dock.isVisible() and window.tabs.isVisible()
    records = tmp_path / "records"

    QTimer.singleShot(0, lambda: fill_start_dialog(qtbot, "Ana", str(exercise_dir), str(records)))
    with qtbot.waitSignal(training.treeReady, timeout=LOAD_TIMEOUT_MS):
        window.action["training_start"].trigger()
    window.activateWindow()
    qtbot.waitUntil(window.isActiveWindow, timeout=5000)
    wait_frame(qtbot, window)
    assert training.dock.isVisible() and not window.tabs.isVisible()
    assert window.active is training.bridge and window.session is training.session
    assert panel.progress.value() == 1 and panel.progress.maximum() == 2
    assert panel.progress_label.text().startswith("Tree 1 of 2: orchard-a")
    assert panel.note_label.text() == "thin the five thickest"
    assert panel.reference_label.text() == "Checked against: LTR algorithm at target 0.50"
    session = training.session
    reference = list(training.reference.cuts)
    assert len(reference) == 5 and window.view.state.reference == frozenset()  # the rule's choice is hidden

    # the trainee zooms in, clicks one reference branch and, with Ctrl, one the reference keeps, and cuts both
    distance = window.view.camera.distance
    wheel(qtbot, window, 3)
    assert window.view.camera.distance < distance
    points = points_of(window, session.measures.branches)
    agreed = next(b for b in reference if b in points)
    extra = next(b for b in points if b not in reference)
    click_view(qtbot, window, points[agreed])
    click_view(qtbot, window, points[extra], ctrl=True)
    assert session.selected == (agreed, extra)
    qtbot.mouseClick(panel.cut_selected_button, Qt.MouseButton.LeftButton)
    assert session.cut == {agreed, extra}
    wait_frame(qtbot, window)
    # then a second reference branch with the Delete key, then undo and redo it
    more = points_of(window, [b for b in reference if b != agreed])
    second = next(iter(more))
    click_view(qtbot, window, more[second])
    window.view.setFocus()
    qtbot.keyClick(window, Qt.Key.Key_Delete)
    assert session.cut == {agreed, extra, second}
    qtbot.mouseClick(panel.undo_button, Qt.MouseButton.LeftButton)
    qtbot.mouseClick(panel.redo_button, Qt.MouseButton.LeftButton)
    assert session.cut == {agreed, extra, second}
    assert panel.severity.ltr_label.text() == f"LTR {session.ltr():.2f} - {session.band().name}"

    with qtbot.waitSignal(training.checked, timeout=5000) as checked:
        qtbot.mouseClick(panel.check_button, Qt.MouseButton.LeftButton)
    result = checked.args[0]
    expected = score_cuts(session.measures, [agreed, extra, second], training.reference, session.settings)
    assert result.score == expected.score and set(result.common) == {agreed, second}
    assert result.extra == (extra,) and set(result.missed) == set(reference) - {agreed, second}
    assert panel.score_label.text() == f"Score {expected.score}/100 - {expected.band}"
    assert f"Missed (the reference cuts them, you did not): {len(reference) - 2}" in panel.explanation.toPlainText()
    assert not panel.check_button.isEnabled() and panel.next_button.text() == "Next tree"

    # the review: the whole tree, the trainee's cuts and the reference's outlined in their own colours
    state = window.view.state
    assert state.cut == frozenset() and set(state.selected) == {agreed, extra, second}
    assert state.reference == frozenset(reference)
    wait_frame(qtbot, window)
    frame = frame_array(window)
    assert count_near(frame, points[agreed], colors.REFERENCE_AGREED) >= 6
    assert count_near(frame, points[extra], colors.SELECTED) >= 6
    missed_points = points_of(window, result.missed)
    assert missed_points, "no missed branch visible from the home view"
    assert any(count_near(frame, p, colors.REFERENCE) >= 6 for p in missed_points.values())
    # a checked tree cannot be cut any more
    click_view(qtbot, window, points[extra])
    window.view.setFocus()
    qtbot.keyClick(window, Qt.Key.Key_Delete)
    assert window.session.cut == {agreed, extra, second} and window.session.selected == ()

    files = sorted(records.glob("Ana_orchard-a_*.json"))
    assert len(files) == 1
    record = json.loads(files[0].read_text())
    assert [c["branch"] for c in record["cuts"]] == [agreed, extra, second]  # in order, each with a time
    assert all(c["time_s"] is not None and c["time_s"] >= 0 for c in record["cuts"])
    assert [e["action"] for e in record["events"]] == ["cut", "cut", "restore", "cut"]
    assert record["score"]["score"] == expected.score and record["exercise"]["index"] == 1

    # next tree: the expert's plan; the trainee cuts nothing and checks
    with qtbot.waitSignal(training.treeReady, timeout=LOAD_TIMEOUT_MS):
        qtbot.mouseClick(panel.next_button, Qt.MouseButton.LeftButton)
    window.activateWindow()
    assert panel.progress.value() == 2 and panel.progress_label.text().startswith("Tree 2 of 2: orchard-b")
    assert panel.reference_label.text() == "Checked against: expert plan b.json"
    assert training.session.cut == frozenset() and window.tree.name == "orchard-b"
    window.action["training_check"].trigger()
    assert training.result.missed and training.result.common == ()
    assert panel.next_button.text() == "Finish"
    qtbot.mouseClick(panel.next_button, Qt.MouseButton.LeftButton)
    assert not training.active and window.tabs.isVisible() and window.active is window.manual
    done = [c for c in dialogs.calls if c[0] == "information" and c[1] == "Training"]
    assert done and "Exercise finished." in done[-1][2] and "2. orchard-b" in done[-1][2]
    qtbot.waitUntil(lambda: not training.dock.isVisible(), timeout=2000)

    summary = ClassSummaryDialog(records, window)
    try:
        assert len(summary.records) == 2 and "Ana" in summary.text.toPlainText()
        csv_text = summary.save_csv(tmp_path / "class.csv").read_text()
        assert csv_text.count("\n") == 3 and csv_text.startswith("trainee,tree")
    finally:
        summary.deleteLater()


def test_train_on_the_open_tree_and_stop(qtbot, make_window, dialogs, tmp_path) -> None:  # noqa: ANN001
    from prunevis.app.training_dialogs import StartTrainingDialog

    from .conftest import open_and_wait

    window = make_window()
    from prunevis.model import write_tree_dir
    from prunevis.synth.tree import generate_tree

    open_and_wait(qtbot, window, write_tree_dir(generate_tree(7, n_branches=8), tmp_path / "t"))
    dialog = StartTrainingDialog(window, tmp_path / "rec")
    try:
        assert dialog.source_box.currentIndex() == 1  # a tree is open: train on it
        with pytest.raises(Exception, match="trainee's name"):
            dialog.choice()
        dialog.trainee_edit.setText("Ben")
        dialog.reference_box.setCurrentIndex(2)
        assert dialog.plan_edit.isEnabled()
        with pytest.raises(Exception, match="plan file"):
            dialog.choice()
        dialog.reference_box.setCurrentIndex(1)
        trainee, exercise, records = dialog.choice()
    finally:
        dialog.deleteLater()
    assert trainee == "Ben" and len(exercise) == 1 and exercise.items[0].reference.kind == "mld"
    training = window.training
    with qtbot.waitSignal(training.treeReady, timeout=LOAD_TIMEOUT_MS):
        training.start(exercise, trainee, records)
    window.activateWindow()
    assert training.reference.label.startswith("MLD rule")
    assert not window.action["manual_mode"].isEnabled()
    qtbot.mouseClick(training.panel.stop_button, Qt.MouseButton.LeftButton)
    assert not training.active and window.action["manual_mode"].isEnabled()
    assert window.active is window.manual and window.tables.currentIndex() == 0
    assert not (tmp_path / "rec").exists()  # nothing checked, nothing recorded


def test_a_tree_that_cannot_be_played_is_skipped_and_opening_another_stops(qtbot, make_window, tmp_path) -> None:  # noqa: ANN001
    from prunevis.model import write_tree_dir
    from prunevis.pruning.plan import make_plan, write_plan
    from prunevis.synth.tree import generate_tree
    from prunevis.training.exercise import Exercise, ExerciseItem
    from prunevis.training.score import ReferenceSpec

    a = write_tree_dir(generate_tree(7, n_branches=8, name="a"), tmp_path / "a")
    other = write_plan(make_plan(generate_tree(3, n_branches=8), [0]), tmp_path / "other.json")
    exercise = Exercise("Mixed", (ExerciseItem(a, ReferenceSpec("plan", plan_path=str(other))),
                                  ExerciseItem(a, ReferenceSpec("ltr", 1.0))))
    window = make_window()
    training, panel = window.training, window.training.panel
    with qtbot.waitSignal(training.failed, timeout=LOAD_TIMEOUT_MS) as failed:
        training.start(exercise, "Cleo", tmp_path / "rec")
    window.activateWindow()
    assert "does not fit this tree" in failed.args[0] and "does not fit" in panel.explanation.toPlainText()
    assert training.session is None and not panel.check_button.isEnabled() and panel.next_button.isEnabled()
    with qtbot.waitSignal(training.treeReady, timeout=LOAD_TIMEOUT_MS):
        qtbot.mouseClick(panel.next_button, Qt.MouseButton.LeftButton)
    window.activateWindow()
    assert training.index == 1 and panel.check_button.isEnabled()
    with qtbot.waitSignal(window.treeLoaded, timeout=LOAD_TIMEOUT_MS):
        window.open_tree(a)  # File > Open during training
    window.activateWindow()
    assert not training.active and window.active is window.manual and window.tabs.isVisible()
    assert window.statusBar().currentMessage() == "Training stopped: a was opened"
