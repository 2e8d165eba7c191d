"""Reader of the original TreeViz tool's directories, as researchers have them (docs/treeviz-layout.md).

    TrunkCircles/paralayer_K.txt          x, y, r (one per line, metres), K from the bottom
    BranchCircles/layersN/paralayer_K.txt x, y, r, z (per-branch frame), K = 0 nearest the trunk
    Cylinder/cylinderpara_N.txt           base x y z, axis a b c, radius, height (trunk-circle frame)
    tree.obj or PLY/*.ply                 part meshes, y-up and offset (registered here)
    Pictures/newNNN.png                   turntable photos, 288 steps to a full turn

The reader is forgiving where the data is dirty (non-finite or outlying circles are dropped with a
PrunevisWarning naming the file) and strict where it is malformed (TreeFormatError naming file and line).
Everything returned is in the trunk-circle frame: metres, +z up.
"""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import numpy as np

from ..errors import PrunevisWarning, TreeFormatError
from .frustum import circles_to_mesh
from .meshmatch import Registration, register_parts, rotation_between
from .textio import read_text
from .tree import Branch, Cylinder, Mesh, Photo, StackedCircles, Tree, Trunk
from .treeviz_meshes import MeshParts, read_mesh_parts
from .treeviz_text import CYLINDER, LAYERS, PARALAYER, numbered, read_cylinder, read_paralayer

OUTLIER_FACTOR = 3.0  # a circle whose radius exceeds this many times its part's median is dropped
TURNTABLE_STEPS = 288  # photos newNNN.png: NNN = 1..288 over one full turn
PHOTO = re.compile(r"^new(\d+)\.png$", re.IGNORECASE)
MESH_SIDES = 16


def detect(path: Path) -> bool:
    path = Path(path)
    return path.is_dir() and (path / "TrunkCircles").is_dir() and (path / "BranchCircles").is_dir()


class _Notes:
    """Collects repair messages: each is warned once (PrunevisWarning) and kept for Tree.warnings."""

    def __init__(self) -> None:
        self.messages: list[str] = []

    def warn(self, message: str) -> None:
        self.messages.append(message)
        warnings.warn(message, PrunevisWarning, stacklevel=3)


def _read_part_circles(files: dict[int, Path], count: int, part: str, notes: _Notes,
                       folder: Path) -> tuple[np.ndarray, np.ndarray]:
    """Good circles of one part: (k,) layer indices and (k, count) values, after dropping bad ones."""
    if not files:
        raise TreeFormatError(folder, f"no paralayer_<K>.txt files for the {part}")
    index = np.array(list(files), dtype=np.int64)
    rows = np.array([read_paralayer(p, count) for p in files.values()])
    finite = np.isfinite(rows).all(axis=1) & (rows[:, 2] > 0)
    if not finite.any():
        raise TreeFormatError(folder, f"every circle of the {part} is non-finite or has no positive radius")
    median = float(np.median(rows[finite, 2]))
    keep = finite & (rows[:, 2] <= OUTLIER_FACTOR * median)
    for k, path in zip(index[~keep], np.array(list(files.values()), dtype=object)[~keep]):
        row = rows[index == k][0]
        if not np.isfinite(row).all():
            reason = "non-finite values"
        elif row[2] <= 0:
            reason = f"radius {row[2]:g} m is not positive"
        else:
            reason = f"radius {row[2]:.3g} m is more than {OUTLIER_FACTOR:g}x the {part}'s median {median:.3g} m"
        notes.warn(f"{path}: circle dropped ({reason})")
    return index[keep], rows[keep]


def _trunk_circles(root: Path, height: float, z0: float, notes: _Notes) -> tuple[StackedCircles, int]:
    folder = root / "TrunkCircles"
    files = numbered(folder, PARALAYER)
    index, rows = _read_part_circles(files, 3, "trunk", notes, folder)
    n = int(max(files)) + 1
    z = z0 + index * (height / max(n - 1, 1))
    return StackedCircles(np.column_stack([rows[:, 0], rows[:, 1], z]), rows[:, 2]), n


def _cylinders(root: Path, ids: list[int], notes: _Notes) -> dict[int, Cylinder]:
    folder = root / "Cylinder"
    files = numbered(folder, CYLINDER) if folder.is_dir() else {}
    out: dict[int, Cylinder] = {}
    for bid in ids:
        if bid not in files:
            notes.warn(f"{folder / f'cylinderpara_{bid}.txt'}: missing; branch {bid} has no cylinder")
            continue
        v = read_cylinder(files[bid])
        out[bid] = Cylinder(v[0:3], v[3:6], float(v[6]), float(v[7]))
    return out


def _branch_circles(folder: Path, bid: int, cylinder: Cylinder | None, notes: _Notes) -> StackedCircles:
    """A branch's circles placed rigidly on its cylinder: first good circle at the base, local +z along
    the axis (the files hold each branch in its own rotated frame); radii are kept exactly."""
    files = numbered(folder, PARALAYER)
    index, rows = _read_part_circles(files, 4, f"branch {bid}", notes, folder)
    if index[0] != min(files):
        notes.warn(f"{files[min(files)]}: branch {bid}'s first circle was dropped; its diameter comes from "
                   f"paralayer_{index[0]}.txt")
    local = rows[:, [0, 1, 3]]
    radii = rows[:, 2]
    if cylinder is None:
        return StackedCircles(local, radii)
    offsets = local - local[0]
    rot = rotation_between(np.array([0.0, 0.0, 1.0]), cylinder.axis)
    centers = cylinder.base + offsets @ rot.T
    return StackedCircles(centers, radii, np.tile(cylinder.axis, (len(radii), 1)))


def _photos(root: Path) -> tuple[Photo, ...]:
    folder = root / "Pictures"
    if not folder.is_dir():
        return ()
    found = []
    for entry in folder.iterdir():
        m = PHOTO.match(entry.name)
        if m and entry.is_file():
            found.append((int(m.group(1)), entry))
    found.sort()
    return tuple(Photo(p, (n - 1) * 360.0 / TURNTABLE_STEPS) for n, p in found)


def _branch_ids(root: Path) -> dict[int, Path]:
    folder = root / "BranchCircles"
    layers = numbered(folder, LAYERS, dirs=True)
    if not layers:
        raise TreeFormatError(folder, "no layersN folders (a TreeViz tree needs at least one branch)")
    return layers


def read(path: Path) -> Tree:
    """Read a TreeViz directory into one z-up frame (the trunk circles'), registering its meshes."""
    root = Path(path)
    if not detect(root):
        raise TreeFormatError(root, "not a TreeViz directory (needs TrunkCircles/ and BranchCircles/)")
    notes = _Notes()
    layers = _branch_ids(root)
    ids = list(layers)
    cylinders = _cylinders(root, ids, notes)
    parts = read_mesh_parts(root)
    if (root / "DirTree.txt").exists():
        read_text(root / "DirTree.txt")  # documentation only; read to refuse binary junk early
    # Trunk height: from the trunk mesh along its long axis, else from the cylinder bases.
    z0 = 0.0
    reg: Registration | None = None
    bases = np.array([c.base for c in cylinders.values()]).reshape(-1, 3)
    if parts is not None and parts.trunk is not None:
        height = _mesh_height(parts)
    elif len(bases):
        height = float(bases[:, 2].max() - z0)
    else:
        height = 1.0
    trunk_circles, n_layers = _trunk_circles(root, height, z0, notes)
    branch_circles = {bid: _branch_circles(layers[bid], bid, cylinders.get(bid), notes) for bid in ids}
    meshes: dict[int, Mesh] = {}
    trunk_mesh: Mesh | None = None
    if parts is not None and parts.branches:
        reg = register_parts(parts, trunk_circles, [cylinders.get(b) for b in ids], z0)
        if not reg.matched:
            notes.warn(f"{parts.source}: mesh parts could not be matched to the cylinders by geometry "
                       f"({reg.reason}); using the file order")
        for i, bid in enumerate(ids):
            j = reg.assignment.get(i)
            if j is not None:
                meshes[bid] = reg.apply(parts.branches[j])
        if parts.trunk is not None:
            trunk_mesh = reg.apply(parts.trunk)
    missing = [bid for bid in ids if bid not in meshes]
    if trunk_mesh is None or missing:
        what = (["the trunk"] if trunk_mesh is None else []) + ([f"branches {missing}"] if missing else [])
        notes.warn(f"{root}: no mesh for {' and '.join(what)}; built from the circle model")
        if trunk_mesh is None:
            trunk_mesh = circles_to_mesh(trunk_circles, MESH_SIDES)
        for bid in missing:
            meshes[bid] = circles_to_mesh(branch_circles[bid], MESH_SIDES)
    branches = tuple(Branch(bid, branch_circles[bid], cylinders.get(bid), meshes[bid]) for bid in ids)
    return Tree(root.name, Trunk(trunk_circles, trunk_mesh), branches, ground_z=z0, source="treeviz",
                photos=_photos(root), path=root, warnings=tuple(notes.messages))


def _mesh_height(parts: MeshParts) -> float:
    from .meshmatch import up_axis

    assert parts.trunk is not None
    up = up_axis(parts.trunk.vertices)
    heights = parts.trunk.vertices[:, up]
    return float(heights.max() - heights.min())
