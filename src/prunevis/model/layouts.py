"""Tree layouts keyed by name: each has a detector and a reader; ``load_tree`` picks the first match."""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from ..errors import TreeFormatError
from .tree import Tree


@dataclass(frozen=True)
class Layout:
    name: str
    module: str  # imported lazily: holds ``detect(path) -> bool`` and ``read(path) -> Tree``
    description: str

    def _fn(self, name: str) -> Callable:
        return getattr(importlib.import_module(self.module, __package__), name)

    def detect(self, path: Path) -> bool:
        return bool(self._fn("detect")(path))

    def read(self, path: Path) -> Tree:
        return self._fn("read")(path)


LAYOUTS: dict[str, Layout] = {
    "prunevis": Layout("prunevis", ".layout_prunevis", "canonical prunevis tree directory (tree.json)"),
    "treeviz": Layout("treeviz", ".treeviz", "TreeViz directory (TrunkCircles/, BranchCircles/, Cylinder/)"),
    "qsm": Layout("qsm", ".qsm", "TreeQSM cylinder table (.txt, 15 columns)"),
}


def detect_layout(path: Path) -> Layout:
    path = Path(path)
    if not path.exists():
        raise TreeFormatError(path, "no such file or directory")
    for layout in LAYOUTS.values():
        try:
            if layout.detect(path):
                return layout
        except ModuleNotFoundError:
            continue
    if path.is_dir() and not any(path.iterdir()):
        raise TreeFormatError(path, "directory is empty")
    raise TreeFormatError(path, "not a tree: expected tree.json (prunevis), TrunkCircles/ + BranchCircles/ "
                          "(TreeViz) or a TreeQSM table")


def load_tree(path: Path | str, layout: str | None = None) -> Tree:
    """Read a tree in any known layout (auto-detected unless ``layout`` names one)."""
    path = Path(path)
    if layout is not None:
        if layout not in LAYOUTS:
            raise TreeFormatError(path, f"unknown layout {layout!r} (known: {', '.join(LAYOUTS)})")
        return LAYOUTS[layout].read(path)
    return detect_layout(path).read(path)
