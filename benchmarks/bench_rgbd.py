"""One RGB-D frame by the image route, now and at a named git revision, in the same run.

    scripts/bench rgbd            # or: python benchmarks/bench_rgbd.py [--base REV] [--frames 00001 00025]

For each real DATR frame (../shared/real/datr-apple, 1200 x 1920 = 2.3 megapixels; skipped when absent)
this times, in fresh processes, ``run_rgbd`` + ``build_tree`` of the working tree (with the frame
figures) and of ``--base`` (default d21adea, before skeletonize-then-thin, kept pieces and the frame
figures; its package is taken with ``git archive``), best of ``--repeats``, and prints the ratio. The
target is 2 s or less per frame for the route with its figures.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tarfile
import tempfile
from io import BytesIO
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DATR = ROOT.parent / "shared" / "real" / "datr-apple"
BASE = "d21adea"

ROUTE = r"""
import sys, time
from pathlib import Path
from prunevis.stereo.pipeline import run_rgbd
from prunevis.stereo.treebuild import build_tree
d, n, figures, repeats = Path(sys.argv[1]), sys.argv[2], sys.argv[3] == "1", int(sys.argv[4])
best = float("inf")
for _ in range(repeats):
    t = time.perf_counter()
    r = run_rgbd(d / f"frame_{n}_color.png", d / f"frame_{n}_depth_mm.png", d / f"frame_{n}_intrinsics.json")
    tree, obstacles, _ = build_tree(r, "t")
    if figures:
        from prunevis.stereo.camera import CAMERA_TO_ZUP
        from prunevis.stereo.frame_report import frame_report
        frame_report(r, tree, obstacles, CAMERA_TO_ZUP)
    best = min(best, time.perf_counter() - t)
print(best)
"""


def timed(src: Path, frame: str, figures: bool, repeats: int) -> float:
    env = {**os.environ, "PYTHONPATH": str(src)}
    out = subprocess.run([sys.executable, "-c", ROUTE, str(DATR), frame, "1" if figures else "0", str(repeats)],
                         env=env, check=True, capture_output=True, text=True)
    return float(out.stdout.strip().splitlines()[-1])


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--base", default=BASE, help=f"git revision to compare with (default {BASE})")
    parser.add_argument("--frames", nargs="+", default=["00001", "00025"])
    parser.add_argument("--repeats", type=int, default=2)
    args = parser.parse_args()
    if not DATR.is_dir():
        print(f"skipped: {DATR} is not present")
        return 0
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", args.base, "src/prunevis"], check=True,
                             capture_output=True).stdout
    with tempfile.TemporaryDirectory() as tmp:
        with tarfile.open(fileobj=BytesIO(archive)) as tar:
            tar.extractall(tmp, filter="data")
        print(f"{'frame':>6} {'now (s)':>8} {args.base + ' (s)':>14} {'ratio':>6}")
        for frame in args.frames:
            now = timed(ROOT / "src", frame, True, args.repeats)
            then = timed(Path(tmp) / "src", frame, False, args.repeats)
            print(f"{frame:>6} {now:>8.2f} {then:>14.2f} {then / now:>5.1f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
