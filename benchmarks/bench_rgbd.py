"""One RGB-D frame by both routes, now and at a named git revision, in the same run.

    scripts/bench rgbd            # or: python benchmarks/bench_rgbd.py [--base REV] [--frames 00001 00025]

For each real DATR frame (../shared/real/datr-apple, 1200 x 1920 = 2.3 megapixels; skipped when absent)
this times, in fresh processes, best of ``--repeats`` after one untimed run (imports), both routes with
their frame figures, in the working tree and at ``--base`` (default: ``BENCH_RGBD_AGAINST``, else 417e361,
before the one-sided depth route and the faster image route; its package is taken with ``git archive``),
and prints wall and CPU seconds (of the run with the best wall time; CPU counts every thread, and on a
shared machine tells the work apart from the wait), the ratios of the wall and of the CPU times, and the
working tree's figures (silhouette IoU, mask covered, primaries thicker than the trunk where they join or
shorter than 5 cm):

- image: ``run_rgbd`` + ``build_tree`` + ``frame_report`` (figures of the tree and the obstacle model);
- depth: ``prunevis reconstruct frame_points.ply --units mm --up=-y --color --depth --intrinsics --out``
  in the process (reading, reconstruction, figures, writing the tree directory).

The target is 2 s or less per frame for each route with its figures.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tarfile
import tempfile
from io import BytesIO
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DATR = ROOT.parent / "shared" / "real" / "datr-apple"
BASE = "417e361"

IMAGE = r"""
import json, sys, time
from pathlib import Path
from prunevis.stereo.camera import CAMERA_TO_ZUP
from prunevis.stereo.frame_report import frame_report
from prunevis.stereo.pipeline import run_rgbd
from prunevis.stereo.treebuild import build_tree
d, n, repeats = Path(sys.argv[1]), sys.argv[2], int(sys.argv[3])
times = []
for _ in range(repeats + 1):
    t, c = time.perf_counter(), time.process_time()
    r = run_rgbd(d / f"frame_{n}_color.png", d / f"frame_{n}_depth_mm.png", d / f"frame_{n}_intrinsics.json")
    tree, obstacles, _ = build_tree(r, "t")
    report = frame_report(r, tree, obstacles, CAMERA_TO_ZUP)
    times.append((time.perf_counter() - t, time.process_time() - c))
print("TIME", *min(times[1:]))
print("FIGURES", json.dumps({"frame_fit": report["frame_fit"], "plausibility": report["plausibility"]}))
"""

DEPTH = r"""
import contextlib, io, json, sys, tempfile, time
from pathlib import Path
from prunevis.cli import main
d, n, repeats = Path(sys.argv[1]), sys.argv[2], int(sys.argv[3])
args = [str(d / f"frame_{n}_points.ply"), "--units", "mm", "--up=-y", "--color", str(d / f"frame_{n}_color.png"),
        "--depth", str(d / f"frame_{n}_depth_mm.png"), "--intrinsics", str(d / f"frame_{n}_intrinsics.json")]
times = []
with tempfile.TemporaryDirectory() as tmp:
    for i in range(repeats + 1):
        t, c = time.perf_counter(), time.process_time()
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
            assert main(["reconstruct", *args, "--out", f"{tmp}/t{i}"]) == 0
        times.append((time.perf_counter() - t, time.process_time() - c))
    record = json.loads(Path(tmp, f"t{repeats}", "reconstruction.json").read_text())
print("TIME", *min(times[1:]))
print("FIGURES", json.dumps({k: record.get(k) for k in ("frame_fit", "plausibility")}))
"""


def timed(src: Path, route: str, frame: str, repeats: int) -> tuple[float, float, dict] | None:
    """(wall, CPU) seconds of the run with the best wall time of ``route`` on ``frame`` with the package in
    ``src`` (CPU: the process's, every thread's) and the last run's figures ({"frame_fit", "plausibility"},
    None where that revision has none); None where it fails there (the depth route at 417e361 stops on
    frame 00025: "no trunk")."""
    env = {**os.environ, "PYTHONPATH": str(src)}
    out = subprocess.run([sys.executable, "-c", route, str(DATR), frame, str(repeats)],
                         env=env, capture_output=True, text=True)
    if out.returncode:
        return None
    lines = {line.split(" ", 1)[0]: line.split(" ", 1)[1] for line in out.stdout.splitlines() if " " in line}
    wall, cpu = lines["TIME"].split()
    return float(wall), float(cpu), json.loads(lines["FIGURES"])


def figures_text(fig: dict) -> str:
    """IoU, coverage and the plausibility counts the targets name (IoU >= 0.6, coverage >= 70 %, none thicker
    than the trunk where it joins, no primary under 5 cm)."""
    fit, plaus = fig.get("frame_fit") or {}, fig.get("plausibility") or {}
    if not fit or not plaus:
        return "no figures"
    return (f"IoU {fit['silhouette_iou']:.3f}, covered {100 * fit['mask_covered']:.1f} %, "
            f"{plaus['primaries']} primaries, {plaus['thicker_than_trunk']} thicker than the trunk, "
            f"{plaus['shorter_than_5cm']} under 5 cm")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    base = os.environ.get("BENCH_RGBD_AGAINST", BASE)
    parser.add_argument("--base", default=base, help=f"git revision to compare with (default: BENCH_RGBD_AGAINST, "
                        f"else {BASE})")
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
        print(f"{'frame':>6} {'route':>6} {'now: wall, CPU (s)':>19} {args.base + ': wall, CPU (s)':>22} "
              f"{'ratio: wall, CPU':>16}")
        for frame in args.frames:
            for name, route in (("image", IMAGE), ("depth", DEPTH)):
                now = timed(ROOT / "src", route, frame, args.repeats)
                then = timed(Path(tmp) / "src", route, frame, args.repeats)
                if now is None:
                    raise SystemExit(f"the {name} route fails on frame {frame} in the working tree")
                base = "fails" if then is None else f"{then[0]:.2f}, {then[1]:.2f}"
                ratio = "-" if then is None else f"{then[0] / now[0]:.2f}x, {then[1] / now[1]:.2f}x"
                print(f"{frame:>6} {name:>6} {f'{now[0]:.2f}, {now[1]:.2f}':>19} {base:>22} {ratio:>16}  "
                      f"now: {figures_text(now[2])}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
