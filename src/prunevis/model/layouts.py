"""Tree layouts keyed by name: each has a detector and a reader; ``load_tree`` picks the first match.

Folder layouts detect themselves; a file's layout is its kind by content (``sniff.sniff``), so the same
rule decides between a TreeQSM table and a point cloud, or a QSM CSV and a caliper sheet, everywhere.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from ..errors import TreeFormatError
from .sniff import sniff
from .tree import Tree


@dataclass(frozen=True)
class Layout:
    name: str
    module: str  # imported lazily: holds ``read(path) -> Tree`` (and ``detect(path) -> bool`` for folders)
    description: str
    is_file: bool = False  # a file layout: detected by content (its name is a kind of ``sniff``)
    reader: str = "read"  # the module's function that reads it

    def _fn(self, name: str) -> Callable:
        return getattr(importlib.import_module(self.module, __package__), name)

    def detect(self, path: Path) -> bool:
        if self.is_file:
            return sniff(path) == self.name
        return bool(self._fn("detect")(path))

    def read(self, path: Path) -> Tree:
        return self._fn(self.reader)(path)


LAYOUTS: dict[str, Layout] = {
    "prunevis": Layout("prunevis", ".layout_prunevis", "canonical prunevis tree directory (tree.json)"),
    "treeviz": Layout("treeviz", ".treeviz", "TreeViz directory (TrunkCircles/, BranchCircles/, Cylinder/)"),
    "treeqsm": Layout("treeqsm", ".qsm", "TreeQSM cylinder table (.txt, 15 columns)", True),
    "treeqsm-mat": Layout("treeqsm-mat", ".qsm_mat", "TreeQSM MATLAB file (.mat v5/v7, OptQSM or QSM)", True),
    "simpleforest": Layout("simpleforest", ".qsm_csv", "SimpleForest cylinder CSV", True, "read_simpleforest"),
    "archi": Layout("archi", ".qsm_csv", "aRchi cylinder CSV", True, "read_archi"),
    "appleqsm": Layout("appleqsm", ".appleqsm", "AppleQSM JSON (centimetres)", True),
}
ALIASES = {"qsm": "treeqsm"}
NOT_TREES = {"caliper": "a CSV sheet that is no SimpleForest or aRchi QSM (a caliper sheet is ground truth "
                        "for prunevis evaluate, not a tree)",
             "cloud": "a point cloud (reconstruct a tree from it with prunevis reconstruct)"}


def detect_layout(path: Path) -> Layout:
    path = Path(path)
    if not path.exists():
        raise TreeFormatError(path, "no such file or directory")
    if path.is_file():
        kind = sniff(path)
        if kind in LAYOUTS:
            return LAYOUTS[kind]
        if kind in NOT_TREES:
            raise TreeFormatError(path, f"not a tree: this is {NOT_TREES[kind]}")
    for layout in LAYOUTS.values():
        if layout.is_file:
            continue
        try:
            if layout.detect(path):
                return layout
        except ModuleNotFoundError:
            continue
    if path.is_dir() and not any(path.iterdir()):
        raise TreeFormatError(path, "directory is empty")
    raise TreeFormatError(path, "not a tree: expected tree.json (prunevis), TrunkCircles/ + BranchCircles/ "
                          "(TreeViz), a TreeQSM table or .mat, a SimpleForest or aRchi CSV or an AppleQSM JSON")


def load_tree(path: Path | str, layout: str | None = None) -> Tree:
    """Read a tree in any known layout (auto-detected unless ``layout`` names one)."""
    path = Path(path)
    if layout is not None:
        name = ALIASES.get(layout, layout)
        if name not in LAYOUTS:
            raise TreeFormatError(path, f"unknown layout {layout!r} (known: {', '.join(LAYOUTS)})")
        return LAYOUTS[name].read(path)
    return detect_layout(path).read(path)
