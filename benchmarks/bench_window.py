"""Window figures on tree4 (Mesa llvmpipe under Xvfb): start to first frame, frames per second while
rotating, click-to-highlight latency. Each is printed with a baseline measured in the same run:

- start to first frame: a fresh process showing tree4, against a fresh process showing the empty window;
- rotating: frames per second with tree4, against the bundled sample tree (indoor1, synthetic);
- click to highlight: a real mouse click on a branch until the frame with its outline is drawn, against
  a plain repaint of the same view.

Run: scripts/bench window (re-runs itself under xvfb-run when there is no display).
"""

from __future__ import annotations

import os
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TREE4 = ROOT.parent / "shared" / "real" / "treeviz" / "tree4"


def say(line: str) -> None:
    sys.stdout.write(line + "\n")
    sys.stdout.flush()


def first_frame_child(tree: str) -> None:
    """Child process: show the window (on ``tree`` unless 'none'), print FRAME at the first drawn frame."""
    import tempfile

    from PySide6.QtCore import QTimer

    from prunevis.app.main import ensure_application
    from prunevis.app.main_window import MainWindow

    app = ensure_application()
    window = MainWindow(settings_path=Path(tempfile.mkdtemp()) / "settings.json")
    window.resize(1400, 900)

    def on_frame(_ms: float) -> None:
        if tree == "none" or window.view.tree is not None:
            say("FRAME")
            QTimer.singleShot(0, app.quit)

    window.view.frameDrawn.connect(on_frame)
    window.show()
    if tree != "none":
        window.open_tree(tree)
    app.exec()


def time_first_frame(tree: str, runs: int = 3) -> float:
    """Median seconds from process start to the FRAME line."""
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        proc = subprocess.Popen([sys.executable, __file__, "--first-frame", tree], stdout=subprocess.PIPE,
                                stderr=subprocess.DEVNULL, text=True)
        assert proc.stdout is not None
        for line in proc.stdout:
            if line.startswith("FRAME"):
                times.append(time.perf_counter() - start)
                break
        proc.wait(timeout=120)
    return statistics.median(times)


def in_process_figures() -> tuple[float, float, float, float]:
    """(fps tree4, fps sample, click-to-highlight s, plain repaint s) in one window."""
    import tempfile

    import numpy as np
    from PySide6.QtCore import QCoreApplication, QPoint, Qt
    from PySide6.QtTest import QTest

    from prunevis.app.main import ensure_application
    from prunevis.app.main_window import MainWindow

    ensure_application()
    window = MainWindow(settings_path=Path(tempfile.mkdtemp()) / "settings.json")
    window.resize(1400, 900)
    window.show()
    view = window.view

    def spin_until(cond, timeout_s: float = 30.0) -> None:  # noqa: ANN001
        deadline = time.perf_counter() + timeout_s
        while not cond():
            QCoreApplication.processEvents()
            if time.perf_counter() > deadline:
                raise RuntimeError("bench window: the window stopped drawing")

    paint_ms: list[float] = []

    def rotate_fps(frames: int = 40) -> float:
        """Frames per second while turning: each step asks for a repaint as a drag does (update()) and
        waits until the frame is drawn; the time spent in paintGL goes to ``paint_ms``."""
        paint_ms.clear()
        view.camera.reset()
        drawn = view.frame_count
        view.update()
        spin_until(lambda: view.frame_count > drawn)
        start = time.perf_counter()
        for _ in range(frames):
            drawn = view.frame_count
            view.camera.orbit(3.0, 0.0)
            view.update()
            spin_until(lambda d=drawn: view.frame_count > d)
            paint_ms.append(view.last_frame_ms)
        return frames / (time.perf_counter() - start)

    def load(path: Path) -> None:
        before = window.tree
        window.open_tree(path)
        spin_until(lambda: window.tree is not None and window.tree is not before)

    from prunevis.resources import sample_tree_path

    load(sample_tree_path())
    fps_sample = rotate_fps()
    load(TREE4)
    fps_tree = rotate_fps()
    paint_tree = statistics.median(paint_ms)
    size = view.pixel_size()
    view.camera.reset()
    view.repaint()
    w, h = view.pixel_size()
    spot = None
    for y in np.linspace(h * 0.15, h * 0.85, 25).astype(int):
        for x in np.linspace(w * 0.2, w * 0.8, 25).astype(int):
            if view.pick(QPoint(int(x), int(y))) is not None:
                spot = QPoint(int(x), int(y))
                break
        if spot is not None:
            break
    assert spot is not None, "no branch found in the view"
    clicks, repaints = [], []
    for _ in range(5):
        frames = view.frame_count
        start = time.perf_counter()
        view.update()
        spin_until(lambda f=frames: view.frame_count > f)
        repaints.append(time.perf_counter() - start)
        window.manual.session.clear_selection()
        QCoreApplication.processEvents()
        frames = view.frame_count
        start = time.perf_counter()
        QTest.mouseClick(view, Qt.MouseButton.LeftButton, Qt.KeyboardModifier.NoModifier, spot)
        spin_until(lambda f=frames: view.frame_count > f and window.manual.session.current is not None)
        clicks.append(time.perf_counter() - start)
    window.close()
    say(f"(tree4 view {size[0]}x{size[1]} px: {paint_tree:.1f} ms of each frame in paintGL, the rest is Qt's "
        f"compositing and the X server)")
    return fps_tree, fps_sample, statistics.median(clicks), statistics.median(repaints)


def main() -> int:
    if not TREE4.is_dir():
        say(f"bench window: skipped, {TREE4} is not present")
        return 0
    first_tree = time_first_frame(str(TREE4))
    first_empty = time_first_frame("none")
    fps_tree, fps_sample, click, repaint = in_process_figures()
    say(f"start to first frame, tree4   {first_tree:7.2f} s    empty window {first_empty:6.2f} s    "
          f"ratio {first_tree / first_empty:5.2f}")
    say(f"rotating, tree4               {fps_tree:7.1f} fps  sample tree  {fps_sample:6.1f} fps  "
          f"ratio {fps_tree / fps_sample:5.2f}")
    say(f"click to highlight            {click * 1000:7.1f} ms   plain repaint {repaint * 1000:5.1f} ms  "
          f"ratio {click / repaint:5.2f}")
    return 0


if __name__ == "__main__":
    if len(sys.argv) == 3 and sys.argv[1] == "--first-frame":
        first_frame_child(sys.argv[2])
        raise SystemExit(0)
    if not os.environ.get("DISPLAY") and shutil.which("xvfb-run"):
        raise SystemExit(subprocess.call(["xvfb-run", "-a", "-s", "-screen 0 1600x1000x24", sys.executable,
                                          __file__, *sys.argv[1:]]))
    raise SystemExit(main())
