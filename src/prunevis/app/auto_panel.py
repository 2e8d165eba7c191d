"""Automatic mode (the paper's figure 3): four criteria, each a switch and a range, the AND switch,
Apply Criteria and Cut All Selected, on the automatic session.

Ranges are shown in centimetres and degrees; the panel builds an engine ``Criteria`` and asks the engine
which branches qualify. It never computes LTR itself.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, cast

import numpy as np
from PySide6.QtCore import QSignalBlocker, Qt, Signal
from PySide6.QtGui import QAction
from PySide6.QtWidgets import (
    QCheckBox,
    QComboBox,
    QDoubleSpinBox,
    QGridLayout,
    QGroupBox,
    QHBoxLayout,
    QLabel,
    QPushButton,
    QVBoxLayout,
    QWidget,
)
from superqt import QLabeledDoubleRangeSlider

from .session_bridge import SessionBridge
from .severity_box import SeverityBox
from .widgets import action_button

if TYPE_CHECKING:
    from ..pruning.criteria import Criteria
    from ..pruning.settings import Settings
    from ..pruning.severity import Band

ALGORITHMS = (("LTR", "ltr"), ("MLD", "mld"))


class RangeCriterion(QWidget):
    """A check box and a labelled two-handle range slider (values in display units: cm, deg or none)."""

    def __init__(self, title: str, decimals: int, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.check = QCheckBox(title, self)
        self.slider = QLabeledDoubleRangeSlider(Qt.Orientation.Horizontal, self)
        self.slider.setDecimals(decimals)
        self.slider.setEnabled(False)
        self.check.toggled.connect(self.slider.setEnabled)
        layout = QVBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        layout.addWidget(self.check)
        layout.addWidget(self.slider)

    def set_span(self, low: float, high: float) -> None:
        """Slider limits ``low..high``; the handles go to the limits."""
        if not high > low:
            high = low + 1.0
        with QSignalBlocker(self.slider):
            # superqt annotates the range slider's setRange with ints; the double slider takes floats
            self.slider.setRange(cast(int, low), cast(int, high))
            self.slider.setValue((low, high))

    def set_values(self, low: float, high: float) -> None:
        self.slider.setValue((low, high))

    def value(self) -> tuple[float, float] | None:
        """(low, high) in display units when switched on, else None."""
        if not self.check.isChecked():
            return None
        low, high = self.slider.value()
        return float(low), float(high)


def _span(values: np.ndarray, step: float) -> tuple[float, float]:
    finite = values[np.isfinite(values)]
    if not len(finite):
        return 0.0, step
    return math.floor(finite.min() / step) * step, math.ceil(finite.max() / step) * step


class AutoPanel(QWidget):
    """Criteria for automatic selection. ``criteria()`` is the engine Criteria of the switched-on rows;
    ``applyRequested`` asks the window to apply them to the automatic session."""

    applyRequested = Signal()

    def __init__(self, bridge: SessionBridge, bands_of: Callable[[], Sequence[Band]], actions: dict[str, QAction],
                 settings_of: Callable[[], Settings], parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.bridge = bridge
        self.settings_of = settings_of
        self.severity = SeverityBox(bridge, bands_of, self)
        box = QGroupBox("Automatic Pruning Criteria", self)
        grid = QVBoxLayout(box)
        self.diameter = RangeCriterion("Diameter (cm)", 2, box)
        self.angle = RangeCriterion("Branch to trunk angle (deg)", 1, box)
        self.ratio = RangeCriterion("Branch to trunk diameter ratio", 3, box)
        for row in (self.diameter, self.angle, self.ratio):
            grid.addWidget(row)
        self.ltr_check = QCheckBox("LTR after pruning", box)
        self.algorithm = QComboBox(box)
        for label, key in ALGORITHMS:
            self.algorithm.addItem(label, key)
        self.target = QDoubleSpinBox(box)
        self.target.setRange(0.05, 20.0)
        self.target.setSingleStep(0.05)
        self.target.setDecimals(2)
        self.target.setValue(float(settings_of().target_ltr))
        ltr_row = QHBoxLayout()
        ltr_row.addWidget(self.ltr_check)
        ltr_row.addWidget(QLabel("algorithm"))
        ltr_row.addWidget(self.algorithm)
        ltr_row.addWidget(QLabel("target"))
        ltr_row.addWidget(self.target)
        grid.addLayout(ltr_row)
        self.only_reachable = QCheckBox("Only reachable (the LTR / MLD rule skips branches the tool cannot reach)",
                                        box)
        grid.addWidget(self.only_reachable)
        self.and_check = QCheckBox("AND (a branch must meet every switched-on criterion; off: any of them)", box)
        self.and_check.setChecked(True)
        grid.addWidget(self.and_check)
        self.apply_button = QPushButton("Apply Criteria", box)
        self.apply_button.clicked.connect(self.applyRequested.emit)
        self.selected_label = QLabel(box)
        buttons = QGridLayout()
        buttons.addWidget(self.apply_button, 0, 0, 1, 2)
        buttons.addWidget(action_button(actions["cut_selected"], self), 1, 0, 1, 2)
        buttons.addWidget(action_button(actions["undo"], self), 2, 0)
        buttons.addWidget(action_button(actions["redo"], self), 2, 1)
        buttons.addWidget(action_button(actions["reset"], self), 3, 0, 1, 2)
        layout = QVBoxLayout(self)
        layout.addWidget(self.severity)
        layout.addWidget(box)
        layout.addWidget(self.selected_label)
        layout.addLayout(buttons)
        layout.addStretch(1)
        bridge.changed.connect(self._on_changed)
        self._on_changed("session")

    def _on_changed(self, kind: str) -> None:
        session = self.bridge.session
        if session is None:
            return
        if kind == "session":
            branches = list(session.measures.branches.values())
            diam_cm = np.array([m.diameter * 100.0 for m in branches])
            angle_deg = np.degrees([m.angle for m in branches])
            ratio = np.array([m.ratio for m in branches])
            self.diameter.set_span(*_span(diam_cm, 0.1))
            self.angle.set_span(*_span(np.asarray(angle_deg), 1.0))
            self.ratio.set_span(*_span(ratio, 0.01))
        if kind == "settings":  # Edit > Severity ranges changed the target: follow it
            self.target.setValue(float(session.settings.target_ltr))
        n = len(session.selected)
        self.selected_label.setText(f"{n} branch{'es' if n != 1 else ''} selected, {len(session.cut)} cut")

    def criteria(self) -> Criteria:
        """The engine's Criteria for the switched-on rows (ranges in cm, deg, unitless)."""
        from ..pruning.criteria import Criteria, LtrRule

        rule = None
        if self.ltr_check.isChecked():
            rule = LtrRule(self.algorithm.currentData(), float(self.target.value()), self.settings_of().mld)
        return Criteria(diameter_cm=self.diameter.value(), angle_deg=self.angle.value(), ratio=self.ratio.value(),
                        ltr=rule, combine="and" if self.and_check.isChecked() else "or")
