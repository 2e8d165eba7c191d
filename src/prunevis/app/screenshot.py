"""Pictures of the real window for the documentation (``scripts/window-screenshot``).

``python -m prunevis.app.screenshot [--tree DIR] [--out FILE]`` opens the window on a tree (default: the
TreeViz tree with photos when it is present, else the bundled sample), selects the two thickest branches,
and saves the whole window as it is drawn, plus the automatic mode after Apply Criteria with LTR 1.25.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from PySide6.QtCore import QCoreApplication, QEventLoop, QTimer
from PySide6.QtWidgets import QWidget

from .main import ensure_application

REAL_TREE = Path(__file__).resolve().parents[4] / "shared" / "real" / "treeviz" / "tree1"


def _wait(ms: int) -> None:
    loop = QEventLoop()
    QTimer.singleShot(ms, loop.quit)
    loop.exec()


def _grab(window: QWidget, path: Path) -> None:
    """The window as the display shows it (the X server's pixels, GL view and its labels included)."""
    window.screen().grabWindow(window.winId()).save(str(path))


def capture(tree_path: Path, out: Path, auto_out: Path | None, size: tuple[int, int] = (1500, 900)) -> None:
    """Save the window on ``tree_path`` to ``out`` (and the automatic mode to ``auto_out``)."""
    app = ensure_application()
    from .main_window import MainWindow

    with tempfile.TemporaryDirectory() as tmp:
        window = MainWindow(settings_path=Path(tmp) / "settings.json")
        window.resize(*size)
        window.show()
        failed: list[str] = []
        window.loadFailed.connect(failed.append)
        window.open_tree(tree_path)
        while window.tree is None and not failed:
            QCoreApplication.processEvents(QEventLoop.ProcessEventsFlag.AllEvents, 50)
        if failed:
            raise SystemExit(failed[0])
        session = window.manual.session
        if session is None:
            raise SystemExit(f"{tree_path}: no session after opening the tree")
        thick = sorted(session.measures.branches, key=lambda b: -session.measures.branches[b].diameter)
        session.set_selection(thick[1:3][::-1] + thick[:1])
        window.view.camera.orbit(25.0, 0.0)
        window.view.cameraChanged.emit(window.view.camera.azimuth_deg)
        window.action["highlight_rank"].setChecked(False)
        _wait(600)
        out.parent.mkdir(parents=True, exist_ok=True)
        _grab(window, out)
        if auto_out is not None:
            window.tabs.setCurrentIndex(1)
            window.auto_panel.ltr_check.setChecked(True)
            window.auto_panel.target.setValue(1.25)
            window.apply_criteria()
            window.action["show_ids"].setChecked(True)
            _wait(600)
            _grab(window, auto_out)
        window.close()
        window.deleteLater()
        app.processEvents()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tree", type=Path, default=None, help="tree directory (default: tree1 or the sample)")
    parser.add_argument("--out", type=Path, default=Path("docs/images/window.png"))
    parser.add_argument("--auto-out", type=Path, default=Path("docs/images/window-automatic.png"))
    args = parser.parse_args(argv)
    if args.tree is None:
        from ..resources import sample_tree_path

        args.tree = REAL_TREE if REAL_TREE.is_dir() else sample_tree_path()
    capture(args.tree, args.out, args.auto_out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
