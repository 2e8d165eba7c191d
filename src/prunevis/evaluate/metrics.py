"""Accuracy of a reconstruction against the truth: counts, errors, LTR and agreement of pruning decisions.

Definitions (metres and radians inside; the summary is in mm, deg and unitless, each key labelled):

- recall = matched / true branches; precision = matched / reconstructed branches;
- within_5mm_fraction: true branches of 1 cm or more whose matched diameter is within 5 mm, over all true
  branches of 1 cm or more (a missed branch counts against);
- diameter classes by the true diameter (by the reconstructed one for spurious branches); within a class
  ``within_5mm_fraction`` is over all its true branches;
- LTR (equation 2) of each side with the engine's ``ltr``; cut agreement: Jaccard index of the sets cut by
  the LTR and the MLD algorithms at the target on each side (reconstructed ids mapped to true ones through
  the matching; a cut of a spurious branch never agrees), and the LTR the true tree reaches with the cuts
  chosen on the reconstruction.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..pruning.measure import ltr
from .match import DEFAULT_GATE_M, DEFAULT_MAX_ANGLE_RAD, match_by_geometry, match_by_order
from .truth import Side

WITHIN_M = 0.005
COUNTED_MIN_DIAMETER_M = 0.01
# diameter classes (cm, lower bound inclusive)
DIAMETER_CLASSES_CM: tuple[tuple[str, float, float], ...] = (
    ("<1cm", 0.0, 1.0), ("1-2cm", 1.0, 2.0), ("2-3cm", 2.0, 3.0), (">=3cm", 3.0, math.inf))


@dataclass(frozen=True)
class BranchRow:
    """One true branch with its match, a missed one (recon_id None) or a spurious one (truth_id None).
    Diameters and union heights in metres, angles in radians (NaN where unknown)."""

    truth_id: int | None
    recon_id: int | None
    diameter_true: float = math.nan
    diameter_recon: float = math.nan
    angle_true: float = math.nan
    angle_recon: float = math.nan
    union_height_true: float = math.nan
    union_height_recon: float = math.nan

    @property
    def status(self) -> str:
        return "spurious" if self.truth_id is None else "missed" if self.recon_id is None else "matched"

    @property
    def diameter_err(self) -> float:
        return self.diameter_recon - self.diameter_true

    @property
    def angle_err(self) -> float:
        return self.angle_recon - self.angle_true

    @property
    def union_height_err(self) -> float:
        return self.union_height_recon - self.union_height_true

    @property
    def class_diameter(self) -> float:
        return self.diameter_recon if self.truth_id is None else self.diameter_true

    @property
    def within_5mm(self) -> bool:
        return self.status == "matched" and abs(self.diameter_err) <= WITHIN_M + 1e-12


@dataclass(frozen=True, eq=False)
class Evaluation:
    """rows: per branch (matched by truth id, then missed, then spurious); summary: the JSON document."""

    rows: tuple[BranchRow, ...]
    summary: dict[str, Any]
    recon: Side
    truth: Side
    pairs: tuple[tuple[int, int], ...] = field(default=())


def _num(x: float | None, scale: float = 1.0, digits: int = 6) -> float | None:
    if x is None or not math.isfinite(x):
        return None
    return round(float(x) * scale, digits)


def _median_abs(values: Iterable[float], scale: float) -> float | None:
    arr = np.abs(np.array([v for v in values if math.isfinite(v)], dtype=float))
    return _num(float(np.median(arr)), scale) if len(arr) else None


def _ratio(num: int, den: int) -> float | None:
    return num / den if den else None


def row_stats(rows: list[BranchRow], within_min_diameter_m: float = COUNTED_MIN_DIAMETER_M) -> dict[str, Any]:
    """Counts, recall, precision and error medians of ``rows`` (a whole tree or one diameter class);
    ``within_5mm_fraction`` counts the true branches of ``within_min_diameter_m`` or more."""
    true = [r for r in rows if r.truth_id is not None]
    recon = [r for r in rows if r.recon_id is not None]
    matched = [r for r in rows if r.status == "matched"]
    counted = [r for r in true if r.diameter_true >= COUNTED_MIN_DIAMETER_M - 1e-12]
    within_counted = [r for r in true if r.diameter_true >= within_min_diameter_m - 1e-12]
    return {
        "branches_true": len(true), "branches_recon": len(recon), "branches_matched": len(matched),
        "branches_missed": len(true) - len(matched), "branches_spurious": len(recon) - len(matched),
        "recall": _ratio(len(matched), len(true)), "precision": _ratio(len(matched), len(recon)),
        "recall_1cm": _ratio(sum(r.status == "matched" for r in counted), len(counted)),
        "diameter_abs_err_mm_median": _median_abs((r.diameter_err for r in matched), 1e3),
        "diameter_err_mm_mean": _num(float(np.mean([r.diameter_err for r in matched])), 1e3) if matched else None,
        "within_5mm_fraction": _ratio(sum(r.within_5mm for r in within_counted), len(within_counted)),
        "angle_abs_err_deg_median": _median_abs((math.degrees(r.angle_err) for r in matched), 1.0),
        "union_height_abs_err_mm_median": _median_abs((r.union_height_err for r in matched), 1e3),
    }


def _class_of(diameter: float) -> str:
    cm = diameter * 100.0
    for name, lo, hi in DIAMETER_CLASSES_CM:
        if lo <= cm < hi:
            return name
    return DIAMETER_CLASSES_CM[-1][0]


def _jaccard(a: set, b: set) -> float:
    return 1.0 if not a and not b else len(a & b) / len(a | b)


def _decisions(side: Side, target: float, mld: Any) -> dict[str, list[int]]:
    from ..pruning.algorithms import ltr_algorithm, mld_algorithm

    return {"ltr": [int(i) for i in ltr_algorithm(side.measures, target)],
            "mld": [int(i) for i in mld_algorithm(side.measures, target, mld)]}


def cut_agreement(recon: Side, truth: Side, pairs: Iterable[tuple[int, int]], target: float,
                  mld: Any) -> dict[str, Any]:
    """Cut sets of both sides by the LTR and MLD algorithms at ``target``, their Jaccard index and the LTR
    of the true tree after the reconstruction's cuts (keys ``cut_agreement_<alg>``, ``cuts_<alg>_true``,
    ``cuts_<alg>_recon`` (recon ids), ``ltr_true_after_recon_cuts_<alg>``)."""
    to_truth = dict(pairs)
    mine, theirs = _decisions(recon, target, mld), _decisions(truth, target, mld)
    out: dict[str, Any] = {}
    for alg in ("ltr", "mld"):
        true_cuts = set(theirs[alg])
        mapped = {to_truth.get(r, ("spurious", r)) for r in mine[alg]}
        out[f"cut_agreement_{alg}"] = _jaccard(true_cuts, mapped)
        out[f"cuts_{alg}_true"] = sorted(true_cuts)
        out[f"cuts_{alg}_recon"] = sorted(mine[alg])
        out[f"ltr_true_after_recon_cuts_{alg}"] = _num(ltr(truth.measures, sorted(to_truth[r] for r in mine[alg]
                                                                                  if r in to_truth)))
    return out


def _rows(recon: Side, truth: Side, pairs: list[tuple[int, int]]) -> list[BranchRow]:
    rf, tf = recon.by_id, truth.by_id

    def val(x: float | None) -> float:
        return math.nan if x is None else float(x)

    rows = []
    matched_recon = {r for r, _ in pairs}
    matched_truth = {t for _, t in pairs}
    for r_id, t_id in pairs:
        r, t = rf[r_id], tf[t_id]
        rows.append(BranchRow(t_id, r_id, t.diameter, r.diameter, val(t.angle), val(r.angle),
                              val(t.union_height), val(r.union_height)))
    for t in truth.features:
        if t.id not in matched_truth:
            rows.append(BranchRow(t.id, None, t.diameter, angle_true=val(t.angle),
                                  union_height_true=val(t.union_height)))
    for r in recon.features:
        if r.id not in matched_recon:
            rows.append(BranchRow(None, r.id, diameter_recon=r.diameter, angle_recon=val(r.angle),
                                  union_height_recon=val(r.union_height)))
    return rows


def evaluate_sides(recon: Side, truth: Side, target_ltr: float = 1.25, mld: Any = None,
                   gate_m: float = DEFAULT_GATE_M, max_angle_rad: float = DEFAULT_MAX_ANGLE_RAD) -> Evaluation:
    """Match and measure; see the module docstring for every figure. ``mld``: MLD coefficients
    (``prunevis.pruning.settings.MldCoefficients``; default the paper's)."""
    if mld is None:
        from ..pruning.settings import MldCoefficients

        mld = MldCoefficients()
    if recon.geometric and truth.geometric:
        pairs, method = match_by_geometry(recon.features, truth.features, gate_m, max_angle_rad), "geometry"
    else:
        pairs, method = match_by_order(recon.features, truth.features), "order"
    rows = _rows(recon, truth, pairs)
    summary: dict[str, Any] = {"recon": recon.label, "truth": truth.label, "matching": method,
                               "gate_cm": _num(gate_m, 100.0), "max_angle_deg": _num(math.degrees(max_angle_rad))}
    summary.update(row_stats(rows))
    d_true, d_recon = truth.measures.trunk_diameter_30cm, recon.measures.trunk_diameter_30cm
    summary.update({"trunk_diameter_true_mm": _num(d_true, 1e3), "trunk_diameter_recon_mm": _num(d_recon, 1e3),
                    "trunk_diameter_err_mm": _num(d_recon - d_true, 1e3), "target_ltr": target_ltr})
    ltr_ok = math.isfinite(d_true) and d_true > 0 and math.isfinite(d_recon) and d_recon > 0
    ltr_true = ltr(truth.measures) if ltr_ok else math.nan
    ltr_recon = ltr(recon.measures) if ltr_ok else math.nan
    summary.update({"ltr_true": _num(ltr_true), "ltr_recon": _num(ltr_recon),
                    "ltr_err": _num(ltr_recon - ltr_true),
                    "ltr_rel_err": _num((ltr_recon - ltr_true) / ltr_true) if ltr_ok and ltr_true > 0 else None})
    if ltr_ok:
        summary.update(cut_agreement(recon, truth, pairs, target_ltr, mld))
    else:
        summary.update({"cut_agreement_ltr": None, "cut_agreement_mld": None})
    summary["by_class"] = {name: row_stats([r for r in rows if _class_of(r.class_diameter) == name], 0.0)
                           for name, _, _ in DIAMETER_CLASSES_CM}
    summary["branches"] = [branch_json(r) for r in rows]
    return Evaluation(tuple(rows), summary, recon, truth, tuple(pairs))


def branch_json(row: BranchRow) -> dict[str, Any]:
    """One row of the per-branch table (mm, deg)."""
    return {"truth_id": row.truth_id, "recon_id": row.recon_id, "status": row.status,
            "diameter_true_mm": _num(row.diameter_true, 1e3), "diameter_recon_mm": _num(row.diameter_recon, 1e3),
            "diameter_err_mm": _num(row.diameter_err, 1e3), "within_5mm": row.within_5mm,
            "angle_true_deg": _num(math.degrees(row.angle_true)),
            "angle_recon_deg": _num(math.degrees(row.angle_recon)),
            "angle_err_deg": _num(math.degrees(row.angle_err)),
            "union_height_true_mm": _num(row.union_height_true, 1e3),
            "union_height_recon_mm": _num(row.union_height_recon, 1e3),
            "union_height_err_mm": _num(row.union_height_err, 1e3)}


def evaluate(recon: Any, truth: Any, target_ltr: float = 1.25, mld: Any = None, gate_m: float = DEFAULT_GATE_M,
             max_angle_rad: float = DEFAULT_MAX_ANGLE_RAD) -> Evaluation:
    """Evaluate a reconstructed Tree against a true Tree or a CaliperTruth."""
    from .caliper import CaliperTruth
    from .truth import caliper_side, tree_side

    truth_side = caliper_side(truth) if isinstance(truth, CaliperTruth) else tree_side(truth)
    return evaluate_sides(tree_side(recon, use_truth=False), truth_side, target_ltr, mld, gate_m, max_angle_rad)


def rows_by_recon_id(result: Evaluation) -> dict[int, BranchRow]:
    """The matched and spurious rows keyed by reconstructed branch id (for a window's branch info)."""
    return {r.recon_id: r for r in result.rows if r.recon_id is not None}
