"""Manual mode (the paper's figure 1): severity status, current branch info, switches and cut buttons."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from PySide6.QtWidgets import QGridLayout, QGroupBox, QVBoxLayout, QWidget

from .branch_info import BranchInfoBox
from .session_bridge import SessionBridge
from .severity_box import SeverityBox
from .widgets import action_button, action_checkbox


class ManualPanel(QWidget):
    """Widgets of manual pruning; every control triggers a main-window action on the manual session.

    ``actions`` maps names ("highlight_rank", "analyze", "show_ids", "cut_current", "cut_selected", "reset",
    "undo", "redo") to the QActions of the window.
    """

    def __init__(self, bridge: SessionBridge, bands_of: Callable[[], Sequence[Any]], actions: dict[str, Any],
                 parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.bridge = bridge
        self.severity = SeverityBox(bridge, bands_of, self)
        self.info = BranchInfoBox(bridge, self)
        switches = QGroupBox("View", self)
        sw = QVBoxLayout(switches)
        self.highlight_box = action_checkbox(actions["highlight_rank"], switches)
        self.analyze_box = action_checkbox(actions["analyze"], switches)
        self.ids_box = action_checkbox(actions["show_ids"], switches)
        for box in (self.highlight_box, self.analyze_box, self.ids_box):
            sw.addWidget(box)
        cuts = QGroupBox("Pruning", self)
        grid = QGridLayout(cuts)
        self.cut_current_button = action_button(actions["cut_current"], cuts)
        self.cut_selected_button = action_button(actions["cut_selected"], cuts)
        self.reset_button = action_button(actions["reset"], cuts)
        self.undo_button = action_button(actions["undo"], cuts)
        self.redo_button = action_button(actions["redo"], cuts)
        grid.addWidget(self.cut_current_button, 0, 0, 1, 2)
        grid.addWidget(self.cut_selected_button, 1, 0, 1, 2)
        grid.addWidget(self.undo_button, 2, 0)
        grid.addWidget(self.redo_button, 2, 1)
        grid.addWidget(self.reset_button, 3, 0, 1, 2)
        layout = QVBoxLayout(self)
        layout.addWidget(self.severity)
        layout.addWidget(self.info)
        layout.addWidget(switches)
        layout.addWidget(cuts)
        layout.addStretch(1)
