"""Fit figures on real clouds: ``scripts/bench fit``.

For aRchi's tree 1 (``../shared/real/clouds/archi-tree1``) against TreeQSM's model of the same cloud
(``../shared/real/qsm/Tree_1_TreeQSM.txt``): the share of the cloud within 1 cm and the median distance for
all of TreeQSM's cylinders, for its trunk and primary cylinders (BranchOrder <= 1), and for the QSM as
prunevis reads it (trunk and primaries as stacked circles, measured as a reconstruction is). Then
``prunevis reconstruct`` on each real tree cloud (aRchi's tree 1, AdTree's tree1 and tree7) with the fit of
its result, and AdTree's house (which must be refused). Times: the exact distance computation beside a
baseline measured in the same run, cKDTree's nearest-neighbour query of the cloud against the model's
axis samples (what any distance needs at least).
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from prunevis.model import load_tree
from prunevis.model.qsm import read_table
from prunevis.recon.clouds import read_cloud
from prunevis.recon.fit_figures import _axis_samples, coverage, cylinder_frusta, distances, tree_frusta

REAL = Path(__file__).resolve().parents[1].parent / "shared" / "real"


def _figures(name: str, points: np.ndarray, frusta) -> None:  # noqa: ANN001
    from scipy.spatial import cKDTree

    start = time.perf_counter()
    samples, _ = _axis_samples(frusta, np.zeros(3))
    cKDTree(samples).query(points, k=1)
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


if __name__ == "__main__":
    raise SystemExit(main())
