"""The evaluation report: ``report.md`` with plots (matplotlib, Agg canvas: no pyplot, no GUI backend),
the per-branch table and an overlay picture of both trees, plus ``evaluation.json`` beside it."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from ..model.atomic import write_text_atomic
from .metrics import DIAMETER_CLASSES_CM, WITHIN_M, Evaluation

SUMMARY_ROWS = (  # (key, label, format)
    ("branches_true", "true branches", "{}"), ("branches_recon", "reconstructed branches", "{}"),
    ("branches_matched", "matched", "{}"), ("recall", "recall (matched / true)", "{:.3f}"),
    ("precision", "precision (matched / reconstructed)", "{:.3f}"),
    ("recall_1cm", "recall, true branches >= 1 cm", "{:.3f}"),
    ("diameter_abs_err_mm_median", "diameter abs. error median (mm)", "{:.2f}"),
    ("diameter_err_mm_mean", "diameter error mean (mm)", "{:+.2f}"),
    ("within_5mm_fraction", "within 5 mm (true >= 1 cm; missed count against)", "{:.1%}"),
    ("angle_abs_err_deg_median", "angle abs. error median (deg)", "{:.2f}"),
    ("union_height_abs_err_mm_median", "union height abs. error median (mm)", "{:.1f}"),
    ("trunk_diameter_true_mm", "trunk diameter at 30 cm, true (mm)", "{:.1f}"),
    ("trunk_diameter_recon_mm", "trunk diameter at 30 cm, reconstructed (mm)", "{:.1f}"),
    ("trunk_diameter_err_mm", "trunk diameter error (mm)", "{:+.2f}"),
    ("ltr_true", "LTR, true", "{:.3f}"), ("ltr_recon", "LTR, reconstructed", "{:.3f}"),
    ("ltr_rel_err", "LTR relative error", "{:+.1%}"),
    ("cut_agreement_ltr", "cut agreement, LTR algorithm (Jaccard)", "{:.3f}"),
    ("ltr_true_after_recon_cuts_ltr", "true LTR after the reconstruction's LTR cuts", "{:.3f}"),
    ("cut_agreement_mld", "cut agreement, MLD algorithm (Jaccard)", "{:.3f}"),
    ("ltr_true_after_recon_cuts_mld", "true LTR after the reconstruction's MLD cuts", "{:.3f}"),
)
CLASS_COLUMNS = ("branches_true", "branches_recon", "branches_matched", "recall", "precision",
                 "diameter_abs_err_mm_median", "within_5mm_fraction", "angle_abs_err_deg_median")


def fmt(value: Any, pattern: str = "{}") -> str:
    """A table cell: ``n/a`` for None."""
    return "n/a" if value is None else pattern.format(value)


def figure_canvas(width_in: float, height_in: float) -> Any:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width_in, height_in), dpi=110, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def plot_diameters(result: Evaluation, path: Path) -> None:
    """Reconstructed against true diameter (mm) of the matched branches, with the +-5 mm band."""
    matched = [r for r in result.rows if r.status == "matched"]
    t = np.array([r.diameter_true for r in matched]) * 1e3
    m = np.array([r.diameter_recon for r in matched]) * 1e3
    missed = np.array([r.diameter_true for r in result.rows if r.status == "missed"]) * 1e3
    fig = figure_canvas(5.0, 4.6)
    ax = fig.add_subplot()
    top = max([1.0, *t, *m, *missed]) * 1.1
    line = np.array([0.0, top])
    band = WITHIN_M * 1e3
    ax.fill_between(line, line - band, line + band, color="tab:green", alpha=0.15, label="+-5 mm")
    ax.plot(line, line, color="tab:green", lw=1)
    ax.scatter(t, m, s=18, color="tab:blue", label=f"matched ({len(t)})", zorder=3)
    if len(missed):
        ax.scatter(missed, np.zeros_like(missed), marker="x", color="tab:red", label=f"missed ({len(missed)})",
                   zorder=3)
    ax.set(xlim=(0, top), ylim=(0, top), xlabel="true diameter (mm)", ylabel="reconstructed diameter (mm)",
           title="Branch diameter 2.5 cm from the union", aspect="equal")
    ax.legend(loc="upper left")
    fig.savefig(path)


def plot_errors(result: Evaluation, path: Path) -> None:
    """Histograms of the diameter error (mm) and the angle error (deg) of the matched branches."""
    matched = [r for r in result.rows if r.status == "matched"]
    d = np.array([r.diameter_err for r in matched]) * 1e3
    a = np.degrees(np.array([r.angle_err for r in matched]))
    a = a[np.isfinite(a)]
    fig = figure_canvas(8.0, 3.2)
    for k, (values, label, mark) in enumerate(((d, "diameter error (mm)", 5.0), (a, "angle error (deg)", 5.0))):
        ax = fig.add_subplot(1, 2, k + 1)
        if len(values):
            ax.hist(values, bins=max(5, min(30, len(values))), color="tab:blue", alpha=0.8)
        else:
            ax.text(0.5, 0.5, "no values", ha="center", va="center", transform=ax.transAxes)
        for x in (-mark, mark):
            ax.axvline(x, color="tab:green", lw=1, ls="--")
        ax.set(xlabel=label, ylabel="branches")
    fig.savefig(path)


def _tree_path(side: Any, folder: Path, name: str) -> Path | None:
    tree = side.tree
    if tree is None:
        return None
    if tree.path is not None:
        return Path(tree.path)
    from ..model import write_tree_dir

    return write_tree_dir(tree, folder / name)


def markdown_table(header: list[str], rows: list[list[str]]) -> list[str]:
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return out + ["| " + " | ".join(r) + " |" for r in rows]


def report_markdown(result: Evaluation, overlay_note: str | None) -> str:
    """The report's Markdown text (plots are referenced by their file names)."""
    s = result.summary
    lines = [f"# Evaluation: {s['recon']} against {s['truth']}", "",
             f"Branches matched by {s['matching']}"
             + (f" (gate {s['gate_cm']} cm, {s['max_angle_deg']} deg)" if s["matching"] == "geometry" else
                " (caliper order, bottom to top)")
             + f"; pruning decisions at target LTR {s['target_ltr']}.", "", "## Summary", ""]
    lines += markdown_table(["figure", "value"],
                            [[label, fmt(s.get(key), pattern)] for key, label, pattern in SUMMARY_ROWS])
    lines += ["", "## By diameter class (true diameter; spurious branches by their reconstructed one)", ""]
    lines += markdown_table(["class", *CLASS_COLUMNS],
                    [[name, *(fmt(s["by_class"][name][c], "{:.3g}" if isinstance(s["by_class"][name][c], float)
                                  else "{}") for c in CLASS_COLUMNS)] for name, _, _ in DIAMETER_CLASSES_CM])
    lines += ["", "## Plots", "", "![diameters](diameters.png)", "", "![errors](errors.png)", "",
              "## Both trees", ""]
    lines += [overlay_note] if overlay_note else [
        "The reconstruction, with the truth drawn over it as a translucent ghost; true branches that the "
        "reconstruction missed in red, its spurious branches in magenta:", "", "![overlay](overlay.png)"]
    lines += ["", "## Per branch", ""]
    cols = ["truth_id", "recon_id", "status", "diameter_true_mm", "diameter_recon_mm", "diameter_err_mm",
            "angle_true_deg", "angle_recon_deg", "angle_err_deg", "union_height_true_mm", "union_height_err_mm"]
    body = [[fmt(b[c], "{:.1f}" if isinstance(b[c], float) else "{}") for c in cols] for b in s["branches"]]
    lines += markdown_table(cols, body)
    return "\n".join(lines) + "\n"


def write_report(result: Evaluation, folder: Path, overlay: bool = True) -> Path:
    """Write ``report.md``, ``diameters.png``, ``errors.png``, ``overlay.png`` (when rendering works) and
    ``evaluation.json`` into ``folder``; returns the report's path."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    plot_diameters(result, folder / "diameters.png")
    plot_errors(result, folder / "errors.png")
    note: str | None = "The overlay picture was not requested."
    if overlay:
        from .overlay import render_overlay

        recon = _tree_path(result.recon, folder, "_recon_tree")
        truth = _tree_path(result.truth, folder, "_truth_tree")
        if recon is None:
            note = "No overlay picture: the reconstruction has no geometry."
        else:
            missed = [r.truth_id for r in result.rows if r.truth_id is not None and r.recon_id is None]
            spurious = [r.recon_id for r in result.rows if r.recon_id is not None and r.truth_id is None]
            why = render_overlay(recon, truth, folder / "overlay.png", missed=missed, spurious=spurious)
            note = None if why is None else f"No overlay picture: {why}."
            if note is None and truth is None:
                note = ("The reconstruction alone (a caliper sheet has no geometry to overlay), its spurious "
                        "branches in magenta:\n\n"
                        "![overlay](overlay.png)")
    write_text_atomic(folder / "evaluation.json", json.dumps(result.summary, indent=1) + "\n")
    path = folder / "report.md"
    write_text_atomic(path, report_markdown(result, note))
    return path

