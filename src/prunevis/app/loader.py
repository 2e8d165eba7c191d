"""Loading a tree off the GUI thread, with a progress dialog while it takes long."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from PySide6.QtCore import QObject, Qt, QThread, Signal
from PySide6.QtWidgets import QProgressDialog, QWidget

from ..errors import PrunevisError
from .widgets import busy_dialog, close_busy_dialog


class LoadThread(QThread):
    """Reads ``path`` with ``load_tree``, measures it and runs ``prepare(tree)`` (e.g. building the GPU-ready
    geometry); emits ``loaded(tree, prepared)`` or ``failed(message)``."""

    loaded = Signal(object, object)
    failed = Signal(str)

    def __init__(self, path: Path, prepare: Callable[[Any], Any] | None = None,
                 parent: QObject | None = None) -> None:
        super().__init__(parent)
        self.path = Path(path)
        self.prepare = prepare

    def run(self) -> None:
        from ..model import load_tree
        from ..pruning.measure import measure_tree

        try:
            tree = load_tree(self.path)
            if not tree.branches:
                raise PrunevisError(f"{self.path}: the tree has no primary branches to prune")
            measure_tree(tree)  # fails here, off the GUI thread, rather than in the session
            prepared = self.prepare(tree) if self.prepare is not None else None
        except PrunevisError as exc:
            self.failed.emit(str(exc))
        except Exception as exc:  # noqa: BLE001 - a reader's bug must not leave the window waiting forever
            self.failed.emit(f"{self.path}: cannot read the tree: {type(exc).__name__}: {exc}")
        else:
            self.loaded.emit(tree, prepared)


class TreeLoader(QObject):
    """Runs one LoadThread at a time; shows a busy progress dialog after ``delay_ms``."""

    loaded = Signal(object, object, object)  # tree, path, prepared
    failed = Signal(str, object)  # message, path

    def __init__(self, parent_widget: QWidget, prepare: Callable[[Any], Any] | None = None,
                 delay_ms: int = 400) -> None:
        super().__init__(parent_widget)
        self.prepare = prepare
        self.parent_widget = parent_widget
        self.delay_ms = delay_ms
        self.thread: LoadThread | None = None
        self.progress: QProgressDialog | None = None

    @property
    def busy(self) -> bool:
        return self.thread is not None

    def start(self, path: Path) -> bool:
        """Start loading ``path``; False when a load is already running."""
        if self.thread is not None:
            return False
        thread = LoadThread(Path(path), self.prepare, self)
        thread.loaded.connect(lambda tree, prepared: self._done(thread, (tree, prepared), None),
                              Qt.ConnectionType.QueuedConnection)
        thread.failed.connect(lambda msg: self._done(thread, None, msg), Qt.ConnectionType.QueuedConnection)
        self.thread = thread
        self.progress = busy_dialog(f"Loading {Path(path).name} ...", "Opening tree", self.parent_widget, self.delay_ms)
        thread.start()
        return True

    def _done(self, thread: LoadThread, result: Any, message: str | None) -> None:
        thread.wait()
        self.thread = None
        close_busy_dialog(self.progress)
        self.progress = None
        thread.deleteLater()
        if message is None:
            self.loaded.emit(result[0], thread.path, result[1])
        else:
            self.failed.emit(message, thread.path)

    def wait(self) -> None:
        if self.thread is not None:
            self.thread.wait()
