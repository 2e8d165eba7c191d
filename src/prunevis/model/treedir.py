"""The canonical tree directory (docs/tree-format.md): strict reader and atomic writer.

    tree.json                manifest: format, version, name, units, up, ground_z, source, branches, photos
    trunk/circles.txt        x y z r per line, bottom to top (metres)
    branches/<id>/circles.txt  x y z r per line, first circle nearest the trunk
    branches/<id>/cylinder.txt base x y z / axis x y z / radius r / height h
    tree.obj                 one object per part: ``trunk`` and ``branch_<id>``
    photos/                  optional photos, listed with their azimuths in the manifest
    truth.json               optional ground truth
    fit.json                 optional fit to the cloud it was made from (model/fit.py)
"""

from __future__ import annotations

import json
import math
from pathlib import Path, PurePosixPath
from typing import Any

import numpy as np

from ..errors import TreeFormatError
from .atomic import atomic_directory, repair_interrupted_swap
from .fit import FIT_FILE, fit_json, read_fit
from .mesh_write import part_meshes
from .obj import obj_text, read_obj
from .textio import read_circles, read_json, read_keyed
from .tree import Branch, BranchTruth, Cylinder, GroundTruth, Mesh, Photo, StackedCircles, Tree, Trunk

FORMAT = "prunevis-tree"
VERSION = 1
MANIFEST = "tree.json"
CYLINDER_KEYS = {"base": 3, "axis": 3, "radius": 1, "height": 1}


def is_tree_dir(path: Path) -> bool:
    return (Path(path) / MANIFEST).is_file()


def _require(cond: bool, path: Path, reason: str) -> None:
    if not cond:
        raise TreeFormatError(path, reason)


def _finite(value: Any, path: Path, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise TreeFormatError(path, f"{what} must be a finite number, found {value!r}")
    return float(value)


def confined(root: Path, name: Any, manifest: Path, what: str) -> Path:
    """``root / name`` for a relative name that stays inside ``root``; anything else is refused."""
    if not isinstance(name, str) or not name:
        raise TreeFormatError(manifest, f"{what} must be a relative file name, found {name!r}")
    pure = PurePosixPath(name.replace("\\", "/"))
    if pure.is_absolute() or ".." in pure.parts or ":" in name:
        raise TreeFormatError(manifest, f"{what} {name!r} points outside the tree directory")
    resolved = (root / pure).resolve()
    if root.resolve() not in resolved.parents and resolved != root.resolve():
        raise TreeFormatError(manifest, f"{what} {name!r} points outside the tree directory")
    return root / pure


def _stacked(path: Path) -> StackedCircles:
    rows = read_circles(path)
    return StackedCircles(rows[:, :3], rows[:, 3])


def _cylinder(path: Path) -> Cylinder:
    keys = read_keyed(path, CYLINDER_KEYS)
    radius, height = float(keys["radius"][0]), float(keys["height"][0])
    _require(radius > 0, path, f"cylinder radius must be positive, found {radius:g}")
    _require(height > 0, path, f"cylinder height must be positive, found {height:g}")
    _require(float(np.max(np.abs(keys["axis"]))) > 1e-12, path, "cylinder axis has zero length")
    return Cylinder(keys["base"], keys["axis"], radius, height)


def read_tree_dir(root: Path) -> Tree:
    """Read a canonical tree directory; any defect raises TreeFormatError naming file and line."""
    root = Path(root)
    repair_interrupted_swap(root)
    if not root.is_dir():
        raise TreeFormatError(root, "not a directory")
    manifest_path = root / MANIFEST
    manifest = read_json(manifest_path)
    if not isinstance(manifest, dict):
        raise TreeFormatError(manifest_path, "manifest must be a JSON object")
    _require(manifest.get("format") == FORMAT, manifest_path, f"format must be {FORMAT!r}")
    version = manifest.get("version")
    _require(version == VERSION, manifest_path, f"unsupported version {version!r} (this reads {VERSION})")
    _require(manifest.get("units", "m") == "m", manifest_path, "units must be 'm'")
    _require(manifest.get("up", "+z") == "+z", manifest_path, "up must be '+z'")
    ground_z = _finite(manifest.get("ground_z", 0.0), manifest_path, "ground_z")
    ids = manifest.get("branches")
    if not (isinstance(ids, list) and all(isinstance(i, int) and not isinstance(i, bool) for i in ids)):
        raise TreeFormatError(manifest_path, "branches must be a list of integer ids")
    _require(len(set(ids)) == len(ids), manifest_path, "branch ids are not unique")

    meshes: dict[str, Mesh] = {}
    mesh_path = root / "tree.obj"
    if mesh_path.exists():
        meshes = read_obj(mesh_path)
    trunk_circles = _stacked(root / "trunk" / "circles.txt")
    trunk = Trunk(trunk_circles, meshes.get("trunk"))
    branches = []
    for bid in ids:
        folder = root / "branches" / str(bid)
        if not folder.is_dir():
            raise TreeFormatError(folder, f"branch {bid} is listed in the manifest but its folder is missing")
        cyl_path = folder / "cylinder.txt"
        branches.append(Branch(bid, _stacked(folder / "circles.txt"),
                               _cylinder(cyl_path) if cyl_path.exists() else None,
                               meshes.get(f"branch_{bid}")))
    photos = []
    for i, entry in enumerate(manifest.get("photos", [])):
        _require(isinstance(entry, dict), manifest_path, f"photos[{i}] must be an object")
        photo = confined(root, entry.get("file"), manifest_path, f"photos[{i}].file")
        _require(photo.is_file(), photo, "photo listed in the manifest is missing")
        photos.append(Photo(photo, _finite(entry.get("azimuth_deg"), manifest_path, f"photos[{i}].azimuth_deg")))
    truth_path = root / "truth.json"
    truth = _read_truth(truth_path) if truth_path.exists() else None
    fit_path = root / FIT_FILE
    fit = read_fit(read_json(fit_path), fit_path, ids) if fit_path.exists() else None
    return Tree(str(manifest.get("name", root.name)), trunk, tuple(branches), ground_z,
                str(manifest.get("source", "")), tuple(photos), truth, root, fit=fit)


def _read_truth(path: Path) -> GroundTruth:
    data = read_json(path)
    if not isinstance(data, dict):
        raise TreeFormatError(path, "truth must be a JSON object")
    branches = {}
    for i, entry in enumerate(data.get("branches", [])):
        _require(isinstance(entry, dict) and isinstance(entry.get("id"), int), path,
                 f"branches[{i}] needs an integer id")
        d = _finite(entry.get("diameter_m"), path, f"branches[{i}].diameter_m")
        _require(d > 0, path, f"branches[{i}].diameter_m must be positive")
        uh = entry.get("union_height_m")
        ang = entry.get("angle_deg")
        branches[entry["id"]] = BranchTruth(
            d, None if uh is None else _finite(uh, path, f"branches[{i}].union_height_m"),
            None if ang is None else math.radians(_finite(ang, path, f"branches[{i}].angle_deg")))
    trunk_d = data.get("trunk_diameter_30cm_m")
    s2t = data.get("sensor_to_tree")
    if s2t is not None:
        s2t = np.asarray(s2t, dtype=float)
        _require(s2t.shape == (4, 4) and bool(np.isfinite(s2t).all()), path, "sensor_to_tree must be 4x4 finite")
    return GroundTruth(None if trunk_d is None else _finite(trunk_d, path, "trunk_diameter_30cm_m"),
                       branches, s2t)


def _exact(value: float) -> str:
    """The shortest text that reads back as exactly ``value`` (write then read gives the same tree)."""
    return repr(float(value))


def _circles_text(c: StackedCircles) -> str:
    rows = np.column_stack([c.centers, c.radii])
    return "# x y z r (metres)\n" + "\n".join(" ".join(map(_exact, r)) for r in rows) + "\n"


def _cylinder_text(c: Cylinder) -> str:
    b, a = c.base, c.axis
    return (f"base {' '.join(map(_exact, b))}\naxis {' '.join(map(_exact, a))}\n"
            f"radius {_exact(c.radius)}\nheight {_exact(c.height)}\n")


def _truth_json(t: GroundTruth) -> dict[str, Any]:
    out: dict[str, Any] = {"trunk_diameter_30cm_m": t.trunk_diameter_30cm, "branches": [
        {"id": bid, "diameter_m": bt.diameter, "union_height_m": bt.union_height,
         "angle_deg": None if bt.angle is None else math.degrees(bt.angle)}
        for bid, bt in sorted(t.branches.items())]}
    if t.sensor_to_tree is not None:
        out["sensor_to_tree"] = np.asarray(t.sensor_to_tree).tolist()
    return out


def write_tree_dir(tree: Tree, root: Path, sides: int = 16, extra: dict[str, bytes] | None = None) -> Path:
    """Write ``tree`` as a canonical directory at ``root``, atomically (old one kept until the swap).

    Parts without a mesh get one from their circles. Photos are copied into ``photos/``. ``extra`` maps
    relative file names to bytes written alongside (e.g. a capture or provenance).
    """
    root = Path(root)
    with atomic_directory(root) as tmp:
        (tmp / "trunk").mkdir()
        (tmp / "trunk" / "circles.txt").write_text(_circles_text(tree.trunk.circles))
        for b in tree.branches:
            folder = tmp / "branches" / str(b.id)
            folder.mkdir(parents=True)
            (folder / "circles.txt").write_text(_circles_text(b.circles))
            if b.cylinder is not None:
                (folder / "cylinder.txt").write_text(_cylinder_text(b.cylinder))
        (tmp / "tree.obj").write_text(obj_text(part_meshes(tree, sides)))
        photos = []
        if tree.photos:
            (tmp / "photos").mkdir()
        for i, p in enumerate(tree.photos):
            name = f"photos/{i:03d}{Path(p.path).suffix.lower() or '.png'}"
            (tmp / name).write_bytes(Path(p.path).read_bytes())
            photos.append({"file": name, "azimuth_deg": p.azimuth_deg})
        if tree.truth is not None:
            (tmp / "truth.json").write_text(json.dumps(_truth_json(tree.truth), indent=1))
        if tree.fit is not None:
            (tmp / FIT_FILE).write_text(json.dumps(fit_json(tree.fit, tree.branch_ids), indent=1) + "\n")
        for rel, data in (extra or {}).items():
            target = confined(tmp, rel, tmp / MANIFEST, "extra file")
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_bytes(data)
        manifest = {"format": FORMAT, "version": VERSION, "name": tree.name, "units": "m", "up": "+z",
                    "ground_z": tree.ground_z, "source": tree.source, "branches": tree.branch_ids,
                    "photos": photos}
        (tmp / MANIFEST).write_text(json.dumps(manifest, indent=1) + "\n")
    return root
