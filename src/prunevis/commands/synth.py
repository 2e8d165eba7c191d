"""``prunevis synth OUT --seed N``: a synthetic dormant tree with exact ground truth, and optional
simulated sensor data (Kinect v2 depth capture, stereo pair, turntable photos).
``prunevis synth OUT --from TREE --seed N``: the same for a tree that prunevis reads (a real tree's shape)."""

from __future__ import annotations

import argparse
import importlib
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING

from ..errors import PrunevisError

if TYPE_CHECKING:
    from ..model.tree import Tree

HELP = ("generate a synthetic tall-spindle apple tree with ground truth (and optional simulated captures), "
        "or scan a tree that prunevis reads (--from)")

NOISE_LEVELS = ("default", "hard", "harder")
EXTRAS = {  # flag -> (module, function, what it is)
    "capture": ("prunevis.synth.kinect", "write_capture", "the Kinect v2 capture simulator"),
    "stereo": ("prunevis.synth.stereo_pair", "write_stereo_pair", "the stereo pair simulator"),
    "photos": ("prunevis.synth.photos", "write_turntable_photos", "the turntable photo renderer"),
}


def _views(text: str) -> list[str]:
    views = [v.strip() for v in text.split(",") if v.strip()]
    if not views:
        raise argparse.ArgumentTypeError("give at least one view, e.g. front,back")
    return views


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {value}")
    return value


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("out", help="tree directory to write (replaced atomically if it exists)")
    parser.add_argument("--seed", type=int, required=True,
                        help="random seed (same seed, same tree; with --from, same sensor noise)")
    parser.add_argument("--from", dest="from_tree", metavar="TREE",
                        help="scan this tree (any layout prunevis reads) instead of generating one; "
                             "writes the capture (front,back unless --views)")
    parser.add_argument("--branches", type=int, metavar="K", help="number of primary branches (default 10-40)")
    parser.add_argument("--height", type=float, metavar="M", help="tree height in metres (default 1.5-3.0)")
    parser.add_argument("--sides", type=int, default=16, help="sides of each mesh ring (default 16)")
    parser.add_argument("--no-shoots", action="store_true", help="no thin secondary shoots on the branches")
    parser.add_argument("--name", help="tree name (default synth-SEED)")
    cap = parser.add_argument_group("simulated capture (any of these writes OUT/capture)")
    cap.add_argument("--views", type=_views, metavar="LIST", help="Kinect views, comma-separated (default front,back)")
    cap.add_argument("--fusion", type=_positive_int, metavar="N",
                     help="depth frames fused per view (default: one frame)")
    cap.add_argument("--fusion-method", choices=("points", "tsdf"),
                     help="how fused frames are merged: points (averaged returns, default) or tsdf (KinectFusion)")
    cap.add_argument("--noise", choices=NOISE_LEVELS, help="depth noise level (default 'default')")
    parser.add_argument("--stereo", action="store_true", help="also write a simulated stereo pair to OUT/stereo")
    parser.add_argument("--photos", type=_positive_int, metavar="N", help="also render N turntable photos")


def _extra(key: str) -> Callable[..., object]:
    """The writer of one optional part, or PrunevisError (one line) where it is not installed."""
    module_name, func_name, what = EXTRAS[key]
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        if exc.name == module_name:
            raise PrunevisError(f"{what} ({module_name}) is not available in this installation") from None
        raise PrunevisError(f"{what} ({module_name}) needs {exc.name!r}, which is not installed") from None
    func = getattr(module, func_name, None)
    if func is None:
        raise PrunevisError(f"{what} ({module_name}.{func_name}) is not available in this installation")
    return func


def _real_shape(path: str, sides: int, name: str | None) -> Tree:
    """The tree at ``path`` placed before the simulated sensors, with its engine truth; one-line errors
    for trees that cannot be read or do not fit the sensor's view."""
    from ..model import load_tree
    from ..synth.from_tree import check_in_view, scene_tree

    tree = scene_tree(load_tree(path), sides, name, f"prunevis synth --from {path} --sides {sides}")
    check_in_view(replace(tree, path=Path(path)))
    return tree


def run(args: argparse.Namespace) -> int:
    from ..model import write_tree_dir
    from ..synth.tree import generate_tree

    shaping = [flag for flag, on in (("--branches", args.branches is not None), ("--height", args.height is not None),
                                     ("--no-shoots", args.no_shoots)) if on]
    if args.from_tree is not None and shaping:
        raise PrunevisError(f"{' and '.join(shaping)} cannot be used with --from: {args.from_tree} is scanned "
                            "as it is")
    want_capture = args.from_tree is not None or any(
        v is not None for v in (args.views, args.fusion, args.noise, args.fusion_method))
    if args.fusion_method is not None and (args.fusion or 1) < 2:
        raise PrunevisError(f"--fusion-method {args.fusion_method} needs --fusion N with N >= 2 frames to fuse")
    wanted = [k for k, on in (("capture", want_capture), ("stereo", args.stereo), ("photos", args.photos))
              if on]
    writers = {k: _extra(k) for k in wanted}  # fail before writing anything if a part is missing
    out = Path(args.out)
    if out.exists() and not (out.is_dir() and ((out / "tree.json").is_file() or not any(out.iterdir()))):
        raise PrunevisError(f"{out}: exists and is not a tree directory; refusing to replace it")
    if args.from_tree is None:
        tree = generate_tree(args.seed, args.branches, args.height, not args.no_shoots, args.sides, args.name)
    else:
        tree = _real_shape(args.from_tree, args.sides, args.name)
    write_tree_dir(tree, out, sides=args.sides)
    tree = replace(tree, path=out)
    truth = tree.truth
    assert truth is not None and truth.trunk_diameter_30cm is not None
    print(f"{out}: {tree.name}, {len(tree.branches)} branches, trunk {truth.trunk_diameter_30cm * 100:.2f} cm "
          f"at 30 cm, height {tree.trunk.circles.centers[-1, 2]:.2f} m")
    if "capture" in writers:
        options = {k: v for k, v in (("fusion", args.fusion), ("fusion_method", args.fusion_method))
                   if v is not None}  # else the simulator's defaults
        writers["capture"](tree, out / "capture", views=args.views or ["front", "back"],
                           noise=args.noise or "default", seed=args.seed, **options)
        print(f"{out / 'capture'}: simulated capture")
    if "stereo" in writers:
        writers["stereo"](tree, out / "stereo", seed=args.seed)
        print(f"{out / 'stereo'}: simulated stereo pair")
    if "photos" in writers:
        writers["photos"](tree, out, n=args.photos)
        print(f"{out}: {args.photos} turntable photos")
    return 0
