"""``prunevis render DIR --out shot.png``: the picture a user would see, rendered off-screen (EGL or OSMesa).

Also ``--turntable N``: N frames all round the tree into a folder of PNGs, or one .gif/.mp4 (imageio).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..errors import PrunevisError

HELP = "render a tree to a PNG off-screen (or a turntable of frames / GIF / MP4), as the window shows it"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("tree", help="tree directory (prunevis or TreeViz layout) or QSM table")
    parser.add_argument("--out", required=True, help="output .png; with --turntable a folder, .gif or .mp4")
    parser.add_argument("--size", default="1280x800", help="image size WIDTHxHEIGHT in pixels (default 1280x800)")
    parser.add_argument("--azimuth", type=float, default=None, metavar="DEG",
                        help="camera azimuth in degrees, counter-clockwise from +x (default -90: from -y)")
    parser.add_argument("--elevation", type=float, default=None, metavar="DEG",
                        help="camera elevation above the horizon in degrees (default 15)")
    parser.add_argument("--highlight-rank", action="store_true", help="contour branches by diameter rank")
    parser.add_argument("--select", default="", metavar="IDS", help="comma-separated branch ids; the last is current")
    parser.add_argument("--cut", default="", metavar="IDS", help="comma-separated branch ids to hide as cut")
    parser.add_argument("--analyze", action="store_true", help="draw only the selected branches")
    parser.add_argument("--no-shadow", action="store_true", help="no shadow on the ground")
    parser.add_argument("--show-ids", action="store_true", help="label each drawn branch with its id")
    parser.add_argument("--access", action="store_true",
                        help="mark each checked cut (the --select ids, else the LTR cuts) by tool access and draw "
                             "the current cut's tool along its path")
    parser.add_argument("--turntable", type=int, default=0, metavar="N",
                        help="N frames all round the tree, starting at --azimuth")
    parser.add_argument("--fps", type=float, default=12.0, help="frames per second of a turntable GIF/MP4")
    parser.add_argument("--backend", choices=("auto", "egl", "osmesa"), default="auto",
                        help="headless OpenGL: Mesa EGL surfaceless, OSMesa, or the first that works (default)")


def parse_size(text: str) -> tuple[int, int]:
    """'1280x800' -> (1280, 800); PrunevisError when it is not two positive integers."""
    parts = text.lower().split("x")
    try:
        w, h = (int(p) for p in parts)
    except ValueError:
        raise PrunevisError(f"--size {text!r}: expected WIDTHxHEIGHT, e.g. 1280x800") from None
    if not (0 < w <= 8192 and 0 < h <= 8192):
        raise PrunevisError(f"--size {text!r}: width and height must be 1..8192 pixels")
    return w, h


def parse_ids(text: str, known: list[int], option: str) -> tuple[int, ...]:
    """'3,5' -> (3, 5), checked against the tree's branch ids."""
    if not text.strip():
        return ()
    try:
        ids = tuple(int(t) for t in text.split(",") if t.strip())
    except ValueError:
        raise PrunevisError(f"{option} {text!r}: expected comma-separated branch ids") from None
    unknown = sorted(set(ids) - set(known))
    if unknown:
        raise PrunevisError(f"{option}: no branch {', '.join(map(str, unknown))} (the tree has {known})")
    return ids


def _draw_access(image, tree, camera, selected: tuple[int, ...], cut: frozenset, settings_path):  # type: ignore[no-untyped-def]
    """The picture with the access marks of the selected cuts (else the LTR rule's at the settings target)."""
    from ..access import plan_with_access, settings_tool
    from ..pruning.algorithms import ltr_algorithm
    from ..pruning.measure import measure_tree
    from ..pruning.settings import load_settings
    from ..render.access_marks import draw_access

    settings = load_settings(settings_path)
    measures = measure_tree(tree)
    ids = list(selected) or ltr_algorithm(measures, settings.target_ltr, sorted(cut))
    tool = settings_tool(settings)
    plan = plan_with_access(tree, ids, tool, measures=measures, settings=settings, base_cut_ids=sorted(cut))
    return draw_access(image, camera, plan.cuts, plan.tool, selected[-1] if selected else None)


def run(args: argparse.Namespace) -> int:
    size = parse_size(args.size)
    if args.turntable < 0:
        raise PrunevisError("--turntable N: N must be positive")
    out = Path(args.out)
    if not args.turntable and out.suffix.lower() != ".png":
        raise PrunevisError(f"--out {out}: a single picture is written as .png")
    if args.turntable and out.suffix.lower() in (".png", ".jpg", ".jpeg"):
        raise PrunevisError(f"--out {out}: a turntable goes to a folder, a .gif or an .mp4")
    # PyOpenGL fixes its platform at import: choose it before anything imports OpenGL
    from ..render.headless import prepare_platform

    prepare_platform(args.backend)
    from ..model import load_tree
    from ..render.state import ViewState

    tree = load_tree(args.tree)
    selected = parse_ids(args.select, tree.branch_ids, "--select")
    state = ViewState(selected=selected, current=selected[-1] if selected else None,
                      cut=frozenset(parse_ids(args.cut, tree.branch_ids, "--cut")), analyze=args.analyze,
                      highlight_rank=args.highlight_rank, shadow=not args.no_shadow, show_ids=args.show_ids)
    if args.turntable:
        from ..render.turntable import write_turntable

        paths = write_turntable(tree, out, args.turntable, size, state, args.elevation, args.fps, args.backend,
                                args.azimuth)
        print(f"{out}: {args.turntable} frames ({len(paths)} file{'s' if len(paths) != 1 else ''})")
        return 0
    from ..model.atomic import write_bytes_atomic
    from ..model.images import encode_png
    from ..render.camera import default_camera
    from ..render.headless import render_image

    camera = default_camera(tree, args.azimuth, args.elevation, size[0] / size[1])
    image = render_image(tree, camera, state, size, args.backend)
    if state.show_ids:
        from ..render.labels import draw_labels

        image = draw_labels(image, tree, camera, state)
    if args.access:
        image = _draw_access(image, tree, camera, selected, state.cut, getattr(args, "settings", None))
    out.parent.mkdir(parents=True, exist_ok=True)
    write_bytes_atomic(out, encode_png(image, compress_level=3))
    print(f"{out}: {size[0]}x{size[1]} ({tree.name}, {len(tree.branches)} branches)", file=sys.stdout)
    return 0
