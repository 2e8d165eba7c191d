"""``prunevis info DIR [--json FILE|-]``: trunk, LTR and its band, and the measures of every branch."""

from __future__ import annotations

import argparse
import json
import math
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from ..model.tree import Tree
    from ..pruning.measure import TreeMeasures
    from ..pruning.settings import Settings

HELP = "measure a tree (any layout): trunk diameter and TCSA, LTR and its band, per-branch measures"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("tree", help="tree directory (prunevis or TreeViz layout) or QSM file "
                        "(TreeQSM, SimpleForest, aRchi, AppleQSM)")
    parser.add_argument("--json", metavar="FILE|-", help="write the measures as JSON to FILE (- for stdout)")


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
    from ..recon.frame_fit import recorded_frame_fit

    if (fit := recorded_frame_fit(tree.path if tree.path is not None and tree.path.is_dir() else None)) is not None:
        document["frame_fit"] = fit  # how well the model explains the RGB-D frame it came from
    return document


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
    print(f"{'id':>4} {'diameter_cm':>12} {'lcsa_cm2':>9} {'angle_deg':>10} {'ratio':>7} {'union_height_m':>15}")
    for b in doc["branches"]:
        print(f"{b['id']:>4} {b['diameter_cm']:>12.2f} {b['lcsa_cm2']:>9.2f} {b['angle_deg']:>10.1f} "
              f"{b['ratio']:>7.3f} {b['union_height_m']:>15.3f}")
    return 0
