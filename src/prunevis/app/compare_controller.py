"""File > Compare with Ground Truth...: read a truth (tree of any layout or caliper CSV) off the GUI thread,
evaluate the open tree against it with the evaluation package, keep the result for the view and the panels.

The controller owns no widgets besides the status-bar summary label: the view asks ``overlay()`` for the
truth tree to draw, Current Branch Info asks ``row(recon_id)`` for a branch's errors; both follow
``changed``. A truth that cannot be read or evaluated gives one dialog and leaves the comparison that was
shown (if any) in place.
"""

from __future__ import annotations

import math
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING, Any

from PySide6.QtCore import QObject, Signal
from PySide6.QtWidgets import QLabel, QMessageBox

from ..errors import PrunevisError
from .worker import Worker

if TYPE_CHECKING:
    from ..model import Tree
    from ..pruning.settings import Settings


def read_truth(path: Path) -> Any:
    """A CaliperTruth for a ``.csv`` file, else the Tree ``load_tree`` reads (any layout)."""
    from ..evaluate.caliper import is_caliper_csv, read_caliper_csv
    from ..model import load_tree

    return read_caliper_csv(path) if is_caliper_csv(path) else load_tree(path)


def compare_with_truth(recon: Tree, path: Path, settings: Settings, align: bool = False) -> tuple[object, object]:
    """Read the truth at ``path`` and evaluate ``recon`` against it: (``Evaluation``, the Tree or CaliperTruth
    read). With ``align`` a truth tree is first moved so that its trunk base lies on the reconstruction's
    (the window keeps showing the reconstruction where it is; the overlay follows). Any thread."""
    from ..evaluate.metrics import evaluate
    from ..model.tree import Tree

    truth = read_truth(path)
    if isinstance(truth, Tree) and not truth.branches:
        raise PrunevisError(f"{path}: the truth tree has no primary branches")
    if align and isinstance(truth, Tree):
        from ..evaluate.align import translate_tree, trunk_base

        truth = translate_tree(truth, trunk_base(recon) - trunk_base(truth))
    return evaluate(recon, truth, settings.target_ltr, settings.mld), truth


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
        self.worker = Worker(window, delay_ms)
        self.worker.done.connect(self._finish)
        self.worker.failed.connect(self._failed)
        self.label = QLabel()
        self.label.setObjectName("compareSummary")
        self.label.hide()
        window.statusBar().addPermanentWidget(self.label)
        window.actions["show_truth"].setEnabled(False)  # until a truth tree is compared

    # ---- state -----------------------------------------------------------------------------------
    @property
    def busy(self) -> bool:
        return self.worker.busy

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
        first, see ``compare_with_truth``); False when no tree is open or a comparison is already running."""
        recon = self.window.tree
        if recon is None or self.worker.busy:
            return False
        path = Path(path)
        job = partial(compare_with_truth, recon, path, self.window.settings, align)
        self.worker.start(job, f"Comparing with {path.name} ...", "Compare with Ground Truth", (recon, path),
                          bug=lambda exc: f"{path}: cannot compare with this truth: {type(exc).__name__}: {exc}")
        self.window.statusBar().showMessage(f"Comparing with {path} ...")
        return True

    def _failed(self, message: str, tag: tuple[Tree, Path]) -> None:
        self.window.statusBar().showMessage(f"Could not compare with {tag[1]}")
        QMessageBox.critical(self.window, "Compare with Ground Truth", message)
        self.failed.emit(message)

    def _finish(self, done: tuple[object, object], tag: tuple[Tree, Path]) -> None:
        recon, path = tag
        if recon is not self.window.tree:  # another tree was opened meanwhile: the result is stale
            self.window.statusBar().showMessage(f"Comparison with {path} dropped: another tree is open")
            return
        result, truth = done
        self._install(result, truth, path)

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
        self.worker.wait()
