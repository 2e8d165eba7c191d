"""TreeQSM MATLAB files (.mat v5/v7, struct ``OptQSM`` or ``QSM``), as docs/formats/treeqsm-mat.md describes.

Read through ``scipy.io.loadmat``. From ``cylinder``: radius, length, start, axis, parent, extension, added,
UnmodRadius, branch, BranchOrder, PositionInBranch (the text table's 15 columns; the tree is built from them
by the same rule, TreeQSM starting a child on its parent's surface). Primaries are counted from the
cylinders' BranchOrder and branch, not from the ``branch`` struct. What TreeQSM reports about the tree
(``treedata`` DBH, volume, height; ``pmdistance`` point-to-model distances) is kept as ``Tree.metadata``.
A v7.3 file (HDF5) is refused with one line saying to save it as v7.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..errors import TreeFormatError
from .cylinders import tree_from_cylinders
from .qsm import COLUMNS, check_table, cylinder_table
from .tree import Tree

STRUCTS = ("OptQSM", "QSM")
_FIELDS = {"radius": 1, "length": 1, "start": 3, "axis": 3, "parent": 1, "extension": 1, "added": 1,
           "UnmodRadius": 1, "branch": 1, "BranchOrder": 1, "PositionInBranch": 1}
_TREEDATA = {"DBHqsm": "dbh_qsm_m", "DBHcyl": "dbh_cyl_m", "TotalVolume": "total_volume_l",
             "TrunkVolume": "trunk_volume_l", "BranchVolume": "branch_volume_l", "TreeHeight": "tree_height_m",
             "TrunkLength": "trunk_length_m", "NumberBranches": "number_branches"}
_PMDISTANCE = {"median": "pmdistance_median_m", "mean": "pmdistance_mean_m", "max": "pmdistance_max_m",
               "TrunkMedian": "pmdistance_trunk_median_m", "BranchMedian": "pmdistance_branch_median_m"}
MAX_MAT_BYTES = 1024**3


def _load(path: Path) -> dict:
    import scipy.io

    with path.open("rb") as fh:
        head = fh.read(128)
    if head.startswith(b"MATLAB 7.3"):
        raise TreeFormatError(path, "MATLAB v7.3 (HDF5) file: save it as v7 in MATLAB "
                              "(save(file, 'OptQSM', '-v7')) and open that")
    if path.stat().st_size > MAX_MAT_BYTES:
        raise TreeFormatError(path, f"file is larger than {MAX_MAT_BYTES / 1e9:.0f} GB")
    try:
        return scipy.io.loadmat(path, squeeze_me=True, struct_as_record=False, mat_dtype=False,
                                variable_names=list(STRUCTS))
    except Exception as exc:  # noqa: BLE001 - scipy's MAT parser raises zlib, Unbound..., any kind on a bad file
        raise TreeFormatError(path, f"not a readable MATLAB file ({type(exc).__name__}: {str(exc)[:80]})") from None


def _field(struct: object, name: str, path: Path, where: str) -> object:
    names = getattr(struct, "_fieldnames", None)
    if names is None or name not in names:
        raise TreeFormatError(path, f"{where} has no field {name!r}")
    return getattr(struct, name)


def _columns(cylinder: object, path: Path) -> np.ndarray:
    """The (n, 15) TreeQSM columns from the ``cylinder`` struct (float64)."""
    parts = []
    n = None
    for name, width in _FIELDS.items():
        value = _field(cylinder, name, path, "cylinder")
        try:
            arr = np.asarray(value, dtype=np.float64)
        except (TypeError, ValueError):
            raise TreeFormatError(path, f"cylinder.{name} is not numeric") from None
        arr = arr.reshape(-1, width) if arr.ndim <= 1 and arr.size % width == 0 and width > 1 else arr
        arr = arr.reshape(-1, 1) if width == 1 and arr.ndim <= 1 else arr
        if arr.ndim != 2 or arr.shape[1] != width:
            raise TreeFormatError(path, f"cylinder.{name} has shape {arr.shape}, expected (n, {width})")
        if n is None:
            n = len(arr)
        elif len(arr) != n:
            raise TreeFormatError(path, f"cylinder.{name} has {len(arr)} rows, cylinder.radius {n}")
        parts.append(arr)
    table = np.hstack(parts)
    if len(table) == 0:
        raise TreeFormatError(path, "cylinder struct holds no cylinders")
    return table


def _scalar(value: object) -> float | None:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        return None
    if arr.size != 1 or not math.isfinite(float(arr.reshape(-1)[0])):
        return None
    return float(arr.reshape(-1)[0])


def _metadata(qsm: object) -> dict[str, object]:
    meta: dict[str, object] = {"format": "TreeQSM .mat"}
    names = getattr(qsm, "_fieldnames", [])
    for struct_name, keys in (("treedata", _TREEDATA), ("pmdistance", _PMDISTANCE)):
        struct = getattr(qsm, struct_name, None) if struct_name in names else None
        present = getattr(struct, "_fieldnames", [])
        for name, key in keys.items():
            value = _scalar(getattr(struct, name)) if name in present else None
            if value is not None:
                meta[key] = value
    return meta


def read(path: Path) -> Tree:
    """Read a TreeQSM .mat file as a Tree (trunk + BranchOrder 1 branches, ids = TreeQSM branch numbers)."""
    path = Path(path)
    if not path.is_file():
        raise TreeFormatError(path, "expected a file")
    contents = _load(path)
    name = next((s for s in STRUCTS if s in contents), None)
    if name is None:
        raise TreeFormatError(path, "no OptQSM or QSM struct in this MATLAB file")
    qsm = contents[name]
    models = 1
    if isinstance(qsm, np.ndarray):  # several models (TreeQSM's QSM array): the first one
        if qsm.size == 0:
            raise TreeFormatError(path, f"{name} is empty")
        models = qsm.size
        qsm = qsm.reshape(-1)[0]
    table = _columns(_field(qsm, "cylinder", path, name), path)
    rows = np.arange(1, len(table) + 1)
    check_table(table, rows, path, "cylinder")
    meta = _metadata(qsm)
    if models > 1:
        meta["models_in_file"] = models  # the first one is read
    return tree_from_cylinders(cylinder_table(table, rows), path, f"TreeQSM .mat {path.name} ({name})", "surface",
                               meta)


__all__ = ["COLUMNS", "read"]
