"""Fuzz inputs of the QSM readers: the real files in shared/real (copied into the campaign's working folder,
never into the repository) and small seeds generated here from a synthetic tree (TreeQSM .mat, SimpleForest
and aRchi CSVs, AppleQSM JSON), so that a clone without shared/ still fuzzes every reader."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np

# target name -> file name inside its working folder (all read through load_tree, detection included)
QSM_FILES = {"treeqsm-mat": "tree.mat", "simpleforest": "tree.csv", "archi": "tree.csv", "appleqsm": "tree.json"}
REAL_FILES = {"treeqsm-mat": ("qsm-formats", "treeqsm_QSM.mat"),
              "simpleforest": ("qsm-formats", "simpleforest_QSM.csv"),
              "archi": ("qsm-formats", "archi_QSM2.csv"), "appleqsm": ("apple-qsm-trees", "tree5.json")}


def target_name(name: str) -> str:
    """The reader a target exercises ("archi.generated" -> "archi")."""
    return name.split(".", 1)[0]


def read_qsm_target(name: str, root: Path) -> object:
    from prunevis.model import load_tree

    return load_tree(root / QSM_FILES[target_name(name)])


def _generated(kind: str, path: Path) -> None:
    """A small file of ``kind`` made from a synthetic tree through the TreeQSM writer's cylinders."""
    from prunevis.model.qsm_write import tree_cylinders
    from prunevis.synth.tree import generate_tree

    tree = generate_tree(7, n_branches=5)
    if kind == "appleqsm":
        def cm(a: np.ndarray) -> list:
            return np.round(a * 100, 4).tolist()

        doc = {"trunk_radius": float(tree.trunk.circles.radii[0] * 100), "trunk_points": cm(tree.trunk.circles.centers),
               "branch_points": [cm(b.circles.centers) for b in tree.branches],
               "branch_points_radius": [cm(b.circles.radii) for b in tree.branches]}
        path.write_text(json.dumps(doc))
        return
    c, _ = tree_cylinders(tree)
    end = c.start + c.axis * c.length[:, None]
    if kind == "treeqsm-mat":
        import scipy.io

        cylinder = {"radius": c.radius, "length": c.length, "start": c.start, "axis": c.axis,
                    "parent": c.parent.astype(float), "extension": c.extension.astype(float),
                    "added": np.zeros(len(c.radius)), "UnmodRadius": c.radius, "branch": c.branch.astype(float),
                    "BranchOrder": c.order.astype(float), "PositionInBranch": c.position.astype(float)}
        scipy.io.savemat(path, {"OptQSM": {"cylinder": cylinder, "treedata": {"DBHqsm": 0.05, "TreeHeight": 2.0}}})
        return
    rows = []
    for i in range(len(c.radius)):
        p = int(c.parent[i])
        start, stop = (c.start[i], end[i])
        if kind == "simpleforest":
            rows.append([i, p - 1, *start, *stop, c.radius[i], c.length[i], 1.0, 0.001, 0, -1, c.order[i], 2,
                         c.branch[i]])
        else:
            rows.append([*start, *stop, i + 1, p, 0, c.radius[i], c.length[i], 0.0, c.branch[i], 1, 0, c.order[i] + 1])
    header = (" ID, parentID, startX, startY, startZ, endX, endY, endZ, radius, length, growthLength, "
              "averagePointDistance,segmentID, parentSegmentID, branchOrder, reverseBranchOrder, branchID"
              if kind == "simpleforest" else
              "startX,startY,startZ,endX,endY,endZ,cyl_ID,parent_ID,extension_ID,radius_cyl,length,volume,"
              "axis_ID,segment_ID,node_ID,branching_order")
    path.write_text(header + "\n" + "\n".join(",".join(f"{v:.9g}" for v in row) for row in rows) + "\n")


def qsm_folders(work: Path, real: Path) -> list[tuple[str, Path, Path]]:
    """(target name, working folder, file) for each QSM reader: generated seeds always, real files if present."""
    out = []
    for kind, filename in QSM_FILES.items():
        folder = work / f"{kind}.generated"
        folder.mkdir()
        _generated(kind, folder / filename)
        out.append((f"{kind}.generated", folder, folder / filename))
        source = real.joinpath(*REAL_FILES[kind])
        if source.is_file():
            folder = work / kind
            folder.mkdir()
            shutil.copy(source, folder / filename)
            (folder / filename).chmod(0o644)
            out.append((kind, folder, folder / filename))
    return out
