"""How well a tree explains the cloud it was made from, as a tree directory carries it (``fit.json``).

Written by a reconstruction (and by ``prunevis info --cloud``), read by the tree-directory reader, so the
pruning engine, plans and the window see each branch's point support without the reconstruction code.
docs/tree-format.md describes the file.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import TreeFormatError

FIT_FILE = "fit.json"
FORMAT = "prunevis-fit"
VERSION = 1


@dataclass(frozen=True)
class BranchSupport:
    """points : cloud points attributed to the branch (nearer to it than to any other part and within the
    support distance of its surface); first_points : those in its first ``support_length_m`` from its first
    circle; low : first_points below the threshold the fit was made with."""

    points: int
    first_points: int
    low: bool


@dataclass(frozen=True)
class TreeFit:
    """Cloud-level figures (points measured, the share within ``within_m`` metres of the model surface, the
    median point-to-model distance in metres) and per-branch support by branch id."""

    points: int
    within_m: float
    fraction_within: float
    median_distance_m: float
    support_distance_m: float
    support_length_m: float
    min_points: int
    branches: dict[int, BranchSupport] = field(default_factory=dict)

    @property
    def low_support_ids(self) -> list[int]:
        return sorted(i for i, s in self.branches.items() if s.low)


def fit_json(fit: TreeFit, branch_ids: list[int] | None = None) -> dict[str, Any]:
    """The JSON object of ``fit.json`` (units in the key names), for the branches ``branch_ids`` (all)."""
    keep = set(fit.branches if branch_ids is None else branch_ids)
    return {"format": FORMAT, "version": VERSION, "points": fit.points, "within_m": fit.within_m,
            "fraction_within": fit.fraction_within, "median_distance_m": fit.median_distance_m,
            "support_distance_m": fit.support_distance_m, "support_length_m": fit.support_length_m,
            "low_support_points": fit.min_points,
            "branches": [{"id": i, "points": s.points, "first_points": s.first_points, "low_support": s.low}
                         for i, s in sorted(fit.branches.items()) if i in keep]}


def _number(data: dict, key: str, path: Path, integer: bool = False) -> Any:
    value: Any = data.get(key)
    ok = isinstance(value, int) if integer else isinstance(value, (int, float)) and math.isfinite(value)
    if isinstance(value, bool) or not ok or value < 0:
        raise TreeFormatError(path, f"{key} must be a non-negative {'integer' if integer else 'number'}, "
                              f"found {value!r}")
    return value


def read_fit(data: Any, path: Path, branch_ids: list[int]) -> TreeFit:
    """A TreeFit from the parsed ``fit.json`` at ``path``; every branch id must be one of the tree's."""
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise TreeFormatError(path, f"format must be {FORMAT!r}")
    if data.get("version") != VERSION:
        raise TreeFormatError(path, f"unsupported version {data.get('version')!r} (this reads {VERSION})")
    entries = data.get("branches")
    if not isinstance(entries, list):
        raise TreeFormatError(path, "branches must be a list")
    branches = {}
    for k, entry in enumerate(entries):
        if not isinstance(entry, dict) or entry.get("id") not in branch_ids or isinstance(entry.get("id"), bool):
            raise TreeFormatError(path, f"branches[{k}] needs the id of one of the tree's branches")
        low = entry.get("low_support")
        if not isinstance(low, bool):
            raise TreeFormatError(path, f"branches[{k}].low_support must be true or false")
        branches[int(entry["id"])] = BranchSupport(_number(entry, "points", path, True),
                                                   _number(entry, "first_points", path, True), low)
    return TreeFit(_number(data, "points", path, True), _number(data, "within_m", path),
                   _number(data, "fraction_within", path), _number(data, "median_distance_m", path),
                   _number(data, "support_distance_m", path), _number(data, "support_length_m", path),
                   _number(data, "low_support_points", path, True), branches)
