"""Orchard scale: trees per minute for the full chain with 1 and 2 Dask workers, and engine-only planning
for 10,000 synthetic trees, each beside a plain serial loop measured in the same run.

    scripts/bench batch [--chain-trees 4] [--plan-trees 10000]

Full chain: ``prunevis synth --views front,back`` trees through reconstruct, evaluate, prune. Engine-only:
stacked random trees (benchmarks/bench_engine.py) planned by the LTR algorithm: a serial loop of one-tree
plans, the same work as one vectorized batch, and that batch split over a 2-worker LocalCluster.
"""

from __future__ import annotations

import argparse
import dataclasses
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_engine import random_batch  # noqa: E402

from prunevis.batch.jobs import jobs_from_inputs  # noqa: E402
from prunevis.batch.runner import dask_client, run_batch  # noqa: E402
from prunevis.pruning.algorithms import batch_ltr_algorithm  # noqa: E402
from prunevis.pruning.measure import TreeBatch, measure_batch  # noqa: E402

TARGET = 1.25


def part(batch: TreeBatch, start: int, stop: int) -> TreeBatch:
    n = len(batch.ids)
    return TreeBatch(*[v[start:stop] if isinstance(v, np.ndarray) and v.shape[:1] == (n,) else v
                       for v in (getattr(batch, f.name) for f in dataclasses.fields(batch))])


def plan(batch: TreeBatch) -> np.ndarray:
    return batch_ltr_algorithm(measure_batch(batch), TARGET)


def engine_only(n_trees: int) -> None:
    batch = random_batch(n_trees)
    loop_n = min(n_trees, 500)
    t = time.perf_counter()
    loop = [plan(part(batch, i, i + 1)) for i in range(loop_n)]
    serial = (time.perf_counter() - t) * n_trees / loop_n
    t = time.perf_counter()
    whole = plan(batch)
    vector = time.perf_counter() - t
    assert all(np.array_equal(loop[i][0], whole[i]) for i in range(loop_n)), "batch and loop disagree"
    with dask_client(None, 2) as client:
        halves = [part(batch, 0, n_trees // 2), part(batch, n_trees // 2, n_trees)]
        futures = client.scatter(halves)
        client.gather(client.map(plan, futures, pure=False))  # warm the workers
        t = time.perf_counter()
        results = client.gather(client.map(plan, futures, pure=False))
        dask = time.perf_counter() - t
    assert np.array_equal(np.concatenate(results), whole)
    print(f"engine-only planning, {n_trees} trees x 40 branches (LTR algorithm at {TARGET}):")
    print(f"  serial loop of one-tree plans : {n_trees / serial:10.0f} decisions/s  (baseline, {loop_n} measured)")
    print(f"  one vectorized batch          : {n_trees / vector:10.0f} decisions/s  ({serial / vector:.0f}x)")
    print(f"  batch on 2 Dask workers       : {n_trees / dask:10.0f} decisions/s  ({serial / dask:.0f}x)")


def full_chain(n_trees: int) -> None:
    from prunevis.cli import main as cli

    work = Path(tempfile.mkdtemp(prefix="prunevis-bench-batch-"))
    try:
        inputs = []
        for seed in range(n_trees):
            out = work / f"tree{seed}"
            assert cli(["synth", str(out), "--seed", str(seed), "--views", "front,back"]) == 0
            inputs.append(str(out))
        jobs = jobs_from_inputs(inputs, ("reconstruct", "evaluate", "prune"))
        runs = {}
        for label, kwargs in [("serial loop (no Dask)", {"serial": True}), ("1 worker", {"workers": 1}),
                              ("2 workers", {"workers": 2})]:
            t = time.perf_counter()
            rows = run_batch(jobs, work / label.replace(" ", "_"), **kwargs)
            runs[label] = time.perf_counter() - t
            failed = sum(r["status"] != "ok" for r in rows)
            print(f"  {label:22s}: {n_trees * 60 / runs[label]:6.1f} trees/min  ({runs[label]:.1f} s, "
                  f"{failed} failed)", flush=True)
        base = runs["serial loop (no Dask)"]
        print(f"  scaling: 2 workers / 1 worker = {runs['1 worker'] / runs['2 workers']:.2f}x; "
              f"2 workers / serial = {base / runs['2 workers']:.2f}x")
    finally:
        shutil.rmtree(work, ignore_errors=True)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--chain-trees", type=int, default=4)
    parser.add_argument("--plan-trees", type=int, default=10_000)
    args = parser.parse_args()
    engine_only(args.plan_trees)
    print(f"full chain (synth -> reconstruct -> evaluate -> prune), {args.chain_trees} trees, two views each:")
    full_chain(args.chain_trees)
    return 0


if __name__ == "__main__":
    sys.exit(main())
