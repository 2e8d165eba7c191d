"""``prunevis reconstruct IN --out TREE_DIR``: depth views or a point cloud to a stacked-circle tree."""

from __future__ import annotations

import argparse
import re
import sys
import time
from pathlib import Path

HELP = "reconstruct a stacked-circle tree from a capture (front/back depth views) or a point cloud"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    # let "--up -y" through: argparse would take "-y" for an option; treat it like a negative number
    if hasattr(parser, "_negative_number_matcher"):
        parser._negative_number_matcher = re.compile(r"^-\d+$|^-\d*\.\d+$|^-[xyz]$")
    parser.add_argument("input", help="capture directory, tree directory holding capture/, or a point-cloud "
                        "file (.ply .pcd .xyz .las) or directory of them")
    parser.add_argument("--out", required=True, metavar="TREE_DIR", help="tree directory to write")
    parser.add_argument("--units", choices=["m", "cm", "mm"], default=None,
                        help="units of a point-cloud file (default: chosen from its extent, with a warning)")
    parser.add_argument("--up", default=None, choices=["+x", "-x", "+y", "-y", "+z", "-z"],
                        help="axis of a point-cloud file that points up (the DATR cloud: -y; default: found "
                        "from the trunk, with a warning)")
    parser.add_argument("--save-intermediate", action="store_true",
                        help="also write intermediate/*.ply (levelled views, skeletons, merged cloud, parts)")
    parser.add_argument("--seed", type=int, default=0, help="seed of every random choice (default 0)")
    parser.add_argument("--merge", choices=["auto", "poses", "skeleton"], default="auto",
                        help="initial alignment of the views: poses when all have pose.json (auto), or the "
                        "skeleton features")
    frame = parser.add_argument_group("the RGB-D frame a camera-frame cloud came from: a cloud file is then fitted "
                                      "as seen from one side, and the figures say how well the model explains "
                                      "the frame (docs/reconstruction.md)")
    frame.add_argument("--color", metavar="PNG", help="colour image with the tree mask in its alpha channel")
    frame.add_argument("--depth", metavar="PNG", help="16-bit depth image in millimetres")
    frame.add_argument("--intrinsics", metavar="JSON", help="fx fy cx cy width height")
    frame.add_argument("--no-frame", action="store_true",
                       help="do not look for the frame beside a cloud file NAME_points.EXT (NAME_color.png, "
                       "NAME_depth_mm.png, NAME_intrinsics.json: found and used by default, with a note)")
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                        help="override a parameter of the config (docs/reconstruction.md), repeatable")


def _overrides(items: list[str]) -> dict[str, object]:
    from ..errors import PrunevisError
    from ..recon.config import ReconConfig

    types = {k: type(v) for k, v in ReconConfig().as_dict().items()}
    out: dict[str, object] = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or name not in types:
            raise PrunevisError(f"--set {item!r}: expected NAME=VALUE with a known parameter name")
        try:
            out[name] = types[name](value)
        except ValueError:
            raise PrunevisError(f"--set {item!r}: {value!r} is not a {types[name].__name__}") from None
    return out


FRAME_FILES = (("color", "color.png"), ("depth", "depth_mm.png"), ("intrinsics", "intrinsics.json"))


def frame_beside(cloud: Path) -> dict[str, Path] | None:
    """The RGB-D frame files beside a camera-frame cloud ``NAME_points.EXT`` (``NAME_color.png``,
    ``NAME_depth_mm.png``, ``NAME_intrinsics.json``, as the DATR frames are laid out), or None unless
    all three are there."""
    stem = cloud.stem
    if not cloud.is_file() or not stem.endswith("points"):
        return None
    prefix = stem[: -len("points")]
    found = {key: cloud.with_name(prefix + name) for key, name in FRAME_FILES}
    return found if all(p.is_file() for p in found.values()) else None


def _read_frame(args: argparse.Namespace) -> tuple:
    """(camera, mask (h, w) bool, depth (h, w) metres) of --intrinsics, --color's alpha and --depth."""
    from pathlib import Path

    from ..errors import PrunevisError
    from ..stereo.camera import check_size, read_alpha, read_camera, read_depth_mm

    if not (args.color and args.depth and args.intrinsics):
        raise PrunevisError("give all of --color, --depth and --intrinsics for the frame figures")
    camera = read_camera(Path(args.intrinsics))
    mask = read_alpha(Path(args.color))
    if mask is None:
        raise PrunevisError(f"{args.color}: no alpha channel: the tree mask is read from it")
    depth = read_depth_mm(Path(args.depth))
    check_size(camera, mask.shape, Path(args.color))
    check_size(camera, depth.shape, Path(args.depth))
    return camera, mask, depth


def _frame_fit(frame: tuple, tree: object, sensor_to_tree: list) -> dict:
    """The frame figures (recon.frame_fit) of ``tree`` against the frame's mask and depth."""
    import numpy as np

    from ..recon.frame_fit import frame_figures, tree_parts

    camera, mask, depth = frame
    fig = frame_figures(tree_parts(tree), np.asarray(sensor_to_tree), camera, mask, depth)  # type: ignore[arg-type]
    return fig.as_dict()


def run(args: argparse.Namespace) -> int:
    from ..recon.config import ReconConfig
    from ..recon.pipeline import reconstruct
    from ..recon.single_view import plausibility
    from ..recon.writer import write_reconstruction

    cfg = ReconConfig(seed=args.seed, merge_initial=args.merge).replace(**_overrides(args.set))
    start = time.perf_counter()

    def progress(i: int, n: int, stage: str) -> None:
        print(f"reconstruct: [{i}/{n}] {stage} ({time.perf_counter() - start:.1f} s)", file=sys.stderr, flush=True)

    given = args.color or args.depth or args.intrinsics
    beside = None if given or args.no_frame else frame_beside(Path(args.input))
    if beside is not None:
        for key, path in beside.items():
            setattr(args, key, str(path))
        print(f"reconstruct: note: using the frame beside the cloud ({', '.join(p.name for p in beside.values())}); "
              "--no-frame fits the cloud alone", file=sys.stderr)
    frame = _read_frame(args) if given or beside is not None else None
    if frame is not None and Path(args.input).is_file():  # one camera view: the one-sided fit
        from ..errors import PrunevisError
        from ..recon.single_view import reconstruct_frame

        if args.set:
            raise PrunevisError("--set tunes the cloud pipeline; the one-sided fit of a cloud file with its frame "
                                "(--color, --depth, --intrinsics) takes none of its parameters")

        result = reconstruct_frame(Path(args.input), frame[0], frame[1], args.units, args.up)
    else:
        result = reconstruct(args.input, cfg, args.units, args.up, progress)
    if frame is not None:
        t = time.perf_counter()
        result.provenance["frame_fit"] = _frame_fit(frame, result.tree, result.provenance["sensor_to_tree"])
        result.provenance["timings_s"]["frame_fit"] = time.perf_counter() - t
        result.provenance["plausibility"] = plausibility(result.tree)
    prov = result.provenance
    for key, value in prov.get("chosen", {}).items():
        print(f"reconstruct: warning: no --{key} given; chose {value} "
              f"({'from the extent' if key == 'units' else 'from the trunk, as a direction in the file'})",
              file=sys.stderr)
    write_reconstruction(result, args.out, args.save_intermediate)
    for m in prov["merge"]:
        print(f"merge {m['view']}: initial {m['initial']}, residual {100 * m['residual_m']:.2f} cm, "
              f"overlap {100 * m['overlap']:.0f}%")
    tree = result.tree
    print(f"{args.out}: trunk of {len(tree.trunk.circles)} circles "
          f"({200 * tree.trunk.circles.radii[0]:.2f} cm at the base), {len(tree.branches)} primary branches "
          f"in {time.perf_counter() - start:.1f} s")
    if "frame_fit" in prov:
        from ..recon.frame_fit import frame_fit_line
        from ..recon.single_view import plausibility_line

        print(frame_fit_line(prov["frame_fit"]))
        print(plausibility_line(prov["plausibility"]))
    if "single_view" in prov:
        sv = prov["single_view"]
        print(f"one-sided fit: {sv['with_cloud_section']} of {sv['key_points']} key points with cloud points across "
              f"the branch ({sv['with_arc']} with an arc), {sv['secondary_pieces']} secondary pieces in the mesh of "
              f"the part they grow from, {sv['detached_pieces']} detached from the trunk and its branches")
    for b in tree.branches:
        print(f"  branch {b.id}: diameter {100 * b.diameter:.2f} cm, {len(b.circles)} circles")
    return 0
