"""``prunevis info DIR``: what a tree holds, per branch."""

from __future__ import annotations

import argparse

HELP = "summarise a tree directory (any layout): trunk, branches and their diameters"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("tree", help="tree directory (prunevis or TreeViz layout) or QSM table")


def run(args: argparse.Namespace) -> int:
    from ..model import load_tree

    tree = load_tree(args.tree)
    trunk = tree.trunk.circles
    print(f"{tree.name}: {len(tree.branches)} primary branches, trunk of {len(trunk)} circles "
          f"({2 * trunk.radii[0] * 100:.2f} cm at the base)")
    print(f"{'id':>4} {'diameter_cm':>12}")
    for b in tree.branches:
        print(f"{b.id:>4} {b.diameter * 100:>12.2f}")
    return 0
