"""Wavefront OBJ with one named object per part: a vectorized reader and writer.

Only what tree meshes use: ``o``/``g`` names, ``v``, ``vn``, ``vt``, triangular or polygonal ``f``
(fanned into triangles), with ``v``, ``v/vt``, ``v//vn`` or ``v/vt/vn`` references, negative indices
included. ``mtllib``/``usemtl`` are ignored (nothing outside the file is ever opened).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import TreeFormatError
from .textio import read_text
from .tree import Mesh

MAX_OBJ_BYTES = 512 * 1024 * 1024


def _floats_fast(rows: list[str], width: int) -> np.ndarray | None:
    """All rows at once when each holds exactly ``width`` numbers; None sends the caller the slow way."""
    try:
        flat = np.array(" ".join(rows).split(), dtype=np.float64)
    except ValueError:
        return None
    return flat.reshape(-1, width) if flat.size == len(rows) * width else None


def _floats(rows: list[str], width: int, path: Path, lines: list[int], what: str) -> np.ndarray:
    fast = _floats_fast(rows, width)
    out = fast if fast is not None else np.empty((len(rows), width))
    for i, (row, line) in enumerate(zip(rows, lines) if fast is None else ()):
        tokens = row.split()
        if len(tokens) < width:
            raise TreeFormatError(path, f"{what} needs {width} numbers, found {len(tokens)}", line)
        try:
            out[i] = [float(t) for t in tokens[:width]]
        except ValueError:
            raise TreeFormatError(path, f"{what}: {row.strip()!r} is not numbers", line) from None
    bad = ~np.isfinite(out).all(axis=1)
    if bad.any():
        raise TreeFormatError(path, f"{what} is not finite", lines[int(np.flatnonzero(bad)[0])])
    return out


def read_obj(path: Path) -> dict[str, Mesh]:
    """Parts by object name, in file order. Vertices are shared file-wide, as OBJ defines them."""
    path = Path(path)
    text = read_text(path, MAX_OBJ_BYTES)
    v_rows: list[str] = []
    v_lines: list[int] = []
    vn_rows: list[str] = []
    vn_lines: list[int] = []
    vt_rows: list[str] = []
    vt_lines: list[int] = []
    parts: dict[str, list[tuple[list[str], int]]] = {}
    current = "default"
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line[0] == "#":
            continue
        head, _, rest = line.partition(" ")
        if head == "v":
            v_rows.append(rest)
            v_lines.append(number)
        elif head == "vn":
            vn_rows.append(rest)
            vn_lines.append(number)
        elif head == "vt":
            vt_rows.append(rest)
            vt_lines.append(number)
        elif head in ("o", "g"):
            current = rest.strip() or "default"
            parts.setdefault(current, [])
        elif head == "f":
            parts.setdefault(current, []).append((rest.split(), number))
    vertices = _floats(v_rows, 3, path, v_lines, "vertex")
    normals = _floats(vn_rows, 3, path, vn_lines, "normal") if vn_rows else None
    uvs = _floats(vt_rows, 2, path, vt_lines, "texture coordinate") if vt_rows else None
    meshes: dict[str, Mesh] = {}
    for name, faces in parts.items():
        if not faces:
            continue
        meshes[name] = _part_mesh(name, faces, vertices, normals, uvs, path)
    if not meshes:
        raise TreeFormatError(path, "no faces in mesh")
    return meshes


def _index(token: str, count: int, path: Path, line: int) -> int:
    try:
        i = int(token)
    except ValueError:
        raise TreeFormatError(path, f"face index {token!r} is not an integer", line) from None
    i = i - 1 if i > 0 else count + i
    if not 0 <= i < count:
        raise TreeFormatError(path, f"face index {token} out of range (1..{count})", line)
    return i


def _resolve(refs: np.ndarray, count: int) -> np.ndarray | None:
    """0-based indices from 1-based or negative OBJ references, or None if any is out of range."""
    idx = np.where(refs > 0, refs - 1, count + refs)
    return None if ((idx < 0) | (idx >= count)).any() else idx


def _fast_triangles(faces: list[tuple[list[str], int]], n_vertices: int,
                    n_uvs: int | None) -> tuple[np.ndarray, np.ndarray] | None:
    """(m, 3) vertex and texture indices of all-triangle faces written one uniform way (``v``, ``v/vt``,
    ``v//vn`` or ``v/vt/vn``), parsed at once; None when anything is irregular (the slow path then
    reports the exact line)."""
    if not faces or any(len(tokens) != 3 for tokens, _ in faces):
        return None
    joined = " ".join(" ".join(tokens) for tokens, _ in faces)
    first = faces[0][0][0]
    slashes, doubled = first.count("/"), "//" in first
    corners = 3 * len(faces)
    if joined.count("/") != slashes * corners or joined.count("//") != (corners if doubled else 0):
        return None
    fields = {0: 1, 1: 2, 2: 2 if doubled else 3}.get(slashes)
    if fields is None:
        return None
    try:
        refs = np.array(joined.replace("//", "/").replace("/", " ").split(), dtype=np.int64)
    except ValueError:
        return None
    if refs.size != corners * fields:
        return None
    refs = refs.reshape(-1, 3, fields)
    tri_v = _resolve(refs[..., 0], n_vertices)
    if tri_v is None:
        return None
    if n_uvs is None or fields == 1 or doubled:
        return tri_v, np.full_like(tri_v, -1)
    tri_t = _resolve(refs[..., 1], n_uvs)
    return None if tri_t is None else (tri_v, tri_t)


def _part_mesh(name: str, faces: list[tuple[list[str], int]], vertices: np.ndarray,
               normals: np.ndarray | None, uvs: np.ndarray | None, path: Path) -> Mesh:
    tri_v: list[tuple[int, int, int]] = []
    tri_t: list[tuple[int, int, int]] = []
    fast = _fast_triangles(faces, len(vertices), None if uvs is None else len(uvs))
    for tokens, line in faces if fast is None else ():
        if len(tokens) < 3:
            raise TreeFormatError(path, f"face of object {name!r} has fewer than 3 vertices", line)
        refs = [t.split("/") for t in tokens]
        vi = [_index(r[0], len(vertices), path, line) for r in refs]
        ti = [_index(r[1], len(uvs), path, line) if len(r) > 1 and r[1] else -1
              for r in refs] if uvs is not None else [-1] * len(vi)
        for k in range(1, len(vi) - 1):
            tri_v.append((vi[0], vi[k], vi[k + 1]))
            tri_t.append((ti[0], ti[k], ti[k + 1]))
    tv = np.array(tri_v, dtype=np.int64) if fast is None else fast[0]
    used, local = np.unique(tv, return_inverse=True)
    part_uvs = None
    tt = np.array(tri_t, dtype=np.int64) if fast is None else fast[1]
    if uvs is not None and (tt >= 0).all():
        part_uvs = np.zeros((len(used), 2))
        part_uvs[local.reshape(-1)] = uvs[tt.reshape(-1)]
    del normals  # per-corner normals are recomputed per vertex; they would split vertices otherwise
    mesh = Mesh(vertices[used], local.reshape(-1, 3), None, part_uvs)
    return mesh.with_normals()


def obj_text(parts: dict[str, Mesh]) -> str:
    """OBJ text with one ``o`` object per part (vertices, texture coordinates, normals, faces)."""
    out: list[str] = ["# prunevis tree mesh: one object per part", ""]
    offset = 0
    for name, mesh in parts.items():
        m = mesh.with_normals()
        n = len(m.vertices)
        out.append(f"o {name}")
        out.append(_lines("v %.6f %.6f %.6f", m.vertices))
        out.append(_lines("vt %.5f %.5f", m.uvs if m.uvs is not None else np.zeros((n, 2))))
        assert m.normals is not None
        out.append(_lines("vn %.4f %.4f %.4f", m.normals))
        out.append(_lines("f %d/%d/%d %d/%d/%d %d/%d/%d", np.repeat(m.faces + offset + 1, 3, axis=1)))
        offset += n
    return "\n".join(out) + "\n"


def _lines(fmt: str, rows: np.ndarray) -> str:
    """The rows (k, m) formatted one a line with ``fmt`` (m fields), joined by newlines: one % operation."""
    return "\n".join([fmt] * len(rows)) % tuple(np.asarray(rows).ravel().tolist())
