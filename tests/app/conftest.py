"""Window fixtures: a MainWindow on a temporary settings file, dialogs recorded, leaked windows fail the test."""

from __future__ import annotations

import gc
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pytest
import shiboken6

pytest.importorskip("PySide6")
pytest.importorskip("pytestqt")

from PySide6.QtCore import QCoreApplication, QEvent, QPoint, Qt  # noqa: E402
from PySide6.QtWidgets import QApplication, QMessageBox  # noqa: E402

LOAD_TIMEOUT_MS = 60_000


@pytest.fixture(scope="session")
def qapp_cls():  # noqa: ANN201 - pytest-qt hook
    """Create the QApplication through the app's own entry so the GL surface format is set first."""
    from prunevis.app.main import ensure_application

    class _Factory:
        def __new__(cls, *args: object) -> QApplication:
            return ensure_application()

    return _Factory


class DialogRecorder:
    """Stands in for QMessageBox's static functions: records (kind, title, text) instead of blocking."""

    def __init__(self) -> None:
        self.calls: list[tuple[str, str, str]] = []

    def hook(self, kind: str) -> Callable[..., QMessageBox.StandardButton]:
        def record(parent: object, title: str, text: str, *args: object, **kw: object) -> QMessageBox.StandardButton:
            self.calls.append((kind, title, text))
            return QMessageBox.StandardButton.Ok
        return record


@pytest.fixture
def dialogs(monkeypatch: pytest.MonkeyPatch) -> DialogRecorder:
    recorder = DialogRecorder()
    for kind in ("critical", "warning", "information", "question"):
        monkeypatch.setattr(QMessageBox, kind, staticmethod(recorder.hook(kind)))
    return recorder


def _flush_deletes() -> None:
    for _ in range(3):
        QCoreApplication.sendPostedEvents(None, QEvent.Type.DeferredDelete)
        QCoreApplication.processEvents()
    gc.collect()


def widget_keys() -> set[int]:
    """The C++ addresses of the current top-level widgets (Python wrappers come and go; these do not)."""
    return {shiboken6.getCppPointer(w)[0] for w in QApplication.topLevelWidgets()}


def leaked_widgets(before: set[int]) -> list[object]:
    """Top-level widgets not in ``before`` (``widget_keys()``) that are still shown or are ours, after
    pending deletes."""
    _flush_deletes()
    return [w for w in QApplication.topLevelWidgets() if shiboken6.getCppPointer(w)[0] not in before
            and (w.isVisible() or type(w).__module__.startswith("prunevis"))]


@pytest.fixture
def make_window(qtbot, tmp_path: Path, dialogs: DialogRecorder) -> Iterator[Callable[..., object]]:  # noqa: ANN001
    """``make_window(settings_path=None)`` builds a shown MainWindow on ``tmp_path/settings.json``;
    at the end every window is closed and deleted, and any new top-level widget left fails the test."""
    from prunevis.app.main_window import MainWindow

    before = widget_keys()
    windows: list[MainWindow] = []

    def make(settings_path: Path | None = None) -> MainWindow:
        window = MainWindow(settings_path=settings_path or tmp_path / "settings.json")
        window.resize(1200, 800)
        window.show()
        qtbot.waitExposed(window)
        window.activateWindow()
        qtbot.waitUntil(window.isActiveWindow, timeout=5000)
        windows.append(window)
        return window

    yield make
    for window in windows:
        window.loader.wait()
        window.close()
        window.deleteLater()
    windows.clear()
    leaked = leaked_widgets(before)
    assert not leaked, f"top-level widgets left behind: {[type(w).__name__ for w in leaked]}"


def open_and_wait(qtbot, window, path: Path) -> object:  # noqa: ANN001
    """Open ``path`` in ``window`` and wait until it is shown; returns the tree."""
    with qtbot.waitSignal(window.treeLoaded, timeout=LOAD_TIMEOUT_MS) as blocker:
        assert window.open_tree(path)
    window.activateWindow()  # the progress dialog may have taken the focus (no window manager under Xvfb)
    qtbot.waitUntil(window.isActiveWindow, timeout=5000)
    wait_frame(qtbot, window)
    return blocker.args[0]


def wait_frame(qtbot, window) -> None:  # noqa: ANN001
    """Wait until the view has drawn a new frame."""
    frames = window.view.frame_count
    window.view.update()
    qtbot.waitUntil(lambda: window.view.frame_count > frames, timeout=10_000)


def branch_anchor(tree, branch_id: int) -> np.ndarray:  # noqa: ANN001
    """(3,) metres: a point on the branch's surface axis, a third of the way along its circles."""
    centers = tree.branch(branch_id).circles.centers
    return centers[max(0, min(len(centers) - 1, len(centers) // 3))]


def screen_point(window, point: np.ndarray) -> QPoint:  # noqa: ANN001
    xy = window.view.project(point.reshape(1, 3))[0]
    return QPoint(round(float(xy[0])), round(float(xy[1])))


def click_view(qtbot, window, pos: QPoint, ctrl: bool = False) -> None:  # noqa: ANN001
    modifier = Qt.KeyboardModifier.ControlModifier if ctrl else Qt.KeyboardModifier.NoModifier
    qtbot.mouseClick(window.view, Qt.MouseButton.LeftButton, modifier, pos)
