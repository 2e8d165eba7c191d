"""Start the window: the OpenGL surface format, the QApplication and ``run_window(path)``."""

from __future__ import annotations

import sys
from pathlib import Path

from PySide6.QtGui import QSurfaceFormat
from PySide6.QtWidgets import QApplication


def surface_format() -> QSurfaceFormat:
    """OpenGL 3.3 core profile with a 24-bit depth and an 8-bit stencil buffer (the outline passes need it)."""
    fmt = QSurfaceFormat()
    fmt.setVersion(3, 3)
    fmt.setProfile(QSurfaceFormat.OpenGLContextProfile.CoreProfile)
    fmt.setDepthBufferSize(24)
    fmt.setStencilBufferSize(8)
    fmt.setSamples(0)
    fmt.setSwapInterval(0)
    return fmt


def ensure_application(argv: list[str] | None = None) -> QApplication:
    """The running QApplication, or a new one created after the default surface format is set."""
    app = QApplication.instance()
    if isinstance(app, QApplication):
        return app
    if app is not None:
        raise RuntimeError("a QCoreApplication without widgets is already running; the window needs a QApplication")
    QSurfaceFormat.setDefaultFormat(surface_format())
    app = QApplication(list(argv) if argv is not None else sys.argv[:1])
    app.setOrganizationName("prunevis")
    app.setApplicationName("prunevis")
    return app


def run_window(path: str | Path | None = None, settings_path: Path | None = None) -> int:
    """Open the pruning window on ``path`` (the bundled sample when None); returns the exit code."""
    app = ensure_application()
    from ..resources import sample_tree_path
    from .main_window import MainWindow

    window = MainWindow(settings_path=settings_path)
    window.resize(1400, 900)
    window.show()
    window.open_tree(Path(path) if path is not None else sample_tree_path())
    code = int(app.exec())
    window.deleteLater()
    return code
