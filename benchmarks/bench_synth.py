"""Synthetic tree generator benchmark: ``scripts/bench synth``.

Baseline (measured in the same run): meshing the finished tree's circles (``circles_to_mesh`` of every part,
no shoots), i.e. the least any generator of these trees has to do. Figures: generation and writing the
canonical directory, as ratios to that baseline, for the two bundled sizes and a 40-branch 3 m tree.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

from prunevis.model import write_tree_dir
from prunevis.model.frustum import circles_to_mesh
from prunevis.synth.tree import generate_tree

CASES = (("indoor1-like", 15, 1.5, 12), ("orchard-like", 30, 2.5, 12), ("large", 40, 3.0, 16))


def best_of(fn, repeats: int = 5) -> float:
    """Smallest wall time (seconds) of ``repeats`` calls."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> int:
    sys.stdout.write(f"{'case':<14} {'baseline ms':>11} {'generate':>9} {'write':>7}  (ratios to the baseline)\n")
    with tempfile.TemporaryDirectory() as tmp:
        for name, n, height, sides in CASES:
            tree = generate_tree(3, n, height, sides=sides)
            parts = [tree.trunk.circles] + [b.circles for b in tree.branches]
            base = best_of(lambda parts=parts, sides=sides: [circles_to_mesh(c, sides) for c in parts])
            gen = best_of(lambda n=n, height=height, sides=sides: generate_tree(3, n, height, sides=sides))
            out = Path(tmp) / name
            write = best_of(lambda tree=tree, out=out, sides=sides: write_tree_dir(tree, out, sides=sides), 3)
            sys.stdout.write(f"{name:<14} {base * 1e3:>11.2f} {gen / base:>8.1f}x {write / base:>6.1f}x\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
