"""Training: score a trainee's cuts against a reference plan (the LTR algorithm, MLD or an expert's plan).

Pure Python and numpy (no Qt). The score (0-100) and its formula are documented in docs/training.md:

- agreement A: Jaccard index of the two cut sets weighted by LCSA (the cross-section area removed),
  ``A = sum(LCSA, common) / sum(LCSA, trainee | reference)``; 1 when both cut nothing;
- LTR factor B: 1 when the LTR reached lies in the accepted range (the Well Pruned band, widened to hold
  the reference's own LTR when the reference ends outside it); above the range it falls linearly to 0 at
  twice the range's top; below it (cutting too much) it falls twice as fast, to 0 at half its bottom;
- score = round(100 * B * (1 + A) / 2): reaching the band with other branches earns half, matching the
  reference's cuts earns the other half, and the LTR factor scales both.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import PruningError
from ..model.tree import Tree
from ..pruning.algorithms import ltr_algorithm, mld_algorithm
from ..pruning.measure import TreeMeasures, ltr, measure_tree
from ..pruning.settings import Settings
from ..pruning.severity import SEVERELY_PRUNED, WELL_PRUNED

REFERENCE_KINDS = ("ltr", "mld", "plan")
SEVERE_SLOPE = 2.0  # the LTR factor falls this many times faster below the range than above it


@dataclass(frozen=True)
class ReferenceSpec:
    """How the reference cuts are chosen: ``kind`` "ltr" | "mld" (at ``target``; None: the settings'
    target) or "plan" (an expert's plan file at ``plan_path``, made for this tree)."""

    kind: str = "ltr"
    target: float | None = None
    plan_path: str | None = None

    def __post_init__(self) -> None:
        if self.kind not in REFERENCE_KINDS:
            raise PruningError(f"reference must be one of {', '.join(REFERENCE_KINDS)}, got {self.kind!r}")
        if self.kind == "plan" and not self.plan_path:
            raise PruningError("a plan reference needs the plan file's path")
        if self.target is not None and (isinstance(self.target, bool) or not isinstance(self.target, (int, float))
                                        or not math.isfinite(self.target) or self.target <= 0):
            raise PruningError(f"reference target LTR must be a positive number, got {self.target!r}")

    @classmethod
    def parse(cls, text: str, target: float | None = None, base: Path | None = None) -> ReferenceSpec:
        """``"ltr"``, ``"mld"`` or a plan file's path (relative paths resolved against ``base``)."""
        word = text.strip()
        if word.lower() in ("ltr", "mld"):
            return cls(word.lower(), target)
        path = Path(word)
        if base is not None and not path.is_absolute():
            path = base / path
        return cls("plan", target, str(path))

    def to_dict(self) -> dict:
        out: dict = {"kind": self.kind}
        if self.target is not None:
            out["target"] = float(self.target)
        if self.plan_path is not None:
            out["plan"] = self.plan_path
        return out


@dataclass(frozen=True)
class Reference:
    """The reference cuts for one tree: ``cuts`` (ids, in the rule's or the plan's order), the target LTR
    the trainee is held to, ``label`` (plain words) and the LTR the reference reaches."""

    spec: ReferenceSpec
    cuts: tuple[int, ...]
    target: float
    label: str
    ltr_after: float

    def to_dict(self) -> dict:
        return {**self.spec.to_dict(), "target": self.target, "label": self.label, "cuts": list(self.cuts),
                "ltr_after": round(self.ltr_after, 6)}


def reference_cuts(tree: Tree, spec: ReferenceSpec, settings: Settings | None = None,
                   measures: TreeMeasures | None = None) -> Reference:
    """The reference's cuts on ``tree`` (nothing cut yet). A plan must fit the tree (ids and diameters)."""
    settings = settings or Settings()
    measures = measures or measure_tree(tree)
    target = float(spec.target if spec.target is not None else settings.target_ltr)
    if spec.kind == "ltr":
        cuts = ltr_algorithm(measures, target)
        label = f"LTR algorithm at target {target:.2f}"
    elif spec.kind == "mld":
        cuts = mld_algorithm(measures, target, settings.mld)
        label = f"MLD rule at target {target:.2f}"
    else:
        from ..pruning.plan import apply_plan, read_plan
        from ..pruning.session import PruningSession

        assert spec.plan_path is not None  # ReferenceSpec refuses a plan reference without a path
        plan = read_plan(spec.plan_path)
        if spec.target is None and isinstance(plan.rule.get("ltr"), dict) and "target" in plan.rule["ltr"]:
            target = float(plan.rule["ltr"]["target"])
        probe = PruningSession(tree, settings)
        try:
            apply_plan(probe, plan)
        except PruningError as exc:
            raise PruningError(f"{spec.plan_path}: {exc}") from None
        cuts = plan.branch_ids
        label = f"expert plan {Path(spec.plan_path).name}"
    return Reference(spec, tuple(int(c) for c in cuts), target, label, ltr(measures, cuts))


@dataclass(frozen=True)
class TrainingScore:
    """A trainee's cuts against a reference: sets of ids, LTR reached and its band, agreement A (0..1,
    LCSA-weighted Jaccard), plain Jaccard of the ids, LTR factor B (0..1), score (0..100) and why."""

    trainee: tuple[int, ...]
    reference: tuple[int, ...]
    common: tuple[int, ...]
    missed: tuple[int, ...]
    extra: tuple[int, ...]
    ltr_before: float
    ltr_after: float
    reference_ltr: float
    target: float
    band: str
    band_rgb: tuple[float, float, float]
    accepted: tuple[float, float]
    agreement: float
    jaccard: float
    ltr_factor: float
    score: int
    explanation: tuple[str, ...] = field(default_factory=tuple)

    def to_dict(self) -> dict:
        return {"score": self.score, "agreement": round(self.agreement, 6), "jaccard": round(self.jaccard, 6),
                "ltr_factor": round(self.ltr_factor, 6), "common": list(self.common), "missed": list(self.missed),
                "extra": list(self.extra), "trainee_cuts": list(self.trainee),
                "reference_cuts": list(self.reference), "ltr_before": round(self.ltr_before, 6),
                "ltr_after": round(self.ltr_after, 6), "reference_ltr": round(self.reference_ltr, 6),
                "target": self.target, "band": self.band,
                "accepted_ltr": [round(self.accepted[0], 6), round(self.accepted[1], 6)],
                "explanation": list(self.explanation)}


def ltr_factor(value: float, low: float, high: float) -> float:
    """B in 0..1: 1 inside [low, high]; above, 1 - (value - high) / high; below, 1 - 2 (low - value) / low."""
    if low <= value <= high:
        return 1.0
    if value > high:
        return max(0.0, 1.0 - (value - high) / high)
    return max(0.0, 1.0 - SEVERE_SLOPE * (low - value) / low) if low > 0 else 0.0


def _ids(values: Iterable[int]) -> tuple[int, ...]:
    return tuple(dict.fromkeys(int(v) for v in values))


def _list(ids: Iterable[int], measures: TreeMeasures, limit: int = 6) -> str:
    ids = list(ids)
    words = [f"{b} ({measures.branches[b].diameter * 100:.1f} cm)" for b in ids[:limit]]
    if len(ids) > limit:
        words.append(f"and {len(ids) - limit} more")
    return ", ".join(words)


def _line(title: str, ids: tuple[int, ...], measures: TreeMeasures) -> str:
    return f"{title}: none." if not ids else f"{title}: {len(ids)}: branch {_list(ids, measures)}."


def score_cuts(measures: TreeMeasures, trainee_cuts: Iterable[int], reference: Reference,
               settings: Settings | None = None) -> TrainingScore:
    """Score ``trainee_cuts`` (ids, in the order made) against ``reference`` on the tree of ``measures``.

    Unknown ids raise PruningError. The Well Pruned band is taken at the reference's target with the
    settings' band factors.
    """
    settings = (settings or Settings()).with_target(reference.target)
    trainee = _ids(trainee_cuts)
    measures.arrays.index_of(trainee)  # unknown ids raise
    ref = _ids(reference.cuts)
    t_set, r_set = set(trainee), set(ref)
    thick = sorted(measures.branches, key=lambda b: (-measures.branches[b].diameter, b))
    common = tuple(b for b in thick if b in t_set & r_set)
    missed = tuple(b for b in thick if b in r_set - t_set)
    extra = tuple(b for b in thick if b in t_set - r_set)
    area = {b: measures.branches[b].lcsa for b in t_set | r_set}
    union = sum(area.values())
    agreement = 1.0 if union <= 0 else sum(area[b] for b in common) / union
    jaccard = 1.0 if not (t_set | r_set) else len(common) / len(t_set | r_set)
    before, after = ltr(measures, ()), ltr(measures, trainee)
    band = settings.band(after)
    red, green, blue = (float(c) for c in band.color_rgb)
    well = next(b for b in settings.bands() if b.name == WELL_PRUNED)
    low, high = min(well.low, reference.ltr_after), max(well.high, reference.ltr_after)
    factor = ltr_factor(after, low, high)
    score = int(round(100.0 * factor * (1.0 + agreement) / 2.0))
    lines = [f"You made {len(trainee)} cut(s); the reference ({reference.label}) makes {len(ref)}.",
             _line("In common", common, measures),
             _line("Missed (the reference cuts them, you did not)", missed, measures),
             _line("Extra (you cut them, the reference does not)", extra, measures),
             f"LTR {before:.2f} before, {after:.2f} after your cuts: {band.name} "
             f"(target {reference.target:.2f}; Well Pruned is {well.low:.2f} to {well.high:.2f}; "
             f"the reference reaches {reference.ltr_after:.2f})."]
    if factor < 1.0 and after > high:
        lines.append(f"Not enough was cut: the LTR is {after - high:.2f} above {high:.2f}; "
                     f"the thickest limbs you left are {_list([b for b in thick if b not in t_set][:3], measures)}.")
    elif factor < 1.0:
        lines.append(f"Too much was cut: the LTR is {low - after:.2f} below {low:.2f}"
                     + (" (Severely Pruned)." if band.name == SEVERELY_PRUNED else "."))
    lines.append(f"Agreement with the reference by cross-section area: {agreement * 100:.0f}% "
                 f"({len(common)} of {len(t_set | r_set)} branches); LTR factor {factor:.2f}.")
    lines.append(f"Score {score}/100 = 100 x LTR factor {factor:.2f} x (1 + agreement {agreement:.2f}) / 2.")
    return TrainingScore(trainee=trainee, reference=ref, common=common, missed=missed, extra=extra,
                         ltr_before=before, ltr_after=after, reference_ltr=reference.ltr_after,
                         target=reference.target, band=band.name,
                         band_rgb=(red, green, blue),
                         accepted=(low, high), agreement=agreement, jaccard=jaccard, ltr_factor=factor,
                         score=score, explanation=tuple(lines))
