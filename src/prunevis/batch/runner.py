"""Run jobs on Dask (a LocalCluster by default, or an existing scheduler), skipping trees already done."""

from __future__ import annotations

import contextlib
import json
import os
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from .jobs import Job
from .table import write_table
from .work import process_job, row_path

Progress = Callable[[int, int, dict[str, Any]], None]


def finished_rows(out: Path, jobs: list[Job]) -> dict[str, dict[str, Any]]:
    """Rows of trees already done in ``out`` (a resumed run skips them). Unreadable rows count as not done."""
    done = {}
    for job in jobs:
        path = row_path(out, job.tree_id)
        try:
            row = json.loads(path.read_text())
        except (OSError, ValueError):
            continue
        if isinstance(row, dict) and row.get("tree_id") == job.tree_id and row.get("input") == job.input:
            done[job.tree_id] = row
    return done


@contextlib.contextmanager
def dask_client(scheduler: str | None, workers: int | None) -> Iterator[Any]:
    """A Dask client: to ``scheduler`` when given, else to a LocalCluster with one thread per worker."""
    from distributed import Client, LocalCluster

    if scheduler:
        client = Client(scheduler, timeout="30s")
        try:
            yield client
        finally:
            client.close()
        return
    n = workers or max(1, os.cpu_count() or 1)
    with LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                      silence_logs=40) as cluster, Client(cluster) as client:
        yield client


def run_batch(jobs: list[Job], out: Path, *, scheduler: str | None = None, workers: int | None = None,
              settings_path: str | None = None, serial: bool = False,
              progress: Progress | None = None) -> list[dict[str, Any]]:
    """Process every job not already done in ``out``; return all rows in job order and write the table.

    ``serial`` runs in this process with no Dask at all (the reference the distributed run must match).
    """
    out = Path(out)
    (out / "trees").mkdir(parents=True, exist_ok=True)
    rows = finished_rows(out, jobs)
    todo = [j for j in jobs if j.tree_id not in rows]
    count = len(rows)

    def record(row: dict[str, Any]) -> None:
        nonlocal count
        rows[row["tree_id"]] = row
        count += 1
        if progress:
            progress(count, len(jobs), row)

    if serial or not todo:
        for job in todo:
            record(process_job(job, str(out), settings_path))
    else:
        from distributed import as_completed

        with dask_client(scheduler, workers) as client:
            futures = client.map(process_job, todo, out=str(out), settings_path=settings_path,
                                 key=[f"prunevis-tree-{j.tree_id}" for j in todo], retries=2)
            for future in as_completed(futures):
                record(future.result())
    ordered = [rows[j.tree_id] for j in jobs]
    write_table(ordered, out)
    return ordered
