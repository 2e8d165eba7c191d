"""The 3D view: a QOpenGLWidget that hands drawing and picking to the shared TreeRenderer.

Left drag orbits, right or middle drag pans, the wheel zooms; a left click without a drag picks a branch
(``clicked(id | None, toggle)``, toggle when Ctrl is held); hovering picks too (``hovered(id | None)``).
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

import numpy as np
from PySide6.QtCore import QPoint, Qt, QTimer, Signal
from PySide6.QtGui import QColor, QImage, QMouseEvent, QPainter, QWheelEvent
from PySide6.QtOpenGLWidgets import QOpenGLWidget
from PySide6.QtWidgets import QWidget

from ..render.camera import OrbitCamera, tree_bounds
from ..render.colors import LABEL
from ..render.labels import label_anchor
from ..render.state import ViewState

if TYPE_CHECKING:
    from PySide6.QtCore import QEvent

    from ..model import Tree
    from ..render.renderer import TreeRenderer

DRAG_THRESHOLD_PX = 4
ORBIT_DEG_PER_PX = 0.4
WHEEL_STEP = 1.15  # zoom factor per wheel notch (120 eighths of a degree)


class TreeGLView(QOpenGLWidget):
    """Draws ``state`` of ``tree`` through ``camera``; the renderer lives in this widget's GL context."""

    clicked = Signal(object, bool)
    hovered = Signal(object)
    cameraChanged = Signal(float)
    frameDrawn = Signal(float)

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.camera = OrbitCamera()
        self.state = ViewState()
        self.tree: Tree | None = None
        self.renderer: TreeRenderer | None = None
        self.last_frame_ms = 0.0
        self.frame_count = 0
        self._tree_dirty = False
        self._press_pos: QPoint | None = None
        self._last_pos = QPoint()
        self._dragging = False
        self._hover_pos: QPoint | None = None
        self._hover_timer = QTimer(self)
        self._hover_timer.setSingleShot(True)
        self._hover_timer.setInterval(40)
        self._hover_timer.timeout.connect(self._pick_hover)
        self.setMouseTracking(True)
        self.setFocusPolicy(Qt.FocusPolicy.StrongFocus)
        self.setMinimumSize(320, 240)
        self.access_marks: tuple | None = None  # (plan cuts, tool, current id) drawn by access_overlay

    # ---- data ------------------------------------------------------------------------------------
    @staticmethod
    def prepare_renderer(tree: Tree) -> TreeRenderer:
        """A TreeRenderer already holding ``tree``'s geometry (CPU work only: safe on a worker thread)."""
        from ..render.renderer import TreeRenderer

        renderer = TreeRenderer()
        renderer.set_tree(tree)
        return renderer

    def set_tree(self, tree: Tree, renderer: TreeRenderer | None = None) -> None:
        """Show ``tree`` and fit the camera round it; ``renderer`` from ``prepare_renderer(tree)`` (or None)."""
        self.tree = tree
        self._anchors = {b.id: label_anchor(b) for b in tree.branches}
        if renderer is not None:
            self._release()
            self.renderer = renderer
            self._tree_dirty = False
        else:
            self._tree_dirty = True
        w, h = self.pixel_size()
        self.camera.fit(*tree_bounds(tree), aspect=w / h)
        self.cameraChanged.emit(float(self.camera.azimuth_deg))
        self.update()

    def set_state(self, state: ViewState) -> None:
        self.state = state
        self.update()

    def reset_view(self) -> None:
        self.camera.reset()
        self.cameraChanged.emit(float(self.camera.azimuth_deg))
        self.update()

    def grab_frame(self) -> QImage:
        """The last rendered frame, (height, width) in physical pixels."""
        return self.grabFramebuffer()

    def pixel_size(self) -> tuple[int, int]:
        ratio = self.devicePixelRatioF()
        return max(1, round(self.width() * ratio)), max(1, round(self.height() * ratio))

    def project(self, points: np.ndarray) -> np.ndarray:
        """(n, 2) widget coordinates (logical pixels, top-left origin) of (n, 3) points in metres."""
        w, h = self.pixel_size()
        return np.asarray(self.camera.project(np.atleast_2d(points), w, h)) / self.devicePixelRatioF()

    # ---- GL --------------------------------------------------------------------------------------
    def initializeGL(self) -> None:
        from ..render.renderer import TreeRenderer

        if self.renderer is None:
            self.renderer = TreeRenderer()
            self._tree_dirty = True
        self.context().aboutToBeDestroyed.connect(self._release)

    def _release(self) -> None:
        if self.renderer is None:
            return
        if self.isValid():
            self.makeCurrent()
            self.renderer.release()
            self.doneCurrent()
        self.renderer = None

    def _sync_tree(self) -> None:
        if self._tree_dirty and self.renderer is not None and self.tree is not None:
            self.renderer.set_tree(self.tree)
            self._tree_dirty = False

    def paintGL(self) -> None:
        start = time.perf_counter()
        self._sync_tree()
        w, h = self.pixel_size()
        if self.tree is not None and self.renderer is not None:
            self.renderer.draw(w, h, self.camera, self.state, framebuffer=self.defaultFramebufferObject())
            if self.state.show_ids:
                self._draw_ids()
            if self.access_marks is not None:
                self._draw_access()
        else:
            from OpenGL import GL

            GL.glClearColor(0.16, 0.17, 0.19, 1.0)
            GL.glClear(GL.GL_COLOR_BUFFER_BIT | GL.GL_DEPTH_BUFFER_BIT)
        self.last_frame_ms = (time.perf_counter() - start) * 1000.0
        self.frame_count += 1
        self.frameDrawn.emit(self.last_frame_ms)

    def label_points(self) -> dict[int, np.ndarray]:
        """{branch id: (2,) widget position} of the id labels of the branches drawn now."""
        state, tree = self.state, self.tree
        if tree is None:
            return {}
        ids = [b.id for b in tree.branches if b.id not in state.cut and (not state.analyze or b.id in state.selected)]
        if not ids:
            return {}
        anchors = np.array([self._anchors[b] for b in ids])
        return dict(zip(ids, self.project(anchors)))

    def _draw_ids(self) -> None:
        painter = QPainter(self)
        try:
            font = painter.font()
            font.setBold(True)
            painter.setFont(font)
            metrics = painter.fontMetrics()
            for bid, (x, y) in self.label_points().items():
                text = str(bid)
                box = metrics.boundingRect(text).adjusted(-3, -1, 3, 1)
                box.moveCenter(QPoint(round(x), round(y)))
                painter.fillRect(box, QColor(0, 0, 0, 150))
                painter.setPen(QColor(*(round(c * 255) for c in LABEL)))
                painter.drawText(box, Qt.AlignmentFlag.AlignCenter, text)
        finally:
            painter.end()

    def _draw_access(self) -> None:
        from .access_overlay import paint_access

        painter = QPainter(self)
        try:
            cuts, tool, current = self.access_marks or ((), None, None)
            paint_access(painter, self.project, cuts, tool, current, self.camera.view_matrix()[0, :3])
        finally:
            painter.end()

    def pick(self, pos: QPoint) -> int | None:
        """Branch id under widget position ``pos`` (logical pixels), None for trunk or empty space."""
        if self.renderer is None or self.tree is None or not self.isValid():
            return None
        ratio = self.devicePixelRatioF()
        w, h = self.pixel_size()
        self.makeCurrent()
        try:
            self._sync_tree()
            hit = self.renderer.pick(int(pos.x() * ratio), int(pos.y() * ratio), w, h, self.camera, self.state)
        finally:
            self.doneCurrent()
        return None if hit is None else int(hit)

    # ---- mouse -----------------------------------------------------------------------------------
    def mousePressEvent(self, event: QMouseEvent) -> None:
        self._press_pos = event.position().toPoint()
        self._last_pos = self._press_pos
        self._dragging = False
        event.accept()

    def mouseMoveEvent(self, event: QMouseEvent) -> None:
        pos = event.position().toPoint()
        buttons = event.buttons()
        if not buttons:  # no button held: a hover
            self._hover_pos = pos
            self._hover_timer.start()
            return
        if self._press_pos is not None and (pos - self._press_pos).manhattanLength() >= DRAG_THRESHOLD_PX:
            self._dragging = True
        if not self._dragging:
            return
        delta = pos - self._last_pos
        self._last_pos = pos
        if buttons & Qt.MouseButton.LeftButton:
            self.camera.orbit(-delta.x() * ORBIT_DEG_PER_PX, delta.y() * ORBIT_DEG_PER_PX)
            self.cameraChanged.emit(float(self.camera.azimuth_deg))
        elif buttons & (Qt.MouseButton.RightButton | Qt.MouseButton.MiddleButton):
            self.camera.pan(delta.x() / max(1, self.width()), delta.y() / max(1, self.height()))
        self.update()

    def mouseReleaseEvent(self, event: QMouseEvent) -> None:
        was_click = not self._dragging and self._press_pos is not None
        self._press_pos = None
        self._dragging = False
        if was_click and event.button() == Qt.MouseButton.LeftButton:
            toggle = bool(event.modifiers() & Qt.KeyboardModifier.ControlModifier)
            self.clicked.emit(self.pick(event.position().toPoint()), toggle)
        event.accept()

    def wheelEvent(self, event: QWheelEvent) -> None:
        notches = event.angleDelta().y() / 120.0
        if notches:
            self.camera.zoom(WHEEL_STEP ** notches)
            self.update()
        event.accept()

    def leaveEvent(self, event: QEvent) -> None:
        self._hover_timer.stop()
        self._hover_pos = None
        self.hovered.emit(None)
        super().leaveEvent(event)

    def _pick_hover(self) -> None:
        if self._hover_pos is not None:
            self.hovered.emit(self.pick(self._hover_pos))
