"""The canonical layout's entry in the layout table."""

from __future__ import annotations

from pathlib import Path

from .tree import Tree
from .treedir import is_tree_dir, read_tree_dir


def detect(path: Path) -> bool:
    return Path(path).is_dir() and is_tree_dir(path)


def read(path: Path) -> Tree:
    return read_tree_dir(path)
