"""File > Compare with Ground Truth...: read a truth (tree of any layout or caliper CSV) off the GUI thread,
evaluate the open tree against it with the evaluation package, keep the result for the view and the panels.

The controller owns no widgets besides the status-bar summary label: the view asks ``overlay()`` for the
truth tree to draw, Current Branch Info asks ``row(recon_id)`` for a branch's errors; both follow
``changed``. A truth that cannot be read or evaluated gives one dialog and leaves the comparison that was
shown (if any) in place.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from PySide6.QtCore import QObject, Qt, QThread, Signal
from PySide6.QtWidgets import QLabel, QMessageBox, QProgressDialog

from ..errors import PrunevisError
from .widgets import busy_dialog, close_busy_dialog


def read_truth(path: Path) -> Any:
    """A CaliperTruth for a ``.csv`` file, else the Tree ``load_tree`` reads (any layout)."""
    from ..evaluate.caliper import is_caliper_csv, read_caliper_csv
    from ..model import load_tree

    return read_caliper_csv(path) if is_caliper_csv(path) else load_tree(path)


class CompareThread(QThread):
    """Reads the truth at ``path`` and evaluates ``recon`` against it; emits ``done(result, truth)``
    (an ``Evaluation`` and the Tree or CaliperTruth read) or ``failed(message)``. With ``align`` a truth
    tree is first moved so that its trunk base lies on the reconstruction's (the window keeps showing the
    reconstruction where it is; the overlay follows)."""

    done = Signal(object, object)
    failed = Signal(str)

    def __init__(self, recon: Any, path: Path, settings: Any, parent: QObject | None = None,
                 align: bool = False) -> None:
        super().__init__(parent)
        self.recon = recon
        self.path = Path(path)
        self.settings = settings
        self.align = align

    def run(self) -> None:
        from ..evaluate.metrics import evaluate
        from ..model.tree import Tree

        try:
            truth = read_truth(self.path)
            if isinstance(truth, Tree) and not truth.branches:
                raise PrunevisError(f"{self.path}: the truth tree has no primary branches")
            if self.align and isinstance(truth, Tree):
                from ..evaluate.align import translate_tree, trunk_base

                truth = translate_tree(truth, trunk_base(self.recon) - trunk_base(truth))
            result = evaluate(self.recon, truth, self.settings.target_ltr, self.settings.mld)
        except PrunevisError as exc:
            self.failed.emit(str(exc))
        except Exception as exc:  # noqa: BLE001 - a reader's bug must not leave the window waiting forever
            self.failed.emit(f"{self.path}: cannot compare with this truth: {type(exc).__name__}: {exc}")
        else:
            self.done.emit(result, truth)


def _fmt(value: float | None, spec: str, scale: float = 1.0, suffix: str = "") -> str:
    return "n/a" if value is None or not math.isfinite(value) else f"{value * scale:{spec}}{suffix}"


def summary_line(summary: dict[str, Any]) -> str:
    """One line of the evaluation's summary: recall, precision, median |diameter error|, within 5 mm."""
    return (f"vs {summary['truth']}: recall {_fmt(summary.get('recall'), '.2f')}, "
            f"precision {_fmt(summary.get('precision'), '.2f')}, "
            f"median |diameter error| {_fmt(summary.get('diameter_abs_err_mm_median'), '.1f', suffix=' mm')}, "
            f"within 5 mm {_fmt(summary.get('within_5mm_fraction'), '.0%')}")


class CompareController(QObject):
    """The window's comparison with a ground truth: ``result`` (Evaluation or None), ``truth`` (Tree or
    CaliperTruth), ``path``; ``changed`` after a comparison is installed or cleared, ``failed(message)``
    after a truth could not be used (the dialog has been shown)."""

    changed = Signal()
    failed = Signal(str)

    def __init__(self, window: Any, delay_ms: int = 400) -> None:
        super().__init__(window)
        self.window = window
        self.delay_ms = delay_ms
        self.result: Any = None
        self.truth: Any = None
        self.path: Path | None = None
        self._rows: dict[int, Any] = {}
        self.thread: CompareThread | None = None
        self.progress: QProgressDialog | None = None
        self.label = QLabel()
        self.label.setObjectName("compareSummary")
        self.label.hide()
        window.statusBar().addPermanentWidget(self.label)
        window.actions["show_truth"].setEnabled(False)  # until a truth tree is compared

    # ---- state -----------------------------------------------------------------------------------
    @property
    def busy(self) -> bool:
        return self.thread is not None

    @property
    def truth_tree(self) -> Any:
        """The truth as a Tree (drawable), or None (none loaded, or a caliper sheet)."""
        return None if self.truth is None or hasattr(self.truth, "diameters") else self.truth

    def row(self, recon_id: int) -> Any:
        """The evaluation's BranchRow of reconstructed branch ``recon_id`` (matched or spurious), or None
        when no comparison is shown."""
        return self._rows.get(int(recon_id))

    def overlay(self) -> Any:
        """The truth tree drawn over the reconstruction: when one is loaded and View > Show Ground Truth is
        on, else None (the window model's overlay)."""
        return self.window.model.overlay

    # ---- running ---------------------------------------------------------------------------------
    def start(self, path: Path | str, align: bool = False) -> bool:
        """Compare the open tree with the truth at ``path`` in the background (``align``: trunk bases
        first, see ``CompareThread``); False when no tree is open or a comparison is already running."""
        recon = self.window.tree
        if recon is None or self.thread is not None:
            return False
        thread = CompareThread(recon, Path(path), self.window.settings, self, align)
        thread.done.connect(lambda result, truth: self._finish(thread, (result, truth), None),
                            Qt.ConnectionType.QueuedConnection)
        thread.failed.connect(lambda message: self._finish(thread, None, message), Qt.ConnectionType.QueuedConnection)
        self.thread = thread
        self.progress = busy_dialog(f"Comparing with {Path(path).name} ...", "Compare with Ground Truth",
                                    self.window, self.delay_ms)
        self.window.statusBar().showMessage(f"Comparing with {path} ...")
        thread.start()
        return True

    def _finish(self, thread: CompareThread, done: tuple[Any, Any] | None, message: str | None) -> None:
        thread.wait()
        self.thread = None
        close_busy_dialog(self.progress)
        self.progress = None
        thread.deleteLater()
        if message is not None:
            self.window.statusBar().showMessage(f"Could not compare with {thread.path}")
            QMessageBox.critical(self.window, "Compare with Ground Truth", message)
            self.failed.emit(message)
            return
        if thread.recon is not self.window.tree:  # another tree was opened meanwhile: the result is stale
            self.window.statusBar().showMessage(f"Comparison with {thread.path} dropped: another tree is open")
            return
        result, truth = done  # type: ignore[misc]
        self._install(result, truth, thread.path)

    def _install(self, result: Any, truth: Any, path: Path | None) -> None:
        from ..evaluate.metrics import rows_by_recon_id

        self.result, self.truth, self.path = result, truth, path
        self._rows = rows_by_recon_id(result) if result is not None else {}
        self.window.actions["show_truth"].setEnabled(self.truth_tree is not None)
        self.window.model.set_truth(self.truth_tree)
        if result is None:
            self.label.clear()
            self.label.hide()
        else:
            line = summary_line(result.summary)
            self.label.setText(f"Ground truth {line}")
            self.label.setToolTip(str(path))
            self.label.show()
            self.window.statusBar().showMessage(f"Compared with {path}")
        self.changed.emit()

    def clear(self) -> None:
        """Forget the comparison (a new tree was opened): no overlay, no errors, no summary."""
        if self.result is not None or self.truth is not None:
            self._install(None, None, None)

    def wait(self) -> None:
        if self.thread is not None:
            self.thread.wait()
