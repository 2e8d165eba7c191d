"""``prunevis evaluate RECON REF [REF ...]``: accuracy of a reconstruction against the truth, or against
several references at once and how far those agree (JSON and a report)."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

HELP = ("measure a reconstructed tree against the truth (a tree of any layout or a caliper CSV), or against "
        "several references and their spread: branches found, diameter/angle/union errors, LTR and agreement "
        "of pruning decisions")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("recon", help="the reconstructed tree (prunevis or TreeViz directory, or a QSM table)")
    parser.add_argument("references", nargs="+", metavar="REF",
                        help="the true tree (any layout; its truth.json wins where present) or a caliper CSV "
                        "(diameters bottom to top, optional union heights); several: each is evaluated and "
                        "the references are compared with each other (the first is the anchor)")
    parser.add_argument("--report", metavar="DIR", help="write report.md with plots and an overlay picture")
    parser.add_argument("--json", metavar="FILE", help="write the figures as JSON to FILE ('-': stdout)")
    parser.add_argument("--target-ltr", type=float, default=None,
                        help="target LTR of the pruning decisions (default: the settings' target, 1.25)")
    parser.add_argument("--align", choices=("none", "trunk"), default="none",
                        help="'trunk': translate RECON so its trunk base lies on each REF's, and each REF onto "
                        "the first's (trees made in different frames; no rotation). Default: none, the trees "
                        "share a frame")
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


def _table_lines(summaries: list[dict]) -> list[str]:
    """One row per reference: the figures of ``_summary_lines`` in columns."""
    cols = (("true", "branches_true", "{}"), ("recon", "branches_recon", "{}"), ("match", "branches_matched", "{}"),
            ("recall", "recall", "{:.2f}"), ("prec.", "precision", "{:.2f}"),
            ("|dD| mm", "diameter_abs_err_mm_median", "{:.2f}"), ("<=5mm", "within_5mm_fraction", "{:.0%}"),
            ("|dA| deg", "angle_abs_err_deg_median", "{:.1f}"), ("trunk dD mm", "trunk_diameter_err_mm", "{:+.1f}"),
            ("LTR err", "ltr_rel_err", "{:+.1%}"), ("cuts LTR", "cut_agreement_ltr", "{:.2f}"),
            ("cuts MLD", "cut_agreement_mld", "{:.2f}"))
    names = [f"{k + 1}. {s['truth']}" for k, s in enumerate(summaries)]
    cells = [["n/a" if s.get(key) is None else fmt.format(s[key]) for _, key, fmt in cols] for s in summaries]
    widths = [max(len(h), *(len(c[j]) for c in cells)) for j, (h, _, _) in enumerate(cols)]
    first = max(len("reference"), *(len(n) for n in names))
    lines = ["  " + "reference".ljust(first) + "  " + "  ".join(h.rjust(w) for (h, _, _), w in zip(cols, widths))]
    lines += ["  " + n.ljust(first) + "  " + "  ".join(c.rjust(w) for c, w in zip(row, widths))
              for n, row in zip(names, cells)]
    return lines


def _spread_lines(spread: dict) -> list[str]:
    def stats(doc: dict, fmt: str, unit: str = "", spread_fmt: str | None = None) -> str:
        values = ", ".join("n/a" if v is None else fmt.format(v) for v in doc["values"])
        if doc["n"] < 2:
            return values + unit
        wide = spread_fmt or fmt
        return (f"{values}{unit} (mean {wide.format(doc['mean'])}, range {fmt.format(doc['min'])}-"
                f"{fmt.format(doc['max'])}, std {wide.format(doc['std'])})")

    def opt(value: float | None) -> str:
        return "n/a" if value is None else f"{value:.1f} mm"

    shared = spread["shared_by_pair"]
    pairs = [f"{i + 1}-{j + 1} {shared[i][j]}" for i in range(len(shared)) for j in range(i + 1, len(shared))]
    return [
        f"the references against each other (matched by {spread['matching']}, anchor {spread['anchor']}):",
        f"  primary branches: {stats(spread['branches'], '{:.0f}', '', '{:.1f}')}",
        f"  trunk diameter at 30 cm: {stats(spread['trunk_diameter_30cm_mm'], '{:.1f}', ' mm')}",
        f"  LTR: {stats(spread['ltr'], '{:.3f}')}",
        f"  {spread['groups_total']} distinct primaries, {spread['groups_shared']} in two or more references, "
        f"{spread['groups_in_all']} in all; their diameters differ by {opt(spread['diameter_range_mm_median'])}"
        f" (median range; std {opt(spread['diameter_std_mm_median'])}, widest range "
        f"{opt(spread['diameter_range_mm_max'])})",
        "  shared primaries by pair: " + ", ".join(pairs),
    ]


def run(args: argparse.Namespace) -> int:
    from ..errors import PrunevisError
    from ..evaluate.multi import evaluate_many, read_reference
    from ..model import load_tree
    from ..pruning.settings import load_settings

    for name in ("gate_cm", "max_angle_deg"):
        value = getattr(args, name)
        if not (math.isfinite(value) and value > 0):
            raise PrunevisError(f"--{name.replace('_', '-')} must be a positive number, got {value}")
    settings = load_settings(getattr(args, "settings", None))
    target = settings.target_ltr if args.target_ltr is None else args.target_ltr
    recon = load_tree(args.recon)
    references = [read_reference(path) for path in args.references]
    multi = evaluate_many(recon, references, target, settings.mld, args.gate_cm / 100.0,
                          math.radians(args.max_angle_deg), align=args.align == "trunk")
    single = len(references) == 1
    document = multi.evaluations[0].summary if single else multi.document
    to_stdout = args.json == "-"
    if not to_stdout:
        if single:
            print("\n".join(_summary_lines(document)))
        else:
            print(f"{recon.name} against {len(references)} references:")
            print("\n".join(_table_lines(document["references"]) + _spread_lines(document["spread"])))
    if args.report:
        from ..evaluate.report import write_report
        from ..evaluate.report_multi import write_multi_report

        path = write_report(multi.evaluations[0], Path(args.report)) if single else \
            write_multi_report(multi, Path(args.report))
        print(f"report: {path}", file=sys.stderr if to_stdout else sys.stdout)
    if args.json:
        text = json.dumps(document, indent=1)
        if to_stdout:
            print(text)
        else:
            from ..model.atomic import write_text_atomic

            write_text_atomic(Path(args.json), text + "\n")
    return 0
