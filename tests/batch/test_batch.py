from __future__ import annotations

import json
import os
import signal
from pathlib import Path

import psutil
import pytest

from prunevis.batch.jobs import Job, jobs_from_file, jobs_from_inputs, parse_stages
from prunevis.batch.runner import run_batch
from prunevis.cli import main
from prunevis.errors import PrunevisError
from prunevis.model import write_tree_dir
from prunevis.synth.tree import generate_tree

VOLATILE = ("wall_s", "plan_file")  # timing, and the results folder's own path


@pytest.fixture(scope="module")
def trees(tmp_path_factory) -> list[Path]:
    root = tmp_path_factory.mktemp("orchard")
    return [write_tree_dir(generate_tree(seed), root / f"tree{seed:02d}") for seed in range(20)]


def _stable(rows: list[dict]) -> list[dict]:
    return [{k: v for k, v in r.items() if k not in VOLATILE} for r in rows]


def test_twenty_trees_on_two_workers_match_a_serial_run(trees, tmp_path) -> None:
    jobs = jobs_from_inputs([str(t) for t in trees], parse_stages("evaluate,prune"))
    serial = run_batch(jobs, tmp_path / "serial", serial=True)
    dask = run_batch(jobs, tmp_path / "dask", workers=2)
    assert _stable(dask) == _stable(serial)
    assert all(r["status"] == "ok" for r in dask)
    assert all(r["ltr_after"] <= 1.25 < r["ltr_before"] or r["cuts"] == 0 for r in dask)
    assert all(r["recall"] == 1.0 for r in dask)  # each tree is evaluated against its own exact truth
    for row in dask:
        plan = json.loads(Path(row["plan_file"]).read_text())
        assert len(plan["cuts"]) == row["cuts"]
    import pyarrow.parquet as pq

    table = pq.read_table(tmp_path / "dask" / "results.parquet")
    assert table.num_rows == 20 and table.column("tree_id").to_pylist() == [j.tree_id for j in jobs]
    assert (tmp_path / "dask" / "results.csv").read_text().count("\n") == 21
    assert "20 trees: 20 done" in (tmp_path / "dask" / "summary.md").read_text()


def test_a_failed_tree_never_stops_the_batch_and_a_rerun_skips_finished_trees(trees, tmp_path) -> None:
    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / "tree.json").write_text("{ not json")
    jobs = jobs_from_inputs([str(trees[0]), str(broken), str(trees[1])], ("prune",))
    seen: list[str] = []
    rows = run_batch(jobs, tmp_path / "out", serial=True, progress=lambda d, n, r: seen.append(r["tree_id"]))
    assert [r["status"] for r in rows] == ["ok", "failed", "ok"]
    assert "tree.json" in rows[1]["error"] and "invalid JSON" in rows[1]["error"]
    done_file = tmp_path / "out" / "trees" / f"{jobs[0].tree_id}.json"
    stamp = done_file.stat().st_mtime_ns
    (tmp_path / "out" / "trees" / f"{jobs[2].tree_id}.json").unlink()  # as if the run was killed before it
    seen.clear()
    again = run_batch(jobs, tmp_path / "out", serial=True, progress=lambda d, n, r: seen.append(r["tree_id"]))
    assert seen == [jobs[2].tree_id]
    assert done_file.stat().st_mtime_ns == stamp
    assert _stable(again) == _stable(rows)


def test_killing_a_worker_mid_run_loses_and_duplicates_nothing(trees, tmp_path) -> None:
    jobs = jobs_from_inputs([str(t) for t in trees], ("evaluate", "prune"))
    killed: list[int] = []

    def kill_one_worker(done: int, total: int, row: dict) -> None:
        if killed:
            return
        workers = [p for p in psutil.Process().children(recursive=True)
                   if any("spawn_main" in part for part in p.cmdline())]
        if workers:
            killed.append(workers[0].pid)
            os.kill(workers[0].pid, signal.SIGKILL)

    rows = run_batch(jobs, tmp_path / "out", workers=2, progress=kill_one_worker)
    assert killed, "no worker process was found to kill"
    assert [r["tree_id"] for r in rows] == [j.tree_id for j in jobs]
    assert all(r["status"] == "ok" for r in rows)
    assert sorted(p.name for p in (tmp_path / "out" / "trees").glob("*.json")) == sorted(
        f"{j.tree_id}.json" for j in jobs)


def test_batch_file_with_per_tree_options_and_cli(trees, tmp_path, capsys) -> None:
    listing = tmp_path / "orchard.json"
    listing.write_text(json.dumps({"trees": [
        {"input": str(trees[2]), "id": "row1-a", "target": 2.0},
        {"input": str(trees[3]), "id": "row1-b", "algorithm": "mld"}]}))
    jobs = jobs_from_file(listing, ("prune",))
    assert [j.tree_id for j in jobs] == ["row1-a", "row1-b"] and jobs[0].options == {"target": 2.0}
    assert main(["batch", str(listing), "--do", "prune", "--out", str(tmp_path / "r"), "--serial"]) == 0
    rows = {r["tree_id"]: r for r in (json.loads(p.read_text()) for p in (tmp_path / "r" / "trees").glob("*.json"))}
    assert rows["row1-a"]["ltr_after"] <= 2.0
    assert json.loads(Path(rows["row1-b"]["plan_file"]).read_text())["rule"]["algorithm"] == "mld"


@pytest.mark.parametrize("args, words", [
    (["--do", "cook"], "--do takes"),
    (["--do", "prune", "--workers", "0"], "--workers"),
])
def test_bad_batch_requests_are_one_line_errors(trees, tmp_path, capsys, args, words) -> None:
    assert main(["batch", str(trees[0]), "--out", str(tmp_path / "o"), *args]) == 2
    err = capsys.readouterr().err.strip()
    assert words in err and "\n" not in err


def test_missing_inputs_and_bad_batch_files(tmp_path) -> None:
    with pytest.raises(PrunevisError, match="not a tree directory"):
        jobs_from_inputs([str(tmp_path / "nope")], ("prune",))
    bad = tmp_path / "b.json"
    bad.write_text(json.dumps({"trees": [{"input": "x", "algorithm": "best"}]}))
    with pytest.raises(PrunevisError, match="algorithm"):
        jobs_from_file(bad, ("prune",))
    assert Job("a", "b", ("prune",)).options == {}


def test_the_full_chain_reconstructs_evaluates_and_prunes_a_captured_tree(tmp_path) -> None:
    out = tmp_path / "tree"
    assert main(["synth", str(out), "--seed", "4", "--views", "front,back"]) == 0
    jobs = jobs_from_inputs([str(out)], parse_stages("reconstruct,evaluate,prune"))
    (row,) = run_batch(jobs, tmp_path / "results", serial=True)
    assert row["status"] == "ok", row["error"]
    assert (tmp_path / "results" / "trees" / jobs[0].tree_id / "recon" / "tree.json").is_file()
    assert row["recall"] is not None and row["recall"] > 0.3  # evaluated against the synthetic truth
    assert row["ltr_after"] is not None and row["branch_count"] > 3
