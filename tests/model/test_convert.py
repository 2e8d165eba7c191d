"""``prunevis convert``: lossless round trips through TreeQSM text, the rTwig CSV and meshes."""

from __future__ import annotations

import csv

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from prunevis.cli import main
from prunevis.model import load_tree, write_tree_dir
from prunevis.model.qsm_write import RTWIG_COLUMNS
from prunevis.pruning.measure import measure_tree
from prunevis.synth.tree import generate_tree

from ..conftest import real_path

TOL_M = 1e-6
SHARED = {"mat": ("qsm-formats", "treeqsm_QSM.mat"), "simpleforest": ("qsm-formats", "simpleforest_QSM.csv"),
          "archi": ("qsm-formats", "archi_QSM2.csv"), "apple": ("apple-qsm-trees", "tree2.json")}


def assert_same_measures(a, b) -> None:
    """Trunk circles at the joints, each primary's measured diameter, union point and direction agree."""
    ta, tb = a.trunk.circles, b.trunk.circles
    assert len(ta) == len(tb)
    np.testing.assert_allclose(ta.centers, tb.centers, rtol=0, atol=TOL_M)
    np.testing.assert_allclose(ta.radii[:-1], tb.radii[:-1], rtol=0, atol=TOL_M)  # the top is no joint
    assert a.branch_ids == b.branch_ids
    ma, mb = measure_tree(a).arrays, measure_tree(b).arrays
    for name in ("diameter", "union_point", "direction"):
        np.testing.assert_allclose(getattr(ma, name), getattr(mb, name), rtol=0, atol=TOL_M, err_msg=name)
    for ba, bb in zip(a.branches, b.branches, strict=True):
        np.testing.assert_allclose(ba.circles.centers[0], bb.circles.centers[0], rtol=0, atol=TOL_M)


@pytest.mark.parametrize("source", list(SHARED))
def test_shared_qsm_through_treeqsm_text_measures_the_same(tmp_path, capsys, source):
    path = real_path(*SHARED[source])
    out = tmp_path / "tree.txt"
    assert main(["convert", str(path), str(out)]) == 0
    err = capsys.readouterr().err
    assert ("secondary branches are not in the tree model" in err) == (source != "apple")
    assert_same_measures(load_tree(path), load_tree(out))
    assert main(["info", str(out)]) == 0


def test_mat_info_json_agrees_after_treeqsm_text(tmp_path, capsys):
    import json

    mat = real_path(*SHARED["mat"])
    out = tmp_path / "tree.txt"
    assert main(["convert", str(mat), str(out)]) == 0
    docs = []
    for p in (mat, out):
        capsys.readouterr()
        assert main(["info", str(p), "--json", "-"]) == 0
        docs.append(json.loads(capsys.readouterr().out))
    assert len(docs[0]["branches"]) == len(docs[1]["branches"]) == 14
    assert docs[0]["trunk"] == docs[1]["trunk"] and docs[0]["branches"] == docs[1]["branches"]


def test_canonical_through_treeqsm_text_and_back(tmp_path, capsys):
    tree = generate_tree(5, n_branches=12)
    canonical = write_tree_dir(tree, tmp_path / "canonical")
    assert main(["convert", str(canonical), str(tmp_path / "tree.txt")]) == 0
    assert "meshes are not kept" in capsys.readouterr().err
    assert main(["convert", str(tmp_path / "tree.txt"), str(tmp_path / "back")]) == 0
    back = load_tree(tmp_path / "back")
    assert_same_measures(load_tree(canonical), back)
    # beyond the measured circle the centres come back exactly (the radii become cylinder radii)
    for a, b in zip(load_tree(canonical).branches, back.branches, strict=True):
        np.testing.assert_allclose(a.circles.centers, b.circles.centers, rtol=0, atol=TOL_M)


def test_moved_tree_converts_to_moved_cylinders(tmp_path):
    from dataclasses import replace

    from prunevis.model.qsm_write import tree_cylinders

    tree = generate_tree(2, n_branches=6)
    shift = np.array([3.0, -7.0, 0.5])
    moved = replace(tree, trunk=replace(tree.trunk, circles=replace(
        tree.trunk.circles, centers=tree.trunk.circles.centers + shift)), branches=tuple(
        replace(b, circles=replace(b.circles, centers=b.circles.centers + shift),
                cylinder=replace(b.cylinder, base=b.cylinder.base + shift)) for b in tree.branches))
    a, _ = tree_cylinders(tree)
    b, _ = tree_cylinders(moved)
    np.testing.assert_allclose(a.start + shift, b.start, atol=1e-9)
    np.testing.assert_allclose(a.radius, b.radius, atol=1e-12)
    np.testing.assert_array_equal(a.parent, b.parent)


def test_rtwig_csv_holds_the_same_cylinders_as_the_treeqsm_text(tmp_path):
    tree = generate_tree(4, n_branches=8)
    canonical = write_tree_dir(tree, tmp_path / "c")
    assert main(["convert", str(canonical), str(tmp_path / "t.txt")]) == 0
    assert main(["convert", str(canonical), str(tmp_path / "t.csv")]) == 0
    with (tmp_path / "t.csv").open() as fh:
        rows = list(csv.reader(fh))
    assert tuple(rows[0]) == RTWIG_COLUMNS
    table = np.array(rows[1:], dtype=float)
    qsm = np.loadtxt(tmp_path / "t.txt", skiprows=1)
    assert len(table) == len(qsm)
    col = {name: table[:, k] for k, name in enumerate(RTWIG_COLUMNS)}
    np.testing.assert_array_equal(col["id"], np.arange(1, len(table) + 1))
    np.testing.assert_array_equal(col["parent"], qsm[:, 8])
    assert (col["parent"] < col["id"]).all()
    np.testing.assert_allclose(table[:, 2:5], qsm[:, 2:5], atol=0)
    np.testing.assert_allclose(table[:, 8:11], table[:, 2:5] + table[:, 5:8] * col["length"][:, None], atol=1e-12)
    np.testing.assert_array_equal(col["branch_order"], qsm[:, 13])
    assert set(col["branch"][col["branch_order"] == 1].astype(int)) == set(tree.branch_ids)


@pytest.mark.parametrize("suffix", [".obj", ".ply"])
def test_meshes_have_one_part_per_branch(tmp_path, suffix):
    import trimesh

    tree = generate_tree(1, n_branches=5)
    canonical = write_tree_dir(tree, tmp_path / "c")
    out = tmp_path / f"tree{suffix}"
    assert main(["convert", str(canonical), str(out)]) == 0
    if suffix == ".obj":
        from prunevis.model.obj import read_obj

        parts = read_obj(out)
        assert sorted(parts) == sorted(["trunk", *(f"branch_{i}" for i in tree.branch_ids)])
        return
    mesh = trimesh.load(out, process=False)
    part = mesh.metadata["_ply_raw"]["face"]["data"]["part"].reshape(-1)
    assert sorted(set(part.tolist())) == sorted([-1, *tree.branch_ids])
    assert len(part) == len(mesh.faces)
    z = mesh.vertices[mesh.faces[part == -1]].reshape(-1, 3)[:, 2]
    assert z.max() - z.min() > 1.0  # the trunk part is the tall one


def test_bad_requests_fail_in_one_line_and_leave_output_alone(tmp_path, capsys):
    bad = tmp_path / "bad.txt"
    bad.write_text("0.1 0.5 0 0 0 0 0 1 0 0 0 0.1 1 0 1\n0.1 -0.5 0 0 0 0 0 1 1 0 0 0.1 1 0 2\n")
    out = tmp_path / "out.txt"
    out.write_text("keep me\n")
    assert main(["convert", str(bad), str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "bad.txt:2: length must be positive" in err
    assert out.read_text() == "keep me\n"
    assert main(["convert", str(bad), str(tmp_path / "out.xyz")]) == 2
    assert "use --to" in capsys.readouterr().err


def test_to_overrides_the_extension(tmp_path):
    tree = generate_tree(3, n_branches=4)
    canonical = write_tree_dir(tree, tmp_path / "c")
    out = tmp_path / "cylinders.dat"
    assert main(["convert", str(canonical), str(out), "--to", "treeqsm"]) == 0
    assert len(load_tree(out, layout="treeqsm").branches) == 4


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(seed=st.integers(0, 10_000), n_branches=st.integers(1, 14))
def test_any_synthetic_tree_survives_treeqsm_text(tmp_path, seed, n_branches):
    from prunevis.model.qsm_write import tree_cylinders, treeqsm_text

    tree = generate_tree(seed, n_branches=n_branches)
    cylinders, _ = tree_cylinders(tree)
    path = tmp_path / f"t{seed}_{n_branches}.txt"
    path.write_text(treeqsm_text(cylinders))
    assert_same_measures(tree, load_tree(path))
