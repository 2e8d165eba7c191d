"""Manual mode (the paper's figure 1): severity status, current branch info, switches and cut buttons."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

from PySide6.QtGui import QAction
from PySide6.QtWidgets import QGroupBox, QVBoxLayout, QWidget

from .branch_info import BranchInfoBox
from .session_bridge import SessionBridge
from .severity_box import SeverityBox
from .widgets import action_checkbox, cut_buttons

if TYPE_CHECKING:
    from ..pruning.severity import Band


class ManualPanel(QWidget):
    """Widgets of manual pruning; every control triggers a main-window action on the manual session.

    ``actions`` maps names ("highlight_rank", "analyze", "show_ids", "cut_current", "cut_selected", "reset",
    "undo", "redo") to the QActions of the window.
    """

    def __init__(self, bridge: SessionBridge, bands_of: Callable[[], Sequence[Band]], actions: dict[str, QAction],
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
        cuts, buttons = cut_buttons(actions, "Pruning", self)
        self.cut_current_button, self.cut_selected_button = buttons["cut_current"], buttons["cut_selected"]
        self.undo_button, self.redo_button, self.reset_button = buttons["undo"], buttons["redo"], buttons["reset"]
        layout = QVBoxLayout(self)
        layout.addWidget(self.severity)
        layout.addWidget(self.info)
        layout.addWidget(switches)
        layout.addWidget(cuts)
        layout.addStretch(1)
