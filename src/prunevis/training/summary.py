"""Class summary over many training records: one row per session, figures per trainee, CSV and a plot.

Records are the ``*.json`` files under a folder (searched recursively) whose format is a training record;
other JSON files (exercise lists, plans) are skipped with a PrunevisWarning; a broken record is an error
naming its file. matplotlib is imported only by ``plot_summary``.
"""

from __future__ import annotations

import csv
import io
import json
import statistics
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from ..errors import PrunevisError, PrunevisWarning
from ..model.atomic import write_bytes_atomic, write_text_atomic
from .records import RECORD_FORMAT, read_record

if TYPE_CHECKING:
    from matplotlib.figure import Figure

ROW_COLUMNS = ("trainee", "tree", "reference", "target_ltr", "score", "agreement_pct", "cuts", "common", "missed",
               "extra", "ltr_before", "ltr_after", "band", "duration_s", "finished_at", "exercise", "file")


@dataclass(frozen=True)
class TraineeSummary:
    """Figures of one trainee over their sessions (scores 0-100, times in seconds)."""

    trainee: str
    sessions: int
    mean_score: float
    best_score: int
    last_score: int
    well_pruned: int
    mean_duration_s: float


def find_records(folder: Path | str) -> list[tuple[Path, dict]]:
    """(path, record) of every training record under ``folder``, oldest first (by finishing time, then path)."""
    root = Path(folder)
    if not root.is_dir():
        raise PrunevisError(f"{root}: not a folder of training records")
    found = []
    for path in sorted(root.rglob("*.json")):
        try:
            head = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError):
            head = None
        if not isinstance(head, dict) or head.get("format") != RECORD_FORMAT:
            if head is None or (isinstance(head, dict) and "trainee" in head):
                read_record(path)  # a damaged record: raise the error that names the file and line
            warnings.warn(f"{path}: not a training record, skipped", PrunevisWarning, stacklevel=2)
            continue
        found.append((path, read_record(path)))
    found.sort(key=lambda item: (item[1]["finished_at"], str(item[0])))
    return found


def record_row(record: dict, path: Path | None = None) -> dict:
    """One row of the class table (the ``ROW_COLUMNS``) from a record."""
    s = record["score"]
    ref = record["reference"]
    ex = record.get("exercise") or {}
    return {"trainee": record["trainee"], "tree": record["tree"]["name"],
            "reference": ref.get("label", ref.get("kind", "")), "target_ltr": ref.get("target", ""),
            "score": s["score"], "agreement_pct": round(100.0 * s["agreement"], 1), "cuts": len(record["cuts"]),
            "common": len(s["common"]), "missed": len(s["missed"]), "extra": len(s["extra"]),
            "ltr_before": round(float(s.get("ltr_before", float("nan"))), 4), "ltr_after": round(s["ltr_after"], 4),
            "band": s["band"], "duration_s": round(record["duration_s"], 1), "finished_at": record["finished_at"],
            "exercise": f"{ex.get('title', '')} {ex.get('index', '')}".strip() if ex else "",
            "file": "" if path is None else str(path)}


def summarize(records: list[dict]) -> list[TraineeSummary]:
    """Per-trainee figures, by trainee name (records in time order: ``last`` is the latest)."""
    by: dict[str, list[dict]] = {}
    for r in records:
        by.setdefault(r["trainee"], []).append(r)
    out = []
    for name in sorted(by, key=str.casefold):
        rs = by[name]
        scores = [int(r["score"]["score"]) for r in rs]
        out.append(TraineeSummary(name, len(rs), statistics.fmean(scores), max(scores), scores[-1],
                                  sum(r["score"]["band"] == "Well Pruned" for r in rs),
                                  statistics.fmean(float(r["duration_s"]) for r in rs)))
    return out


def rows_to_csv(rows: list[dict]) -> str:
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=ROW_COLUMNS, lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    return buf.getvalue()


def write_summary_csv(rows: list[dict], path: Path | str) -> Path:
    """The class table, one row per session, written atomically."""
    p = Path(path)
    write_text_atomic(p, rows_to_csv(rows))
    return p


def plot_summary(records: list[dict], path: Path | str) -> Path:
    """A figure (PNG/SVG/PDF by extension): each trainee's scores in time order, and the mean score per tree."""
    if not records:
        raise PrunevisError("no training records to plot")
    p = Path(path)
    fig = summary_figure(records)
    buf = io.BytesIO()
    fmt = (p.suffix.lstrip(".") or "png").lower()
    try:
        fig.savefig(buf, format=fmt, dpi=110)
    except ValueError as exc:
        raise PrunevisError(f"{p}: cannot write a plot in this format: {exc}") from None
    write_bytes_atomic(p, buf.getvalue())
    return p


def summary_figure(records: list[dict]) -> Figure:
    """The class summary's matplotlib Figure: left, scores by trainee against the session number (whole
    numbers only); right, the mean score per tree."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure
    from matplotlib.ticker import MaxNLocator

    fig = Figure(figsize=(10, 4.5), layout="constrained")
    left, right = fig.subplots(1, 2)
    summaries = summarize(records)
    for s in summaries:
        scores = [r["score"]["score"] for r in records if r["trainee"] == s.trainee]
        left.plot(range(1, len(scores) + 1), scores, marker="o", label=f"{s.trainee} (mean {s.mean_score:.0f})")
    most = max(s.sessions for s in summaries)
    left.set_xlim(0.5, most + 0.5)
    left.xaxis.set_major_locator(MaxNLocator(integer=True, min_n_ticks=1))
    left.set_xlabel("session (in time order)")
    left.set_ylabel("score (0-100)")
    left.set_ylim(0, 105)
    left.set_title("Scores by trainee")
    left.grid(alpha=0.3)
    left.legend(fontsize="small", loc="lower right")
    trees: dict[str, list[int]] = {}
    for r in records:
        trees.setdefault(r["tree"]["name"], []).append(r["score"]["score"])
    names = sorted(trees)
    right.bar(range(len(names)), [statistics.fmean(trees[n]) for n in names], color="#4a8f3c")
    right.set_xticks(range(len(names)), names, rotation=30, ha="right", fontsize="small")
    right.set_ylabel("mean score (0-100)")
    right.set_ylim(0, 105)
    right.set_title(f"Mean score by tree ({len(records)} sessions)")
    return fig


def summary_text(summaries: list[TraineeSummary]) -> str:
    """A plain table for the terminal and the window."""
    head = f"{'trainee':<20} {'sessions':>8} {'mean':>6} {'best':>5} {'last':>5} {'well':>5} {'mean time (s)':>14}"
    lines = [head]
    for s in summaries:
        lines.append(f"{s.trainee[:20]:<20} {s.sessions:>8} {s.mean_score:>6.1f} {s.best_score:>5} "
                     f"{s.last_score:>5} {s.well_pruned:>5} {s.mean_duration_s:>14.1f}")
    return "\n".join(lines)
