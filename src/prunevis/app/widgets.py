"""Small shared helpers for panels: buttons bound to actions, check boxes bound to checkable actions."""

from __future__ import annotations

from PySide6.QtCore import QSignalBlocker, Qt
from PySide6.QtGui import QAction
from PySide6.QtWidgets import QCheckBox, QGridLayout, QGroupBox, QProgressDialog, QPushButton, QWidget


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


def close_busy_dialog(progress: QProgressDialog | None) -> None:
    """Take down a ``busy_dialog`` (None: nothing to do)."""
    if progress is not None:
        progress.reset()
        progress.deleteLater()


def cut_buttons(actions: dict[str, QAction], title: str, parent: QWidget | None = None
                ) -> tuple[QGroupBox, dict[str, QPushButton]]:
    """The group of cut / undo / redo / reset buttons both pruning panels show, each following its action;
    returns the group and the buttons by action name."""
    group = QGroupBox(title, parent)
    grid = QGridLayout(group)
    names = ("cut_current", "cut_selected", "undo", "redo", "reset")
    buttons = {name: action_button(actions[name], group) for name in names}
    grid.addWidget(buttons["cut_current"], 0, 0, 1, 2)
    grid.addWidget(buttons["cut_selected"], 1, 0, 1, 2)
    grid.addWidget(buttons["undo"], 2, 0)
    grid.addWidget(buttons["redo"], 2, 1)
    grid.addWidget(buttons["reset"], 3, 0, 1, 2)
    return group, buttons
