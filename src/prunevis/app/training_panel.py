"""The Training dock: progress through the exercise, LTR status, cut buttons, "Check my pruning", the score
with its explanation and the review colours, next tree; and ``install_training(window)``, which adds the
dock and the Training menu to a MainWindow."""

from __future__ import annotations

import html
from collections.abc import Callable
from typing import TYPE_CHECKING

from PySide6.QtCore import Qt
from PySide6.QtGui import QAction
from PySide6.QtWidgets import (
    QDockWidget,
    QGroupBox,
    QHBoxLayout,
    QLabel,
    QMessageBox,
    QProgressBar,
    QPushButton,
    QScrollArea,
    QTextBrowser,
    QVBoxLayout,
    QWidget,
)

from ..render import colors
from .menus import make_action
from .severity_box import SeverityBox, css_color
from .training_controller import TrainingController
from .widgets import cut_buttons

if TYPE_CHECKING:
    from ..model import Tree
    from ..pruning.severity import Band
    from ..training.score import TrainingScore
    from .main_window import MainWindow

LEGEND = ((colors.REFERENCE_AGREED, "cut by you and by the reference"),
          (colors.SELECTED, "cut by you only (extra)"),
          (colors.REFERENCE, "cut by the reference only (missed)"))


class TrainingPanel(QWidget):
    """Widgets of one training run; every control acts through ``controller`` or the window's actions."""

    def __init__(self, controller: TrainingController, actions: dict[str, QAction],
                 parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.controller = controller
        c = controller
        self.title_label = QLabel("No exercise", self)
        self.title_label.setWordWrap(True)
        font = self.title_label.font()
        font.setBold(True)
        self.title_label.setFont(font)
        self.progress = QProgressBar(self)
        self.progress.setFormat("Tree %v of %m")
        self.progress_label = QLabel("", self)
        self.reference_label = QLabel("", self)
        self.reference_label.setWordWrap(True)
        self.note_label = QLabel("", self)
        self.note_label.setWordWrap(True)
        self.severity = SeverityBox(c.bridge, self._bands, self)

        cuts, buttons = cut_buttons(actions, "Your pruning", self)
        self.cut_current_button, self.cut_selected_button = buttons["cut_current"], buttons["cut_selected"]
        self.undo_button, self.redo_button, self.reset_button = buttons["undo"], buttons["redo"], buttons["reset"]
        self.check_button = QPushButton("Check my pruning", self)
        self.check_button.clicked.connect(c.check)

        result = QGroupBox("Result", self)
        rl = QVBoxLayout(result)
        self.score_label = QLabel("-", result)
        self.score_label.setObjectName("trainingScore")
        self.score_label.setAlignment(Qt.AlignmentFlag.AlignCenter)
        self.score_label.setWordWrap(True)
        big = self.score_label.font()
        big.setPointSizeF(big.pointSizeF() * 1.4)
        big.setBold(True)
        self.score_label.setFont(big)
        self.explanation = QTextBrowser(result)
        self.explanation.setMinimumHeight(140)
        rl.addWidget(self.score_label)
        rl.addWidget(self.explanation)
        for rgb, text in LEGEND:
            row = QHBoxLayout()
            swatch = QLabel(result)
            swatch.setFixedSize(16, 16)
            swatch.setStyleSheet(f"background-color: {css_color(rgb)}; border: 1px solid #444;")
            row.addWidget(swatch)
            row.addWidget(QLabel(text, result), 1)
            rl.addLayout(row)
        self.next_button = QPushButton("Next tree", self)
        self.next_button.clicked.connect(c.next_tree)
        self.stop_button = QPushButton("Stop training", self)
        self.stop_button.clicked.connect(c.stop)

        layout = QVBoxLayout(self)
        for w in (self.title_label, self.progress, self.progress_label, self.reference_label, self.note_label,
                  self.severity, cuts, self.check_button, result, self.next_button, self.stop_button):
            layout.addWidget(w)
        layout.addStretch(1)
        c.progressChanged.connect(self._on_progress)
        c.treeReady.connect(self._on_ready)
        c.checked.connect(self._on_checked)
        c.failed.connect(self._on_failed)
        c.bridge.changed.connect(self._update_buttons)
        self._update_buttons()

    def _bands(self) -> tuple[Band, Band, Band]:
        session = self.controller.bridge.session
        settings = session.settings if session is not None else self.controller.window.settings
        return settings.bands()

    def _update_buttons(self, *_: object) -> None:
        c = self.controller
        self.check_button.setEnabled(c.session is not None and not c.is_checked)
        self.next_button.setEnabled(c.active and (c.is_checked or (c.session is None and c._waiting is None)))
        self.next_button.setText("Next tree" if c.has_next or not c.active else "Finish")
        self.stop_button.setEnabled(c.active)

    def _on_progress(self, index: int, total: int) -> None:
        c = self.controller
        title = "" if c.exercise is None else c.exercise.title
        self.title_label.setText(f"{title} - trainee: {c.trainee}")
        self.progress.setRange(0, total)
        self.progress.setValue(index + 1)
        self.progress_label.setText(f"Loading tree {index + 1} of {total}: {c.item.name} ...")
        self.reference_label.setText("")
        self.note_label.setText(c.item.note)
        self.score_label.setText("-")
        self.score_label.setStyleSheet("")
        self.explanation.setPlainText("Prune the tree: click a branch (Ctrl+click for more), cut it, and press "
                                      "\"Check my pruning\" when you are done.")
        self._update_buttons()

    def _on_ready(self, tree: Tree) -> None:
        c = self.controller
        self.progress_label.setText(f"Tree {c.index + 1} of {c.total}: {tree.name} "
                                    f"({len(tree.branches)} branches)")
        self.reference_label.setText("" if c.reference is None else f"Checked against: {c.reference.label}")
        self._update_buttons()

    def _on_checked(self, result: TrainingScore) -> None:
        self.score_label.setText(f"Score {result.score}/100 - {result.band}")
        self.score_label.setStyleSheet(f"QLabel#trainingScore {{ background-color: {css_color(result.band_rgb)}; "
                                       "border-radius: 4px; padding: 4px; }")
        self.explanation.setHtml("".join(f"<p>{html.escape(line)}</p>" for line in result.explanation))
        self._update_buttons()

    def _on_failed(self, message: str) -> None:
        self.progress_label.setText("This tree cannot be played; press Next tree to skip it.")
        self.explanation.setPlainText(message)
        self._update_buttons()


def install_training(window: MainWindow) -> TrainingController:
    """Add the Training dock (hidden until training starts) and the Training menu to ``window``."""
    from functools import partial

    from . import training_dialogs as dialogs

    controller = TrainingController(window)
    panel = TrainingPanel(controller, window.action, window)
    dock = QDockWidget("Training", window)
    dock.setObjectName("trainingDock")
    scroll = QScrollArea(dock)  # the panel keeps its size on short screens and scrolls
    scroll.setWidgetResizable(True)
    scroll.setHorizontalScrollBarPolicy(Qt.ScrollBarPolicy.ScrollBarAlwaysOff)
    scroll.setWidget(panel)
    dock.setWidget(scroll)
    dock.setFeatures(QDockWidget.DockWidgetFeature.NoDockWidgetFeatures)
    window.addDockWidget(Qt.DockWidgetArea.RightDockWidgetArea, dock)
    dock.hide()
    controller.panel, controller.dock = panel, dock

    def next_if_enabled() -> None:
        if panel.next_button.isEnabled():
            controller.next_tree()

    def make(text: str, slot: Callable[[], object], shortcut: str | None = None) -> QAction:
        return make_action(window, text, slot, shortcut)

    actions = {
        "training_start": make("Start &Exercise...", partial(dialogs.start_training, window, controller)),
        "training_check": make("&Check My Pruning", controller.check, "Ctrl+Return"),
        "training_next": make("&Next Tree", next_if_enabled),
        "training_stop": make("&Stop Training", controller.stop),
        "training_summary": make("Class &Summary...", partial(dialogs.show_class_summary, window, controller)),
    }
    menu = window.menuBar().addMenu("&Training")
    for name in ("training_start", None, "training_check", "training_next", "training_stop", None,
                 "training_summary"):
        menu.addSeparator() if name is None else menu.addAction(actions[name])
    help_menu = next((a for a in window.menuBar().actions() if a.text().replace("&", "") == "Help"), None)
    if help_menu is not None:  # keep Help last
        window.menuBar().insertMenu(help_menu, menu)
    window.action.update(actions)

    def on_active(*_: object) -> None:
        running = controller.active
        dock.setVisible(running)
        for name in ("training_check", "training_next", "training_stop"):
            actions[name].setEnabled(running)
        actions["training_check"].setEnabled(running and controller.session is not None
                                             and not controller.is_checked)

    for signal in (controller.progressChanged, controller.treeReady, controller.checked, controller.stopped):
        signal.connect(on_active)
    controller.finished.connect(lambda records: finished_message(window, records))
    on_active()
    return controller


def finished_message(window: QWidget, records: list[dict]) -> None:
    """Tell the trainee the exercise is over, with each tree's score."""
    if not records:
        QMessageBox.information(window, "Training", "The exercise is over (no tree was checked).")
        return
    scores = [int(r["score"]["score"]) for r in records]
    lines = [f"{k}. {r['tree']['name']}: {s}/100 ({r['score']['band']})" for k, (r, s) in
             enumerate(zip(records, scores), start=1)]
    QMessageBox.information(window, "Training", "Exercise finished.\n" + "\n".join(lines)
                            + f"\nMean score: {sum(scores) / len(scores):.0f}/100")
