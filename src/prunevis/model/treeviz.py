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
from .tree import Branch, Cylinder, Photo, StackedCircles, Tree, Trunk
from .treeviz_meshes import read_mesh_parts
from .treeviz_place import GROUND_Z, place_meshes
from .treeviz_text import CYLINDER, LAYERS, PARALAYER, numbered, read_cylinder, read_paralayer

OUTLIER_FACTOR = 3.0  # a circle whose radius exceeds this many times its part's median is dropped
TURNTABLE_STEPS = 288  # photos newNNN.png: NNN = 1..288 over one full turn
PHOTO = re.compile(r"^new(\d+)\.png$", re.IGNORECASE)
MESH_SIDES = 16
MIN_TRUNK_HEIGHT_M = 0.3  # when the cylinders give no height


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


def _trunk_rows(root: Path, notes: _Notes) -> tuple[np.ndarray, np.ndarray, int]:
    """Good trunk layers: (k,) layer indices, (k, 3) rows x y r, and n (the layer count)."""
    folder = root / "TrunkCircles"
    files = numbered(folder, PARALAYER)
    index, rows = _read_part_circles(files, 3, "trunk", notes, folder)
    return index, rows, int(max(files)) + 1


def trunk_layers(index: np.ndarray, rows: np.ndarray, n: int, height: float, z0: float) -> StackedCircles:
    """Trunk circles: layer k of n at z0 + k * height / (n - 1) (metres)."""
    z = z0 + index * (height / max(n - 1, 1))
    return StackedCircles(np.column_stack([rows[:, 0], rows[:, 1], z]), rows[:, 2])


def _cylinders(root: Path, ids: list[int]) -> dict[int, Cylinder]:
    """Cylinder/cylinderpara_N.txt of every branch N: base xyz, axis abc, radius, height (metres)."""
    folder = root / "Cylinder"
    files = numbered(folder, CYLINDER) if folder.is_dir() else {}
    out: dict[int, Cylinder] = {}
    for bid in ids:
        if bid not in files:
            raise TreeFormatError(folder / f"cylinderpara_{bid}.txt", f"missing: branch {bid} (BranchCircles/"
                                  f"layers{bid}) needs its cylinder for its position and direction")
        v = read_cylinder(files[bid])
        out[bid] = Cylinder(v[0:3], v[3:6], float(v[6]), float(v[7]))
    return out


def _branch_circles(folder: Path, bid: int, cylinder: Cylinder, notes: _Notes) -> StackedCircles:
    """A branch's circles laid on its cylinder, radii exact: the first good circle at the base, circle K
    at (K - K_first) layer steps along the axis.

    The files hold each branch in its own rotated frame (and hand-edited circles may sit elsewhere in
    it), so only the layer step is taken from them: the median z step between consecutive layers, else
    the cylinder height over the layer count.
    """
    files = numbered(folder, PARALAYER)
    index, rows = _read_part_circles(files, 4, f"branch {bid}", notes, folder)
    if index[0] != min(files):
        notes.warn(f"{files[min(files)]}: branch {bid}'s first circle was dropped; its diameter comes from "
                   f"paralayer_{index[0]}.txt")
    steps = np.abs(np.diff(rows[:, 3]))[np.diff(index) == 1]
    step = float(np.median(steps)) if len(steps) else 0.0
    if not (0.0 < step < cylinder.height * 10):
        step = cylinder.height / max(len(index) - 1, 1)
    along = (index - index[0]) * step
    centers = cylinder.base + along[:, None] * cylinder.axis
    return StackedCircles(centers, rows[:, 2], np.tile(cylinder.axis, (len(index), 1)))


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
    cylinders = _cylinders(root, ids)
    index, rows, n_layers = _trunk_rows(root, notes)
    parts = read_mesh_parts(root)
    placed = place_meshes(parts, ids, cylinders, index, rows, n_layers, notes.warn)
    trunk_mesh = placed.trunk
    if trunk_mesh is not None:  # ground and height from the registered trunk mesh
        z0 = float(trunk_mesh.vertices[:, 2].min())
        height = float(trunk_mesh.vertices[:, 2].max()) - z0
    else:  # the circle frame's own z = 0, up to the highest cylinder base
        z0 = GROUND_Z
        bases = [c.base[2] for c in cylinders.values()]
        height = max(max(bases, default=0.0) - z0, MIN_TRUNK_HEIGHT_M)
    trunk_circles = trunk_layers(index, rows, n_layers, height, z0)
    branch_circles = {bid: _branch_circles(layers[bid], bid, cylinders[bid], notes) for bid in ids}
    meshes = dict(placed.branches)
    missing = [bid for bid in ids if bid not in meshes]
    if trunk_mesh is None or missing:
        what = (["the trunk"] if trunk_mesh is None else []) + ([f"branches {missing}"] if missing else [])
        notes.warn(f"{root}: no mesh for {' and '.join(what)}; built from the circle model")
        if trunk_mesh is None:
            trunk_mesh = circles_to_mesh(trunk_circles, MESH_SIDES)
        for bid in missing:
            meshes[bid] = circles_to_mesh(branch_circles[bid], MESH_SIDES)
    branches = tuple(Branch(bid, branch_circles[bid], cylinders[bid], meshes[bid]) for bid in ids)
    return Tree(root.name, Trunk(trunk_circles, trunk_mesh), branches, ground_z=z0, source="treeviz",
                photos=_photos(root), path=root, warnings=tuple(notes.messages))
