"""Several references against each other: how far the trees that a reconstruction is measured against
agree among themselves (branch counts, the diameters of the primaries they share, the trunk, the LTR).

The references' primaries are gathered into groups, one group per branch that the references share:
the first reference's branches open the groups; each further reference is matched against the groups
(by ``match_by_geometry`` on the union point and direction of the branch that opened the group when both
have geometry, else ``match_by_order``), and its unmatched branches open groups of their own. A group
holds at most one branch of each reference. Statistics over values use the population standard deviation
(``ddof=0``): they describe the references given, they do not estimate a larger population.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from .match import DEFAULT_GATE_M, DEFAULT_MAX_ANGLE_RAD, BranchFeature, match_by_geometry, match_by_order
from .truth import Side


def value_stats(values: Sequence[float | None], scale: float = 1.0, digits: int = 6) -> dict[str, Any]:
    """``{"values", "n", "mean", "min", "max", "std"}`` of ``values`` times ``scale`` (integers, unscaled,
    stay integers); None or NaN values stay in ``values`` as None and are left out of the statistics (all
    None when none is finite)."""
    shown = [None if v is None or not math.isfinite(v) else v if isinstance(v, int) and scale == 1.0
             else round(float(v) * scale, digits) for v in values]
    finite = np.array([v for v in shown if v is not None], dtype=float)
    if not len(finite):
        return {"values": shown, "n": 0, "mean": None, "min": None, "max": None, "std": None}
    return {"values": shown, "n": len(finite), "mean": round(float(finite.mean()), digits),
            "min": round(float(finite.min()), digits), "max": round(float(finite.max()), digits),
            "std": round(float(finite.std()), digits)}


@dataclass(frozen=True)
class BranchGroup:
    """One primary shared by the references: ``ids[k]`` is reference k's branch id, or None where that
    reference has no branch here; ``opener`` is the feature that opened the group (its matcher key)."""

    ids: tuple[int | None, ...]
    opener: BranchFeature


def _shifted(features: Sequence[BranchFeature], offset: np.ndarray) -> list[BranchFeature]:
    return [f if f.union_point is None else replace(f, union_point=f.union_point + offset) for f in features]


def group_branches(sides: Sequence[Side], offsets: Sequence[np.ndarray] | None = None,
                   gate_m: float = DEFAULT_GATE_M,
                   max_angle_rad: float = DEFAULT_MAX_ANGLE_RAD) -> list[BranchGroup]:
    """The groups of shared primaries of ``sides`` (see the module docstring), ordered by the union height
    of the branch that opened each (groups without a height last). ``offsets[k]`` (3,) metres moves
    reference k's union points into the first reference's frame before matching (None: one frame)."""
    members: list[list[int | None]] = []
    openers: list[BranchFeature] = []
    geometric: list[bool] = []
    for k, side in enumerate(sides):
        features = list(side.features) if offsets is None else _shifted(side.features, offsets[k])
        keys = [replace(f, id=g) for g, f in enumerate(openers)]
        if not keys:
            pairs: list[tuple[int, int]] = []
        elif side.geometric and all(geometric):
            pairs = match_by_geometry(features, keys, gate_m, max_angle_rad)
        else:
            pairs = match_by_order(features, keys)
        for row in members:
            row.append(None)
        for branch_id, g in pairs:
            members[g][k] = branch_id
        matched = {branch_id for branch_id, _ in pairs}
        for f in features:
            if f.id not in matched:
                members.append([None] * k + [f.id])
                openers.append(f)
                geometric.append(side.geometric)
    groups = [BranchGroup(tuple(m), o) for m, o in zip(members, openers)]
    return sorted(groups, key=lambda g: math.inf if g.opener.union_height is None or not
                  math.isfinite(g.opener.union_height) else g.opener.union_height)


FIGURE_KEYS = (  # the reconstruction-against-reference figures whose spread across references is kept
    "recall", "precision", "diameter_abs_err_mm_median", "within_5mm_fraction", "angle_abs_err_deg_median",
    "union_height_abs_err_mm_median", "trunk_diameter_err_mm", "ltr_rel_err", "cut_agreement_ltr",
    "cut_agreement_mld")


def spread_of(sides: Sequence[Side], summaries: Sequence[dict[str, Any]],
              offsets: Sequence[np.ndarray] | None = None, gate_m: float = DEFAULT_GATE_M,
              max_angle_rad: float = DEFAULT_MAX_ANGLE_RAD) -> dict[str, Any]:
    """The ``spread`` document of several references (mm, deg, unitless; every statistic a
    ``value_stats`` dict over the references in order).

    sides : the references' sides; summaries : each reference's evaluation summary (for ``figures``, the
    spread of the reconstruction's figures across references and ``ltr``).
    """
    from ..pruning.measure import ltr

    groups = group_branches(sides, offsets, gate_m, max_angle_rad)
    by_id = [side.by_id for side in sides]

    def diameters(g: BranchGroup) -> list[float | None]:
        return [None if i is None else by_id[k][i].diameter for k, i in enumerate(g.ids)]

    def heights(g: BranchGroup) -> list[float | None]:
        return [None if i is None else by_id[k][i].union_height for k, i in enumerate(g.ids)]

    group_docs: list[dict[str, Any]] = [{"ids": list(g.ids), "references": sum(i is not None for i in g.ids),
                   "diameter_mm": value_stats(diameters(g), 1e3),
                   "union_height_mm": value_stats(heights(g), 1e3)} for g in groups]
    shared = [d["diameter_mm"] for d in group_docs if d["references"] >= 2]
    ltrs = [ltr(s.measures) if math.isfinite(s.measures.trunk_diameter_30cm)
            and s.measures.trunk_diameter_30cm > 0 else None for s in sides]
    geometric = all(s.geometric for s in sides)
    return {
        "labels": [s.label for s in sides], "anchor": sides[0].label if sides else None,
        "matching": "geometry" if geometric else "order",
        "gate_cm": round(gate_m * 100.0, 6) if geometric else None,
        "branches": value_stats([len(s.features) for s in sides]),
        "trunk_diameter_30cm_mm": value_stats([s.measures.trunk_diameter_30cm for s in sides], 1e3),
        "ltr": value_stats(ltrs),
        "groups_total": len(groups),
        "groups_in_all": sum(d["references"] == len(sides) for d in group_docs),
        "groups_shared": len(shared),
        "shared_by_pair": [[sum(g.ids[i] is not None and g.ids[j] is not None for g in groups)
                            for j in range(len(sides))] for i in range(len(sides))],
        "diameter_std_mm_median": _median([d["std"] for d in shared]),
        "diameter_range_mm_median": _median([d["max"] - d["min"] for d in shared]),
        "diameter_range_mm_max": max((d["max"] - d["min"] for d in shared), default=None),
        "figures": {key: value_stats([s.get(key) for s in summaries]) for key in FIGURE_KEYS},
        "groups": group_docs,
    }


def _median(values: Sequence[float]) -> float | None:
    return round(float(np.median(values)), 6) if len(values) else None
