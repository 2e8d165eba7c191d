"""The run's result table (CSV always, Parquet when pyarrow is installed) and its summary report."""

from __future__ import annotations

import csv
import io
from pathlib import Path
from typing import Any

from ..model.atomic import write_bytes_atomic, write_text_atomic
from .work import COLUMNS


def table_csv(rows: list[dict[str, Any]]) -> str:
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=list(COLUMNS), extrasaction="ignore", lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    return buffer.getvalue()


def table_parquet(rows: list[dict[str, Any]]) -> bytes | None:
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ModuleNotFoundError:
        return None
    columns = {c: [r.get(c) for r in rows] for c in COLUMNS}
    sink = pa.BufferOutputStream()
    pq.write_table(pa.table(columns), sink)
    return sink.getvalue().to_pybytes()


def write_table(rows: list[dict[str, Any]], out: Path) -> None:
    write_text_atomic(out / "results.csv", table_csv(rows))
    data = table_parquet(rows)
    if data is not None:
        write_bytes_atomic(out / "results.parquet", data)
    write_summary(rows, out)


def _fmt(value: Any) -> str:
    if value is None:
        return "-"
    return f"{value:.3g}" if isinstance(value, float) else str(value)


def write_summary(rows: list[dict[str, Any]], out: Path) -> Path:
    """``summary.md`` with a table of the trees and plots across them (matplotlib, when installed)."""
    ok = [r for r in rows if r.get("status") == "ok"]
    lines = ["# Batch summary", "", f"{len(rows)} trees: {len(ok)} done, {len(rows) - len(ok)} failed.", ""]
    plots = _plots(ok, out)
    lines += [f"![{name}]({name})" for name in plots] + [""]
    keys = ["tree_id", "status", "trunk_diameter_cm", "branch_count", "ltr_before", "ltr_after", "cuts", "recall",
            "within_5mm_fraction", "wall_s", "error"]
    if any(r.get("reachable_share") is not None for r in rows):
        keys.insert(7, "reachable_share")
    lines += ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    lines += ["| " + " | ".join(_fmt(r.get(k)).replace("|", "/") for k in keys) + " |" for r in rows]
    path = out / "summary.md"
    write_text_atomic(path, "\n".join(lines) + "\n")
    return path


def _plots(rows: list[dict[str, Any]], out: Path) -> list[str]:
    try:
        import matplotlib

        matplotlib.use("Agg")
        from matplotlib.figure import Figure
    except ModuleNotFoundError:
        return []
    if not rows:
        return []
    names = []
    fig = Figure(figsize=(9, 3.2))
    ax1, ax2, ax3 = fig.subplots(1, 3)
    ids = range(len(rows))
    before = [r.get("ltr_before") or 0 for r in rows]
    after = [r.get("ltr_after") or 0 for r in rows]
    ax1.bar(ids, before, color="#c0392b", label="before")
    ax1.bar(ids, after, color="#27ae60", label="after")
    ax1.set(title="LTR before / after", xlabel="tree", ylabel="LTR")
    ax1.legend()
    ax2.hist([r.get("cuts") or 0 for r in rows], bins=10, color="#34495e")
    ax2.set(title="cuts per tree", xlabel="cuts", ylabel="trees")
    acc = [r["within_5mm_fraction"] for r in rows if r.get("within_5mm_fraction") is not None]
    ax3.hist(acc, bins=10, range=(0, 1), color="#2980b9")
    ax3.set(title="diameters within 5 mm", xlabel="fraction", ylabel="trees")
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=90)
    write_bytes_atomic(out / "summary.png", buffer.getvalue())
    names.append("summary.png")
    return names
