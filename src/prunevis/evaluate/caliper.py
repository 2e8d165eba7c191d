"""Caliper sheets: ground truth as people take it in the orchard (diameters from bottom to top).

A CSV file whose first line names the columns (``#`` starts a comment; blank lines are skipped)::

    # tree 7, measured 2024-02-01, 2.5 cm from the union
    diameter_mm,union_height_cm
    18.2,42
    12.5,55

Columns: ``diameter_mm`` | ``diameter_cm`` | ``diameter_m`` (required), ``union_height_mm`` | ``_cm`` | ``_m``
(optional; height of the union above the ground), ``part`` (optional: ``branch``, the default, or ``trunk``:
that row's diameter is the trunk's, 30 cm above the ground). Unknown columns are ignored (e.g. ``note``).
Branch rows are listed bottom to top and become ids 1..n in that order.
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass
from pathlib import Path

from ..errors import TreeFormatError
from ..model.textio import content_lines, parse_float

_UNITS = {"mm": 1e-3, "cm": 1e-2, "m": 1.0}


@dataclass(frozen=True)
class CaliperTruth:
    """diameters : branch diameters bottom to top (m); union_heights : the same order (m) or None;
    trunk_diameter_30cm : m or None; name : for reports."""

    diameters: tuple[float, ...]
    union_heights: tuple[float, ...] | None
    trunk_diameter_30cm: float | None
    name: str


def is_caliper_csv(path: Path) -> bool:
    """True for a .csv that is no QSM (SimpleForest, aRchi, TreeQSM): the model's content table decides."""
    from ..model.sniff import sniff

    return sniff(path) == "caliper"


def _unit_column(header: list[str], stem: str, path: Path, line: int) -> tuple[int, float] | None:
    found = [(k, _UNITS[name[len(stem) + 1:]]) for k, name in enumerate(header)
             if name.startswith(stem + "_") and name[len(stem) + 1:] in _UNITS]
    if len(found) > 1:
        raise TreeFormatError(path, f"more than one {stem} column", line)
    return found[0] if found else None


def read_caliper_csv(path: Path | str) -> CaliperTruth:
    """Read a caliper sheet; any defect raises TreeFormatError naming the file and line."""
    path = Path(path)
    rows = [(number, next(csv.reader(io.StringIO(text)))) for number, text in content_lines(path)]
    if not rows:
        raise TreeFormatError(path, "empty caliper sheet: expected a header such as diameter_mm,union_height_cm")
    header_line, header = rows[0]
    header = [h.strip().lower() for h in header]
    diam = _unit_column(header, "diameter", path, header_line)
    if diam is None:
        raise TreeFormatError(path, "the first line must name the columns, with diameter_mm, diameter_cm or "
                              f"diameter_m among them (found {','.join(header)})", header_line)
    height = _unit_column(header, "union_height", path, header_line)
    part = header.index("part") if "part" in header else None
    diameters: list[float] = []
    heights: list[float] = []
    trunk: float | None = None
    for number, cells in rows[1:]:
        cells = [c.strip() for c in cells]
        if len(cells) != len(header):
            raise TreeFormatError(path, f"expected {len(header)} columns, found {len(cells)}", number)
        written = cells[part] if part is not None else "branch"
        kind = written.lower()
        if kind not in ("branch", "trunk"):
            raise TreeFormatError(path, f"part must be 'branch' or 'trunk', found {written!r}", number)
        d = parse_float(cells[diam[0]], path, number, header[diam[0]]) * diam[1]
        if d <= 0:
            raise TreeFormatError(path, f"diameter must be positive, found {cells[diam[0]]}", number)
        if kind == "trunk":
            if trunk is not None:
                raise TreeFormatError(path, "a second trunk row", number)
            trunk = d
            continue
        diameters.append(d)
        if height is not None:
            h = parse_float(cells[height[0]], path, number, header[height[0]]) * height[1]
            if heights and h < heights[-1]:
                raise TreeFormatError(path, "branches must be listed bottom to top (union height decreases)",
                                      number)
            heights.append(h)
    if not diameters:
        raise TreeFormatError(path, "no branch rows in the caliper sheet")
    return CaliperTruth(tuple(diameters), tuple(heights) if height is not None else None, trunk, path.stem)
