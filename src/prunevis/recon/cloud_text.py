"""Text point clouds (.xyz .txt .pts .csv): the first three numbers of each row are x y z.

Rows are split on whitespace, commas or semicolons. Further columns (intensity, labels, colours,
normals) are ignored, whatever they hold. ``#`` and ``//`` start comments. Lines before the first row of
numbers are a header and skipped: column names (``X Y Z Intensity``, ``//X,Y,Z``) or the point count
that Leica's .pts puts first. Parsing is numpy's C reader (``np.loadtxt``; with ``#`` the only comment
sign where no ``//`` occurs, which keeps every line in C); on a defect the file is scanned once more to
name the first bad line.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from ..errors import TreeFormatError

HEADER_SCAN_LINES = 100
_SPLIT = re.compile(r"[\s,;]+")


def _tokens(line: str) -> list[str]:
    text = line.split("#", 1)[0].split("//", 1)[0]
    return [t for t in _SPLIT.split(text) if t]


def _numbers(tokens: list[str]) -> bool:
    try:
        [float(t) for t in tokens[:3]]
    except ValueError:
        return False
    return len(tokens) >= 3


def _layout(path: Path) -> tuple[int, str | None]:
    """(number of header lines to skip, delimiter for np.loadtxt: None for whitespace)."""
    with open(path, encoding="utf-8", errors="replace") as handle:
        for lineno, line in enumerate(handle):
            tokens = _tokens(line)
            if tokens and _numbers(tokens):
                data = line.split("#", 1)[0]
                delimiter = "," if "," in data else ";" if ";" in data else None
                return lineno, delimiter
            if lineno >= HEADER_SCAN_LINES:
                break
    raise TreeFormatError(path, f"no row of three numbers x y z in the first {HEADER_SCAN_LINES} lines")


def _first_bad_line(path: Path, skip: int) -> TreeFormatError:
    with open(path, encoding="utf-8", errors="replace") as handle:
        for lineno, line in enumerate(handle, 1):
            tokens = _tokens(line)
            if lineno <= skip or not tokens:
                continue
            if len(tokens) < 3:
                return TreeFormatError(path, f"expected at least three numbers x y z, found {line.strip()[:40]!r}",
                                       lineno)
            if not _numbers(tokens):
                return TreeFormatError(path, f"expected numbers x y z, found {line.strip()[:40]!r}", lineno)
    return TreeFormatError(path, "not a readable text point cloud")


def _holds(path: Path, text: bytes) -> bool:
    """Whether the file's bytes contain ``text`` (mapped, not read into memory)."""
    import mmap

    with open(path, "rb") as handle:
        if handle.seek(0, 2) == 0:
            return False
        with mmap.mmap(handle.fileno(), 0, access=mmap.ACCESS_READ) as data:
            return data.find(text) >= 0


def read_text_cloud(path: Path) -> np.ndarray:
    """(n, 3) float64 x y z of a text cloud; TreeFormatError naming the file and line on any defect."""
    path = Path(path)
    skip, delimiter = _layout(path)
    comments = ("#", "//") if _holds(path, b"//") else "#"  # one comment character: numpy's reader stays in C
    try:
        pts = np.loadtxt(path, dtype=np.float64, comments=comments, delimiter=delimiter, skiprows=skip,
                         usecols=(0, 1, 2), ndmin=2, encoding="utf-8")
    except (ValueError, IndexError, UnicodeDecodeError):
        raise _first_bad_line(path, skip) from None
    if len(pts) == 0:
        raise TreeFormatError(path, "no points")
    return pts
