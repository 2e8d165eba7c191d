"""The work for one tree, run on a worker: reconstruct, evaluate, prune; its row is written atomically."""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

from ..errors import PrunevisError
from ..model.atomic import write_text_atomic
from .jobs import Job

COLUMNS = ("tree_id", "input", "status", "trunk_diameter_cm", "branch_count", "ltr_before", "ltr_after",
           "cuts", "plan_file", "recall", "precision", "diameter_abs_err_mm_median", "within_5mm_fraction",
           "angle_abs_err_deg_median", "trunk_diameter_err_mm", "cut_agreement_ltr", "reachable_share", "wall_s",
           "error")
ACCURACY_KEYS = ("recall", "precision", "diameter_abs_err_mm_median", "within_5mm_fraction",
                 "angle_abs_err_deg_median", "trunk_diameter_err_mm", "cut_agreement_ltr")


def row_path(out: Path, tree_id: str) -> Path:
    return Path(out) / "trees" / f"{tree_id}.json"


def _reconstruct(src: Path, dst: Path, seed: int) -> Path:
    from ..recon.config import ReconConfig
    from ..recon.pipeline import reconstruct
    from ..recon.writer import write_reconstruction

    return write_reconstruction(reconstruct(src, ReconConfig(seed=seed)), dst)


def _stages(job: Job, out: Path, settings_path: str | None, row: dict[str, Any]) -> None:
    from ..model import load_tree
    from ..model.treedir import is_tree_dir
    from ..pruning.algorithms import ltr_algorithm, mld_algorithm
    from ..pruning.measure import measure_tree
    from ..pruning.plan import make_plan, write_plan
    from ..pruning.settings import load_settings

    settings = load_settings(settings_path)
    target = float(job.options.get("target", settings.target_ltr))
    src = Path(job.input)
    folder = Path(out) / "trees" / job.tree_id
    truth = None
    if "reconstruct" in job.stages:
        tree = load_tree(_reconstruct(src, folder / "recon", int(job.options.get("seed", 0))))
        truth = load_tree(src) if is_tree_dir(src) else None
    else:
        tree = load_tree(src)
        truth = tree if tree.truth is not None else None
    if job.options.get("truth"):
        truth = load_tree(job.options["truth"])
    measures = measure_tree(tree)
    row["trunk_diameter_cm"] = round(measures.trunk_diameter_30cm * 100, 4)
    row["branch_count"] = len(tree.branches)
    if "evaluate" in job.stages and truth is not None:
        from ..evaluate.metrics import evaluate

        summary = evaluate(tree, truth, target, settings.mld).summary
        row.update({k: summary.get(k) for k in ACCURACY_KEYS})
    if "prune" in job.stages:
        algorithm = job.options.get("algorithm", "ltr")
        cuts = (ltr_algorithm(measures, target) if algorithm == "ltr"
                else mld_algorithm(measures, target, settings.mld))
        rule = {"kind": "algorithm", "algorithm": algorithm, "target_ltr": target}
        if job.options.get("access"):
            from ..access import plan_with_access, settings_tool

            plan = plan_with_access(tree, cuts, settings_tool(settings), measures=measures, settings=settings,
                                    rule=rule)
            reached = sum(bool(c["access"]["reachable"]) for c in plan.cuts)
            row["reachable_share"] = round(reached / len(plan.cuts), 4) if plan.cuts else None
        else:
            plan = make_plan(tree, cuts, measures=measures, settings=settings, rule=rule)
        plan_file = write_plan(plan, folder / "plan.json")
        row.update(ltr_before=plan.ltr_before, ltr_after=plan.ltr_after, cuts=len(plan.cuts),
                   plan_file=str(plan_file))


def process_job(job: Job, out: str, settings_path: str | None = None) -> dict[str, Any]:
    """Run ``job``'s stages and return its row (also written to ``OUT/trees/<id>.json``, atomically).

    A failure is recorded in the row's ``error`` and never raised: a failed tree never stops a batch.
    """
    start = time.perf_counter()
    row: dict[str, Any] = dict.fromkeys(COLUMNS)
    row.update(tree_id=job.tree_id, input=job.input)
    try:
        _stages(job, Path(out), settings_path, row)
        row["status"] = "ok"
    except PrunevisError as exc:
        row.update(status="failed", error=str(exc))
    except Exception as exc:  # noqa: BLE001 - a tree's failure is data for the table, not the batch's end
        row.update(status="failed", error=f"{type(exc).__name__}: {exc}")
    row["wall_s"] = round(time.perf_counter() - start, 4)
    write_text_atomic(row_path(Path(out), job.tree_id), json.dumps(row, indent=1) + "\n")
    return row
