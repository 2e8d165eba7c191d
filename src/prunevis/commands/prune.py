"""``prunevis prune DIR``: choose branches to cut by a rule and write the pruning plan (JSON and/or CSV)."""

from __future__ import annotations

import argparse

HELP = "choose branches to cut (LTR or MLD algorithm and/or ranges) and write the pruning plan"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("tree", help="tree directory (prunevis or TreeViz layout) or QSM table")
    parser.add_argument("--algorithm", choices=["ltr", "mld"], help="severity algorithm for 'LTR after pruning'")
    parser.add_argument("--target", type=float, help="target LTR (default: from the settings, 1.25)")
    parser.add_argument("--diameter", type=float, nargs=2, metavar=("MIN", "MAX"), help="diameter range [cm]")
    parser.add_argument("--angle", type=float, nargs=2, metavar=("MIN", "MAX"),
                        help="branch-to-trunk angle range [deg]")
    parser.add_argument("--ratio", type=float, nargs=2, metavar=("MIN", "MAX"),
                        help="branch-to-trunk diameter ratio range")
    parser.add_argument("--combine", choices=["and", "or"], default="and",
                        help="and: intersection of the criteria given; or: their union (default and)")
    parser.add_argument("--cut-distance", type=float, metavar="CM",
                        help="cut point this far beyond the trunk surface along the branch axis [cm] "
                             "(default: at the branch's first circle)")
    parser.add_argument("--access", action="store_true",
                        help="check that the tool reaches every cut, give each its best approach and put the cuts "
                             "in the order that reaches most of them")
    parser.add_argument("--tool-radius-cm", type=float, metavar="R",
                        help="tool radius for --access [cm] (default: from the settings, 1.5)")
    parser.add_argument("--standoff-cm", type=float, metavar="S",
                        help="length of the tool's path for --access [cm] (default: from the settings, 30)")
    parser.add_argument("--only-reachable", action="store_true",
                        help="the LTR / MLD rule skips branches the tool cannot reach (implies --access)")
    parser.add_argument("--json", metavar="FILE|-", help="write the plan as JSON to FILE (- for stdout)")
    parser.add_argument("--csv", metavar="FILE|-", help="write the cuts as CSV to FILE (- for stdout)")


def run(args: argparse.Namespace) -> int:
    from ..errors import PruningError
    from ..model import load_tree
    from ..model.atomic import write_text_atomic
    from ..pruning.algorithms import max_diameter_mm
    from ..pruning.criteria import Criteria, LtrRule, select_by_criteria
    from ..pruning.measure import measure_tree
    from ..pruning.plan import make_plan, plan_to_csv
    from ..pruning.settings import load_settings
    from .info import write_json_output

    settings = load_settings(getattr(args, "settings", None))
    ranges_given = any(v is not None for v in (args.diameter, args.angle, args.ratio))
    rule = None
    if args.algorithm is not None or args.target is not None or not ranges_given:
        target = settings.target_ltr if args.target is None else args.target
        rule = LtrRule(args.algorithm or "ltr", target, settings.mld)
    criteria = Criteria(diameter_cm=args.diameter, angle_deg=args.angle, ratio=args.ratio, ltr=rule,
                        combine=args.combine)
    cut_distance = None if args.cut_distance is None else args.cut_distance / 100.0
    if cut_distance is not None and not cut_distance >= 0:
        raise PruningError(f"--cut-distance must be >= 0 cm, got {args.cut_distance}")
    tree = load_tree(args.tree)
    if not tree.branches:
        raise PruningError(f"{args.tree}: the tree has no branches to prune")
    measures = measure_tree(tree)
    table = None
    if args.access or args.only_reachable:
        from ..access import access_table, settings_tool

        tool = settings_tool(settings, None if args.tool_radius_cm is None else args.tool_radius_cm / 100.0,
                             None if args.standoff_cm is None else args.standoff_cm / 100.0)
        if args.only_reachable:
            table = access_table(tree, tree.branch_ids, tool, measures=measures,
                                 cut_distance_m=settings.cut_distance_m if cut_distance is None else cut_distance)
    ids = select_by_criteria(measures, criteria, reachable=None if table is None else table.reachable)
    rule_doc = {"kind": "criteria", **criteria.to_dict()}
    if rule is not None and rule.algorithm == "mld":
        rule_doc["ltr"]["max_diameter_mm"] = round(max_diameter_mm(measures.tc, rule.target, rule.coefficients), 4)
    if args.only_reachable:
        rule_doc["only_reachable"] = True
    if args.access or args.only_reachable:
        from ..access import plan_with_access

        plan = plan_with_access(tree, ids, tool, measures=measures, table=table, rule=rule_doc, settings=settings,
                                cut_distance_m=cut_distance)
    else:
        plan = make_plan(tree, ids, measures=measures, rule=rule_doc, settings=settings, cut_distance_m=cut_distance)
    if args.json:
        write_json_output(args.json, plan.to_dict())
    if args.csv:
        if args.csv == "-":
            print(plan_to_csv(plan), end="")
        else:
            from pathlib import Path

            write_text_atomic(Path(args.csv), plan_to_csv(plan))
    if "-" in (args.json, args.csv):
        return 0
    print(f"{tree.name}: LTR {plan.ltr_before:.3f} -> {plan.ltr_after:.3f} ({plan.band_after}); "
          f"{len(plan.cuts)} of {len(tree.branches)} branches to cut")
    for c in plan.cuts:
        x, y, z = c["cut_point_m"]
        line = (f"  branch {c['branch']:>3}: {c['diameter_cm']:.2f} cm, {c['angle_deg']:.1f} deg, ratio "
                f"{c['ratio']:.3f}, cut at ({x:.3f}, {y:.3f}, {z:.3f}) m")
        if "access" in c:
            acc = c["access"]
            line += (f"; {acc['order']}. reachable, clearance {acc['clearance_m'] * 100:.1f} cm" if acc["reachable"]
                     else f"; {acc['order']}. BLOCKED by {', '.join(map(str, acc['blocked_by']))}")
        print(line)
    return 0
