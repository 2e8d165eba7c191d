"""PLY and PCD headers: their sanity before a library allocates what they declare, and a point-cloud PLY writer.

A header may declare 10^12 vertices in a 1 kB file; Open3D would try to allocate them. The declared
payload is checked against the file's size first (binary: exact byte counts; ASCII: at least two bytes
per value), so a lying header is a one-line error and nothing large is allocated.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import TreeFormatError

HEADER_BYTES = 64 * 1024
PLY_SIZES = {"char": 1, "uchar": 1, "int8": 1, "uint8": 1, "short": 2, "ushort": 2, "int16": 2, "uint16": 2,
             "int": 4, "uint": 4, "int32": 4, "uint32": 4, "float": 4, "float32": 4, "double": 8, "float64": 8}


def _int(token: str, path: Path, line: int, what: str) -> int:
    try:
        value = int(token)
    except ValueError:
        raise TreeFormatError(path, f"{what} {token!r} is not an integer", line) from None
    if value < 0:
        raise TreeFormatError(path, f"{what} is negative ({value})", line)
    return value


def _header_lines(path: Path, end: bytes) -> tuple[list[str], int]:
    with open(path, "rb") as handle:
        head = handle.read(HEADER_BYTES)
    stop = head.find(end)
    if stop < 0:
        raise TreeFormatError(path, f"no {end.decode().strip()!r} line in the first {HEADER_BYTES // 1024} kB")
    line_end = head.find(b"\n", stop)
    header_size = len(head) if line_end < 0 else line_end + 1
    return head[:header_size].decode("ascii", errors="replace").splitlines(), header_size


def _check(path: Path, declared: int, payload: int, what: str) -> None:
    if declared > payload:
        raise TreeFormatError(path, f"header declares {what} that need {declared} bytes, but the file holds "
                              f"{payload} bytes after the header")


def check_ply(path: Path) -> None:
    """Raise TreeFormatError when a PLY header declares more data than the file can hold."""
    path = Path(path)
    lines, header_size = _header_lines(path, b"end_header")
    if not lines or lines[0].strip() != "ply":
        raise TreeFormatError(path, "not a PLY file (first line is not 'ply')", 1)
    fmt = "ascii"
    need = 0
    count = 0
    for number, raw in enumerate(lines, start=1):
        parts = raw.split()
        if not parts:
            continue
        if parts[0] == "format" and len(parts) > 1:
            fmt = parts[1]
        elif parts[0] == "element" and len(parts) == 3:
            count = _int(parts[2], path, number, f"element {parts[1]} count")
        elif parts[0] == "property" and len(parts) >= 3:
            if parts[1] == "list":  # at least the count byte(s) per element
                size = PLY_SIZES.get(parts[2], 1) if fmt != "ascii" else 2
            else:
                size = PLY_SIZES.get(parts[1], 1) if fmt != "ascii" else 2
            need += count * size
    _check(path, need, path.stat().st_size - header_size, "elements")


def check_pcd(path: Path) -> None:
    """Raise TreeFormatError when a PCD header declares more points than the file can hold."""
    path = Path(path)
    lines, header_size = _header_lines(path, b"DATA")
    fields: dict[str, list[str]] = {}
    for number, raw in enumerate(lines, start=1):
        parts = raw.split()
        if parts and not parts[0].startswith("#"):
            fields[parts[0].upper()] = parts[1:]
            if parts[0].upper() in ("POINTS", "WIDTH", "HEIGHT") and len(parts) > 1:
                _int(parts[1], path, number, parts[0].upper())
    points = int(fields.get("POINTS", ["0"])[0])
    data = (fields.get("DATA", ["ascii"]) or ["ascii"])[0].lower()
    if data == "binary":
        sizes = [int(s) if s.isdigit() else 4 for s in fields.get("SIZE", ["4"])]
        counts = [int(c) if c.isdigit() else 1 for c in fields.get("COUNT", ["1"] * len(sizes))]
        per_point = sum(s * c for s, c in zip(sizes, counts)) or 4
    elif data == "ascii":
        per_point = 2 * max(1, len(fields.get("FIELDS", ["x"])))
    else:  # binary_compressed: the declared size is checked by the decompressor against a stored length
        return
    _check(path, points * per_point, path.stat().st_size - header_size, f"{points} points")


def ply_bytes(points: np.ndarray) -> bytes:
    """Binary little-endian PLY of (n, 3) points (float32, metres)."""
    pts = np.ascontiguousarray(points, dtype="<f4").reshape(-1, 3)
    header = (f"ply\nformat binary_little_endian 1.0\nelement vertex {len(pts)}\n"
              "property float x\nproperty float y\nproperty float z\nend_header\n").encode()
    return header + pts.tobytes()
