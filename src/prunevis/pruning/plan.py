"""Pruning plans for robots: which branches to cut, where (cut point, cut-plane normal) and from which side.

Written as JSON (schema: ``prunevis/schemas/plan.schema.json``, validated on read) or CSV; writes are atomic.
Units are in the field names; points are in the tree directory's frame (metres, +z up).
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, cast

import numpy as np

from ..errors import PrunevisError, PruningError
from ..model.atomic import write_text_atomic
from ..model.textio import read_json
from ..model.tree import Tree
from .measure import BranchArrays, TreeMeasures, ltr, measure_tree
from .settings import Settings

if TYPE_CHECKING:
    from .session import PruningSession

PLAN_FORMAT = "prunevis-plan"
PLAN_VERSION = 2
CSV_COLUMNS = ("branch", "diameter_cm", "lcsa_cm2", "angle_deg", "ratio", "union_height_m",
               "cut_point_x_m", "cut_point_y_m", "cut_point_z_m", "cut_normal_x", "cut_normal_y", "cut_normal_z",
               "approach_x", "approach_y", "approach_z", "order", "reachable", "clearance_m", "blocked_by",
               "low_support")


@dataclass(frozen=True)
class Plan:
    """A pruning plan as plain JSON-ready data: see ``plan.schema.json`` for every field."""

    tree: str
    ltr_before: float
    ltr_after: float
    rule: dict
    frame: dict
    trunk: dict
    cuts: tuple[dict, ...] = ()
    tree_path: str | None = None
    tool: dict | None = None
    band_after: str | None = None
    extra: dict = field(default_factory=dict)

    @property
    def branch_ids(self) -> list[int]:
        return [int(c["branch"]) for c in self.cuts]

    def to_dict(self) -> dict:
        out = {"format": PLAN_FORMAT, "version": PLAN_VERSION, "tree": self.tree, "tree_path": self.tree_path,
               "ltr_before": self.ltr_before, "ltr_after": self.ltr_after, "band_after": self.band_after,
               "rule": self.rule, "frame": self.frame, "trunk": self.trunk, "cuts": [dict(c) for c in self.cuts]}
        if out["band_after"] is None:
            del out["band_after"]
        if self.tool is not None:
            out["tool"] = dict(self.tool)
        return {**self.extra, **out}


APPROACH_MIN_HORIZONTAL = math.sin(math.radians(5.0))  # axes steeper than 85 deg from horizontal: no approach
APPROACH_MIN_OFFSET_M = 0.005  # a cut point this close (m) to the trunk axis gives no radial direction either


def _horizontal_unit(v: np.ndarray, minimum: float) -> tuple[np.ndarray, np.ndarray]:
    """(k, 3) unit horizontal parts of ``v`` (k, 3), and (k,) True where that part is at least ``minimum``."""
    h = v * np.array([1.0, 1.0, 0.0])
    length = np.linalg.norm(h, axis=1)
    ok = length >= minimum
    return h / np.where(ok, length, 1.0)[:, None], ok


def cut_geometry(arrays: BranchArrays, index: np.ndarray, cut_distance_m: float | None = None
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Cut points (k, 3) m, cut normals (k, 3) and approach directions (k, 3) of branches ``index`` (k,).

    Cut point, on the branch axis (the line through the first circle centre along the branch direction N):
    with ``cut_distance_m`` None, the first circle centre; otherwise ``cut_distance_m`` metres along N beyond
    where the axis leaves the trunk surface (the trunk as the cylinder about the trunk direction d through
    the union u, of the trunk radius at u). Where the axis never leaves that cylinder's surface (it passes
    beside the trunk, or runs along it), there is no such point and the cut falls back to the first circle
    centre, as with None. Cut normal: N (pointing away from the trunk).
    Approach (unit, horizontal): the tool moves in along the branch, -(horizontal part of N), while N is more
    than 5 deg from vertical; for a steeper branch, radially inward, -(horizontal direction from the trunk
    axis to the cut point), while the cut point is at least 5 mm off that axis; else -x. Each choice is
    well conditioned, so the approach does not swing with small changes of a cut point above the union.
    """
    c0 = arrays.first_center[index]
    n = arrays.direction[index]
    u = arrays.union_point[index]
    d = arrays.trunk_direction[index]
    radius = arrays.trunk_diameter_at_union[index] / 2.0

    def across(v: np.ndarray) -> np.ndarray:  # the part of v (k, 3) perpendicular to the trunk direction
        return v - np.einsum("kj,kj->k", v, d)[:, None] * d

    s = np.zeros(len(index))
    if cut_distance_m is not None:
        w0, pn = across(c0 - u), across(n)
        a = np.einsum("kj,kj->k", pn, pn)
        b = 2.0 * np.einsum("kj,kj->k", w0, pn)
        c = np.einsum("kj,kj->k", w0, w0) - radius**2
        disc = b * b - 4.0 * a * c
        meets = (a > 1e-12) & (disc >= 0.0)
        s_surface = (-b + np.sqrt(np.where(meets, disc, 0.0))) / (2.0 * np.where(meets, a, 1.0))
        s = np.where(meets, s_surface + float(cut_distance_m), 0.0)
    point = c0 + s[:, None] * n
    along, along_ok = _horizontal_unit(n, APPROACH_MIN_HORIZONTAL)
    radial, radial_ok = _horizontal_unit(across(point - u), APPROACH_MIN_OFFSET_M)
    out = np.where(along_ok[:, None], along, np.where(radial_ok[:, None], radial, np.array([1.0, 0.0, 0.0])))
    return point, n.copy(), -out


def _round(values: Iterable[float], digits: int = 6) -> list[float]:
    return [round(float(v), digits) + 0.0 for v in values]  # + 0.0: no negative zeros


RECORDS_WITH_SENSOR = ("reconstruction.json", "stereo_report.json")  # written beside a reconstructed tree


def _recorded_sensor(tree: Tree) -> np.ndarray | None:
    """The sensor_to_tree (4, 4) a reconstruction recorded in the tree's directory, or None."""
    folder = None if tree.path is None else Path(tree.path)
    for name in RECORDS_WITH_SENSOR if folder is not None and folder.is_dir() else ():
        record = folder / name  # type: ignore[operator]
        doc = read_json(record) if record.is_file() else None
        if isinstance(doc, dict) and doc.get("sensor_to_tree") is not None:
            arr = np.asarray(doc["sensor_to_tree"], dtype=float)
            if arr.shape != (4, 4) or not np.isfinite(arr).all():
                raise PrunevisError(f"{record}: sensor_to_tree must be a finite 4x4 matrix")
            return arr
    return None


def tree_frame(tree: Tree) -> dict:
    """The frame block of a plan: the tree directory's frame, with sensor_to_tree when the truth has it
    or the tree's reconstruction recorded it."""
    s2t_arr = _recorded_sensor(tree) if tree.truth is None or tree.truth.sensor_to_tree is None else \
        np.asarray(tree.truth.sensor_to_tree, dtype=float).reshape(4, 4)
    s2t = None if s2t_arr is None else s2t_arr.tolist()
    return {"name": "tree", "description": "the tree directory's frame: metres, +z up",
            "units": "m", "up": [0.0, 0.0, 1.0], "ground_z_m": float(tree.ground_z), "sensor_to_tree": s2t}


def make_plan(tree: Tree, cut_ids: Iterable[int], *, measures: TreeMeasures | None = None,
              rule: dict | None = None, settings: Settings | None = None, cut_distance_m: float | None = None,
              base_cut_ids: Iterable[int] = (), tool: dict | None = None,
              access: dict[int, dict] | None = None) -> Plan:
    """A plan cutting ``cut_ids`` (in that order) from ``tree`` whose ``base_cut_ids`` are already gone.

    ``rule`` describes how the cuts were chosen (default ``{"kind": "manual"}``); ``cut_distance_m`` places
    the cut point (None: ``settings.cut_distance_m``, and None there: at the first circle). With ``access``
    (branch id -> {"approach": (3,) checked direction, "reachable", "clearance_m", "blocked_by", "order"},
    as the tool-access check gives it) and ``tool`` ({"radius_m", "standoff_m"}), each cut carries its
    access block and checked approach, and the cuts are listed by their "order".
    """
    measures = measures or measure_tree(tree)
    settings = settings or Settings()
    if cut_distance_m is None:
        cut_distance_m = settings.cut_distance_m
    if cut_distance_m is not None and not (math.isfinite(cut_distance_m) and cut_distance_m >= 0):
        raise PruningError(f"cut distance must be >= 0 m, got {cut_distance_m}")
    base = [int(b) for b in base_cut_ids]
    ids = list(dict.fromkeys(int(b) for b in cut_ids))
    if access is not None:
        ids.sort(key=lambda b: int(access[b]["order"]))
    arr = measures.arrays
    index = arr.index_of(ids)
    points, normals, approach = cut_geometry(arr, index, cut_distance_m)
    if access is not None:
        approach = np.array([access[b]["approach"] for b in ids], np.float64).reshape(-1, 3)
    cuts = tuple({
        "branch": b, "diameter_cm": round(float(arr.diameter[i]) * 100, 4),
        "lcsa_cm2": round(float(arr.lcsa[i]) * 1e4, 4), "angle_deg": round(math.degrees(float(arr.angle[i])), 3),
        "ratio": round(float(arr.ratio[i]), 5), "union_height_m": round(float(arr.union_height[i]), 5),
        "cut_point_m": _round(p), "cut_normal": _round(nv), "approach": _round(a),
    } | ({} if access is None else {"access": _access_block(access[b])})
        for b, i, p, nv, a in zip(ids, index, points, normals, approach))
    after = ltr(measures, base + ids)
    rule = dict(rule or {"kind": "manual"})
    rule.setdefault("cut_distance_m", cut_distance_m)
    cuts = _flag_low_support(cuts, tree)
    trunk = {"diameter_cm": round(measures.trunk_diameter_30cm * 100, 4),
             "tcsa_cm2": round(measures.tcsa * 1e4, 4), "circumference_cm": round(measures.tc * 100, 4)}
    return Plan(tree=tree.name, ltr_before=round(ltr(measures, base), 6), ltr_after=round(after, 6), rule=rule,
                frame=tree_frame(tree), trunk=trunk, cuts=cuts,
                tree_path=None if tree.path is None else str(tree.path), band_after=settings.band(after).name,
                tool=None if tool is None else {k: float(tool[k]) for k in ("radius_m", "standoff_m")})


def _access_block(found: dict) -> dict:
    return {"reachable": bool(found["reachable"]), "clearance_m": round(float(found["clearance_m"]), 5),
            "blocked_by": list(found["blocked_by"]), "order": int(found["order"])}


def _flag_low_support(cuts: tuple[dict, ...], tree: Tree) -> tuple[dict, ...]:
    """The cuts, those of branches the tree's fit marks low-support (``Tree.fit``, model/fit.py) with
    ``"low_support": true`` (few cloud points in their first 10 cm: their diameter is uncertain)."""
    low = set() if tree.fit is None else set(tree.fit.low_support_ids)
    return tuple(c | {"low_support": True} if c["branch"] in low else c for c in cuts)


def plan_to_json(plan: Plan) -> str:
    return json.dumps(plan.to_dict(), indent=2) + "\n"


def plan_to_csv(plan: Plan) -> str:
    """One row per cut, the columns of ``CSV_COLUMNS`` (the rest of the plan is in the JSON form);
    low_support is "true" or empty; the access columns are empty without an access check, blocked_by is
    ";"-separated."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(CSV_COLUMNS)
    for c in plan.cuts:
        writer.writerow([c["branch"], c["diameter_cm"], c.get("lcsa_cm2", ""), c.get("angle_deg", ""),
                         c.get("ratio", ""), c.get("union_height_m", ""), *c["cut_point_m"], *c["cut_normal"],
                         *c["approach"], *_access_columns(c.get("access")),
                         "true" if c.get("low_support") else ""])
    return buf.getvalue()


def _access_columns(access: dict | None) -> list:
    if access is None:
        return ["", "", "", ""]
    return [access["order"], str(access["reachable"]).lower(), access["clearance_m"],
            ";".join(str(b) for b in access["blocked_by"])]


def write_plan(plan: Plan, path: Path | str) -> Path:
    """Write ``plan`` atomically: CSV when ``path`` ends in .csv, JSON otherwise."""
    p = Path(path)
    write_text_atomic(p, plan_to_csv(plan) if p.suffix.lower() == ".csv" else plan_to_json(plan))
    return p


def plan_schema() -> dict:
    """The published JSON schema of plan files."""
    return json.loads(resources.files("prunevis").joinpath("schemas/plan.schema.json").read_text("utf-8"))


def validate_plan_dict(data: object, where: str = "plan") -> dict:
    """``data`` itself once it follows the schema; else raise PrunevisError (one line naming ``where``)."""
    import jsonschema

    validator = jsonschema.Draft202012Validator(plan_schema())
    errors = sorted(validator.iter_errors(data), key=lambda e: list(e.absolute_path))
    if errors:
        err = errors[0]
        at = "/".join(str(p) for p in err.absolute_path) or "top level"
        raise PrunevisError(f"{where}: not a valid pruning plan at {at}: {err.message}")
    return cast(dict, data)  # the schema's top level is "type": "object"


def plan_from_dict(data: object, where: str = "plan") -> Plan:
    """The plan in a JSON value (as read from a plan file), once it follows the schema."""
    data = validate_plan_dict(data, where)
    known = {"format", "version", "tree", "tree_path", "ltr_before", "ltr_after", "band_after", "rule", "frame",
             "trunk", "cuts", "tool"}
    return Plan(tree=data["tree"], ltr_before=float(data["ltr_before"]), ltr_after=float(data["ltr_after"]),
                rule=data["rule"], frame=data["frame"], trunk=data["trunk"], cuts=tuple(data["cuts"]),
                tree_path=data.get("tree_path"), band_after=data.get("band_after"), tool=data.get("tool"),
                extra={k: v for k, v in data.items() if k not in known})


def read_plan(path: Path | str) -> Plan:
    """Read and validate a JSON plan file."""
    p = Path(path)
    data = read_json(p)
    return plan_from_dict(data, str(p))


def apply_plan(session: PruningSession, plan: Plan, diameter_tolerance_cm: float = 0.05) -> frozenset[int]:
    """Cut the plan's branches in ``session`` as one undo step; returns the ids cut.

    Raises PruningError when a branch is unknown or its diameter differs from the plan's by more than
    ``diameter_tolerance_cm`` (the plan was made for another tree).
    """
    measures = session.measures
    ids = plan.branch_ids
    index = measures.arrays.index_of(ids)
    for cut, i in zip(plan.cuts, index):
        have = float(measures.arrays.diameter[i]) * 100
        if abs(have - float(cut["diameter_cm"])) > diameter_tolerance_cm:
            raise PruningError(f"plan for {plan.tree!r} does not fit this tree: branch {cut['branch']} is "
                               f"{have:.2f} cm here, {float(cut['diameter_cm']):.2f} cm in the plan")
    return session.cut_branches(ids)
