"""The window's comparison of the open tree with one or several references (File > Compare with Ground
Truth...), without Qt: ``compare_references`` is the job the worker runs, ``Comparison`` the result the
window model holds and the status bar, Current Branch Info and the ghost show.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..errors import PrunevisError

if TYPE_CHECKING:
    from ..evaluate.caliper import CaliperTruth
    from ..evaluate.metrics import BranchRow, Evaluation
    from ..evaluate.multi import MultiEvaluation
    from ..model import Tree
    from ..pruning.settings import Settings


@dataclass(frozen=True, eq=False)
class Comparison:
    """The open tree against references (in the order chosen; the first one leads).

    multi : the evaluations (``multi.evaluations[k]`` is what ``evaluate`` gives for reference k alone) and
    their spread; paths : one per reference; ghost : the first reference as the view draws it (moved onto the
    open tree's trunk base when aligned), None when it is a caliper sheet (no geometry)."""

    multi: MultiEvaluation
    paths: tuple[Path, ...]
    ghost: Tree | None

    @property
    def first(self) -> Evaluation:
        return self.multi.evaluations[0]

    @property
    def several(self) -> bool:
        return len(self.paths) > 1

    @cached_property
    def labels(self) -> tuple[str, ...]:
        """A short name per reference: its file or folder name (the whole path where two names clash)."""
        names = [p.name for p in self.paths]
        return tuple(n if names.count(n) == 1 else str(p) for n, p in zip(names, self.paths))

    @cached_property
    def _rows(self) -> tuple[dict[int, BranchRow], ...]:
        from ..evaluate.metrics import rows_by_recon_id

        return tuple(rows_by_recon_id(e) for e in self.multi.evaluations)

    def rows(self, recon_id: int) -> tuple[BranchRow | None, ...]:
        """Reconstructed branch ``recon_id``'s row in each reference's evaluation (None: not evaluated)."""
        return tuple(rows.get(int(recon_id)) for rows in self._rows)

    def status_line(self) -> str:
        """The status bar's text: the first reference's figures; with several, a second line on how the
        references agree (two lines rather than one: the window must not widen to fit them)."""
        from ..evaluate.multi import spread_line

        line = f"Ground truth {summary_line(self.first.summary)}"
        return f"{line}\n{spread_line(self.multi.spread)}" if self.several else line


def _fmt(value: float | None, spec: str, scale: float = 1.0, suffix: str = "") -> str:
    return "n/a" if value is None or not math.isfinite(value) else f"{value * scale:{spec}}{suffix}"


def summary_line(summary: dict[str, Any]) -> str:
    """One line of an evaluation's summary: recall, precision, median |diameter error|, within 5 mm."""
    return (f"vs {summary['truth']}: recall {_fmt(summary.get('recall'), '.2f')}, "
            f"precision {_fmt(summary.get('precision'), '.2f')}, "
            f"median |diameter error| {_fmt(summary.get('diameter_abs_err_mm_median'), '.1f', suffix=' mm')}, "
            f"within 5 mm {_fmt(summary.get('within_5mm_fraction'), '.0%')}")


def read_one(path: Path) -> Tree | CaliperTruth:
    """The reference at ``path`` (any reader prunevis has); any failure is one PrunevisError naming it."""
    from ..evaluate.multi import read_reference
    from ..model.tree import Tree

    try:
        ref = read_reference(path)
    except PrunevisError:
        raise
    except Exception as exc:  # noqa: BLE001 - a reader's bug still names the file it choked on
        raise PrunevisError(f"{path}: cannot read this reference: {type(exc).__name__}: {exc}") from exc
    if isinstance(ref, Tree) and not ref.branches:
        raise PrunevisError(f"{path}: the reference tree has no primary branches")
    return ref


def compare_references(recon: Tree, paths: Sequence[Path], settings: Settings, align: bool = False) -> Comparison:
    """Read every reference at ``paths`` and evaluate ``recon`` against them all (``evaluate_many``). With
    ``align`` each reference tree is matched with its trunk base on the reconstruction's (translation only,
    as ``prunevis evaluate --align trunk``); the ghost, the first reference, is moved onto the open tree,
    which stays where it is. Any thread; a bad file raises one PrunevisError naming it."""
    from ..evaluate.multi import evaluate_many
    from ..model.tree import Tree

    if not paths:
        raise PrunevisError("Compare with Ground Truth: no reference chosen")
    refs = [read_one(Path(p)) for p in paths]
    multi = evaluate_many(recon, refs, settings.target_ltr, settings.mld, align=align)
    first = refs[0]
    ghost = first if isinstance(first, Tree) else None
    if align and ghost is not None:
        from ..evaluate.align import translate_tree, trunk_base

        ghost = translate_tree(ghost, trunk_base(recon) - trunk_base(ghost))
    return Comparison(multi, tuple(Path(p) for p in paths), ghost)
