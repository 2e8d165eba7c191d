"""Loading a tree off the GUI thread (through the window's Worker), with a progress dialog while it takes long."""

from __future__ import annotations

from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING

from PySide6.QtCore import QObject, Signal
from PySide6.QtWidgets import QWidget

from ..errors import PrunevisError
from .worker import Worker

if TYPE_CHECKING:
    from ..model import Tree


def load_and_prepare(path: Path, prepare: Callable[[Tree], object] | None) -> tuple[Tree, object]:
    """Read ``path`` with ``load_tree``, measure it and run ``prepare(tree)`` (e.g. building the GPU-ready
    geometry); returns (tree, prepared). Any thread."""
    from ..model import load_tree
    from ..pruning.measure import measure_tree

    tree = load_tree(path)
    if not tree.branches:
        raise PrunevisError(f"{path}: the tree has no primary branches to prune")
    measure_tree(tree)  # fails here, off the GUI thread, rather than in the session
    return tree, prepare(tree) if prepare is not None else None


class TreeLoader(QObject):
    """Loads one tree at a time; ``loaded(tree, path, prepared)`` or ``failed(message, path)``."""

    loaded = Signal(object, object, object)  # tree, path, prepared
    failed = Signal(str, object)  # message, path

    def __init__(self, parent_widget: QWidget, prepare: Callable[[Tree], object] | None = None,
                 delay_ms: int = 400) -> None:
        super().__init__(parent_widget)
        self.prepare = prepare
        self.worker = Worker(parent_widget, delay_ms)
        self.worker.done.connect(lambda result, path: self.loaded.emit(result[0], path, result[1]))
        self.worker.failed.connect(self.failed.emit)

    @property
    def busy(self) -> bool:
        return self.worker.busy

    def start(self, path: Path) -> bool:
        """Start loading ``path``; False when a load is already running."""
        path = Path(path)
        job = partial(load_and_prepare, path, self.prepare)
        return self.worker.start(job, f"Loading {path.name} ...", "Opening tree", path,
                                 bug=lambda exc: f"{path}: cannot read the tree: {type(exc).__name__}: {exc}")

    def wait(self) -> None:
        self.worker.wait()

