"""What a file is, by its content: one table of detectors, tried in order (the first that answers wins).

Kinds: ``treeqsm-mat`` (MATLAB file), ``appleqsm`` (JSON with AppleQSM fields), ``simpleforest`` and
``archi`` (CSV by their column names, stray spaces and case ignored), ``treeqsm`` (text whose rows hold
TreeQSM's 15 columns with whole-number parent/branch/order columns), ``caliper`` (any other ``.csv``: a
sheet of measured diameters) and ``cloud`` (text rows of at least 3 numbers: XYZ/TXT/PTS points).
A tree reader, the caliper reader and the point-cloud reader all ask ``sniff``, so they agree.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

from ..errors import TreeFormatError

HEAD_BYTES = 8192
MAX_JSON_SNIFF_BYTES = 64 * 1024**2

SIMPLEFOREST_COLUMNS = ("id", "parentid", "startx", "starty", "startz", "endx", "endy", "endz", "radius",
                        "branchorder", "branchid")
ARCHI_COLUMNS = ("startx", "starty", "startz", "endx", "endy", "endz", "cyl_id", "parent_id", "radius_cyl",
                 "axis_id", "branching_order")
TREE_KINDS = {"treeqsm-mat": "a TreeQSM .mat file", "appleqsm": "an AppleQSM JSON file",
              "simpleforest": "a SimpleForest cylinder CSV", "archi": "an aRchi cylinder CSV",
              "treeqsm": "a TreeQSM cylinder table"}
_QSM_INTEGRAL = (8, 9, 10, 12, 13, 14)  # parent, extension, added, branch, BranchOrder, PositionInBranch


class Head:
    """The first bytes of a file, decoded once for every detector."""

    def __init__(self, path: Path) -> None:
        self.path = path
        with path.open("rb") as fh:
            self.raw = fh.read(HEAD_BYTES)
        self.binary = b"\x00" in self.raw
        lines = self.raw.decode("utf-8", errors="replace").splitlines()
        if len(self.raw) == HEAD_BYTES and len(lines) > 1:
            lines = lines[:-1]  # the last one may be cut
        self.lines = [t for t in (line.split("#", 1)[0].strip() for line in lines) if t]

    @property
    def suffix(self) -> str:
        return self.path.suffix.lower()


def csv_header(line: str) -> list[str]:
    """Column names of a CSV header line: stripped of spaces and quotes, lower case."""
    return [name.strip().strip('"').strip().lower() for name in line.split(",")]


def _is_mat(head: Head) -> bool:
    return head.raw.startswith(b"MATLAB ") and b"MAT-file" in head.raw[:128]


def _is_appleqsm(head: Head) -> bool:
    if head.binary or not head.raw.lstrip().startswith(b"{") or head.path.stat().st_size > MAX_JSON_SNIFF_BYTES:
        return False
    if not any(f'"{key}"'.encode() in head.raw for key in ("trunk_radius", "trunk_points", "branch_points")):
        return False
    from .appleqsm import is_appleqsm
    from .textio import read_json

    try:
        return is_appleqsm(read_json(head.path))
    except TreeFormatError:
        return True  # names AppleQSM fields but is broken: its reader says where


def _header_has(columns: tuple[str, ...]) -> Callable[[Head], bool]:
    def detect(head: Head) -> bool:
        return not head.binary and bool(head.lines) and set(columns) <= set(csv_header(head.lines[0]))
    return detect


def _numbers(line: str) -> list[float] | None:
    try:
        return [float(t) for t in line.replace(",", " ").split()]
    except ValueError:
        return None


def _is_treeqsm_row(values: list[float]) -> bool:
    return (len(values) == 15 and all(math.isfinite(v) for v in values)
            and all(values[k] == round(values[k]) and values[k] >= 0 for k in _QSM_INTEGRAL))


def _is_treeqsm(head: Head) -> bool:
    if head.binary:
        return False
    rows = head.lines
    if rows and not _numbers(rows[0]) and len(rows[0].replace(",", " ").split()) == 15:
        rows = rows[1:]  # a line of column names
    values = _numbers(rows[0]) if rows else None  # the first row decides; the reader checks every row
    return values is not None and _is_treeqsm_row(values)


def _is_caliper(head: Head) -> bool:
    return head.suffix == ".csv" and not head.binary


def _is_cloud_text(head: Head) -> bool:
    if head.binary or not head.lines:
        return False
    values = _numbers(head.lines[0])
    return values is not None and len(values) >= 3


DETECTORS: tuple[tuple[str, Callable[[Head], bool]], ...] = (
    ("treeqsm-mat", _is_mat),
    ("appleqsm", _is_appleqsm),
    ("simpleforest", _header_has(SIMPLEFOREST_COLUMNS)),
    ("archi", _header_has(ARCHI_COLUMNS)),
    ("treeqsm", _is_treeqsm),
    ("caliper", _is_caliper),
    ("cloud", _is_cloud_text),
)


def sniff(path: Path | str) -> str | None:
    """The kind of the file at ``path`` (see the module docstring), or None (a folder, unreadable, unknown)."""
    path = Path(path)
    try:
        if not path.is_file():
            return None
        head = Head(path)
    except OSError:
        return None
    for kind, detect in DETECTORS:
        if detect(head):
            return kind
    return None


def refuse_tree_model(path: Path | str) -> None:
    """Raise TreeFormatError when ``path`` holds a tree model (a QSM), where a point cloud was expected."""
    kind = sniff(path)
    if kind in TREE_KINDS:
        raise TreeFormatError(path, f"this is {TREE_KINDS[kind]} (a tree model), not a point cloud: "
                              "open it with prunevis info or prunevis view")
