"""``prunevis training``: score a trainee's cuts, summarise a class's records, make and check exercises."""

from __future__ import annotations

import argparse

HELP = "training: score cuts against a reference, class summary of records, exercises"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="training_command", metavar="COMMAND", required=True)
    summary = sub.add_parser("summary", help="class summary over the training records under DIR",
                             description="class summary over the training records (*.json) under DIR")
    summary.add_argument("dir", help="folder of training records (searched recursively)")
    summary.add_argument("--csv", metavar="FILE", help="write one row per session as CSV (- for stdout)")
    summary.add_argument("--plot", metavar="FILE", help="write a plot of the scores (PNG, SVG or PDF)")
    summary.set_defaults(_training=_summary)

    score = sub.add_parser("score", help="score cuts on a tree against a reference",
                           description="score a trainee's cuts on a tree against a reference (LTR, MLD or a plan)")
    score.add_argument("tree", help="tree directory (prunevis or TreeViz layout) or QSM table")
    score.add_argument("--cuts", required=True, metavar="IDS",
                       help="branch ids the trainee cut, in order, comma-separated (\"\" for none)")
    score.add_argument("--reference", default="ltr", metavar="ltr|mld|PLAN.json",
                       help="the LTR algorithm, the MLD rule, or an expert's plan file (default ltr)")
    score.add_argument("--target", type=float, help="target LTR (default: the plan's, else the settings', 1.25)")
    score.add_argument("--json", metavar="FILE|-", help="write the score as JSON")
    score.add_argument("--trainee", help="trainee name (with --record)")
    score.add_argument("--record", metavar="DIR|FILE", help="write a training record (needs --trainee)")
    score.set_defaults(_training=_score)

    make = sub.add_parser("make-exercise", help="write an exercise.json listing trees with a reference each",
                          description="write an exercise (exercise.json) listing trees, each with a reference")
    make.add_argument("out", help="exercise folder (created) or .json file")
    make.add_argument("trees", nargs="+", help="tree directories or files, in the order to play them")
    make.add_argument("--reference", default="ltr", metavar="ltr|mld|PLAN.json",
                      help="reference of every tree (default ltr); edit the file for one per tree")
    make.add_argument("--target", type=float, help="target LTR of the LTR/MLD references")
    make.add_argument("--title", help="title shown to the trainee (default: the folder's name)")
    make.set_defaults(_training=_make_exercise)

    show = sub.add_parser("show-exercise", help="check an exercise and list its trees and reference cuts",
                          description="check an exercise: every tree loads and every reference fits it")
    show.add_argument("exercise", help="exercise folder or exercise.json")
    show.set_defaults(_training=_show_exercise)


def run(args: argparse.Namespace) -> int:
    return int(args._training(args))


def _settings(args: argparse.Namespace):  # noqa: ANN202
    from ..pruning.settings import load_settings

    return load_settings(getattr(args, "settings", None))


def parse_ids(text: str) -> list[int]:
    """``"3, 5 7"`` -> [3, 5, 7] (commas or spaces); PrunevisError on anything else."""
    from ..errors import PrunevisError

    words = text.replace(",", " ").split()
    try:
        return [int(w) for w in words]
    except ValueError:
        raise PrunevisError(f"--cuts: branch ids must be whole numbers, got {text!r}") from None


def _summary(args: argparse.Namespace) -> int:
    from pathlib import Path

    from ..training.summary import (
        find_records,
        plot_summary,
        record_row,
        rows_to_csv,
        summarize,
        summary_text,
        write_summary_csv,
    )

    found = find_records(Path(args.dir))
    records = [r for _, r in found]
    rows = [record_row(r, p) for p, r in found]
    if args.csv == "-":
        print(rows_to_csv(rows), end="")
    elif args.csv:
        write_summary_csv(rows, Path(args.csv))
    if args.plot:
        plot_summary(records, Path(args.plot))
    if args.csv == "-":
        return 0
    print(f"{len(records)} training record(s) in {args.dir}")
    if records:
        print(summary_text(summarize(records)))
    for label, value in (("CSV", args.csv), ("plot", args.plot)):
        if value:
            print(f"{label}: {value}")
    return 0


def _score(args: argparse.Namespace) -> int:
    from pathlib import Path

    from ..errors import PrunevisError
    from ..model import load_tree
    from ..pruning.measure import measure_tree
    from ..training.records import make_record, write_record
    from ..training.score import ReferenceSpec, reference_cuts, score_cuts
    from .info import write_json_output

    if args.record and not (args.trainee and args.trainee.strip()):
        raise PrunevisError("--record needs --trainee NAME")
    settings = _settings(args)
    tree = load_tree(args.tree)
    measures = measure_tree(tree)
    reference = reference_cuts(tree, ReferenceSpec.parse(args.reference, args.target), settings, measures)
    result = score_cuts(measures, parse_ids(args.cuts), reference, settings)
    if args.json:
        write_json_output(args.json, {"tree": tree.name, "reference": reference.to_dict(), **result.to_dict()})
    if args.record:
        written = write_record(make_record(args.trainee, tree, reference, result), Path(args.record))
    if args.json == "-":
        return 0
    print(f"{tree.name}: score {result.score}/100")
    for line in result.explanation:
        print(f"  {line}")
    if args.record:
        print(f"record: {written}")
    return 0


def _make_exercise(args: argparse.Namespace) -> int:
    from pathlib import Path

    from ..errors import PrunevisError
    from ..training.exercise import Exercise, ExerciseItem, write_exercise
    from ..training.score import ReferenceSpec

    out = Path(args.out)
    folder = out.parent if out.suffix.lower() == ".json" else out
    spec = ReferenceSpec.parse(args.reference, args.target)
    if spec.plan_path is not None:
        spec = ReferenceSpec("plan", spec.target, str(Path(spec.plan_path).resolve()))
    items = []
    for tree in args.trees:
        p = Path(tree)
        if not p.exists():
            raise PrunevisError(f"{p}: no such tree")
        items.append(ExerciseItem(p.resolve(), spec))
    folder.mkdir(parents=True, exist_ok=True)
    written = write_exercise(Exercise(args.title or folder.resolve().name, tuple(items)), out)
    print(f"exercise {written}: {len(items)} tree(s), reference {args.reference}")
    return 0


def _show_exercise(args: argparse.Namespace) -> int:
    from ..model import load_tree
    from ..training.exercise import read_exercise
    from ..training.score import reference_cuts

    settings = _settings(args)
    exercise = read_exercise(args.exercise)
    print(f"{exercise.title}: {len(exercise)} tree(s) ({exercise.path})")
    for k, item in enumerate(exercise.items, start=1):
        tree = load_tree(item.tree)
        ref = reference_cuts(tree, item.reference, settings)
        note = f" - {item.note}" if item.note else ""
        print(f"  {k}. {tree.name} ({len(tree.branches)} branches): {ref.label}, {len(ref.cuts)} cut(s), "
              f"LTR after {ref.ltr_after:.2f}{note}")
    return 0
