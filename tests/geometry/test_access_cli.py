"""``prunevis prune --access / --only-reachable`` on a real tree directory, plan version 2 files (JSON and
CSV), version 1 plans and settings still read."""

from __future__ import annotations

import csv
import json

import pytest

from prunevis.cli import main
from prunevis.model import write_tree_dir
from prunevis.pruning.plan import read_plan
from prunevis.pruning.settings import load_settings

from .access_trees import shield_tree


@pytest.fixture
def shield_dir(tmp_path):
    return write_tree_dir(shield_tree(), tmp_path / "shield")


def run_json(capsys, argv):
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def test_prune_access_orders_cuts_and_writes_version_2(capsys, shield_dir, tmp_path):
    doc = run_json(capsys, ["prune", str(shield_dir), "--diameter", "0", "50", "--access", "--json", "-"])
    assert doc["version"] == 2 and doc["tool"] == {"radius_m": 0.015, "standoff_m": 0.3}
    assert [(c["branch"], c["access"]["order"], c["access"]["reachable"]) for c in doc["cuts"]] == \
        [(1, 1, True), (2, 2, True), (3, 3, False)]
    assert doc["cuts"][2]["access"]["blocked_by"] == ["trunk"]
    assert main(["prune", str(shield_dir), "--diameter", "0", "50", "--access", "--tool-radius-cm", "2",
                 "--standoff-cm", "40", "--csv", str(tmp_path / "p.csv"), "--json", str(tmp_path / "p.json")]) == 0
    assert "BLOCKED by trunk" in capsys.readouterr().out
    rows = list(csv.DictReader(open(tmp_path / "p.csv")))
    assert [r["order"] for r in rows] == ["1", "2", "3"] and rows[2]["blocked_by"] == "trunk"
    assert rows[2]["reachable"] == "false"
    assert read_plan(tmp_path / "p.json").tool == {"radius_m": 0.02, "standoff_m": 0.4}


def test_without_access_the_plan_keeps_thickest_first_and_no_access_block(capsys, shield_dir):
    doc = run_json(capsys, ["prune", str(shield_dir), "--diameter", "0", "50", "--json", "-"])
    assert [c["branch"] for c in doc["cuts"]] == [1, 3, 2]  # thickest first
    assert "tool" not in doc and all("access" not in c for c in doc["cuts"])


def test_only_reachable_skips_the_buried_branch(capsys, shield_dir):
    # LTR with a tiny target takes every branch; only the reachable ones stay
    everything = run_json(capsys, ["prune", str(shield_dir), "--algorithm", "ltr", "--target", "0.01", "--json", "-"])
    assert 3 in [c["branch"] for c in everything["cuts"]]
    doc = run_json(capsys, ["prune", str(shield_dir), "--algorithm", "ltr", "--target", "0.01", "--only-reachable",
                            "--json", "-"])
    assert doc["rule"]["only_reachable"] is True
    assert [c["branch"] for c in doc["cuts"]] == [1, 2]
    assert all(c["access"]["reachable"] for c in doc["cuts"])


@pytest.mark.parametrize("extra, message", [
    (["--tool-radius-cm", "0"], "tool radius"),
    (["--standoff-cm", "1"], "must exceed the tool radius"),
])
def test_bad_tool_exits_2(capsys, shield_dir, extra, message):
    assert main(["prune", str(shield_dir), "--access", *extra]) == 2
    assert message in capsys.readouterr().err


def test_version_1_plans_and_settings_still_read(capsys, shield_dir, tmp_path):
    doc = run_json(capsys, ["prune", str(shield_dir), "--json", "-"])
    doc["version"] = 1
    (tmp_path / "v1.json").write_text(json.dumps(doc))
    assert read_plan(tmp_path / "v1.json").tool is None
    (tmp_path / "s1.json").write_text(json.dumps({"version": 1, "target_ltr": 1.1}))
    assert load_settings(tmp_path / "s1.json").tool_radius_m == 0.015
    (tmp_path / "s2.json").write_text(json.dumps({"version": 2, "tool_radius_m": 0.02, "tool_standoff_m": 0.5}))
    s = load_settings(tmp_path / "s2.json")
    assert (s.tool_radius_m, s.tool_standoff_m) == (0.02, 0.5)
    (tmp_path / "bad.json").write_text(json.dumps({"version": 2, "tool_radius_m": 0.2, "tool_standoff_m": 0.1}))
    with pytest.raises(Exception, match="must exceed"):
        load_settings(tmp_path / "bad.json")


def test_batch_access_puts_the_reachable_share_in_the_table(capsys, shield_dir, tmp_path):
    out = tmp_path / "results"
    assert main(["batch", str(shield_dir), "--out", str(out), "--serial", "--access"]) == 0
    rows = list(csv.DictReader(open(out / "results.csv")))
    plan = json.loads((out / "trees" / rows[0]["tree_id"] / "plan.json").read_text())
    reached = sum(c["access"]["reachable"] for c in plan["cuts"])
    assert float(rows[0]["reachable_share"]) == round(reached / len(plan["cuts"]), 4)
    assert "reachable_share" in (out / "summary.md").read_text()


def test_the_obstacle_model_of_a_citrus_tree_blocks_until_its_branch_is_cut(capsys, tmp_path):
    """A fat secondary piece of the obstacle model (obstacles/obstacles.json), grown on branch 1, wraps the
    cut point of branch 2: 2 is blocked by 1 until 1 is cut; without the model both are clear at once."""
    import numpy as np

    from prunevis.model import Branch, Tree
    from prunevis.stereo.obstacle import ObstacleModel
    from prunevis.stereo.obstacle_io import obstacle_files

    from .access_trees import straight

    base = shield_tree()
    thin = Branch(1, straight([0.055, 0.0, 1.0], [1, 0, 0], 0.4, 0.01))
    tree = Tree("citrus", base.trunk, (thin, base.branch(2)))
    plain = write_tree_dir(tree, tmp_path / "plain")
    model = ObstacleModel(np.array([[0.06, 0.0, 1.0]]), np.array([0.07]), np.array([[0.3, 0.0, 1.0]]),
                          np.array([0.07]), np.array([5]))
    extra = {f"obstacles/{k}": v for k, v in obstacle_files(model).items()}
    citrus = write_tree_dir(tree, tmp_path / "citrus", extra=extra)
    argv = ["--diameter", "0", "50", "--access", "--json", "-"]
    free = run_json(capsys, ["prune", str(plain), *argv])
    assert all(c["access"]["reachable"] for c in free["cuts"])
    doc = run_json(capsys, ["prune", str(citrus), *argv])
    assert [(c["branch"], c["access"]["reachable"]) for c in doc["cuts"]] == [(1, True), (2, True)]
    from prunevis.access import access_table, tree_frusta
    from prunevis.geometry.access import Tool
    from prunevis.model import load_tree

    loaded = load_tree(citrus)
    assert tree_frusta(loaded) is not None
    table = access_table(loaded, [2], Tool())
    ok, _, _, blocked = table.check(2)
    assert not ok and blocked == (1,)
