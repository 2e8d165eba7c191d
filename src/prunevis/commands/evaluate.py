"""``prunevis evaluate RECON TRUTH``: accuracy of a reconstruction against the truth (JSON and a report)."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

HELP = ("measure a reconstructed tree against the truth (a tree of any layout or a caliper CSV): branches "
        "found, diameter/angle/union errors, LTR and agreement of pruning decisions")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("recon", help="the reconstructed tree (prunevis or TreeViz directory, or a QSM table)")
    parser.add_argument("truth", help="the true tree (any layout; its truth.json wins where present) or a "
                        "caliper CSV (diameters bottom to top, optional union heights)")
    parser.add_argument("--report", metavar="DIR", help="write report.md with plots and an overlay picture")
    parser.add_argument("--json", metavar="FILE", help="write the figures as JSON to FILE ('-': stdout)")
    parser.add_argument("--target-ltr", type=float, default=None,
                        help="target LTR of the pruning decisions (default: the settings' target, 1.25)")
    parser.add_argument("--align", choices=("none", "trunk"), default="none",
                        help="'trunk': translate RECON so its trunk base lies on TRUTH's (trees made in "
                        "different frames; no rotation). Default: none, the trees share a frame")
    parser.add_argument("--gate-cm", type=float, default=10.0,
                        help="largest union distance of a match, cm (default 10)")
    parser.add_argument("--max-angle-deg", type=float, default=60.0,
                        help="largest direction difference of a match, degrees (default 60)")


def _summary_lines(summary: dict) -> list[str]:
    def f(key: str, unit: str = "", fmt: str = "{:.2f}") -> str:
        value = summary.get(key)
        return "n/a" if value is None else fmt.format(value) + unit

    return [
        f"{summary['recon']} vs {summary['truth']} (matched by {summary['matching']})",
        f"  branches: {summary['branches_true']} true, {summary['branches_recon']} reconstructed, "
        f"{summary['branches_matched']} matched (recall {f('recall')}, precision {f('precision')})",
        f"  diameter |error| median {f('diameter_abs_err_mm_median', ' mm')}; within 5 mm (>= 1 cm): "
        f"{f('within_5mm_fraction', '', '{:.1%}')}",
        f"  angle |error| median {f('angle_abs_err_deg_median', ' deg')}; union height |error| median "
        f"{f('union_height_abs_err_mm_median', ' mm')}",
        f"  trunk diameter at 30 cm: {f('trunk_diameter_recon_mm', ' mm')} vs {f('trunk_diameter_true_mm', ' mm')}"
        f" (error {f('trunk_diameter_err_mm', ' mm')})",
        f"  LTR {f('ltr_recon')} vs {f('ltr_true')} (relative error {f('ltr_rel_err', '', '{:+.1%}')}); cut "
        f"agreement LTR {f('cut_agreement_ltr')}, MLD {f('cut_agreement_mld')}",
    ]


def run(args: argparse.Namespace) -> int:
    from ..errors import PrunevisError
    from ..evaluate.caliper import CaliperTruth, is_caliper_csv, read_caliper_csv
    from ..evaluate.metrics import evaluate
    from ..model import load_tree
    from ..pruning.settings import load_settings

    for name in ("gate_cm", "max_angle_deg"):
        value = getattr(args, name)
        if not (math.isfinite(value) and value > 0):
            raise PrunevisError(f"--{name.replace('_', '-')} must be a positive number, got {value}")
    settings = load_settings(getattr(args, "settings", None))
    target = settings.target_ltr if args.target_ltr is None else args.target_ltr
    recon = load_tree(args.recon)
    truth = read_caliper_csv(args.truth) if is_caliper_csv(Path(args.truth)) else load_tree(args.truth)
    if args.align == "trunk" and not isinstance(truth, CaliperTruth):
        from ..evaluate.align import align_by_trunk_base

        recon = align_by_trunk_base(recon, truth)
    result = evaluate(recon, truth, target, settings.mld, args.gate_cm / 100.0, math.radians(args.max_angle_deg))
    to_stdout = args.json == "-"
    if not to_stdout:
        print("\n".join(_summary_lines(result.summary)))
    if args.report:
        from ..evaluate.report import write_report

        path = write_report(result, Path(args.report))
        print(f"report: {path}", file=sys.stderr if to_stdout else sys.stdout)
    if args.json:
        text = json.dumps(result.summary, indent=1)
        if to_stdout:
            print(text)
        else:
            from ..model.atomic import write_text_atomic

            write_text_atomic(Path(args.json), text + "\n")
    return 0
