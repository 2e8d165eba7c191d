"""Access marks in the 3D view: the same discs, captions and tool as ``render.access_marks``, painted with
Qt over the GL frame (each checked cut green when reachable, red when blocked, with what blocks it; the
current cut's tool along its path)."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
from PySide6.QtCore import QPointF, QRectF, Qt
from PySide6.QtGui import QColor, QPainter, QPen

from ..render.access_marks import BLOCKED, REACHABLE, TOOL, access_caption, tool_outline


def paint_access(painter: QPainter, project: Callable[[np.ndarray], np.ndarray], cuts: Sequence[dict],
                 tool: dict | None, current: int | None, right: np.ndarray) -> None:
    """Paint the marks of ``cuts`` (plan cut dicts with "access"); ``project`` maps (n, 3) metres to (n, 2)
    widget positions; ``right`` (3,) is the camera's right vector (for the tool's drawn width)."""
    checked = [c for c in cuts if "access" in c]
    if current is None and checked:
        current = int(checked[0]["branch"])
    metrics = painter.fontMetrics()
    r = 6.0
    for cut in checked:
        (x, y), = project(np.asarray(cut["cut_point_m"], float)[None])
        colour = QColor(*(REACHABLE if cut["access"]["reachable"] else BLOCKED))
        painter.setPen(QPen(QColor(0, 0, 0)))
        painter.setBrush(colour)
        painter.drawEllipse(QPointF(x, y), r, r)
        text = access_caption(cut)
        box = QRectF(metrics.boundingRect(text)).adjusted(-3, -1, 3, 1)
        box.moveCenter(QPointF(x + 2 * r + box.width() / 2, y))
        painter.fillRect(box, QColor(0, 0, 0, 150))
        painter.setPen(colour)
        painter.drawText(box, Qt.AlignmentFlag.AlignCenter, text)
    for cut in checked:  # the current cut's tool last, over the captions
        if tool is not None and int(cut["branch"]) == current:
            start, tip = tool_outline(cut, tool)
            a, b, edge = project(np.stack([start, tip, tip + float(tool["radius_m"]) * right]))
            pen = QPen(QColor(*TOOL, 170))
            pen.setWidthF(max(2.0, 2.0 * float(np.linalg.norm(edge - b))))
            pen.setCapStyle(Qt.PenCapStyle.RoundCap)
            painter.setPen(pen)
            painter.drawLine(QPointF(*a), QPointF(*b))
