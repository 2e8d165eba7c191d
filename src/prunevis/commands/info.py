"""``prunevis info DIR [--json FILE|-]``: trunk, LTR and its band, and the measures of every branch."""

from __future__ import annotations

import argparse
import json
import math
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from ..model.fit import TreeFit
    from ..model.tree import Tree
    from ..pruning.measure import TreeMeasures
    from ..pruning.settings import Settings

HELP = "measure a tree (any layout): trunk diameter and TCSA, LTR and its band, per-branch measures"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("tree", help="tree directory (prunevis or TreeViz layout) or QSM file "
                        "(TreeQSM, SimpleForest, aRchi, AppleQSM)")
    parser.add_argument("--json", metavar="FILE|-", help="write the measures as JSON to FILE (- for stdout)")
    parser.add_argument("--cloud", metavar="CLOUD", help="measure how well the tree explains this point cloud "
                        "(.las .laz .ply .pcd .xyz .txt, in the tree's frame): share within 1 cm, median "
                        "distance, per-branch support")
    parser.add_argument("--units", choices=["m", "cm", "mm"], default="m", help="units of --cloud (default m)")
    parser.add_argument("--low-support", type=int, default=30, metavar="N",
                        help="with --cloud: a branch with fewer points in its first 10 cm is low-support (30)")


def info_dict(tree: Tree, measures: TreeMeasures, settings: Settings) -> dict:
    """The JSON document of ``info`` (units in the key names)."""
    from ..pruning.measure import ltr

    value = ltr(measures)
    arr = measures.arrays
    branches = [{
        "id": int(arr.ids[i]), "diameter_cm": round(float(arr.diameter[i]) * 100, 4),
        "lcsa_cm2": round(float(arr.lcsa[i]) * 1e4, 4), "angle_deg": round(math.degrees(float(arr.angle[i])), 3),
        "ratio": round(float(arr.ratio[i]), 5), "union_height_m": round(float(arr.union_height[i]), 5),
    } for i in range(len(arr))]
    band = settings.band(value)
    document = {
        "tree": tree.name, "path": None if tree.path is None else str(tree.path),
        "ltr": round(value, 6), "band": band.name, "target_ltr": settings.target_ltr,
        "trunk": {"diameter_cm": round(measures.trunk_diameter_30cm * 100, 4),
                  "tcsa_cm2": round(measures.tcsa * 1e4, 4),
                  "circumference_cm": round(measures.tc * 100, 4)},
        "branches": branches,
    }
    if tree.metadata:
        document["metadata"] = dict(tree.metadata)  # what the source tool itself reported
    if tree.fit is not None:
        document["fit"] = fit_summary(tree.fit)
    from ..recon.frame_fit import recorded_frame_fit

    if (fit := recorded_frame_fit(tree.path if tree.path is not None and tree.path.is_dir() else None)) is not None:
        document["frame_fit"] = fit  # how well the model explains the RGB-D frame it came from
    return document


def fit_summary(fit: TreeFit) -> dict:
    """The fit figures of ``info --json`` (``fit.json``'s content, units in the key names)."""
    from ..model.fit import fit_json

    doc = fit_json(fit)
    return {k: v for k, v in doc.items() if k not in ("format", "version")}


def _fit_lines(tree: Tree) -> list[str]:
    fit = tree.fit
    if fit is None:
        return []
    low = fit.low_support_ids
    return [f"fit: {100 * fit.fraction_within:.1f} % of {fit.points} points within {100 * fit.within_m:g} cm of "
            f"the model, median distance {100 * fit.median_distance_m:.2f} cm; "
            f"{len(low)} low-support branch(es) (< {fit.min_points} points in the first "
            f"{100 * fit.support_length_m:g} cm){': ' + ' '.join(map(str, low)) if low else ''}"]


def with_cloud_fit(tree: Tree, cloud: str, units: str, low_support: int) -> Tree:
    """``tree`` with its fit to the point-cloud file ``cloud`` (read in the tree's frame)."""
    from dataclasses import replace
    from pathlib import Path

    from ..recon.clouds import read_cloud, to_metres_z_up
    from ..recon.config import ReconConfig
    from ..recon.fit_figures import tree_fit

    cfg = ReconConfig()
    points = to_metres_z_up(read_cloud(Path(cloud)), units)
    return replace(tree, fit=tree_fit(points, tree, cfg.fit_within_m, cfg.support_distance_m,
                                      cfg.support_length_m, low_support))


def write_json_output(target: str, document: dict) -> None:
    """Print ``document`` (target "-") or write it atomically to the file ``target``."""
    text = json.dumps(document, indent=2) + "\n"
    if target == "-":
        print(text, end="")
    else:
        from pathlib import Path

        from ..model.atomic import write_text_atomic

        write_text_atomic(Path(target), text)


def run(args: argparse.Namespace) -> int:
    from ..model import load_tree
    from ..pruning.measure import measure_tree
    from ..pruning.settings import load_settings

    settings = load_settings(getattr(args, "settings", None))
    tree = load_tree(args.tree)
    if args.cloud:
        tree = with_cloud_fit(tree, args.cloud, args.units, args.low_support)
    doc = info_dict(tree, measure_tree(tree), settings)
    if args.json:
        write_json_output(args.json, doc)
    if args.json == "-":
        return 0
    trunk = doc["trunk"]
    print(f"{tree.name}: {len(tree.branches)} primary branches; trunk {trunk['diameter_cm']:.2f} cm across "
          f"30 cm above the ground, TCSA {trunk['tcsa_cm2']:.2f} cm2")
    if "frame_fit" in doc:
        from ..recon.frame_fit import frame_fit_line

        print(frame_fit_line(doc["frame_fit"]))
    print(f"LTR {doc['ltr']:.3f}: {doc['band']} (target {settings.target_ltr:g})")
    for line in _fit_lines(tree):
        print(line)
    support = {} if tree.fit is None else tree.fit.branches
    head = f"{'support':>8} {'first_10cm':>10}" if support else ""
    print(f"{'id':>4} {'diameter_cm':>12} {'lcsa_cm2':>9} {'angle_deg':>10} {'ratio':>7} {'union_height_m':>15} {head}")
    for b in doc["branches"]:
        s = support.get(b["id"])
        cells = "" if s is None else f"{s.points:>8} {s.first_points:>10}{'  low support' if s.low else ''}"
        print(f"{b['id']:>4} {b['diameter_cm']:>12.2f} {b['lcsa_cm2']:>9.2f} {b['angle_deg']:>10.1f} "
              f"{b['ratio']:>7.3f} {b['union_height_m']:>15.3f} {cells}".rstrip())
    return 0
