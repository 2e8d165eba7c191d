"""TreeQSM .mat, SimpleForest and aRchi CSVs: the real tree in shared/real/qsm-formats and hand-made files."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from prunevis.errors import TreeFormatError
from prunevis.evaluate.caliper import is_caliper_csv
from prunevis.model import load_tree
from prunevis.model.layouts import detect_layout
from prunevis.model.sniff import sniff
from prunevis.pruning.measure import measure_tree

from ..conftest import real_path

SF_HEADER = (" ID, parentID, startX, startY, startZ, endX, endY, endZ, radius, length, growthLength, "
             "averagePointDistance,segmentID, parentSegmentID, branchOrder, reverseBranchOrder, branchID")
ARCHI_HEADER = ("startX,startY,startZ,endX,endY,endZ,cyl_ID,parent_ID,extension_ID,radius_cyl,length,volume,"
                "axis_ID,segment_ID,node_ID,branching_order")
# a vertical trunk of two 0.5 m cylinders (radius 5 then 4 cm); a branch from the first one's axis at 0.3 m
# height along +x (two 5 cm cylinders, radius 1.2 then 0.8 cm); a twig of order 2 on the branch
CYLINDERS = [  # id, parent, start, end, radius, order (trunk 0), branch
    (1, None, (0, 0, 0), (0, 0, 0.5), 0.05, 0, 1),
    (2, 1, (0, 0, 0.5), (0, 0, 1.0), 0.04, 0, 1),
    (3, 1, (0, 0, 0.3), (0.05, 0, 0.3), 0.012, 1, 2),
    (4, 3, (0.05, 0, 0.3), (0.10, 0, 0.3), 0.008, 1, 2),
    (5, 4, (0.10, 0, 0.3), (0.10, 0.1, 0.3), 0.004, 2, 2),
]


def _simpleforest(rows=CYLINDERS) -> str:
    lines = [SF_HEADER]
    for cid, parent, s, e, r, order, branch in rows:
        lines.append(",".join(map(str, [cid - 1, -1 if parent is None else parent - 1, *s, *e, r, 0.05, 1, 0.001,
                                        0, -1, order, 3, branch])))
    return "\n".join(lines) + "\n"


def _archi(rows=CYLINDERS) -> str:
    lines = [ARCHI_HEADER]
    for cid, parent, s, e, r, order, branch in rows:
        lines.append(",".join(map(str, [*s, *e, cid, 0 if parent is None else parent, 0, r, 0.05, 0.0, branch, 1,
                                        0, order + 1])))
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize("make", [_simpleforest, _archi])
def test_hand_made_csv_measures_at_parent_radius_plus_2_5_cm(tmp_path, make):
    path = tmp_path / "qsm.csv"
    path.write_text(make())
    assert not is_caliper_csv(path)
    tree = load_tree(path)
    assert tree.branch_ids == [2]
    np.testing.assert_allclose(tree.trunk.circles.centers[:, 2], [0, 0.5, 1.0])
    b = tree.branch(2)
    # the child starts on the trunk's axis: 5 cm trunk radius + 2.5 cm = 7.5 cm along the chain, between the
    # cylinder mid-points 2.5 cm (r 12 mm) and 7.5 cm (r 8 mm): r = 8 mm
    np.testing.assert_allclose(b.circles.centers[0], [0.075, 0, 0.3], atol=1e-12)
    assert b.diameter == pytest.approx(0.016)
    assert tree.metadata["cylinders_not_read"] == 1
    m = measure_tree(tree)
    np.testing.assert_allclose(m.arrays.union_point[0], [0, 0, 0.3], atol=1e-12)


def test_rows_in_any_order_give_the_same_tree(tmp_path):
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    a.write_text(_simpleforest())
    b.write_text(_simpleforest(CYLINDERS[::-1]))
    ta, tb = load_tree(a), load_tree(b)
    np.testing.assert_allclose(ta.trunk.circles.centers, tb.trunk.circles.centers)
    np.testing.assert_allclose(ta.branch(2).circles.centers, tb.branch(2).circles.centers)


def _branch_numbers(path, order_col, branch_col, primary):
    with path.open() as fh:
        rows = list(csv.reader(fh))
    header = [h.strip() for h in rows[0]]
    table = np.array(rows[1:], dtype=float)
    order = table[:, header.index(order_col)]
    return sorted(set(table[order == primary, header.index(branch_col)].astype(int).tolist()))


def test_real_simpleforest_and_archi_counts():
    sf = real_path("qsm-formats", "simpleforest_QSM.csv")
    ar = real_path("qsm-formats", "archi_QSM2.csv")
    assert sniff(sf) == "simpleforest" and sniff(ar) == "archi"
    assert not is_caliper_csv(sf) and not is_caliper_csv(ar)
    tsf, tar = load_tree(sf), load_tree(ar)
    assert tsf.branch_ids == _branch_numbers(sf, "branchOrder", "branchID", 1)
    assert tar.branch_ids == _branch_numbers(ar, "branching_order", "axis_ID", 2)  # aRchi's trunk is order 1
    assert (len(tsf.branches), len(tar.branches)) == (18, 19)
    for tree in (tsf, tar):
        d30 = measure_tree(tree).trunk_diameter_30cm
        assert 0.08 < d30 < 0.095  # the three tools' trunks agree within a few millimetres


def test_real_mat_counts_and_metadata(capsys):
    import scipy.io

    from prunevis.cli import main

    path = real_path("qsm-formats", "treeqsm_QSM.mat")
    assert sniff(path) == "treeqsm-mat"
    qsm = scipy.io.loadmat(path, squeeze_me=True, struct_as_record=False)["OptQSM"]
    c = qsm.cylinder
    tree = load_tree(path)
    assert tree.branch_ids == sorted(np.unique(c.branch[c.BranchOrder == 1]).astype(int).tolist())
    assert len(tree.branches) == 14
    assert len(tree.trunk.circles) == int((c.BranchOrder == 0).sum()) + 1
    assert main(["info", str(path), "--json", "-"]) == 0
    meta = json.loads(capsys.readouterr().out)["metadata"]
    assert meta["dbh_qsm_m"] == pytest.approx(float(qsm.treedata.DBHqsm))
    assert meta["total_volume_l"] == pytest.approx(float(qsm.treedata.TotalVolume))
    assert meta["tree_height_m"] == pytest.approx(float(qsm.treedata.TreeHeight))
    assert meta["pmdistance_median_m"] == pytest.approx(float(qsm.pmdistance.median))
    for b in tree.branches:  # TreeQSM starts a child on the parent's surface: 2.5 cm along the chain
        rows = np.flatnonzero((c.branch == b.id) & (c.BranchOrder == 1))
        first = rows[np.argmin(c.PositionInBranch[rows])]
        along = float(np.linalg.norm(b.circles.centers[0] - c.start[first]))
        if c.length[first] >= 0.025:
            assert along == pytest.approx(0.025, abs=1e-5)
        else:  # the chain bends within the first 2.5 cm
            assert along <= 0.025 + 1e-6


def _cylinder_fields(**cylinder) -> dict:
    base = {"radius": [0.05, 0.04, 0.01], "length": [0.5, 0.5, 0.2],
            "start": [[0, 0, 0], [0, 0, 0.5], [0.05, 0, 0.3]], "axis": [[0, 0, 1], [0, 0, 1], [1, 0, 0]],
            "parent": [0, 1, 1], "extension": [2, 0, 0], "added": [0, 0, 0], "UnmodRadius": [0.05, 0.04, 0.01],
            "branch": [1, 1, 2], "BranchOrder": [0, 0, 1], "PositionInBranch": [1, 2, 1]}
    base.update(cylinder)
    return {k: np.asarray(v, dtype=float) for k, v in base.items() if v is not None}


def _savemat(path, struct_name="QSM", **cylinder):
    import scipy.io

    scipy.io.savemat(path, {struct_name: {"cylinder": _cylinder_fields(**cylinder), "treedata": {"DBHqsm": 0.1}}})
    return path


def test_hand_made_mat_and_its_defects(tmp_path):
    tree = load_tree(_savemat(tmp_path / "q.mat"))
    assert tree.branch_ids == [2] and tree.metadata["dbh_qsm_m"] == pytest.approx(0.1)
    np.testing.assert_allclose(tree.branch(2).circles.centers[0], [0.075, 0, 0.3])
    with pytest.raises(TreeFormatError, match="cylinder has no field 'BranchOrder'"):
        load_tree(_savemat(tmp_path / "a.mat", BranchOrder=None))
    with pytest.raises(TreeFormatError, match="cylinder 2: radius must be positive"):
        load_tree(_savemat(tmp_path / "b.mat", radius=[0.05, -0.04, 0.01]))
    with pytest.raises(TreeFormatError, match="cylinder.length has 2 rows"):
        load_tree(_savemat(tmp_path / "c.mat", length=[0.5, 0.5]))
    with pytest.raises(TreeFormatError, match="no OptQSM or QSM struct"):
        load_tree(_savemat(tmp_path / "d.mat", struct_name="Other"))
    import scipy.io

    models = np.empty((1, 2), dtype=[("cylinder", "O")])
    models[0, 0]["cylinder"] = models[0, 1]["cylinder"] = _cylinder_fields()
    scipy.io.savemat(tmp_path / "two.mat", {"QSM": models})
    two = load_tree(tmp_path / "two.mat")
    assert two.branch_ids == [2] and two.metadata["models_in_file"] == 2
    v73 = tmp_path / "v73.mat"
    v73.write_bytes(b"MATLAB 7.3 MAT-file, Platform: GLNXA64, Created on: Mon Jan 1 2024 HDF5 schema 1.00 .".ljust(
        512, b" ") + b"\x89HDF\r\n\x1a\n" + bytes(64))
    with pytest.raises(TreeFormatError, match="save it as v7") as err:
        load_tree(v73)
    assert "\n" not in str(err.value)
    cut = tmp_path / "cut.mat"
    cut.write_bytes((tmp_path / "q.mat").read_bytes()[:300])
    with pytest.raises(TreeFormatError, match="cut.mat"):
        load_tree(cut)


@pytest.mark.parametrize(("edit", "line", "reason"), [
    (lambda t: t.replace("0.012", "abc"), 4, "radius: 'abc' is not a number"),
    (lambda t: t.replace("\n2,0,", "\n2,7,"), 4, "parentID 7 names no cylinder"),
    (lambda t: t.replace("\n1,0,", "\n2,0,"), 4, "ID 2 appears twice"),
    (lambda t: t + "9,8\n", 7, "expected 17 fields, found 2"),
    (lambda t: t.replace(" branchID", " branch"), 1, "header lacks column(s)"),
])
def test_bad_simpleforest_rows_name_the_line(tmp_path, edit, line, reason):
    path = tmp_path / "sf.csv"
    path.write_text(edit(_simpleforest()))
    with pytest.raises(TreeFormatError) as err:
        load_tree(path, layout="simpleforest")
    assert err.value.line == line and reason in err.value.reason, str(err.value)


def test_parent_loop_is_refused(tmp_path):
    rows = [CYLINDERS[0], CYLINDERS[1], (3, 4, (0, 0, 0.3), (0.05, 0, 0.3), 0.012, 1, 2),
            (4, 3, (0.05, 0, 0.3), (0.10, 0, 0.3), 0.008, 1, 2)]
    path = tmp_path / "loop.csv"
    path.write_text(_archi(rows))
    with pytest.raises(TreeFormatError, match="parent links form a loop"):
        load_tree(path)


def test_one_table_tells_the_files_apart(tmp_path):
    (tmp_path / "caliper.csv").write_text("diameter_mm,union_height_cm\n18.2,42\n")
    (tmp_path / "cloud.txt").write_text("0.1 0.2 0.3\n0.2 0.3 0.4\n")
    (tmp_path / "cloud15.xyz").write_text(" ".join(["0.5"] * 15) + "\n")  # 15 numbers, but not whole numbers
    (tmp_path / "qsm.txt").write_text("0.05 0.5 0 0 0 0 0 1 0 2 0 0.05 1 0 1\n")
    (tmp_path / "sf.csv").write_text(_simpleforest())
    (tmp_path / "archi.txt").write_text(_archi())
    kinds = {p.name: sniff(p) for p in tmp_path.iterdir()}
    assert kinds == {"caliper.csv": "caliper", "cloud.txt": "cloud", "cloud15.xyz": "cloud", "qsm.txt": "treeqsm",
                     "sf.csv": "simpleforest", "archi.txt": "archi"}
    assert is_caliper_csv(tmp_path / "caliper.csv") and not is_caliper_csv(tmp_path / "sf.csv")
    assert detect_layout(tmp_path / "archi.txt").name == "archi"  # content, not extension
    for name, words in (("caliper.csv", "caliper sheet"), ("cloud.txt", "point cloud")):
        with pytest.raises(TreeFormatError, match=words):
            load_tree(tmp_path / name)


def test_point_cloud_reader_refuses_a_qsm_table(tmp_path):
    from prunevis.recon.clouds import read_cloud

    path = tmp_path / "qsm.txt"
    path.write_text("0.05 0.5 0 0 0 0 0 1 0 2 0 0.05 1 0 1\n")
    with pytest.raises(TreeFormatError, match="TreeQSM cylinder table .a tree model., not a point cloud"):
        read_cloud(path)
    (tmp_path / "cloud.txt").write_text("0.1 0.2 0.3\n0.2 0.3 0.4\n")
    assert read_cloud(tmp_path / "cloud.txt").shape == (2, 3)
