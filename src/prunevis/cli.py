"""The ``prunevis`` command. Each verb lives in ``prunevis.commands.<verb>`` and provides
``HELP``, ``add_arguments(parser)`` and ``run(args) -> int``; heavy imports stay inside ``run``."""

from __future__ import annotations

import argparse
import importlib
import sys
import warnings

from . import __version__
from .errors import PrunevisError

VERBS = ["info", "prune", "synth", "render", "view", "reconstruct", "evaluate", "stereo", "batch",
         "training", "convert"]


def _available_verbs() -> dict[str, object]:
    modules = {}
    for verb in VERBS:
        try:
            modules[verb] = importlib.import_module(f"prunevis.commands.{verb}")
        except ModuleNotFoundError as exc:
            if exc.name != f"prunevis.commands.{verb}":
                raise
    return modules


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="prunevis", description="Dormant pruning of fruit trees: view, "
                                     "prune, reconstruct and evaluate stacked-circle tree models.")
    parser.add_argument("--version", action="version", version=f"prunevis {__version__}")
    parser.add_argument("--settings", metavar="FILE", help="settings file (default: the user's config folder)")
    sub = parser.add_subparsers(dest="verb", metavar="VERB")
    for verb, module in _available_verbs().items():
        p = sub.add_parser(verb, help=module.HELP, description=module.HELP)  # type: ignore[attr-defined]
        module.add_arguments(p)  # type: ignore[attr-defined]
        p.set_defaults(_run=module.run)  # type: ignore[attr-defined]
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.verb is None:
        parser.print_help()
        return 0
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            code = int(args._run(args) or 0)
        except PrunevisError as exc:
            print(f"prunevis {args.verb}: error: {exc}", file=sys.stderr)
            code = 2
        except KeyboardInterrupt:
            print(f"prunevis {args.verb}: interrupted", file=sys.stderr)
            code = 130
        for w in caught:
            print(f"prunevis {args.verb}: warning: {w.message}", file=sys.stderr)
    return code


if __name__ == "__main__":
    sys.exit(main())
