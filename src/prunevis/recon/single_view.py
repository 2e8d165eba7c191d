"""Plausibility of a tree reconstructed from one view, by the pruning engine's own measures.

A branch seen from one side can come out wider than its trunk (an arc fitted to one side, noise across
a thin branch) or as a stub cut off at a junction. ``plausibility`` counts both where the pruning
measures take them: the branch diameter (its first circle) over the trunk's diameter at the union
(``pruning.measure``), and the primary's length along its circle centres.
"""

from __future__ import annotations

import numpy as np

from ..model.tree import Tree

MIN_PRIMARY_LENGTH_M = 0.05


def plausibility(tree: Tree) -> dict[str, float | int | None]:
    """{"primaries", "thicker_than_trunk" (count with diameter ratio > 1), "max_diameter_ratio",
    "shorter_than_5cm" (count), "shortest_primary_m"}; ratios and lengths None without branches."""
    from ..pruning.measure import measure_tree

    if not tree.branches:
        return {"primaries": 0, "thicker_than_trunk": 0, "max_diameter_ratio": None, "shorter_than_5cm": 0,
                "shortest_primary_m": None}
    ratio = measure_tree(tree).arrays.ratio
    lengths = np.array([float(np.linalg.norm(np.diff(b.circles.centers, axis=0), axis=1).sum())
                        for b in tree.branches])
    return {"primaries": len(tree.branches), "thicker_than_trunk": int((ratio > 1.0).sum()),
            "max_diameter_ratio": round(float(ratio.max()), 4),
            "shorter_than_5cm": int((lengths < MIN_PRIMARY_LENGTH_M).sum()),
            "shortest_primary_m": round(float(lengths.min()), 4)}


def plausibility_line(p: dict) -> str:
    """One terminal line of ``plausibility``."""
    if not p["primaries"]:
        return "plausibility: no primary branches"
    return (f"plausibility: {p['primaries']} primaries, {p['thicker_than_trunk']} thicker than the trunk where "
            f"they join (largest ratio {p['max_diameter_ratio']:.2f}), {p['shorter_than_5cm']} shorter than 5 cm "
            f"(shortest {100 * p['shortest_primary_m']:.1f} cm)")
