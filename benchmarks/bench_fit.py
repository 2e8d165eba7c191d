"""Fit figures on real clouds: ``scripts/bench fit``.

For aRchi's tree 1 (``../shared/real/clouds/archi-tree1``) against TreeQSM's model of the same cloud
(``../shared/real/qsm/Tree_1_TreeQSM.txt``): the share of the cloud within 1 cm and the median distance for
all of TreeQSM's cylinders, for its trunk and primary cylinders (BranchOrder <= 1), and for the QSM as
prunevis reads it (trunk and primaries as stacked circles, measured as a reconstruction is). Then
``prunevis reconstruct`` on each real tree cloud (aRchi's tree 1, AdTree's tree1 and tree7) with the fit of
its result, and AdTree's house (which must be refused). Times: the exact distance computation beside a
baseline measured in the same run, cKDTree's nearest-neighbour query of the cloud against the model's
circle centres (what any distance needs at least).

With ``BENCH_FIT_AGAINST=<git revision>`` (e.g. ``main``): the distances of 15k and 10^6 points (more with
``BENCH_FIT_POINTS=15e3,1e6,1e7``) sampled on a synthetic tree (``generate_tree(1)``, 1 mm noise, 2 % stray
points, at UTM-sized coordinates) to its frusta, by this tree and by that revision, fresh processes taking
turns, CPU and wall seconds, and the largest difference between the two results (within 25 cm, where both
are exact). ``BENCH_FIT_ONLY_AGAINST=1`` skips the real-data part.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from prunevis.model import load_tree
from prunevis.model.qsm import read_table
from prunevis.recon.clouds import read_cloud
from prunevis.recon.fit_figures import coverage, cylinder_frusta, distances, tree_frusta

REAL = Path(__file__).resolve().parents[1].parent / "shared" / "real"


def _figures(name: str, points: np.ndarray, frusta) -> None:  # noqa: ANN001
    from scipy.spatial import cKDTree

    start = time.perf_counter()
    cKDTree(np.vstack([frusta.starts, frusta.ends])).query(points, k=1)
    base = time.perf_counter() - start
    start = time.perf_counter()
    cov = coverage(distances(points, frusta)[0])
    took = time.perf_counter() - start
    print(f"{name:<44} {len(frusta):>6} {100 * cov['fraction_within']:>9.1f}% {100 * cov['median_distance_m']:>9.2f} "
          f"{took:>7.2f} {took / base:>8.1f}x")


def main() -> int:
    cloud_path = REAL / "clouds" / "archi-tree1" / "Tree_1_point_cloud.las"
    qsm_path = REAL / "qsm" / "Tree_1_TreeQSM.txt"
    if not cloud_path.exists():
        print(f"real data missing: {cloud_path}")
        return 1
    cloud = read_cloud(cloud_path)
    table, _ = read_table(qsm_path)
    print(f"aRchi tree 1: {len(cloud)} points; TreeQSM {len(table)} cylinders")
    print(f"{'model':<44} {'frusta':>6} {'within_1cm':>10} {'median_cm':>9} {'time_s':>7} {'x_nn':>9}")
    rows = table[:, 13] <= 1
    _figures("TreeQSM, all cylinders", cloud, cylinder_frusta(table[:, 2:5], table[:, 5:8], table[:, 1], table[:, 0]))
    _figures("TreeQSM, trunk + primary cylinders", cloud,
             cylinder_frusta(table[rows, 2:5], table[rows, 5:8], table[rows, 1], table[rows, 0]))
    _figures("TreeQSM as read (trunk + primary circles)", cloud, tree_frusta(load_tree(qsm_path)))
    print(f"\n{'cloud':<12} {'exit':>4} {'wall_s':>7} {'branches':>8} {'within_1cm':>10} {'median_cm':>9} "
          f"{'low_support':>11} {'fit_s':>6}  message")
    clouds = [cloud_path] + [REAL / "clouds" / "adtree" / f"{n}.xyz" for n in ("tree1", "tree7", "house")]
    with tempfile.TemporaryDirectory() as tmp:
        for path in clouds:
            out = Path(tmp) / path.stem
            start = time.perf_counter()
            done = subprocess.run([sys.executable, "-m", "prunevis", "reconstruct", str(path), "--out", str(out)],
                                  capture_output=True, text=True)
            wall = time.perf_counter() - start
            if done.returncode:
                message = [x for x in done.stderr.splitlines() if not x.startswith("reconstruct: [")][-1]
                print(f"{path.name[:12]:<12} {done.returncode:>4} {wall:>7.1f} {'':>8} {'':>10} {'':>9} {'':>11} "
                      f"{'':>6}  {message[:160]}")
                continue
            fit = json.loads((out / "reconstruction.json").read_text())["fit"]
            low = sum(b["low_support"] for b in fit["branches"])
            print(f"{path.name[:12]:<12} {0:>4} {wall:>7.1f} {len(fit['branches']):>8} "
                  f"{100 * fit['fraction_within']:>9.1f}% {100 * fit['median_distance_m']:>9.2f} {low:>11} "
                  f"{fit['seconds']:>6.2f}")
    return 0


def synthetic(n: int, seed: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """``n`` points (n, 3) on ``generate_tree(seed)`` (1 mm noise, 2 % stray in its box) at UTM-sized
    coordinates, and its frusta as one array (m, 8): starts, ends, r0, r1."""
    import trimesh

    from prunevis.model.frustum import circles_to_mesh
    from prunevis.synth.tree import generate_tree

    tree = generate_tree(seed)
    mesh = trimesh.util.concatenate([trimesh.Trimesh(m.vertices, m.faces, process=False) for m in
                                     (circles_to_mesh(c, 24) for c in [tree.trunk.circles] +
                                      [b.circles for b in tree.branches])])
    rng = np.random.default_rng(seed)
    stray = n // 50
    pts, _ = trimesh.sample.sample_surface(mesh, n - stray, seed=seed)
    pts = np.vstack([pts + rng.normal(0, 0.001, pts.shape), rng.uniform(*mesh.bounds, (stray, 3))])
    f = tree_frusta(tree)
    offset = np.array([512_000.0, 5_400_000.0, 120.0])
    return pts + offset, np.column_stack([f.starts + offset, f.ends + offset, f.r0, f.r1])


def distance_child(data: str, out: str) -> int:
    """Time ``distances`` of whichever prunevis is importable on the saved points and frusta."""
    from prunevis.recon.fit_figures import Frusta

    z = np.load(data)
    m = z["frusta"]
    frusta = Frusta(m[:, :3], m[:, 3:6], m[:, 6], m[:, 7], np.zeros(len(m), np.int64), np.zeros(len(m)))
    wall, cpu = time.perf_counter(), time.process_time()
    d = distances(z["points"], frusta)[0]
    print("TIMES", time.perf_counter() - wall, time.process_time() - cpu)
    np.save(out, d)
    return 0


def against_revision(rev: str, sizes: list[int], rounds: int = 2) -> None:
    """Distance times of this tree and of revision ``rev`` on synthetic clouds, fresh processes taking turns."""
    print(f"\ndistances against {rev} (fresh processes taking turns, {rounds} each (10^7 and more once), best; "
          f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs)")
    print(f"{'points':>10} {'frusta':>6} {rev[:10] + '_cpu_s':>14} {'cpu_s':>7} {'x_cpu':>6} "
          f"{rev[:10] + '_wall_s':>15} {'wall_s':>7} {'x_wall':>6} {'max_diff_m':>10} {'within_1cm':>10} "
          f"{'median_mm':>9}")
    with tempfile.TemporaryDirectory() as tmp:
        archive = subprocess.run(["git", "archive", rev, "src"], cwd=Path(__file__).resolve().parents[1],
                                 check=True, capture_output=True).stdout
        subprocess.run(["tar", "-x", "-C", tmp], input=archive, check=True)
        for n in sizes:
            data = Path(tmp) / f"cloud_{n}.npz"
            pts, frusta = synthetic(n)
            np.savez(data, points=pts, frusta=frusta)
            del pts
            times: dict[str, list[tuple[float, float]]] = {"old": [], "new": []}
            for _ in range(rounds if n < 5_000_000 else 1):  # 10^7: once
                for who, path in (("new", None), ("old", Path(tmp) / "src")):
                    env = dict(os.environ)
                    if path is not None:
                        env["PYTHONPATH"] = str(path)
                    out = subprocess.run([sys.executable, __file__, "--distance-child", str(data),
                                          str(Path(tmp) / f"{who}.npy")], env=env, check=True,
                                         capture_output=True, text=True).stdout
                    times[who].append(tuple(float(v) for v in out.split("TIMES", 1)[1].split()[:2]))
            (w1, c1), (w0, c0) = (np.min(np.array(times[k]), axis=0) for k in ("new", "old"))
            d1, d0 = np.load(Path(tmp) / "new.npy"), np.load(Path(tmp) / "old.npy")
            close = d0 <= 0.25
            print(f"{n:>10} {len(frusta):>6} {c0:>14.2f} {c1:>7.2f} {c0 / c1:>6.1f} {w0:>15.2f} {w1:>7.2f} "
                  f"{w0 / w1:>6.1f} {np.abs(d1 - d0)[close].max():>10.1e} {100 * np.mean(d1 <= 0.01):>9.1f}% "
                  f"{1e3 * np.median(d1):>9.2f}")


if __name__ == "__main__":
    if sys.argv[1:2] == ["--distance-child"]:
        raise SystemExit(distance_child(*sys.argv[2:4]))
    against = os.environ.get("BENCH_FIT_AGAINST")
    sizes = [int(float(x)) for x in os.environ.get("BENCH_FIT_POINTS", "15e3,1e6").split(",")]
    code = main() if not os.environ.get("BENCH_FIT_ONLY_AGAINST") else 0
    if against:
        against_revision(against, sizes)
    raise SystemExit(code)
