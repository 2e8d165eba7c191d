"""One reconstruction against several references at once (e.g. the QSMs of several tools, a caliper sheet).

Each reference gets the evaluation it would get alone (``metrics.evaluate``); ``spread`` says how far the
references agree among themselves (``spread.spread_of``). The JSON document is
``{"references": [each evaluation's summary], "spread": {...}}``; with one reference, callers keep that
reference's summary as it is.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..model.tree import Tree
from .caliper import CaliperTruth
from .match import DEFAULT_GATE_M, DEFAULT_MAX_ANGLE_RAD
from .metrics import Evaluation, evaluate
from .spread import spread_of


def read_reference(path: Path | str) -> Tree | CaliperTruth:
    """A reference read from ``path``: a caliper sheet, else the Tree ``load_tree`` reads (any layout)."""
    from ..model import load_tree
    from .caliper import is_caliper_csv, read_caliper_csv

    path = Path(path)
    return read_caliper_csv(path) if is_caliper_csv(path) else load_tree(path)


@dataclass(frozen=True, eq=False)
class MultiEvaluation:
    """evaluations : one per reference, in the order given; spread : the references against each other."""

    evaluations: tuple[Evaluation, ...]
    spread: dict[str, Any]

    @property
    def document(self) -> dict[str, Any]:
        """The JSON document: ``{"references": [summaries], "spread": spread}``."""
        return {"references": [e.summary for e in self.evaluations], "spread": self.spread}


def evaluate_many(recon: Tree, references: Sequence[Tree | CaliperTruth], target_ltr: float = 1.25,
                  mld: Any = None, gate_m: float = DEFAULT_GATE_M, max_angle_rad: float = DEFAULT_MAX_ANGLE_RAD,
                  align: bool = False) -> MultiEvaluation:
    """Evaluate ``recon`` against each of ``references`` (Trees or caliper sheets) and the references
    against each other. With ``align``, ``recon`` is translated onto each reference tree's trunk base for
    its evaluation, and the reference trees onto the first reference tree's for the spread (translation
    only; see ``align``)."""
    from .align import align_by_trunk_base, trunk_base

    if not references:
        raise ValueError("evaluate_many needs at least one reference")
    evaluations = []
    for ref in references:
        moved = align_by_trunk_base(recon, ref) if align and isinstance(ref, Tree) else recon
        evaluations.append(evaluate(moved, ref, target_ltr, mld, gate_m, max_angle_rad))
    offsets = None
    trees = [r for r in references if isinstance(r, Tree)]
    if align and trees:
        base = trunk_base(trees[0])
        offsets = [base - trunk_base(r) if isinstance(r, Tree) else np.zeros(3) for r in references]
    spread = spread_of([e.truth for e in evaluations], [e.summary for e in evaluations], offsets, gate_m,
                       max_angle_rad)
    return MultiEvaluation(tuple(evaluations), spread)


def _fmt(value: float | None, spec: str) -> str:
    return "n/a" if value is None or not math.isfinite(value) else format(value, spec)


def spread_line(spread: dict[str, Any]) -> str:
    """One line on how the references agree (for a status bar): branch counts, trunk diameters, the
    median spread of the shared primaries' diameters."""
    counts = "/".join(_fmt(v, ".0f") for v in spread["branches"]["values"])
    trunk = spread["trunk_diameter_30cm_mm"]
    return (f"{len(spread['labels'])} references: {counts} primaries, {spread['groups_in_all']} in all; "
            f"trunk {_fmt(trunk['min'], '.1f')}-{_fmt(trunk['max'], '.1f')} mm; shared diameters differ by "
            f"{_fmt(spread['diameter_range_mm_median'], '.1f')} mm (median range)")
