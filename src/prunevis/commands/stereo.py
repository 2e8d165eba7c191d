"""``prunevis stereo``: branch images to frustum modules, a tree directory and an obstacle model.

    prunevis stereo --left L --right R --calib C --out DIR [--sides 12]
    prunevis stereo --color C --depth D --intrinsics I --out DIR
"""

from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path

HELP = "citrus route: stereo or RGB-D branch images to frustum modules, a tree directory and an obstacle model"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    pair = parser.add_argument_group("binocular input (rectified pair, depth by StereoSGBM)")
    pair.add_argument("--left", metavar="PNG", help="left image")
    pair.add_argument("--right", metavar="PNG", help="right image")
    pair.add_argument("--calib", metavar="JSON", help="calibration: fx fy cx cy width height baseline_m")
    rgbd = parser.add_argument_group("RGB-D input")
    rgbd.add_argument("--color", metavar="PNG", help="colour image (an alpha channel is used as the mask)")
    rgbd.add_argument("--depth", metavar="PNG", help="16-bit depth image in millimetres")
    rgbd.add_argument("--intrinsics", metavar="JSON", help="fx fy cx cy width height")
    parser.add_argument("--out", required=True, metavar="DIR", help="tree directory to write (with obstacles/)")
    parser.add_argument("--sides", type=int, default=12, help="sides of each frustum module (default 12)")
    parser.add_argument("--tolerance-px", type=float, default=1.5, help="curve-fitting threshold, pixels")
    parser.add_argument("--min-length-ratio", type=float, default=4.0,
                        help="short-shoot threshold: shoots with length/radius under it are removed")
    parser.add_argument("--depth-range-m", type=float, nargs=2, metavar=("NEAR", "FAR"),
                        help="keep only pixels with a depth in this window (metres)")
    parser.add_argument("--max-disparity-px", type=int, help="StereoSGBM search range (default: calibration's)")
    parser.add_argument("--no-colour-rule", action="store_true", help="do not segment by bark colour")
    parser.add_argument("--arm-path", metavar="TXT",
                        help="also check an arm path: x y z per line, metres, in the output tree's frame")
    parser.add_argument("--arm-radius-cm", type=float, default=0.0, help="arm radius for --arm-path, cm")
    parser.add_argument("--name", help="tree name (default: the output folder's name)")


def run(args: argparse.Namespace) -> int:
    import json

    import numpy as np

    from ..errors import PrunevisError
    from ..model import write_tree_dir
    from ..stereo.camera import CAMERA_TO_ZUP
    from ..stereo.frame_report import frame_line, frame_report
    from ..stereo.obstacle_io import obstacle_files
    from ..stereo.picture import centre_line_picture
    from ..stereo.pipeline import StereoOptions, run_binocular, run_rgbd
    from ..stereo.treebuild import build_tree

    binocular = [args.left, args.right, args.calib]
    rgbd = [args.color, args.depth, args.intrinsics]
    if any(binocular) == any(rgbd) or not (all(binocular) or all(rgbd)):
        raise PrunevisError("give either --left, --right and --calib, or --color, --depth and --intrinsics")
    if args.sides < 3:
        raise PrunevisError(f"--sides must be at least 3, found {args.sides}")
    options = StereoOptions(tolerance_px=args.tolerance_px, min_length_to_radius=args.min_length_ratio,
                            depth_range_m=tuple(args.depth_range_m) if args.depth_range_m else None,
                            max_disparity_px=args.max_disparity_px)
    if args.no_colour_rule:
        options = replace(options, colour=None)
    if all(binocular):
        result, image = run_binocular(Path(args.left), Path(args.right), Path(args.calib), options), args.left
    else:
        result, image = run_rgbd(Path(args.color), Path(args.depth), Path(args.intrinsics), options), args.color
    out = Path(args.out)
    tree, obstacles, mapping = build_tree(result, args.name or out.name, args.sides)
    report = {"image": str(image), **result.report(), "sides": args.sides, "modules": len(obstacles),
              "primary_branches": len(tree.branches), **{k: len(v) for k, v in mapping.items()}}
    c2t = CAMERA_TO_ZUP if result.camera.camera_to_tree is None else np.asarray(result.camera.camera_to_tree)
    report.update(frame_report(result, tree, obstacles, c2t, args.sides))
    extra = {f"obstacles/{k}": v for k, v in obstacle_files(obstacles, args.sides, c2t).items()}
    extra["stereo_report.json"] = (json.dumps(report, indent=1) + "\n").encode()
    extra["centre_line.png"] = centre_line_picture(result)
    write_tree_dir(tree, out, sides=args.sides, extra=extra)
    print(f"{image}: {report['centre_line_px']} centre-line pixels -> {report['key_points']} key points "
          f"({report['reduction_ratio']:.1f}x fewer), {report['segments']} segments, largest deviation "
          f"{report['max_deviation_px']:.2f} px ({report['max_deviation_mm']:.1f} mm in 3D)")
    print(frame_line(report))
    print(f"{len(mapping['detached_pieces'])} pieces detached from the trunk and its branches")
    print(f"{report['pieces']} pieces ({report['junction_px']} junction pixels removed, "
          f"{report['short_shoots_removed']} short shoots): trunk from {report['trunk_pieces']}, "
          f"{len(tree.branches)} primary branches, {report['secondary_pieces']} secondary pieces in the mesh "
          f"of the part they grow from and the obstacle model; {len(obstacles)} modules of {args.sides} sides"
          f" -> {out}")
    if args.arm_path:
        from ..model.textio import read_rows

        path, _ = read_rows(Path(args.arm_path), 3, "arm path point")
        if len(path) == 0:
            raise PrunevisError(f"{args.arm_path}: the arm path has no points")
        hit = obstacles.path_clearance(path, args.arm_radius_cm / 100.0)
        verdict = "HITS a branch" if hit.hit else "is clear"
        print(f"arm path {args.arm_path}: {verdict}; closest approach {hit.clearance_m * 100:.1f} cm on segment "
              f"{hit.segment} (module {hit.module})")
    return 0
