"""Small shared helpers for panels: buttons bound to actions, check boxes bound to checkable actions."""

from __future__ import annotations

from PySide6.QtCore import QSignalBlocker, Qt
from PySide6.QtGui import QAction
from PySide6.QtWidgets import QCheckBox, QProgressDialog, QPushButton, QWidget


def action_button(action: QAction, parent: QWidget | None = None) -> QPushButton:
    """A push button that triggers ``action`` and follows its text and enabled state."""
    button = QPushButton(action.text().replace("&", ""), parent)
    button.setToolTip(action.toolTip())
    button.setEnabled(action.isEnabled())
    button.clicked.connect(action.trigger)
    action.changed.connect(lambda: button.setEnabled(action.isEnabled()))
    return button


def action_checkbox(action: QAction, parent: QWidget | None = None) -> QCheckBox:
    """A check box in two-way step with a checkable ``action`` (each side blocks its own echo)."""
    box = QCheckBox(action.text().replace("&", ""), parent)
    box.setChecked(action.isChecked())

    def from_action(checked: bool) -> None:
        with QSignalBlocker(box):
            box.setChecked(checked)

    box.toggled.connect(action.setChecked)
    action.toggled.connect(from_action)
    return box


def busy_dialog(text: str, title: str, parent: QWidget | None, delay_ms: int) -> QProgressDialog:
    """A window-modal "working..." dialog with no cancel button, shown only after ``delay_ms``."""
    progress = QProgressDialog(text, "", 0, 0, parent)
    progress.setWindowTitle(title)
    progress.setCancelButton(None)
    progress.setWindowModality(Qt.WindowModality.WindowModal)
    progress.setMinimumDuration(delay_ms)
    progress.setValue(0)
    return progress
