"""Pruning Severity Status: the three bands with their LTR ranges and the current LTR on its band's colour.

The LTR and its band come from the session (``session.ltr()``, ``session.band()``); redrawn on every event.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

from PySide6.QtCore import Qt
from PySide6.QtWidgets import QGridLayout, QGroupBox, QLabel, QVBoxLayout, QWidget

from .session_bridge import SessionBridge

if TYPE_CHECKING:
    from ..pruning.severity import Band


def css_color(rgb: Sequence[float]) -> str:
    """``#rrggbb`` of an (r, g, b) colour in 0..1."""
    return "#" + "".join(f"{max(0, min(255, round(float(c) * 255))):02x}" for c in rgb[:3])


def text_color(rgb: Sequence[float]) -> str:
    """Black or white, whichever reads better on ``rgb`` (0..1)."""
    luminance = 0.299 * rgb[0] + 0.587 * rgb[1] + 0.114 * rgb[2]
    return "#000000" if luminance > 0.55 else "#ffffff"


def band_range_text(band: Band) -> str:
    """The LTR range of a band, e.g. ``0.75 <= LTR <= 1.25`` or ``LTR > 1.25``."""
    if math.isinf(band.high):
        return f"LTR > {band.low:.2f}"
    if band.low <= 0:
        return f"LTR < {band.high:.2f}"
    return f"{band.low:.2f} <= LTR <= {band.high:.2f}"


class SeverityBox(QGroupBox):
    """The band list and the ``ltr_label`` (text "LTR 1.84 - Not Pruned Enough", background the band colour).

    ``bands_of`` gives the three bands (engine Band objects) for the session's settings.
    """

    def __init__(self, bridge: SessionBridge, bands_of: Callable[[], Sequence[Band]],
                 parent: QWidget | None = None) -> None:
        super().__init__("Pruning Severity", parent)
        self.bridge = bridge
        self.bands_of = bands_of
        self.band_labels: list[tuple[QLabel, QLabel]] = []
        grid = QGridLayout()
        for row in range(3):
            swatch, text = QLabel(), QLabel()
            swatch.setFixedSize(18, 18)
            grid.addWidget(swatch, row, 0)
            grid.addWidget(text, row, 1)
            self.band_labels.append((swatch, text))
        self.ltr_label = QLabel()
        self.ltr_label.setObjectName("ltrLabel")
        self.ltr_label.setAlignment(Qt.AlignmentFlag.AlignCenter)
        self.ltr_label.setMinimumHeight(40)
        font = self.ltr_label.font()
        font.setPointSizeF(font.pointSizeF() * 1.3)
        font.setBold(True)
        self.ltr_label.setFont(font)
        layout = QVBoxLayout(self)
        layout.addLayout(grid)
        layout.addWidget(QLabel("Current Limb-to-Trunk Ratio"))
        layout.addWidget(self.ltr_label)
        self.band_name = ""
        self.band_rgb: tuple[float, float, float] = (0.5, 0.5, 0.5)
        bridge.changed.connect(self.refresh)
        self.refresh()

    def refresh(self, *_: object) -> None:
        for (swatch, text), band in zip(self.band_labels, self.bands_of()):
            swatch.setStyleSheet(f"background-color: {css_color(band.color_rgb)}; border: 1px solid #444;")
            text.setText(f"{band.name}: {band_range_text(band)}")
        session = self.bridge.session
        if session is None:
            self.ltr_label.setText("LTR -")
            self.ltr_label.setStyleSheet("")
            return
        band = session.band()
        self.band_name = band.name
        r, g, b = band.color_rgb[:3]
        self.band_rgb = (float(r), float(g), float(b))
        self.ltr_label.setText(f"LTR {session.ltr():.2f} - {band.name}")
        self.ltr_label.setStyleSheet(f"QLabel#ltrLabel {{ background-color: {css_color(band.color_rgb)}; "
                                     f"color: {text_color(band.color_rgb)}; border-radius: 4px; padding: 4px; }}")
