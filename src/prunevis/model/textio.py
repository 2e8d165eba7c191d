"""Strict readers of small numeric text files, with errors that name the file and line."""

from __future__ import annotations

import math
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from ..errors import TreeFormatError

MAX_TEXT_BYTES = 64 * 1024 * 1024  # a text part of a tree is never this big; refuse junk early


def read_text(path: Path, max_bytes: int = MAX_TEXT_BYTES) -> str:
    """The file's text (UTF-8), or TreeFormatError for missing, oversized, binary or non-UTF-8 files."""
    if not path.exists():
        raise TreeFormatError(path, "file is missing")
    if not path.is_file():
        raise TreeFormatError(path, "expected a file, found a folder or something else")
    size = path.stat().st_size
    if size > max_bytes:
        raise TreeFormatError(path, f"file is {size / 1e6:.0f} MB, larger than the {max_bytes / 1e6:.0f} MB limit")
    data = path.read_bytes()
    if b"\x00" in data:
        raise TreeFormatError(path, "binary data where text was expected")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise TreeFormatError(path, "not valid UTF-8 text", line) from None


def parse_float(token: str, path: Path, line: int, what: str = "value") -> float:
    try:
        value = float(token)
    except ValueError:
        raise TreeFormatError(path, f"{what}: {token!r} is not a number", line) from None
    if not math.isfinite(value):
        raise TreeFormatError(path, f"{what} is {token} (not finite)", line)
    return value


def content_lines(path: Path) -> Iterator[tuple[int, str]]:
    """(1-based line number, text) of each line of the file that holds more than a ``#`` comment or blanks."""
    for number, raw in enumerate(read_text(path).splitlines(), start=1):
        text = raw.split("#", 1)[0].strip()
        if text:
            yield number, text


def read_rows(path: Path, columns: int, what: str = "row") -> tuple[np.ndarray, list[int]]:
    """Rows of ``columns`` whitespace-separated finite numbers; ``#`` starts a comment.

    Returns the (n, columns) array and the 1-based line number of each row.
    """
    rows: list[list[float]] = []
    lines: list[int] = []
    for number, text in content_lines(path):
        tokens = text.replace(",", " ").split()
        if len(tokens) != columns:
            raise TreeFormatError(path, f"expected {columns} numbers per {what}, found {len(tokens)}", number)
        rows.append([parse_float(t, path, number, what) for t in tokens])
        lines.append(number)
    return np.array(rows, dtype=np.float64).reshape(-1, columns), lines


def read_circles(path: Path) -> np.ndarray:
    """A circles file: one ``x y z r`` line per circle (metres). Returns (n, 4); n >= 1; r > 0."""
    rows, lines = read_rows(path, 4, "circle (x y z r)")
    if len(rows) == 0:
        raise TreeFormatError(path, "no circles in file")
    bad = np.flatnonzero(rows[:, 3] <= 0)
    if len(bad):
        raise TreeFormatError(path, f"radius must be positive, found {rows[bad[0], 3]:g}", lines[bad[0]])
    return rows


def read_keyed(path: Path, keys: dict[str, int]) -> dict[str, np.ndarray]:
    """Lines ``key n1 n2 ...``, each key once with its count of numbers (e.g. ``{"base": 3}``)."""
    found: dict[str, np.ndarray] = {}
    for number, text in content_lines(path):
        key, *tokens = text.split()
        if key not in keys:
            raise TreeFormatError(path, f"unknown key {key!r} (expected {', '.join(keys)})", number)
        if key in found:
            raise TreeFormatError(path, f"key {key!r} given twice", number)
        if len(tokens) != keys[key]:
            raise TreeFormatError(path, f"{key} needs {keys[key]} numbers, found {len(tokens)}", number)
        found[key] = np.array([parse_float(t, path, number, key) for t in tokens])
    missing = [k for k in keys if k not in found]
    if missing:
        raise TreeFormatError(path, f"missing {', '.join(missing)}")
    return found


def read_json(path: Path, max_bytes: int = MAX_TEXT_BYTES) -> object:
    """A JSON file's value; missing, oversized, non-UTF-8 or invalid files raise TreeFormatError (with line)."""
    import json

    text = read_text(Path(path), max_bytes)
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise TreeFormatError(path, f"invalid JSON: {exc.msg}", exc.lineno) from None
    except RecursionError:
        raise TreeFormatError(path, "JSON nested too deeply") from None
