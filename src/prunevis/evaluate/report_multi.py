"""The report of one reconstruction against several references: ``report.md`` with a table of every figure
across the references, a plot per figure, the references against each other (counts, trunk, LTR, the
diameters of the primaries they share, with a plot), and each reference's own report in ``refK/``."""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..model.atomic import write_text_atomic
from .multi import MultiEvaluation
from .report import SUMMARY_ROWS, figure_canvas, fmt, markdown_table, write_report
from .spread import FIGURE_KEYS, value_stats

_LABELS = {key: (label, pattern) for key, label, pattern in SUMMARY_ROWS}


def _short(label: str, width: int = 18) -> str:
    return label if len(label) <= width else label[:width - 1] + "…"


def plot_figure(multi: MultiEvaluation, key: str, path: Path) -> None:
    """Bars of one figure (``key`` of the summaries) per reference, with their mean as a dashed line."""
    values = [e.summary.get(key) for e in multi.evaluations]
    label = _LABELS.get(key, (key, "{}"))[0]
    fig = figure_canvas(1.6 + 0.9 * len(values), 3.0)
    ax = fig.add_subplot()
    x = np.arange(len(values))
    heights = [np.nan if v is None else float(v) for v in values]
    ax.bar(x, np.nan_to_num(heights), color="tab:blue", alpha=0.85)
    for k, v in enumerate(values):
        if v is None:
            ax.text(k, 0, "n/a", ha="center", va="bottom")
    finite = [h for h in heights if np.isfinite(h)]
    if finite:
        ax.axhline(float(np.mean(finite)), color="tab:orange", ls="--", lw=1, label="mean")
        ax.legend(loc="best", fontsize="small")
    ax.axhline(0.0, color="black", lw=0.6)
    ax.set_xticks(x, [f"{k + 1}. {_short(e.summary['truth'])}" for k, e in enumerate(multi.evaluations)],
                  rotation=20, ha="right", fontsize="small")
    ax.set_title(label, fontsize="medium")
    fig.savefig(path)


def plot_spread_diameters(multi: MultiEvaluation, path: Path) -> None:
    """Per shared primary (by union height): each reference's diameter (mm) and the range between them."""
    spread = multi.spread
    numbered = [(n, g) for n, g in enumerate(spread["groups"], 1) if g["references"] >= 2]
    fig = figure_canvas(max(5.0, 1.5 + 0.32 * len(numbered)), 3.6)
    ax = fig.add_subplot()
    if not numbered:
        ax.text(0.5, 0.5, "no primary is in two references", ha="center", va="center", transform=ax.transAxes)
    x = np.array([n for n, _ in numbered])
    groups = [g for _, g in numbered]
    if groups:
        ax.vlines(x, [g["diameter_mm"]["min"] for g in groups], [g["diameter_mm"]["max"] for g in groups],
                  color="0.75", lw=3, zorder=1)
    markers = "osD^v<>p*h"
    for k, label in enumerate(spread["labels"]):
        ys = [g["diameter_mm"]["values"][k] for g in groups]
        keep = [i for i, y in enumerate(ys) if y is not None]
        ax.scatter(x[keep], [ys[i] for i in keep], s=30, marker=markers[k % len(markers)], zorder=3,
                   facecolors="none", edgecolors=f"C{k % 10}", label=f"{k + 1}. {_short(label, 28)}")
    ax.set(xlabel="primary (numbered as in the table; shared by two or more references)",
           ylabel="diameter 2.5 cm from the union (mm)", title="The references' diameters of each shared primary")
    ax.legend(loc="best", fontsize="small")
    fig.savefig(path)


def _cells(values: list[Any], pattern: str) -> list[str]:
    """Table cells: each reference's value, then their mean, min, max and std (no sign on those)."""
    stats = value_stats([v if isinstance(v, (int, float)) else None for v in values])
    plain = "{:.4g}" if pattern == "{}" else pattern.replace("+", "")
    return [fmt(v, pattern) for v in values] + [fmt(stats[s], plain) for s in ("mean", "min", "max", "std")]


def report_multi_markdown(multi: MultiEvaluation, overlays: Sequence[bool] = ()) -> str:
    """The overview's Markdown text (plots and the per-reference reports by their relative paths);
    ``overlays[k]``: reference k's report holds an overlay picture, shown at the end."""
    summaries = [e.summary for e in multi.evaluations]
    spread = multi.spread
    first = summaries[0]
    refs = [f"{k + 1}. {s['truth']}" for k, s in enumerate(summaries)]
    lines = [f"# Evaluation: {first['recon']} against {len(summaries)} references", "",
             f"Pruning decisions at target LTR {first['target_ltr']}; each reference's own report (plots, "
             "overlay picture, per-branch table):", ""]
    lines += [f"- [{name}](ref{k + 1}/report.md), matched by {s['matching']}" for k, (name, s) in
              enumerate(zip(refs, summaries))]
    lines += ["", "## Figure by figure", "", "The reconstruction against each reference, and the spread of each "
              "figure across the references (population std).", ""]
    lines += markdown_table(["figure", *refs, "mean", "min", "max", "std"],
                            [[label, *_cells([s.get(key) for s in summaries], pattern)]
                             for key, label, pattern in SUMMARY_ROWS])
    lines += [""]
    for key in FIGURE_KEYS:
        lines += [f"![{_LABELS[key][0]}](figure-{key}.png)", ""]
    lines += ["## The references against each other", "",
              f"Primaries matched by {spread['matching']}"
              + (f" (gate {spread['gate_cm']} cm)" if spread["gate_cm"] is not None else "")
              + f" against the first reference's, then each other's: {spread['groups_total']} distinct "
              f"primaries, {spread['groups_shared']} in two or more references, {spread['groups_in_all']} in all. "
              f"The shared ones' diameters differ by {fmt(spread['diameter_range_mm_median'], '{:.1f}')} mm "
              f"(median range; widest {fmt(spread['diameter_range_mm_max'], '{:.1f}')} mm, median std "
              f"{fmt(spread['diameter_std_mm_median'], '{:.2f}')} mm).", ""]
    per_ref = (("primary branches", "branches", "{}"), ("trunk diameter at 30 cm (mm)", "trunk_diameter_30cm_mm",
                                                          "{:.1f}"), ("LTR", "ltr", "{:.3f}"))
    lines += markdown_table(["", *refs, "mean", "min", "max", "std"],
                    [[label, *_cells(spread[key]["values"], pattern)] for label, key, pattern in per_ref])
    lines += ["", "Primaries shared by each pair of references (the diagonal: each one's primaries):", ""]
    lines += markdown_table(["", *refs], [[name, *map(str, row)] for name, row in zip(refs, spread["shared_by_pair"])])
    lines += ["", "![diameters of the shared primaries](spread-diameters.png)", "",
              "Per primary (ids and diameters in mm by reference; - where a reference has no such branch):", ""]
    rows = []
    for n, g in enumerate(spread["groups"], 1):
        d = g["diameter_mm"]
        rows.append([str(n), *(f"{fmt(i)}: {fmt(v, '{:.1f}')}" if i is not None else "-"
                               for i, v in zip(g["ids"], d["values"])),
                     fmt(d["mean"], "{:.1f}"), fmt(None if d["n"] < 2 else d["max"] - d["min"], "{:.1f}"),
                     fmt(None if d["n"] < 2 else d["std"], "{:.2f}")])
    lines += markdown_table(["primary", *refs, "mean", "range", "std"], rows)
    shown = [k for k, made in enumerate(overlays) if made]
    if shown:
        lines += ["", "## The reconstruction over each reference", "",
                  "Each reference as a translucent ghost; its branches that the reconstruction missed in red, "
                  "the reconstruction's branches that it lacks in magenta:", ""]
        lines += [f"![{refs[k]}](ref{k + 1}/overlay.png)" for k in shown]
    return "\n".join(lines) + "\n"


def write_multi_report(multi: MultiEvaluation, folder: Path, overlay: bool = True) -> Path:
    """Write ``report.md``, ``figure-<key>.png`` per figure, ``spread-diameters.png``, ``evaluation.json``
    (the several-reference document) and ``ref<K>/`` (each reference's own report) into ``folder``;
    returns the overview's path."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    for k, evaluation in enumerate(multi.evaluations):
        write_report(evaluation, folder / f"ref{k + 1}", overlay)
    for key in FIGURE_KEYS:
        plot_figure(multi, key, folder / f"figure-{key}.png")
    plot_spread_diameters(multi, folder / "spread-diameters.png")
    write_text_atomic(folder / "evaluation.json", json.dumps(multi.document, indent=1) + "\n")
    path = folder / "report.md"
    overlays = [(folder / f"ref{k + 1}" / "overlay.png").is_file() for k in range(len(multi.evaluations))]
    write_text_atomic(path, report_multi_markdown(multi, overlays))
    return path
