"""Camera gestures, reset view, Open Recent, the shortcuts dialog, ``run_window`` and the leak check."""

from __future__ import annotations

import numpy as np
import pytest
from PySide6.QtCore import QPoint, Qt, QTimer
from PySide6.QtWidgets import QApplication, QDialog

from .conftest import open_and_wait


def test_wheel_zoom_right_drag_pan_and_reset_view(qtbot, make_window, tree4) -> None:  # noqa: ANN001
    window = make_window()
    open_and_wait(qtbot, window, tree4)
    view, camera = window.view, window.view.camera
    home = (camera.azimuth_deg, camera.elevation_deg, camera.distance, camera.target.copy())
    centre = QPoint(view.width() // 2, view.height() // 2)
    from PySide6.QtCore import QPointF
    from PySide6.QtGui import QWheelEvent

    wheel = QWheelEvent(QPointF(centre), QPointF(view.mapToGlobal(centre)), QPoint(), QPoint(0, 240),
                        Qt.MouseButton.NoButton, Qt.KeyboardModifier.NoModifier, Qt.ScrollPhase.NoScrollPhase, False)
    QApplication.sendEvent(view, wheel)
    assert camera.distance == pytest.approx(home[2] / 1.15 ** 2)

    qtbot.mousePress(view, Qt.MouseButton.RightButton, pos=centre)
    for step in range(1, 6):
        qtbot.mouseMove(view, centre + QPoint(20 * step, 0))
    qtbot.mouseRelease(view, Qt.MouseButton.RightButton, pos=centre + QPoint(100, 0))
    assert not np.allclose(camera.target, home[3]) and camera.azimuth_deg == home[0]
    # the target moved left on screen: the scene follows the mouse to the right
    moved = window.view.project(home[3].reshape(1, 3))[0]
    assert moved[0] > centre.x() + 50

    qtbot.keyClick(window, Qt.Key.Key_Home)
    assert (camera.azimuth_deg, camera.elevation_deg, camera.distance) == home[:3]
    assert np.allclose(camera.target, home[3])


def test_open_recent_reopens_a_tree(qtbot, make_window, tmp_path, tree4) -> None:  # noqa: ANN001
    from prunevis.resources import sample_tree_path

    window = make_window()
    open_and_wait(qtbot, window, sample_tree_path())
    open_and_wait(qtbot, window, tree4)
    assert window.recent()[:2] == [str(tree4.resolve()), str(sample_tree_path().resolve())]
    window.recent_menu.aboutToShow.emit()
    actions = window.recent_menu.actions()
    assert [a.text() for a in actions[:2]] == window.recent()[:2]
    with qtbot.waitSignal(window.treeLoaded, timeout=30_000) as loaded:
        actions[1].trigger()
    assert loaded.args[0].name == "indoor1" and window.tree is loaded.args[0]
    again = make_window()  # the list lives beside the settings file: a restart keeps it
    assert again.recent()[0] == str(sample_tree_path().resolve())


def test_keyboard_shortcuts_dialog_lists_undo_and_redo(qtbot, make_window) -> None:  # noqa: ANN001
    window = make_window()
    seen: list[list[tuple[str, str]]] = []

    def read_and_close() -> None:
        dialog = QApplication.activeModalWidget()
        if dialog is None:
            QTimer.singleShot(50, read_and_close)
            return
        table = dialog.table
        seen.append([(table.item(r, 0).text(), table.item(r, 1).text()) for r in range(table.rowCount())])
        dialog.reject()

    QTimer.singleShot(50, read_and_close)
    qtbot.keyClick(window, Qt.Key.Key_F1)
    assert seen, "F1 did not open the shortcuts dialog"
    rows = dict(seen[0])
    assert rows["Ctrl+Z"] == "Undo" and rows["Ctrl+Shift+Z"] == "Redo"
    assert rows["Ctrl + click a branch"].startswith("Add it") and rows["Wheel"] == "Zoom"


def test_run_window_opens_the_path_given(qtbot, tmp_path, tree4, dialogs) -> None:  # noqa: ANN001
    from prunevis.app.main import run_window
    from prunevis.app.main_window import MainWindow

    names: list[str] = []

    def check_and_close() -> None:
        windows = [w for w in QApplication.topLevelWidgets() if isinstance(w, MainWindow) and w.isVisible()]
        if not windows or windows[0].tree is None:
            QTimer.singleShot(100, check_and_close)
            return
        names.append(windows[0].tree.name)
        windows[0].close()

    QTimer.singleShot(100, check_and_close)
    assert run_window(tree4, settings_path=tmp_path / "settings.json") == 0
    assert names == ["tree4"]
    QApplication.processEvents()


def test_leak_check_catches_a_stray_window(qtbot) -> None:  # noqa: ANN001
    """The fixture's own check: a visible top-level left behind is reported, a closed one is not."""
    from .conftest import leaked_widgets, widget_keys

    before = widget_keys()
    stray = QDialog()
    stray.show()
    assert leaked_widgets(before) == [stray]
    stray.close()
    stray.deleteLater()
    assert leaked_widgets(before) == []


def test_slow_load_shows_progress_and_keeps_the_window_responsive(qtbot, make_window, monkeypatch,
                                                                 tmp_path) -> None:  # noqa: ANN001
    """The reader is held until the test lets it go: the event loop must run meanwhile (timer ticks, the
    busy dialog appears) and a second load is refused; no wall-clock assumption."""
    import threading

    from PySide6.QtWidgets import QProgressDialog

    import prunevis.model
    from prunevis.model import write_tree_dir
    from prunevis.synth.tree import generate_tree

    path = write_tree_dir(generate_tree(2, n_branches=8), tmp_path / "tree")
    real_load = prunevis.model.load_tree
    release = threading.Event()

    def held_load(path):  # noqa: ANN001, ANN202
        assert release.wait(30), "the test never released the load"
        return real_load(path)

    monkeypatch.setattr(prunevis.model, "load_tree", held_load)
    window = make_window()
    ticks: list[bool] = []
    timer = QTimer(window)
    timer.timeout.connect(lambda: ticks.append(True))
    timer.start(20)

    def dialog_shown() -> bool:
        return any(d.isVisible() for d in window.findChildren(QProgressDialog))

    try:
        assert window.open_tree(path)
        assert not window.open_tree(path), "one load at a time"
        qtbot.waitUntil(dialog_shown, timeout=10_000)  # shown by the event loop while the reader is held
        ticks.clear()
        qtbot.waitUntil(lambda: len(ticks) >= 3, timeout=10_000)
        assert window.loader.busy and window.tree is None
    finally:
        release.set()
    with qtbot.waitSignal(window.treeLoaded, timeout=30_000):
        pass
    timer.stop()
    assert not dialog_shown()
