"""Edit > Severity ranges...: the target LTR and the Well Pruned band's LTR range.

Below the range a tree is Severely Pruned, above it Not Pruned Enough. The range is stored in the engine's
settings as factors of the target (``well_low_factor``, ``well_high_factor``).
"""

from __future__ import annotations

from dataclasses import replace
from typing import TYPE_CHECKING

from PySide6.QtWidgets import QDialog, QDialogButtonBox, QDoubleSpinBox, QFormLayout, QLabel, QWidget

if TYPE_CHECKING:
    from ..pruning.settings import Settings


def _spin(value: float, parent: QWidget) -> QDoubleSpinBox:
    spin = QDoubleSpinBox(parent)
    spin.setRange(0.0, 50.0)
    spin.setDecimals(3)
    spin.setSingleStep(0.05)
    spin.setValue(value)
    return spin


class SeverityDialog(QDialog):
    """Shows ``settings``' bands; ``result_settings()`` is the edited copy (engine Settings)."""

    def __init__(self, settings: Settings, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.setWindowTitle("Severity ranges")
        self.settings = settings
        target = settings.target_ltr
        self.target = _spin(target, self)
        self.target.setMinimum(0.01)
        self.well_low = _spin(settings.well_low_factor * target, self)
        self.well_high = _spin(settings.well_high_factor * target, self)
        self.message = QLabel(self)
        form = QFormLayout(self)
        form.addRow("Target LTR", self.target)
        form.addRow("Well Pruned from LTR", self.well_low)
        form.addRow("Well Pruned up to LTR", self.well_high)
        form.addRow(QLabel("Below the range: Severely Pruned; above it: Not Pruned Enough."))
        form.addRow(self.message)
        self.buttons = QDialogButtonBox(QDialogButtonBox.StandardButton.Ok | QDialogButtonBox.StandardButton.Cancel)
        self.buttons.accepted.connect(self.accept)
        self.buttons.rejected.connect(self.reject)
        form.addRow(self.buttons)
        for spin in (self.target, self.well_low, self.well_high):
            spin.valueChanged.connect(self._check)
        self._check()

    def _check(self) -> None:
        ok = self.well_low.value() < self.well_high.value()
        self.message.setText("" if ok else "The lower bound must be below the upper bound.")
        self.buttons.button(QDialogButtonBox.StandardButton.Ok).setEnabled(ok)

    def set_range(self, target: float, low: float, high: float) -> None:
        self.target.setValue(target)
        self.well_low.setValue(low)
        self.well_high.setValue(high)

    def result_settings(self) -> Settings:
        target = float(self.target.value())
        return replace(self.settings, target_ltr=target, well_low_factor=float(self.well_low.value()) / target,
                       well_high_factor=float(self.well_high.value()) / target)
