"""The ground-truth photo beside the 3D view: the tree's photo nearest the camera's azimuth."""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from PySide6.QtCore import QSize, Qt
from PySide6.QtGui import QPixmap, QResizeEvent
from PySide6.QtWidgets import QLabel, QSizePolicy, QVBoxLayout, QWidget

if TYPE_CHECKING:
    from ..model import Photo

CACHE_SIZE = 16


def nearest_photo_index(azimuths_deg: np.ndarray, azimuth_deg: float) -> int:
    """Index of the azimuth (degrees, (n,)) nearest ``azimuth_deg`` on the circle."""
    diff = (np.asarray(azimuths_deg, dtype=float) - azimuth_deg + 180.0) % 360.0 - 180.0
    return int(np.argmin(np.abs(diff)))


class PhotoPane(QWidget):
    """Shows one of ``photos`` (model Photo: path, azimuth_deg); hidden when a tree has none."""

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.photos: tuple[Photo, ...] = ()
        self.current_index: int | None = None
        self._azimuths = np.zeros(0)
        self._cache: OrderedDict[str, QPixmap] = OrderedDict()
        self.image = QLabel(alignment=Qt.AlignmentFlag.AlignCenter)
        self.image.setSizePolicy(QSizePolicy.Policy.Ignored, QSizePolicy.Policy.Ignored)
        self.image.setMinimumSize(160, 160)
        self.caption = QLabel(alignment=Qt.AlignmentFlag.AlignCenter)
        layout = QVBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        layout.addWidget(self.image, 1)
        layout.addWidget(self.caption)
        self.setVisible(False)

    def sizeHint(self) -> QSize:
        return QSize(360, 480)

    def set_photos(self, photos: Sequence[Photo]) -> None:
        self.photos = tuple(photos)
        self._azimuths = np.array([p.azimuth_deg for p in self.photos], dtype=float)
        self._cache.clear()
        self.current_index = None
        self.setVisible(bool(self.photos))

    def set_azimuth(self, azimuth_deg: float) -> None:
        """Show the photo nearest ``azimuth_deg`` (degrees about +z, as the camera's azimuth)."""
        if not self.photos:
            return
        index = nearest_photo_index(self._azimuths, azimuth_deg)
        if index != self.current_index:
            self.current_index = index
            self._show()

    def _pixmap(self, path: str) -> QPixmap:
        if path in self._cache:
            self._cache.move_to_end(path)
            return self._cache[path]
        pixmap = QPixmap(path)
        self._cache[path] = pixmap
        while len(self._cache) > CACHE_SIZE:
            self._cache.popitem(last=False)
        return pixmap

    def _show(self) -> None:
        if self.current_index is None:
            return
        photo = self.photos[self.current_index]
        pixmap = self._pixmap(str(photo.path))
        if pixmap.isNull():
            self.image.setText(f"cannot read {photo.path.name}")
        else:
            self.image.setPixmap(pixmap.scaled(self.image.size(), Qt.AspectRatioMode.KeepAspectRatio,
                                               Qt.TransformationMode.SmoothTransformation))
        self.caption.setText(f"{photo.path.name}  ({photo.azimuth_deg:.0f}°)")

    def resizeEvent(self, event: QResizeEvent) -> None:
        super().resizeEvent(event)
        self._show()
