"""``prunevis view [DIR]``: the window on a tree (the bundled sample by default); headless without a display."""

from __future__ import annotations

import argparse
import os
import sys

HELP = "open the pruning window on a tree (default: the bundled sample); headless summary without a display"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("tree", nargs="?", help="tree directory (default: the bundled sample)")


def has_display() -> bool:
    if sys.platform in ("win32", "darwin"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def run(args: argparse.Namespace) -> int:
    from ..resources import sample_tree_path

    path = args.tree or str(sample_tree_path())
    try:
        from ..app.main import run_window  # type: ignore[import-not-found]
    except ModuleNotFoundError:
        run_window = None
    if run_window is not None and has_display():
        return int(run_window(path))
    print("prunevis view: no display (or no window toolkit): showing the tree's summary instead", file=sys.stderr)
    from . import info

    return info.run(argparse.Namespace(tree=path, json=None))
