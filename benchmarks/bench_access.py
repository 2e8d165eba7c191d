"""Tool access on a real tree: every LTR cut (target 1.0) of TreeViz tree1 x 256 approach directions.

    scripts/bench access                 # or: python benchmarks/bench_access.py [--quick]

In one run this prints, for the workload (all LTR cuts x 256 directions, tool R 1.5 cm, S 30 cm):
- ours, meshes: prunevis.geometry.access.AccessTable on the tree's part meshes (Open3D BVH per part,
  box culling, coarse-to-fine certified bounds, each (path, part) pair measured and refined only when a
  query of the cutting order needs it), then the greedy cutting order; best of N warm runs (BVHs built)
  and the cold first run;
- every pair refined: the same bounds for every pair (the engine before it worked them out on demand),
  once, with a check that the answers (reachable, clearance, direction, blockers) are the same;
- ours, frusta: the same against an obstacle model of 10^4 frusta (the tree's circle chains plus random
  secondary shoots on its branches), meshes left out;
- baseline (brute force): every path sampled at the engine's finest spacing (1.25 mm) and every sample
  measured against every part (no culling, no horizon, no refinement), on a subset of the directions,
  scaled per path to the full workload; the ratio is baseline / ours;
- the greedy order against brute force over all orders on small crowded trees (reachable cuts, ratio).
Timings are wall times (and the process's CPU time, all threads) on this machine, as loaded as it is during
the run; the load average is printed first.

With ``BENCH_ACCESS_AGAINST=<git revision>``: both workloads by this tree and by that revision (its src/),
fresh processes taking turns (3 rounds each, best of 3 warm runs in each), CPU and wall seconds, and
whether the answers (reachable, clearance, direction, blockers, order) are the same.
``BENCH_ACCESS_ONLY_AGAINST=1`` skips the rest.
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

TREE1 = Path(__file__).resolve().parents[1].parent / "shared" / "real" / "treeviz" / "tree1"
FINE_M = 0.00125


def say(text: str) -> None:
    sys.stdout.write(text + "\n")
    sys.stdout.flush()


def shoot_frusta(tree, total: int, seed: int = 0) -> tuple[np.ndarray, ...]:
    """The tree's circle chains as frusta (piece -1 the trunk, k for branch k), topped up to ``total`` with
    5-module secondary shoots (6-14 cm, r 2-4 mm) starting on random branch centre-line points."""
    rng = np.random.default_rng(seed)
    p0, r0, p1, r1, piece = [], [], [], [], []
    chains = [(-1, tree.trunk.circles)] + [(k, b.circles) for k, b in enumerate(tree.branches)]
    for pid, c in chains:
        p0.append(c.centers[:-1]), p1.append(c.centers[1:]), r0.append(c.radii[:-1]), r1.append(c.radii[1:])
        piece.append(np.full(len(c) - 1, pid))
    n_shoots = (total - sum(len(x) for x in r0)) // 5
    parent = rng.integers(0, len(tree.branches), n_shoots)
    for s, k in enumerate(parent):
        c = tree.branches[k].circles.centers
        base = c[rng.integers(0, len(c))]
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        t = np.linspace(0, rng.uniform(0.06, 0.14), 6)[:, None]
        pts = base + t * d
        r = np.linspace(rng.uniform(0.002, 0.004), 0.001, 6)
        p0.append(pts[:-1]), p1.append(pts[1:]), r0.append(r[:-1]), r1.append(r[1:])
        piece.append(np.full(5, 1000 + s))
    return tuple(np.concatenate(x) for x in (p0, r0, p1, r1, piece))


def brute_per_path(obstacles, table, frusta: bool, n_dirs: int) -> float:
    """Seconds per path of the brute-force baseline, measured on ``n_dirs`` directions of every cut."""
    tool = table.tool
    d = table.directions[:, :n_dirs].reshape(-1, 3)
    p = np.repeat(table.points, n_dirs, axis=0)
    a, b = p - tool.standoff_m * d, p - tool.radius_m * d
    n = int(np.ceil((tool.standoff_m - tool.radius_m) / FINE_M)) + 1
    pts = (a[:, None] + np.linspace(0, 1, n)[None, :, None] * (b - a)[:, None]).reshape(-1, 3)
    t = time.perf_counter()
    if frusta:
        from prunevis.geometry.frustum import point_frustum_distance

        f = obstacles.frusta
        for s in range(0, len(pts), 200):
            q = pts[s:s + 200, None]
            point_frustum_distance(q, f.p0[None], f.e[None], f.length[None], f.r0[None], f.r1[None])
    else:
        obstacles.meshes.brute_distances(pts)
    return (time.perf_counter() - t) / len(a)


def run_workload(label: str, tree, ids, obstacles, frusta: bool, repeats: int, brute_dirs: int) -> None:
    from prunevis.access import access_table
    from prunevis.geometry.access import Tool

    tool = Tool(0.015, 0.30)
    t = time.perf_counter()
    table = access_table(tree, ids, tool, obstacles=obstacles)
    cold = time.perf_counter() - t
    times, cpu = [], []
    for _ in range(repeats):
        t, c = time.perf_counter(), time.process_time()
        table = access_table(tree, ids, tool, obstacles=obstacles)
        found = table.cutting_order(ids)
        times.append(time.perf_counter() - t)
        cpu.append(time.process_time() - c)
    paths = table.directions.shape[0] * table.directions.shape[1]
    ours = min(times)
    full, full_cpu, same = full_refinement(table, ids, found)
    brute = brute_per_path(obstacles, table, frusta, brute_dirs) * paths
    reach = sum(c.reachable for c in found)
    say(f"{label}: {len(ids)} cuts x 256 directions = {paths} paths; ours {ours:.3f} s wall, {min(cpu):.3f} s CPU "
        f"(best of {repeats}; cold {cold:.3f} s); every pair refined {full:.3f} s wall, {full_cpu:.3f} s CPU -> "
        f"{full / ours:.1f}x, same answers: {same}; brute force {brute:.2f} s (from {brute_dirs} directions per cut) "
        f"-> {brute / ours:.0f}x; {reach}/{len(ids)} cuts reachable")


def full_refinement(table, ids, found) -> tuple[float, float, bool]:
    """Wall and CPU seconds of the same paths with every (path, part) pair refined (the engine before it
    worked bounds out on demand), then the cutting order on it; and whether its answers equal ``found``.
    ``table`` keeps those bounds."""
    from prunevis.geometry.access import HORIZON_M
    from prunevis.geometry.paths import segment_lower_bounds

    tool = table.tool
    t, c = time.perf_counter(), time.process_time()
    start = (table.points[:, None] - tool.standoff_m * table.directions).reshape(-1, 3)
    tip = (table.points[:, None] - tool.radius_m * table.directions).reshape(-1, 3)
    table.bounds = segment_lower_bounds(start, tip, table.obstacles, HORIZON_M).reshape(table.bounds.shape)
    again = table.cutting_order(ids)  # on the bounds just set, all final
    wall, cpu = time.perf_counter() - t, time.process_time() - c
    same = all((a.branch, a.reachable, a.clearance_m, a.blocked_by) == (b.branch, b.reachable, b.clearance_m,
                                                                        b.blocked_by)
               and np.array_equal(a.direction, b.direction) for a, b in zip(found, again, strict=True))
    return wall, cpu, same


def order_against_brute_force(trees: int) -> None:
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "geometry"))
    from access_trees import crowded_tree

    from prunevis.access import access_table
    from prunevis.geometry.access import Tool

    ratios, blocked = [], 0
    for seed in range(trees):
        tree = crowded_tree(seed, 6)
        table = access_table(tree, tree.branch_ids, Tool(), n_directions=64)
        best = max(sum(c.reachable for c in table.evaluate(list(p))) for p in itertools.permutations(tree.branch_ids))
        greedy = sum(c.reachable for c in table.cutting_order(tree.branch_ids))
        naive = sum(c.reachable for c in table.evaluate(tree.branch_ids))
        blocked += naive < best
        ratios.append(greedy / best if best else 1.0)
    say(f"order: {trees} crowded 6-branch trees x 64 directions, all 720 orders each: greedy / best reachable "
        f"= {np.mean(ratios):.3f} (min {min(ratios):.3f}); thickest-first fell short of the best on {blocked}")


def load_tree1():
    from prunevis.model import load_tree
    from prunevis.pruning.algorithms import ltr_algorithm
    from prunevis.pruning.measure import measure_tree

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        tree = load_tree(TREE1)
    return tree, ltr_algorithm(measure_tree(tree), 1.0)


def workload_child(kind: str, out: str) -> None:
    """One workload (``kind`` meshes or frusta) in this process: best of 3 warm runs, answers, as JSON."""
    import prunevis
    from prunevis.access import access_table
    from prunevis.geometry.access import Tool
    from prunevis.geometry.obstacles import TreeObstacles

    tree, ids = load_tree1()
    obstacles = TreeObstacles(tree) if kind == "meshes" else \
        TreeObstacles(tree, shoot_frusta(tree, 10_000), meshes=False)
    tool = Tool(0.015, 0.30)
    access_table(tree, ids, tool, obstacles=obstacles).cutting_order(ids)  # BVHs built
    wall, cpu = [], []
    for _ in range(3):
        t, c = time.perf_counter(), time.process_time()
        found = access_table(tree, ids, tool, obstacles=obstacles).cutting_order(ids)
        wall.append(time.perf_counter() - t)
        cpu.append(time.process_time() - c)
    answers = [[a.branch, a.order, bool(a.reachable), float(a.clearance_m), [str(k) for k in a.blocked_by],
                [float(x) for x in a.direction]] for a in found]
    Path(out).write_text(json.dumps({"wall": min(wall), "cpu": min(cpu), "answers": answers,
                                     "source": str(Path(prunevis.__file__).parent)}))


def against_revision(rev: str, rounds: int = 3) -> None:
    """Both workloads by this tree and by revision ``rev``, fresh processes taking turns."""
    say(f"\naccess workloads against {rev} (fresh processes taking turns, {rounds} rounds each, best; "
        f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores)")
    with tempfile.TemporaryDirectory() as tmp:
        archive = subprocess.run(["git", "archive", rev, "src"], cwd=Path(__file__).resolve().parents[1],
                                 check=True, capture_output=True).stdout
        subprocess.run(["tar", "-x", "-C", tmp], input=archive, check=True)
        for kind in ("meshes", "frusta"):
            runs: dict[str, list[dict]] = {"old": [], "new": []}
            for _ in range(rounds):
                for who, path in (("new", None), ("old", Path(tmp) / "src")):
                    env = dict(os.environ)
                    if path is not None:
                        env["PYTHONPATH"] = str(path)
                    out = Path(tmp) / f"{who}.json"
                    subprocess.run([sys.executable, __file__, "--workload-child", kind, str(out)], env=env,
                                   check=True)
                    runs[who].append(json.loads(out.read_text()))
            new, old = runs["new"], runs["old"]
            assert old[0]["source"].startswith(tmp), old[0]["source"]
            c1, w1 = min(r["cpu"] for r in new), min(r["wall"] for r in new)
            c0, w0 = min(r["cpu"] for r in old), min(r["wall"] for r in old)
            same = new[0]["answers"] == old[0]["answers"]
            say(f"{kind}: {rev} {c0:.3f} s CPU, {w0:.3f} s wall; this tree {c1:.3f} s CPU, {w1:.3f} s wall -> "
                f"{c0 / c1:.1f}x CPU, {w0 / w1:.1f}x wall; same answers: {same}")


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args()
    from prunevis.geometry.obstacles import TreeObstacles

    if not TREE1.is_dir():
        say(f"bench access: {TREE1} is not present")
        return
    tree, ids = load_tree1()
    verts = len(tree.trunk.mesh.vertices if tree.trunk.mesh else []) + sum(len(b.mesh.vertices) for b in tree.branches
                                                                            if b.mesh is not None)
    say(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    say(f"tree1: {len(tree.branches)} branches, {verts} mesh vertices loaded; LTR 1.0 cuts {ids}")
    repeats = 1 if args.quick else 3
    run_workload("meshes", tree, ids, TreeObstacles(tree), False, repeats, 4 if args.quick else 8)
    frusta = shoot_frusta(tree, 10_000)
    run_workload(f"frusta ({len(frusta[1])})", tree, ids, TreeObstacles(tree, frusta, meshes=False), True, repeats,
                 2 if args.quick else 4)
    order_against_brute_force(4 if args.quick else 20)


if __name__ == "__main__":
    if sys.argv[1:2] == ["--workload-child"]:
        workload_child(*sys.argv[2:4])
    else:
        if not os.environ.get("BENCH_ACCESS_ONLY_AGAINST"):
            main()
        if os.environ.get("BENCH_ACCESS_AGAINST"):
            against_revision(os.environ["BENCH_ACCESS_AGAINST"])
