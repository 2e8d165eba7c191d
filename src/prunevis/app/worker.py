"""One job at a time off the GUI thread, with a busy dialog while it takes long (loading a tree, comparing
with a ground truth): ``Worker.start(job, ...)`` runs ``job()`` on a QThread and reports on the GUI thread."""

from __future__ import annotations

from collections.abc import Callable

from PySide6.QtCore import QObject, Qt, QThread, Signal
from PySide6.QtWidgets import QProgressDialog, QWidget

from ..errors import PrunevisError
from .widgets import busy_dialog, close_busy_dialog


class _JobThread(QThread):
    """Runs ``job`` once; emits ``finished_job(result, error)``: error None on success, else one line
    (a PrunevisError's text, or ``bug(exc)`` for any other exception)."""

    finished_job = Signal(object, object)

    def __init__(self, job: Callable[[], object], bug: Callable[[Exception], str], parent: QObject) -> None:
        super().__init__(parent)
        self.job, self.bug = job, bug

    def run(self) -> None:
        try:
            result = self.job()
        except PrunevisError as exc:
            self.finished_job.emit(None, str(exc))
        except Exception as exc:  # noqa: BLE001 - a reader's bug must not leave the window waiting forever
            self.finished_job.emit(None, self.bug(exc))
        else:
            self.finished_job.emit(result, None)


class Worker(QObject):
    """Runs one job at a time. ``done(result, tag)`` or ``failed(message, tag)`` follow on the GUI thread,
    after the busy dialog (shown only once the job has taken ``delay_ms``) is down."""

    done = Signal(object, object)
    failed = Signal(str, object)

    def __init__(self, parent_widget: QWidget, delay_ms: int = 400) -> None:
        super().__init__(parent_widget)
        self.parent_widget = parent_widget
        self.delay_ms = delay_ms
        self._job: _JobThread | None = None
        self.progress: QProgressDialog | None = None

    @property
    def busy(self) -> bool:
        return self._job is not None

    def start(self, job: Callable[[], object], text: str, title: str, tag: object = None,
              bug: Callable[[Exception], str] = lambda exc: f"{type(exc).__name__}: {exc}",
              dialog: bool = True) -> bool:
        """Run ``job()`` in the background (``text``/``title``: the busy dialog's; ``dialog`` False: none,
        the window stays usable meanwhile); False when one runs."""
        if self._job is not None:
            return False
        thread = _JobThread(job, bug, self)
        thread.finished_job.connect(lambda result, error: self._finish(thread, tag, result, error),
                                    Qt.ConnectionType.QueuedConnection)
        self._job = thread
        self.progress = busy_dialog(text, title, self.parent_widget, self.delay_ms) if dialog else None
        thread.start()
        return True

    def _finish(self, thread: _JobThread, tag: object, result: object, error: str | None) -> None:
        thread.wait()
        self._job = None
        close_busy_dialog(self.progress)
        self.progress = None
        thread.deleteLater()
        if error is None:
            self.done.emit(result, tag)
        else:
            self.failed.emit(error, tag)

    def wait(self) -> None:
        """Block until the running job (if any) has finished."""
        if self._job is not None:
            self._job.wait()
