"""File > Compare with Ground Truth...: read one or several references (any reader prunevis has) off the GUI
thread, evaluate the open tree against them all (``app/comparison.py``) and install the result in the
window model, which holds it.

The controller owns no widgets besides the status-bar summary label: the view draws the model's overlay
(the first reference), Current Branch Info asks ``rows(recon_id)`` for a branch's errors against each
reference; both follow ``changed``. A reference that cannot be read or evaluated gives one dialog naming
the file (and line) and leaves the comparison that was shown (if any) in place.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING, Any

from PySide6.QtCore import QObject, Signal
from PySide6.QtWidgets import QLabel, QMessageBox

from .comparison import Comparison, compare_references, summary_line
from .worker import Worker

if TYPE_CHECKING:
    from ..evaluate.metrics import BranchRow, Evaluation
    from ..model import Tree

__all__ = ["CompareController", "summary_line"]


class CompareController(QObject):
    """The window's comparison with its references: the window model's ``comparison`` seen as ``result``
    (the first reference's Evaluation, or None) and ``truth_tree`` (the ghost); ``changed`` after a
    comparison is installed or cleared, ``failed(message)`` after references could not be used (the
    dialog has been shown)."""

    changed = Signal()
    failed = Signal(str)

    def __init__(self, window: Any, delay_ms: int = 400) -> None:
        super().__init__(window)
        self.window = window
        self.worker = Worker(window, delay_ms)
        self.worker.done.connect(self._finish)
        self.worker.failed.connect(self._failed)
        self.label = QLabel()
        self.label.setObjectName("compareSummary")
        self.label.hide()
        window.statusBar().addPermanentWidget(self.label)
        window.action["show_truth"].setEnabled(False)  # until a reference tree is compared

    # ---- state (held by the window model) --------------------------------------------------------
    @property
    def comparison(self) -> Comparison | None:
        comparison: Comparison | None = self.window.model.comparison
        return comparison

    @property
    def result(self) -> Evaluation | None:
        """The first reference's evaluation, or None when nothing is compared."""
        comparison = self.comparison
        return None if comparison is None else comparison.first

    @property
    def truth_tree(self) -> Tree | None:
        """The first reference as a drawable Tree, or None (none compared, or a caliper sheet)."""
        comparison = self.comparison
        return None if comparison is None else comparison.ghost

    @property
    def busy(self) -> bool:
        return self.worker.busy

    def rows(self, recon_id: int) -> tuple[BranchRow | None, ...]:
        """Reconstructed branch ``recon_id``'s BranchRow against each reference (matched or spurious; None
        where not evaluated); () when nothing is compared."""
        comparison = self.comparison
        return () if comparison is None else comparison.rows(recon_id)

    def row(self, recon_id: int) -> BranchRow | None:
        """The first reference's BranchRow of reconstructed branch ``recon_id``, or None."""
        rows = self.rows(recon_id)
        return rows[0] if rows else None

    # ---- running ---------------------------------------------------------------------------------
    def start(self, paths: Path | str | Sequence[Path | str], align: bool = False) -> bool:
        """Compare the open tree with the reference(s) at ``paths`` in the background (``align``: trunk
        bases first, see ``compare_references``); False when no tree is open, nothing is chosen or a
        comparison is already running."""
        recon = self.window.tree
        chosen = [Path(paths)] if isinstance(paths, (str, Path)) else [Path(p) for p in paths]
        if recon is None or not chosen or self.worker.busy:
            return False
        names = chosen[0].name if len(chosen) == 1 else f"{len(chosen)} references"
        job = partial(compare_references, recon, chosen, self.window.settings, align)
        self.worker.start(job, f"Comparing with {names} ...", "Compare with Ground Truth", (recon, chosen),
                          bug=lambda exc: f"cannot compare with {names}: {type(exc).__name__}: {exc}")
        self.window.statusBar().showMessage(f"Comparing with {names} ...")
        return True

    def _failed(self, message: str, tag: tuple[Tree, list[Path]]) -> None:
        self.window.statusBar().showMessage("Could not compare: " + message.splitlines()[0])
        QMessageBox.critical(self.window, "Compare with Ground Truth", message)
        self.failed.emit(message)

    def _finish(self, done: Comparison, tag: tuple[Tree, list[Path]]) -> None:
        recon, paths = tag
        if recon is not self.window.tree:  # another tree was opened meanwhile: the result is stale
            self.window.statusBar().showMessage("Comparison dropped: another tree is open")
            return
        self._install(done)
        self.window.statusBar().showMessage(f"Compared with {', '.join(str(p) for p in paths)}")

    def _install(self, comparison: Comparison | None) -> None:
        self.window.model.set_comparison(comparison)
        self.window.action["show_truth"].setEnabled(self.truth_tree is not None)
        if comparison is None:
            self.label.clear()
            self.label.hide()
        else:
            self.label.setText(comparison.status_line())
            self.label.setToolTip("\n".join(str(p) for p in comparison.paths))
            self.label.show()
        self.changed.emit()

    def clear(self) -> None:
        """Forget the comparison (a new tree was opened): no overlay, no errors, no summary."""
        if self.comparison is not None:
            self._install(None)

    def wait(self) -> None:
        self.worker.wait()
