"""Two-view reconstruction benchmark: ``scripts/bench recon`` (``python benchmarks/bench_recon.py --fusion 8``
for KinectFusion-style captures).

Five seeded synthetic trees (``generate_tree(seed)``, seeds 1-5) are captured front and back by the
simulated Kinect v2 (single frames, noise "default", unless --fusion N) and reconstructed with the
default ReconConfig. Baseline (measured in the same run): ray casting one 512x424 view of the same
tree with Open3D's RaycastingScene, the least a depth pipeline costs. Figures per tree: wall time of
each stage (seconds and as a ratio to the baseline), peak resident memory per stage (MiB, the
process's high-water mark reset at each stage on Linux), and the accuracy starting point: recall of
the primary branches, the median absolute diameter error and the median angle between the
reconstructed and true basal cylinder axes. Each capture is also reconstructed with its poses
withheld, to measure the skeleton-feature merge: the turn left in the back view's recovered pose
and how far that error moves the tree's points. Then the real scans against their QSMs, the held-out
proxy (a cloud sampled on the held-out tree's TreeQSM model, benchmarks/qsm_proxy.py), and with
``BENCH_RECON_AGAINST=<rev>`` the pipeline's time beside that revision (benchmarks/recon_real.py;
``--against-only`` runs just that: targets 1 s for 15k points, 3 s for a fused two-view capture).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from prunevis.evaluate.match import match_trees
from prunevis.recon.config import ReconConfig
from prunevis.recon.pipeline import STAGES, reconstruct
from prunevis.synth.kinect import KinectIntrinsics, _Scene, view_pose, write_capture
from prunevis.synth.tree import generate_tree

sys.path.insert(0, str(Path(__file__).resolve().parent))
from qsm_proxy import proxy_figures  # noqa: E402
from recon_real import against_revision, real_figures  # noqa: E402

SEEDS = (1, 2, 3, 4, 5)


def _peak_mib() -> float:
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _reset_peak() -> None:
    try:
        Path("/proc/self/clear_refs").write_text("5")
    except OSError:
        pass  # not Linux: the figure is the process's peak so far


def raycast_baseline(tree) -> float:
    intr = KinectIntrinsics()
    scene = _Scene(tree)
    pose = view_pose(tree, -90.0, intr)
    scene.cast(pose, intr)  # warm up
    times = []
    for _ in range(3):
        t0 = time.perf_counter()
        scene.cast(pose, intr)
        times.append(time.perf_counter() - t0)
    return min(times)


def merge_without_poses(cap: Path, tree, seed: int) -> tuple[float, float, float]:
    """With the capture's poses withheld (skeleton features + ICP only): the turn (deg) left between
    the back view and the truth, the median distance (m) by which that error moves the tree's circle
    centres, and the run's wall time (s)."""
    bare = cap.with_name(cap.name + "-noposes")
    shutil.copytree(cap, bare)
    poses = {}
    for v in ("front", "back"):
        poses[v] = np.array(json.loads((bare / v / "pose.json").read_text())["camera_to_world"])
        (bare / v / "pose.json").unlink()
    t0 = time.perf_counter()
    result = reconstruct(bare, ReconConfig(seed=seed))
    wall = time.perf_counter() - t0
    to0, to1 = (np.array(v["to_frame"]) for v in result.provenance["views"])
    # levelled frame k -> world is pose_k @ inv(to_k); a perfect merge makes this world -> world map identity
    err = poses["front"] @ np.linalg.inv(to0) @ np.array(result.provenance["merge"][0]["transform"]) @ to1 \
        @ np.linalg.inv(poses["back"])
    centres = np.concatenate([tree.trunk.circles.centers] + [b.circles.centers for b in tree.branches])
    moved = centres @ err[:3, :3].T + err[:3, 3]
    angle = float(np.degrees(np.arccos(np.clip((np.trace(err[:3, :3]) - 1) / 2, -1, 1))))
    return angle, float(np.median(np.linalg.norm(moved - centres, axis=1))), wall


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--fusion", type=int, default=0, help="frames fused per view (default: single frames)")
    parser.add_argument("--noise", default="default")
    parser.add_argument("--against-only", action="store_true",
                        help="only the timing beside BENCH_RECON_AGAINST (targets: 15k points <= 1 s, "
                             "a fused two-view capture <= 3 s)")
    parser.add_argument("--rounds", type=int, default=3,
                        help="fresh processes per version in the timing beside BENCH_RECON_AGAINST (best of N)")
    args = parser.parse_args()
    out = sys.stdout
    against = os.environ.get("BENCH_RECON_AGAINST")
    if args.against_only:
        if not against:
            parser.error("--against-only needs BENCH_RECON_AGAINST=<git revision>")
        against_revision(against, lambda line: out.write(line + "\n"), args.rounds)
        return 0
    out.write(f"captures: front+back, fusion {args.fusion or 'off (single frames)'}, noise {args.noise}\n")
    out.write(f"{'seed':>4} {'branches':>8} {'raycast ms':>10} " + " ".join(f"{s:>9}" for s in STAGES)
              + f" {'total s':>8} {'x base':>7} {'peak MiB':>8} {'recall':>6} {'med |dD| mm':>11} {'axis deg':>8}\n")
    totals, recalls, errors, axes = [], [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        for seed in SEEDS:
            tree = generate_tree(seed)
            base = raycast_baseline(tree)
            cap = write_capture(tree, Path(tmp) / f"cap{seed}", ["front", "back"], fusion=args.fusion,
                                noise=args.noise, seed=seed)
            peaks: dict[str, float] = {}
            current = {"stage": ""}

            def progress(i: int, n: int, stage: str, peaks=peaks, current=current) -> None:
                if current["stage"]:
                    peaks[current["stage"]] = _peak_mib()
                current["stage"] = stage
                _reset_peak()

            t0 = time.perf_counter()
            result = reconstruct(cap, ReconConfig(seed=seed), progress=progress)
            total = time.perf_counter() - t0
            peaks[current["stage"]] = _peak_mib()
            timings = result.provenance["timings_s"]
            match = match_trees(result.tree, tree)
            totals.append(total)
            recalls.append(match.recall)
            errors.append(match.median_abs_diameter_error_m)
            axes.append(match.median_axis_error_rad)
            out.write(f"{seed:>4} {len(tree.branches):>8} {1000 * base:>10.1f} "
                      + " ".join(f"{timings[s]:>9.2f}" for s in STAGES)
                      + f" {total:>8.2f} {total / base:>7.0f} {max(peaks.values()):>8.0f} {match.recall:>6.2f}"
                      f" {1000 * match.median_abs_diameter_error_m:>11.1f}"
                      f" {np.degrees(match.median_axis_error_rad):>8.1f}\n")
            angle, shift, wall = merge_without_poses(cap, tree, seed)
            out.write(f"     without poses (skeleton features + ICP): back view turned {angle:.2f} deg off, tree "
                      f"points moved {1000 * shift:.1f} mm (median), {wall:.2f} s\n")
            out.write("     peak MiB per stage: " + ", ".join(f"{s} {peaks.get(s, float('nan')):.0f}"
                                                            for s in STAGES) + "\n")
    out.write(f"mean wall time per tree {np.mean(totals):.2f} s (target < 5 s on 2 cores); "
              f"mean recall {np.mean(recalls):.2f}; median |diameter error| {1000 * np.nanmedian(errors):.1f} mm; "
              f"median axis error {np.degrees(np.nanmedian(axes)):.1f} deg\n")
    real_figures(lambda line: out.write(line + "\n"))
    proxy_figures(lambda line: out.write(line + "\n"))
    if against:
        against_revision(against, lambda line: out.write(line + "\n"), args.rounds)
    return 0


if __name__ == "__main__":
    sys.exit(main())
