"""``prunevis batch INPUTS... --do reconstruct,evaluate,prune --out RESULTS``: many trees in one run."""

from __future__ import annotations

import argparse
import sys

HELP = "process many trees (tree or capture directories, or a batch file) on a local or remote Dask cluster"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("inputs", nargs="+", help="tree directories, capture directories or batch files (.json)")
    parser.add_argument("--do", default="prune", help="stages, comma-separated: reconstruct,evaluate,prune")
    parser.add_argument("--out", required=True, help="results folder (resumable: trees already done are skipped)")
    parser.add_argument("--scheduler", help="address of an existing Dask scheduler, e.g. tcp://host:8786")
    parser.add_argument("--workers", type=int, help="local workers (default: one per core)")
    parser.add_argument("--serial", action="store_true", help="run in this process, without Dask")
    parser.add_argument("--access", action="store_true",
                        help="check every cut for tool access; the table gains each tree's share of reachable cuts")


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from ..batch.jobs import jobs_from_inputs, parse_stages
    from ..batch.runner import run_batch
    from ..errors import PrunevisError

    if args.workers is not None and args.workers < 1:
        raise PrunevisError(f"--workers must be at least 1, got {args.workers}")
    jobs = jobs_from_inputs(args.inputs, parse_stages(args.do))
    if args.access:
        from dataclasses import replace

        jobs = [replace(j, options={**j.options, "access": True}) for j in jobs]

    def progress(done: int, total: int, row: dict) -> None:
        status = row["status"] if row["status"] == "ok" else f"FAILED: {row['error']}"
        print(f"[{done}/{total}] {row['tree_id']}: {status} ({row['wall_s']:.2f} s)", file=sys.stderr)

    rows = run_batch(jobs, Path(args.out), scheduler=args.scheduler, workers=args.workers,
                     settings_path=args.settings, serial=args.serial, progress=progress)
    failed = sum(r["status"] != "ok" for r in rows)
    print(f"{len(rows)} trees, {failed} failed: {Path(args.out) / 'results.csv'}, {Path(args.out) / 'summary.md'}")
    return 0
