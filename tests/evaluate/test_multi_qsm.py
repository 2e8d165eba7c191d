"""One real tree modelled by three QSM tools (TreeQSM .mat, SimpleForest CSV, aRchi CSV) as references."""

from __future__ import annotations

import json

from prunevis.cli import main

from ..conftest import real_path


def test_three_tools_models_of_one_tree_against_each_other(capsys):
    folder = real_path("qsm-formats")
    mat, simpleforest, archi = (folder / n for n in ("treeqsm_QSM.mat", "simpleforest_QSM.csv", "archi_QSM2.csv"))
    assert main(["evaluate", str(mat), str(mat), str(simpleforest), str(archi), "--json", "-"]) == 0
    data = json.loads(capsys.readouterr().out)
    itself, *others = data["references"]
    assert itself["recall"] == 1.0 and itself["diameter_abs_err_mm_median"] == 0.0
    assert [r["branches_true"] for r in others] == [18, 19]
    s = data["spread"]
    assert s["branches"]["values"] == [14, 18, 19] and s["matching"] == "geometry"
    trunk = s["trunk_diameter_30cm_mm"]  # the tools agree on the trunk to a few millimetres ...
    assert 80.0 < trunk["min"] and trunk["max"] < 95.0 and trunk["std"] < 3.0
    pairs = s["shared_by_pair"]  # ... and SimpleForest and aRchi, which start a child on its parent's axis,
    assert pairs[1][2] >= 14  # split the crown into nearly the same primaries
    assert [pairs[k][k] for k in range(3)] == [14, 18, 19]
    assert 19 <= s["groups_total"] <= 14 + 18 + 19 and s["groups_in_all"] <= 14
    shared = [g for g in s["groups"] if g["references"] >= 2]
    assert len(shared) == s["groups_shared"] and all(g["diameter_mm"]["n"] >= 2 for g in shared)
