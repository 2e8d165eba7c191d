"""Accuracy benchmark: seeded synthetic trees, synth -> reconstruct -> evaluate, at three noise levels,
and real tree shapes (five AppleQSM apple trees) scanned by the same simulated sensor.

    scripts/bench accuracy                      # 20 trees x (default, hard, harder, default:tsdf) + apple-qsm
    python benchmarks/bench_accuracy.py --trees 3 --levels default --fusion 4 --out bench-out/quick
    python benchmarks/bench_accuracy.py --levels apple-qsm          # the five real shapes only

A level is a row of ``LEVELS`` (a name, the noise, the fusion method, the views, the trees it scans and the
targets it is held to), or any noise level with an optional fusion method after a colon (``hard:tsdf``;
without one, ``--fusion-method``, points by default). Each tree: ``prunevis synth OUT --seed N --views
front,back --fusion F --fusion-method M --noise LEVEL`` (a level of real shapes adds ``--from TREE``, one
seed per tree from ``--seed0``, the first ``--trees`` of its trees) then
``prunevis reconstruct OUT --out RECON``, evaluated against OUT's ground truth (prunevis.evaluate). The
figures are pooled over all trees of a level (every true branch of every tree counts once); LTR errors are
per tree. The default level is checked against the targets of the issue and is the baseline the harder
levels are given as ratios to. The real captures in ../shared/real (no truth) are reconstructed too:
counts, trunk diameter and a picture, or the error. Writes OUT/report.md (+ plots) and OUT/accuracy.json.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ANSI = re.compile(r"\x1b\[[0-9;]*m")
ROOT = Path(__file__).resolve().parents[1]
REAL = ROOT.parent / "shared" / "real"
# (key, label, target, "min" | "max"): the targets for the default noise level, branches >= 1 cm
TARGETS = (
    ("within_5mm_fraction", "within 5 mm", 0.95, "min"),
    ("diameter_abs_err_mm_median", "median abs. diameter err (mm)", 2.0, "max"),
    ("recall_1cm", "found (>= 1 cm)", 0.97, "min"),
    ("angle_abs_err_deg_median", "median abs. angle err (deg)", 5.0, "max"),
    ("ltr_abs_rel_err_median", "median abs. LTR rel. err", 0.10, "max"),
)
EXTRA = (("trees_ok", "trees reconstructed"), ("trees_without_truth", "trees not generated"),
         ("precision", "precision"), ("ltr_within_10pct_fraction", "trees LTR within 10%"),
         ("cut_agreement_ltr_mean", "cut agreement LTR"), ("cut_agreement_mld_mean", "cut agreement MLD"),
         ("trunk_abs_err_mm_median", "median abs. trunk err (mm)"))


@dataclass(frozen=True)
class Level:
    """One column of the benchmark: how its trees are made and scanned, and the targets it is held to.

    noise: the sensor's noise level; method: fusion method (None: ``--fusion-method``); views: the Kinect
    views; shapes: trees to scan (``synth --from``, one seed each), () for generated trees (``--trees``
    seeds); targets: (key, target, "min" | "max") checked in this column."""

    name: str
    noise: str = "default"
    method: str | None = None
    views: str = "front,back"
    shapes: tuple[Path, ...] = ()
    targets: tuple[tuple[str, float, str], ...] = ()


APPLE_QSM = tuple(REAL / "apple-qsm-trees" / f"tree{i}.json" for i in range(1, 6))
LEVELS = (
    Level("default", targets=tuple((key, target, sense) for key, _, target, sense in TARGETS)),
    Level("hard", "hard"),
    Level("harder", "harder"),
    Level("default:tsdf", method="tsdf"),  # KinectFusion-style TSDF, for comparison
    # real orchard shapes (28-45 primaries, 3.2 m) at the default noise: the real-shape targets
    Level("apple-qsm", shapes=APPLE_QSM, targets=(("within_5mm_fraction", 0.90, "min"),
                                                   ("recall_1cm", 0.90, "min"))),
    # one Kinect view (synth --views front), as an orchard robot sees a tree: what one side costs
    Level("single-view", views="front"),
)


def level_named(name: str) -> Level:
    """The ``LEVELS`` row called ``name``, else a generated-tree level ``NOISE[:METHOD]``."""
    for level in LEVELS:
        if level.name == name:
            return level
    noise, _, method = name.partition(":")
    return Level(name, noise, method or None)


# (name, input, extra reconstruct arguments): the DATR cloud is in millimetres, camera frame (y down)
REAL_INPUTS = (("datr-apple", REAL / "datr-apple" / "frame_00001_points.ply", ("--units", "mm", "--up=-y")),)


def say(text: str) -> None:
    """One line of the benchmark's output (flushed: runs are long)."""
    sys.stdout.write(text + "\n")
    sys.stdout.flush()


def prunevis(*args: str, timeout: float = 1800.0) -> tuple[bool, str, float]:
    """Run ``prunevis ARGS`` in a child process: (ok, last lines of its output, seconds)."""
    t0 = time.perf_counter()
    try:
        proc = subprocess.run([sys.executable, "-m", "prunevis", *args], capture_output=True, text=True,
                              timeout=timeout, cwd=ROOT)
    except subprocess.TimeoutExpired:
        return False, f"timed out after {timeout:.0f} s", time.perf_counter() - t0
    lines = [ln.strip() for ln in ANSI.sub("", proc.stdout + proc.stderr).splitlines()]
    lines = [ln for ln in lines if ln and not set(ln) <= set("^~ ")]
    errors = [ln for ln in lines if "error" in ln.lower()]
    keep = lines[-2:] + [e for e in errors[-1:] if e not in lines[-2:]] if proc.returncode else lines[-3:]
    tail = "\n".join(ln if len(ln) <= 240 else ln[:237] + "..." for ln in keep)
    return proc.returncode == 0, tail, time.perf_counter() - t0


def one_tree(seed: int, level: Level, fusion: int, work: Path, method: str = "points",
             shape: Path | None = None) -> dict:
    """synth -> reconstruct -> evaluate one tree (generated from ``seed``, or ``shape`` scanned with sensor
    noise ``seed``); returns {"seed", "tree", "ok", "error"|"evaluation", "seconds"}. The level's fusion
    method, where it names one, overrides ``method``."""
    from prunevis.errors import PrunevisError
    from prunevis.evaluate.metrics import evaluate
    from prunevis.model import load_tree

    tag = level.name.replace(":", "-") + (f"-{shape.stem}" if shape else "")
    truth_dir, recon_dir = work / f"{tag}-{seed:03d}" / "truth", work / f"{tag}-{seed:03d}" / "recon"
    source = ("--from", str(shape)) if shape else ()
    ok, tail, t_synth = prunevis("synth", str(truth_dir), "--seed", str(seed), *source, "--views", level.views,
                                 "--fusion", str(fusion), "--fusion-method", level.method or method,
                                 "--noise", level.noise)
    if not ok:
        return {"seed": seed, "ok": False, "error": f"synth: {tail}", "seconds": t_synth}
    ok, tail, t_recon = prunevis("reconstruct", str(truth_dir), "--out", str(recon_dir))
    if not ok:  # every true branch of a tree that was not reconstructed is missed
        return {"seed": seed, "ok": False, "error": f"reconstruct: {tail}", "seconds": t_synth + t_recon,
                "missed_rows": missed_rows(load_tree(truth_dir))}
    try:
        result = evaluate(load_tree(recon_dir), load_tree(truth_dir))
    except PrunevisError as exc:
        return {"seed": seed, "ok": False, "error": f"evaluate: {exc}", "seconds": t_synth + t_recon}
    return {"seed": seed, "ok": True, "evaluation": result, "seconds": t_synth + t_recon,
            "recon_seconds": t_recon}


def missed_rows(truth: object) -> list:
    """BranchRows marking every true branch of ``truth`` (a Tree) as missed."""
    from prunevis.evaluate.metrics import BranchRow
    from prunevis.evaluate.truth import tree_side

    return [BranchRow(f.id, None, f.diameter, angle_true=f.angle or math.nan,
                      union_height_true=f.union_height or math.nan) for f in tree_side(truth).features]


def _median_abs(values: list) -> float | None:
    arr = np.abs(np.array([v for v in values if v is not None], dtype=float))
    return float(np.median(arr)) if len(arr) else None


def _mean(values: list) -> float | None:
    arr = np.array([v for v in values if v is not None], dtype=float)
    return float(arr.mean()) if len(arr) else None


def aggregate(runs: list[dict]) -> dict:
    """Pooled figures of one level (see the module docstring)."""
    from prunevis.evaluate.metrics import row_stats

    done = [r for r in runs if r["ok"]]
    rows = [row for r in runs for row in (r["evaluation"].rows if r["ok"] else r.get("missed_rows", []))]
    out = {"trees": len(runs), "trees_ok": len(done), **row_stats(rows)} if rows else {"trees": len(runs),
                                                                                      "trees_ok": len(done)}
    summaries = [r["evaluation"].summary for r in done]
    rel = [s["ltr_rel_err"] for s in summaries]
    out["ltr_abs_rel_err_median"] = _median_abs(rel)
    known = [abs(v) for v in rel if v is not None]
    out["ltr_within_10pct_fraction"] = (sum(v <= 0.10 for v in known) / len(known)) if known else None
    out["cut_agreement_ltr_mean"] = _mean([s["cut_agreement_ltr"] for s in summaries])
    out["cut_agreement_mld_mean"] = _mean([s["cut_agreement_mld"] for s in summaries])
    out["trunk_abs_err_mm_median"] = _median_abs([s["trunk_diameter_err_mm"] for s in summaries])
    out["recon_seconds_median"] = _median_abs([r.get("recon_seconds") for r in done])
    out["failures"] = [f"seed {r['seed']}: {r['error']}" for r in runs if not r["ok"]]
    out["trees_without_truth"] = sum(not r["ok"] and "missed_rows" not in r for r in runs)
    return out


def _cell(value: float | None, key: str) -> str:
    if value is None:
        return "n/a"
    if isinstance(value, int):
        return str(value)
    return f"{value:.1%}" if key.endswith(("fraction", "recall_1cm", "precision")) else f"{value:.3f}"


def summary_table(levels: dict[str, dict]) -> list[str]:
    """Markdown table: one row per figure, one column per level, the default level's target (a level held
    to its own says so in its cells) and (other levels) the ratio to the default level measured in this run."""
    names = list(levels)
    base = levels.get("default")
    head = ["figure", "target", *names, *(f"{n}/default" for n in names if n != "default" and base)]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for key, label, target, sense in (*TARGETS, *((k, lbl, None, "") for k, lbl in EXTRA)):
        cells = [label, "" if target is None else ("\u2265 " if sense == "min" else "\u2264 ") + _cell(target, key)]
        for n in names:
            v = levels[n].get(key)
            own = {k: (t, s) for k, t, s in level_named(n).targets}.get(key)
            met = ""
            if own is not None and v is not None:
                met = " ok" if (v >= own[0] if own[1] == "min" else v <= own[0]) else " MISSED"
                if own != (target, sense):
                    met += f" ({chr(0x2265) if own[1] == 'min' else chr(0x2264)} {_cell(own[0], key)})"
            cells.append(_cell(v, key) + met)
        for n in names:
            if n != "default" and base:
                v, b = levels[n].get(key), base.get(key)
                cells.append("n/a" if v is None or not b else f"{v / b:.2f}")
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def real_runs(out: Path) -> list[str]:
    """Reconstruct each real capture (no truth): counts, trunk diameter, a picture, or the failure."""
    from prunevis.evaluate.overlay import render_overlay
    from prunevis.model import load_tree
    from prunevis.pruning.measure import measure_tree

    lines = []
    for name, path, extra in REAL_INPUTS:
        if not path.exists():
            lines.append(f"- {name}: {path} is absent; skipped.")
            continue
        recon = out / "real" / name
        ok, tail, secs = prunevis("reconstruct", str(path), "--out", str(recon), *extra)
        if not ok:
            lines.append(f"- {name} ({path.name}): reconstruction failed after {secs:.0f} s: `{tail.splitlines()[-1]}`")
            continue
        tree = load_tree(recon)
        m = measure_tree(tree)
        d = np.array([b.diameter for b in tree.branches]) * 1e3
        lines.append(f"- {name} ({path.name}): {len(tree.branches)} primary branches, trunk diameter at 30 cm "
                     f"{m.trunk_diameter_30cm * 1e3:.1f} mm, branch diameters "
                     + (f"{d.min():.1f}-{d.max():.1f} mm (median {np.median(d):.1f})" if len(d) else "none")
                     + f"; {secs:.0f} s.")
        png = out / f"real-{name}.png"
        why = render_overlay(recon, None, png)
        lines += ["", f"![{name}]({png.name})" if why is None else f"  No picture: {why}", ""]
    return lines


def treeviz_slice_runs() -> list[str]:
    """Our circles on TreeViz's own layer slices (tree1's BranchCircles/layersN/layer_K.pcd) against the
    circles the original tool fitted to the same slices (paralayer_K.txt: x, y, r), slice by slice."""
    from prunevis.errors import PrunevisError
    from prunevis.recon.clouds import read_cloud
    from prunevis.recon.pipeline import reconstruct

    root = REAL / "treeviz" / "tree1" / "BranchCircles"
    if not root.is_dir():
        return [f"- TreeViz slices: {root} is absent; skipped."]
    diffs, lines = [], []
    for folder in sorted(root.glob("layers*"), key=lambda p: int(p.name[6:]) if p.name[6:].isdigit() else 0):
        slices = sorted(folder.glob("layer_*.pcd"), key=lambda p: int(p.stem.split("_")[1]))
        if not slices:
            continue
        try:
            circles = reconstruct(folder).tree.trunk.circles
        except PrunevisError as exc:
            lines.append(f"  - {folder.name}: reconstruction failed: {exc}")
            continue
        mine = []
        for path in slices:
            k = path.stem.split("_")[1]
            z = float(np.median(read_cloud(path)[:, 2]))
            theirs = float((folder / f"paralayer_{k}.txt").read_text().split()[2])
            near = int(np.argmin(np.abs(circles.centers[:, 2] - z)))
            if abs(circles.centers[near, 2] - z) < 0.01:
                mine.append(abs(float(circles.radii[near]) - theirs))
        diffs += mine
        lines.append(f"  - {folder.name}: {len(mine)} of {len(slices)} slices got a circle; median |radius "
                     f"difference| {np.median(mine) * 1e3:.2f} mm" if mine else f"  - {folder.name}: no circle "
                     f"at any of its {len(slices)} slices")
    head = (f"- TreeViz tree1 layer slices, our circles against the original tool's: {len(diffs)} slices, "
            f"median |radius difference| {np.median(diffs) * 1e3:.2f} mm, largest {max(diffs) * 1e3:.2f} mm"
            if diffs else "- TreeViz tree1 layer slices: no slice compared")
    return [head, *lines]


def write_report(out: Path, levels: dict[str, dict], runs: dict[str, list[dict]], args: argparse.Namespace,
                 real: list[str]) -> Path:
    from prunevis.evaluate.metrics import Evaluation
    from prunevis.evaluate.report import plot_diameters, plot_errors

    lines = ["# Accuracy benchmark", "",
             f"{args.trees} seeded synthetic trees (seeds {args.seed0}..{args.seed0 + args.trees - 1}), two Kinect "
             f"views (front, back), {args.fusion} fused frames per view ({args.fusion_method} fusion where a level "
             "names no method); figures pooled over the trees of a level "
             "(a tree whose reconstruction failed counts all its branches as missed; one that could not be generated "
             "is left out and counted), branches of 1 cm or more where the figure says so. A level of real shapes "
             "scans each of its trees once (`synth --from TREE`, seeds from the first), the same sensor and fusion. "
             "Anchor: Akbar, Elfiky "
             "and Kak (WACV 2016) report 89.4% of primary-branch diameters within 5 mm on real trees.", ""]
    lines += summary_table(levels)
    for level, level_runs in runs.items():
        pooled = [row for r in level_runs for row in (r["evaluation"].rows if r["ok"] else r.get("missed_rows", []))]
        lines += ["", f"## Level {level}", ""]
        if pooled:
            fake = Evaluation(tuple(pooled), {}, None, None)  # type: ignore[arg-type]
            plot_diameters(fake, out / f"diameters-{level}.png")
            plot_errors(fake, out / f"errors-{level}.png")
            lines += [f"![diameters]({f'diameters-{level}.png'})", "", f"![errors]({f'errors-{level}.png'})", ""]
        lines += ["| seed | true | recon | matched | within 5 mm | LTR rel. err | note |", "|" + "---|" * 7]
        for r in level_runs:
            seed = f"{r['seed']} ({r['tree']})" if r.get("tree") else r["seed"]
            if r["ok"]:
                s = r["evaluation"].summary
                lines.append(f"| {seed} | {s['branches_true']} | {s['branches_recon']} | {s['branches_matched']}"
                             f" | {_cell(s['within_5mm_fraction'], 'fraction')} | {_cell(s['ltr_rel_err'], 'x')} | |")
            else:
                lines.append(f"| {seed} | | | | | | failed: {r['error'].splitlines()[-1]} |")
    lines += ["", "## Real captures (no truth)", "", *real]
    path = out / "report.md"
    path.write_text("\n".join(lines) + "\n")
    return path


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trees", type=int, default=20)
    parser.add_argument("--seed0", type=int, default=1, help="first seed (default 1)")
    parser.add_argument("--levels", default=",".join(lv.name for lv in LEVELS),
                        help="levels (LEVELS names or NOISE[:METHOD]), comma-separated")
    parser.add_argument("--fusion", type=int, default=8, help="depth frames fused per view (default 8)")
    parser.add_argument("--fusion-method", choices=("points", "tsdf"), default="points",
                        help="fusion of levels that name none (default points)")
    parser.add_argument("--out", default=str(ROOT / "bench-out" / "accuracy"))
    parser.add_argument("--no-real", action="store_true", help="skip the real captures")
    args = parser.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    runs: dict[str, list[dict]] = {}
    t0 = time.perf_counter()
    for name in [v.strip() for v in args.levels.split(",") if v.strip()]:
        level = level_named(name)
        absent = [p for p in level.shapes if not p.exists()]
        if absent:
            say(f"{name}: {', '.join(map(str, absent))} absent; level skipped")
            continue
        jobs = ([(args.seed0 + i, p) for i, p in enumerate(level.shapes[:args.trees])] if level.shapes else
                [(seed, None) for seed in range(args.seed0, args.seed0 + args.trees)])
        runs[name] = []
        for seed, shape in jobs:
            r = one_tree(seed, level, args.fusion, out / "trees", args.fusion_method, shape)
            r["tree"] = shape.stem if shape else None
            runs[name].append(r)
            status = "ok" if r["ok"] else "FAILED " + r["error"].splitlines()[-1]
            say(f"{name:>8} seed {seed:3d}{f' {shape.stem}' if shape else ''}: {status} ({r['seconds']:.0f} s)")
    levels = {name: aggregate(level_runs) for name, level_runs in runs.items()}
    real = [] if args.no_real else real_runs(out) + treeviz_slice_runs()
    say("\n".join(summary_table(levels)))
    for name, agg in levels.items():
        for f in agg["failures"]:
            say(f"{name}: {f}")
    report = write_report(out, levels, runs, args, real)
    (out / "accuracy.json").write_text(json.dumps(levels, indent=1, default=lambda v: None if v is None or (
        isinstance(v, float) and math.isnan(v)) else str(v)) + "\n")
    say("\n".join(real))
    say(f"report: {report} ({time.perf_counter() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
