"""Forgiving parsers of the TreeViz text files: one number per line, ``-nan`` allowed, junk refused.

A paralayer file holds one circle: ``x y r`` (trunk) or ``x y r z`` (branch), one value per line, in
metres. A cylinder file holds eight values: base x y z, axis a b c, radius, height (metres).
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np

from ..errors import TreeFormatError
from .textio import read_text

MAX_PARAM_BYTES = 64 * 1024  # a file of a handful of numbers; anything larger is not a TreeViz file
PARALAYER = re.compile(r"^paralayer_(\d+)\.txt$")
CYLINDER = re.compile(r"^cylinderpara_(\d+)\.txt$")
LAYERS = re.compile(r"^layers(\d+)$")


def numbered(folder: Path, pattern: re.Pattern[str], dirs: bool = False) -> dict[int, Path]:
    """Entries of ``folder`` whose whole name matches ``pattern`` (one integer group), by that integer."""
    out: dict[int, Path] = {}
    for entry in folder.iterdir():
        m = pattern.match(entry.name)
        if m and (entry.is_dir() if dirs else entry.is_file()):
            out[int(m.group(1))] = entry
    return dict(sorted(out.items()))


def read_values(path: Path, count: int) -> tuple[np.ndarray, list[int]]:
    """The ``count`` numbers of a small TreeViz file and the 1-based line of each.

    Non-finite values (``nan``, ``-nan``, ``inf``) are returned as they are: callers decide whether to
    drop them. Text that is not a number, or a wrong count, raises TreeFormatError naming file and line.
    """
    text = read_text(path, MAX_PARAM_BYTES)
    values: list[float] = []
    lines: list[int] = []
    for number, raw in enumerate(text.splitlines(), start=1):
        for token in raw.replace(",", " ").split():
            try:
                value = float(token)
            except ValueError:
                raise TreeFormatError(path, f"{token[:40]!r} is not a number", number) from None
            values.append(value)
            lines.append(number)
            if len(values) > count:
                raise TreeFormatError(path, f"expected {count} numbers, found more", number)
    if len(values) < count:
        raise TreeFormatError(path, f"expected {count} numbers (one per line), found {len(values)}")
    return np.array(values, dtype=np.float64), lines


def read_paralayer(path: Path, count: int) -> np.ndarray:
    """One circle: (count,) values; ``count`` is 3 for the trunk (x y r), 4 for a branch (x y r z)."""
    return read_values(path, count)[0]


def read_cylinder(path: Path) -> np.ndarray:
    """(8,) base xyz, axis abc, radius, height; every value finite, axis non-zero, radius and height > 0."""
    values, lines = read_values(path, 8)
    for value, line in zip(values, lines):
        if not math.isfinite(value):
            raise TreeFormatError(path, f"cylinder value is {value} (not finite)", line)
    if float(np.max(np.abs(values[3:6]))) < 1e-9:  # max, not norm: components near 1e308 must not overflow
        raise TreeFormatError(path, "cylinder axis (lines 4-6) has zero length", lines[3])
    if values[6] <= 0:
        raise TreeFormatError(path, f"cylinder radius must be positive, found {values[6]:g}", lines[6])
    if values[7] <= 0:
        raise TreeFormatError(path, f"cylinder height must be positive, found {values[7]:g}", lines[7])
    return values
