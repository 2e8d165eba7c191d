"""``prunevis view [DIR]``: the window on a tree (the bundled sample by default).

Without a display (or without the window toolkit) it prints the tree's summary instead and, where an
off-screen OpenGL (EGL or OSMesa) works, writes the picture the window would show to ``--picture``.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

HELP = "open the pruning window on a tree (default: the bundled sample); headless summary and picture without a display"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("tree", nargs="?", help="tree directory (default: the bundled sample)")
    # SUPPRESS: with no --settings here, ``prunevis --settings FILE view`` keeps the FILE given before the verb
    parser.add_argument("--settings", default=argparse.SUPPRESS, metavar="FILE",
                        help="pruning settings file (default: settings.json in the user's config folder)")
    parser.add_argument("--picture", default=None, metavar="PNG",
                        help="without a display: where to write the rendered view (default: ./<tree>-view.png)")


def has_display() -> bool:
    if sys.platform in ("win32", "darwin"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def write_picture(tree_path: str, picture: str | None) -> Path | None:
    """Render the tree off-screen as the window's first frame; None (with one line on stderr) when no
    off-screen OpenGL is available."""
    from ..errors import PrunevisError
    from ..model import load_tree

    try:
        from ..render.headless import render_image
    except ModuleNotFoundError:
        return None
    tree = load_tree(tree_path)
    out = Path(picture) if picture else Path.cwd() / f"{tree.name}-view.png"
    try:
        image = render_image(tree)
    except (PrunevisError, OSError, RuntimeError, ImportError) as exc:
        print(f"prunevis view: no off-screen OpenGL for a picture ({exc})", file=sys.stderr)
        return None
    from ..model.atomic import write_bytes_atomic
    from ..model.images import encode_png

    out.parent.mkdir(parents=True, exist_ok=True)
    write_bytes_atomic(out, encode_png(image, compress_level=3))
    return out


def run(args: argparse.Namespace) -> int:
    from ..resources import sample_tree_path

    path = args.tree or str(sample_tree_path())
    settings = getattr(args, "settings", None)
    try:
        from ..app.main import run_window
    except ModuleNotFoundError:  # no window toolkit installed
        window = False
    else:
        window = True
    if window and has_display():
        return int(run_window(path, settings_path=Path(settings) if settings else None))
    print("prunevis view: no display (or no window toolkit): showing the tree's summary instead", file=sys.stderr)
    from . import info

    code = info.run(argparse.Namespace(tree=path, json=None, settings=settings, cloud=None))
    written = write_picture(path, getattr(args, "picture", None))
    if written is not None:
        print(f"picture: {written}")
    return code
