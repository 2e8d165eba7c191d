"""Real-cloud figures and the timing against a named revision, for ``benchmarks/bench_recon.py``.

- ``real_figures()``: each real scan in ../shared/real with a QSM of the same cloud (archi-tree1 against
  TreeQSM, AdTree's tree7 against PyTLidar's TreeQSM; tree1 without one) reconstructed with
  ``--units m --up +z`` and with both chosen automatically: primaries found against the QSM's (BranchOrder 1),
  matched within a union gate of 10 % of the tree's height (the QSM's union points taken into the tree's frame:
  with up chosen the tree comes back turned so that up is +z), the median relative diameter difference of the
  matched ones, the trunk diameter at 1.3 m against the QSM's, and the wall time of the pipeline.
- ``against_revision(rev)`` (``BENCH_RECON_AGAINST=<rev>``): the pipeline's wall and CPU time on a 15k-point real
  cloud (tree7), on a fused two-view synthetic capture and on archi-tree1 (LAS), for this tree and for revision
  ``rev``, each in fresh processes taking turns (import time excluded), printed as ratios.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
REAL = ROOT.parent / "shared" / "real"
ADTREE = REAL / "clouds" / "adtree"
CLOUDS = (("archi-tree1", REAL / "clouds" / "archi-tree1" / "Tree_1_point_cloud.las",
           REAL / "qsm" / "Tree_1_TreeQSM.txt"),
          ("adtree-tree7", ADTREE / "tree7.xyz", ADTREE / "tree7_PyTLidar_TreeQSM.txt"),
          ("adtree-tree1", ADTREE / "tree1.xyz", None))


def qsm_primaries(path: Path) -> tuple[np.ndarray, np.ndarray, float]:
    """Union points (b, 3), diameters (b,) m of a TreeQSM table's BranchOrder-1 branches, and its trunk
    diameter (m) at 1.3 m above its base."""
    t = np.loadtxt(path)
    starts, diam = [], []
    for b in np.unique(t[t[:, 13] == 1, 12]):
        rows = t[t[:, 12] == b]
        first = rows[np.argmin(rows[:, 14])]
        starts.append(first[2:5])
        diam.append(2 * first[0])
    trunk = t[t[:, 13] == 0]
    z = trunk[:, 4] - trunk[:, 4].min()
    return np.array(starts), np.array(diam), float(2 * trunk[np.argmin(np.abs(z - 1.3)), 0])


def compare(tree, qsm: Path | None, to_tree: np.ndarray | None = None) -> str:
    """The figures of ``tree`` against the QSM table ``qsm``, whose points are taken into the tree's frame
    by ``to_tree`` (4, 4; the provenance's "sensor_to_tree": with up chosen the tree comes back turned up)."""
    from scipy.optimize import linear_sum_assignment

    c = tree.trunk.circles
    z = c.centers[:, 2] - c.centers[0, 2]
    trunk = 2 * float(np.interp(1.3, z, c.radii))
    text = f"{len(tree.branches)} primaries, trunk {100 * trunk:.1f} cm at 1.3 m"
    if qsm is None:
        return text
    starts, diam, q_trunk = qsm_primaries(qsm)
    if to_tree is not None:
        starts = starts @ to_tree[:3, :3].T + to_tree[:3, 3]
    ours = np.array([b.circles.centers[0] for b in tree.branches]).reshape(-1, 3)
    height = float(np.ptp(np.concatenate([c.centers] + [b.circles.centers for b in tree.branches])[:, 2]))
    gate = 0.1 * height
    cost = np.linalg.norm(starts[:, None] - ours[None], axis=2)
    rows, cols = linear_sum_assignment(cost) if len(ours) else (np.zeros(0, int), np.zeros(0, int))
    ok = cost[rows, cols] < gate
    rel = [abs(tree.branches[j].diameter - diam[i]) / diam[i] for i, j in zip(rows[ok], cols[ok])]
    return (f"{text}; QSM {len(diam)} primaries, trunk {100 * q_trunk:.1f} cm ({100 * (trunk / q_trunk - 1):+.1f} %); "
            f"matched {int(ok.sum())}/{len(diam)} within {100 * gate:.0f} cm, median rel. diameter diff "
            + (f"{100 * np.median(rel):.0f} %" if rel else "n/a"))


def real_figures(say) -> None:
    from prunevis.errors import PrunevisError
    from prunevis.recon.pipeline import reconstruct

    for name, cloud, qsm in CLOUDS:
        if not cloud.exists():
            say(f"{name}: {cloud} is not present")
            continue
        for label, units, up in (("--units m --up +z", "m", "+z"), ("automatic units/up", None, None)):
            t0 = time.perf_counter()
            try:
                result = reconstruct(cloud, units=units, up=up)
            except PrunevisError as exc:
                say(f"{name} ({label}): error: {exc}")
                continue
            to_tree = np.asarray(result.provenance["sensor_to_tree"])
            say(f"{name} ({label}): {compare(result.tree, qsm, to_tree)}; {time.perf_counter() - t0:.1f} s")


def time_child(source: str) -> None:
    """Run in a fresh process: the pipeline's wall and CPU time (every thread's) on ``source`` (imports
    excluded)."""
    from prunevis.recon.pipeline import reconstruct

    args = (None, "m", "+z") if Path(source).is_file() else ()
    reconstruct(Path(source), *args)  # warm imports and caches
    t0, c0 = time.perf_counter(), time.process_time()
    result = reconstruct(Path(source), *args)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    stages = " ".join(f"{k}={v:.3f}" for k, v in result.provenance["timings_s"].items())
    sys.stdout.write(f"TIME {wall:.3f} {cpu:.3f} {stages}\n")


def against_revision(rev: str, say, rounds: int = 2) -> None:
    from prunevis.synth.kinect import write_capture
    from prunevis.synth.tree import generate_tree

    with tempfile.TemporaryDirectory() as tmp:
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", rev, "src"], check=True,
                                 capture_output=True).stdout
        subprocess.run(["tar", "-x", "-C", tmp], input=archive, check=True)
        (Path(tmp) / "src" / "prunevis" / "data").symlink_to(ROOT / "data")
        cap = write_capture(generate_tree(1), Path(tmp) / "cap", ["front", "back"], fusion=8, seed=1)
        inputs = [("tree7 (15k points)", REAL / "clouds" / "adtree" / "tree7.xyz"), ("fused two-view capture", cap),
                  ("archi-tree1 (LAS)", CLOUDS[0][1])]
        targets = {"tree7 (15k points)": 1.0, "fused two-view capture": 3.0}
        for label, source in inputs:
            if not Path(source).exists():
                continue
            times: dict[str, list[tuple[float, float, str]]] = {"this": [], rev: []}
            for _ in range(rounds):
                for key, path in (("this", None), (rev, Path(tmp) / "src")):
                    env = dict(os.environ)
                    if path is not None:
                        env["PYTHONPATH"] = str(path)
                    out = subprocess.run([sys.executable, __file__, "--time-child", str(source)], env=env,
                                         check=True, capture_output=True, text=True).stdout
                    total, cpu, *stages = out.split("TIME", 1)[1].split("\n", 1)[0].split()
                    times[key].append((float(total), float(cpu), ", ".join(s.replace("=", " ") for s in stages)))
            (mine, mine_cpu, mine_stages), (theirs, their_cpu, their_stages) = min(times["this"]), min(times[rev])
            target = targets.get(label)
            say(f"{label}: this tree {mine:.2f} s, {rev} {theirs:.2f} s = {theirs / mine:.2f}x "
                f"(CPU {mine_cpu:.2f} s, {their_cpu:.2f} s = {their_cpu / mine_cpu:.2f}x; best of {rounds}, "
                "fresh processes taking turns"
                + (f"; target {target:.0f} s: {'met' if mine <= target else 'not met'})" if target else ")"))
            say(f"    stages (s), this tree: {mine_stages}; {rev}: {their_stages}")


if __name__ == "__main__" and sys.argv[1:2] == ["--time-child"]:
    time_child(sys.argv[2])
