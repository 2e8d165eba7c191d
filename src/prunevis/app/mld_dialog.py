"""Edit > MLD coefficients...: MD [mm] = a + b TC [cm] + c LTR (the paper's equation 3)."""

from __future__ import annotations

from dataclasses import replace
from typing import TYPE_CHECKING

from PySide6.QtWidgets import QDialog, QDialogButtonBox, QDoubleSpinBox, QFormLayout, QLabel, QPushButton, QWidget

if TYPE_CHECKING:
    from ..pruning.settings import Settings


class MldDialog(QDialog):
    """Edits ``settings.mld``; ``result_settings()`` is the edited copy (engine Settings)."""

    def __init__(self, settings: Settings, parent: QWidget | None = None) -> None:
        super().__init__(parent)

        self.setWindowTitle("MLD coefficients")
        self.settings = settings
        self.spins: dict[str, QDoubleSpinBox] = {}
        form = QFormLayout(self)
        form.addRow(QLabel("Maximum limb diameter MD (mm) = a + b x TC (cm) + c x LTR"))
        for key in ("a", "b", "c"):
            spin = QDoubleSpinBox(self)
            spin.setRange(-1000.0, 1000.0)
            spin.setDecimals(4)
            spin.setValue(float(getattr(settings.mld, key)))
            self.spins[key] = spin
            form.addRow(key, spin)
        paper = QPushButton("Paper's values", self)
        paper.clicked.connect(self._use_paper)
        form.addRow(paper)
        buttons = QDialogButtonBox(QDialogButtonBox.StandardButton.Ok | QDialogButtonBox.StandardButton.Cancel)
        buttons.accepted.connect(self.accept)
        buttons.rejected.connect(self.reject)
        form.addRow(buttons)

    def _use_paper(self) -> None:
        from ..pruning.settings import PAPER_MLD

        for key, value in zip("abc", PAPER_MLD):
            self.spins[key].setValue(value)

    def result_settings(self) -> Settings:
        mld = replace(self.settings.mld, **{k: float(s.value()) for k, s in self.spins.items()})
        return replace(self.settings, mld=mld)
