"""Large clouds: ``scripts/bench bigcloud`` (``python benchmarks/bench_bigcloud.py --points 1e6 1e7 3e7``).

A synthetic tree (``generate_tree(1)``, 15 branches) is sampled on its surface with 1 mm noise to N points
and written as a LAS file at UTM-sized coordinates, as a terrestrial scan comes. ``prunevis reconstruct``
runs on it in a child process; its peak resident memory (the child's ``ru_maxrss``) and wall time are
measured, beside a baseline measured in the same run: a child that only reads the same file with laspy.
The budget is 8 GiB; the figures say how much of it each size takes and what the run found (thinned
points, branches, the fit's coverage of all N input points).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

BUDGET_GIB = 8.0
OFFSET = np.array([512_000.0, 5_400_000.0, 120.0])  # UTM-sized


def write_cloud(path: Path, n: int, seed: int = 1) -> None:
    """A LAS file of ``n`` points on the surface of ``generate_tree(seed)`` (1 mm noise, 0.1 mm scale)."""
    import laspy
    import trimesh

    from prunevis.model.frustum import circles_to_mesh
    from prunevis.synth.tree import generate_tree

    tree = generate_tree(seed)
    parts = [tree.trunk.circles] + [b.circles for b in tree.branches]
    meshes = [circles_to_mesh(c, 24) for c in parts]
    mesh = trimesh.util.concatenate([trimesh.Trimesh(m.vertices, m.faces, process=False) for m in meshes])
    rng = np.random.default_rng(seed)
    header = laspy.LasHeader(point_format=0, version="1.2")
    header.scales = [1e-4] * 3
    header.offsets = OFFSET
    with laspy.open(str(path), mode="w", header=header) as out:
        for lo in range(0, n, 2_000_000):
            k = min(2_000_000, n - lo)
            pts, _ = trimesh.sample.sample_surface(mesh, k, seed=int(rng.integers(2**31)))
            pts = pts + rng.normal(0, 0.001, pts.shape) + OFFSET
            chunk = laspy.ScaleAwarePointRecord.zeros(k, header=header)
            chunk.x, chunk.y, chunk.z = pts.T
            out.write_points(chunk)


def run_child(args: list[str]) -> tuple[float, float, int]:
    """Wall seconds, peak RSS (GiB) and exit code of ``python args...`` in a child process."""
    start = time.perf_counter()
    proc = subprocess.Popen([sys.executable, *args], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - start
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode:
        print(proc.stderr.read().decode()[-2000:] if proc.stderr else "", file=sys.stderr)
    return wall, usage.ru_maxrss / 1024**2, proc.returncode  # ru_maxrss: KiB on Linux


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=float, nargs="+", default=[1e6, 1e7])
    parser.add_argument("--keep", metavar="DIR", help="write the clouds and trees here (default: a temp dir)")
    opts = parser.parse_args()
    root = Path(opts.keep or tempfile.mkdtemp(prefix="bench-bigcloud-"))
    root.mkdir(parents=True, exist_ok=True)
    print(f"{'points':>10} {'read_s':>7} {'read_GiB':>8} {'recon_s':>8} {'recon_GiB':>9} {'of_budget':>9} "
          f"{'x_read_s':>8} {'thinned':>8} {'branches':>8} {'within_1cm':>10}")
    for n in (int(p) for p in opts.points):
        cloud = root / f"tree_{n}.las"
        if not cloud.exists():
            write_cloud(cloud, n)
        read_s, read_gib, _ = run_child(["-c", f"import laspy; laspy.read({str(cloud)!r})"])
        out = root / f"tree_{n}"
        recon_s, recon_gib, code = run_child(["-m", "prunevis", "reconstruct", str(cloud), "--out", str(out)])
        if code:
            print(f"{n:>10} reconstruct failed (exit {code})")
            continue
        prov = json.loads((out / "reconstruction.json").read_text())
        print(f"{n:>10} {read_s:>7.1f} {read_gib:>8.2f} {recon_s:>8.1f} {recon_gib:>9.2f} "
              f"{100 * recon_gib / BUDGET_GIB:>8.0f}% {recon_s / read_s:>8.1f} "
              f"{prov['views'][0]['points_kept']:>8} {prov['result']['branches']:>8} "
              f"{100 * prov['fit']['fraction_within']:>9.1f}%")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
