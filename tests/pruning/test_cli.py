from __future__ import annotations

import json

import pytest

from prunevis.cli import main
from prunevis.model import Tree, write_tree_dir
from tests.conftest import simple_tree


@pytest.fixture
def tree_dir(tmp_path):
    return write_tree_dir(simple_tree(6), tmp_path / "simple")


def run_json(capsys, argv):
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def test_info_json(capsys, tree_dir, tmp_path):
    doc = run_json(capsys, ["info", str(tree_dir), "--json", "-"])
    assert doc["trunk"]["diameter_cm"] == pytest.approx(5.4, abs=1e-3)
    assert [b["id"] for b in doc["branches"]] == list(range(6))
    assert doc["branches"][2]["diameter_cm"] == pytest.approx(1.6)
    assert doc["band"] in ("Severely Pruned", "Well Pruned", "Not Pruned Enough")
    assert main(["info", str(tree_dir), "--json", str(tmp_path / "i.json")]) == 0
    assert "LTR" in capsys.readouterr().out
    assert json.loads((tmp_path / "i.json").read_text()) == doc


def test_prune_default_rule_uses_settings_target(capsys, tree_dir, tmp_path):
    settings = tmp_path / "s.json"
    settings.write_text(json.dumps({"target_ltr": 0.3}))
    doc = run_json(capsys, ["--settings", str(settings), "prune", str(tree_dir), "--json", "-"])
    assert doc["rule"]["ltr"] == {"algorithm": "ltr", "target": 0.3, "mld_coefficients": None}
    assert doc["ltr_after"] <= 0.3 < doc["ltr_before"]
    assert [c["branch"] for c in doc["cuts"]] == [5, 4]  # thickest first
    assert len(doc["cuts"][0]["cut_point_m"]) == 3 and len(doc["cuts"][0]["approach"]) == 3


def test_prune_ranges_and_csv(capsys, tree_dir, tmp_path):
    doc = run_json(capsys, ["prune", str(tree_dir), "--diameter", "1.1", "1.7", "--angle", "0", "90",
                            "--json", "-"])
    assert sorted(c["branch"] for c in doc["cuts"]) == [1, 2]
    assert doc["rule"]["ltr"] is None
    assert main(["prune", str(tree_dir), "--algorithm", "mld", "--csv", str(tmp_path / "c.csv")]) == 0
    assert (tmp_path / "c.csv").read_text().startswith("branch,")


@pytest.mark.parametrize("extra, message", [
    (["--target", "0"], "target LTR must be a positive"),
    (["--diameter", "5", "1"], "minimum 5.0 is above maximum"),
    (["--cut-distance", "-1"], "cut-distance"),
])
def test_prune_bad_input_exits_2(capsys, tree_dir, extra, message):
    assert main(["prune", str(tree_dir), *extra]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0]


def test_bad_trees_and_settings_exit_2(capsys, tmp_path):
    assert main(["prune", str(tmp_path / "missing")]) == 2
    base = simple_tree(1)
    bare = write_tree_dir(Tree("bare", base.trunk, ()), tmp_path / "bare")
    assert main(["prune", str(bare)]) == 2
    assert "no branches" in capsys.readouterr().err
    bad = tmp_path / "bad.json"
    bad.write_text("{\"target_ltr\": -2}")
    assert main(["--settings", str(bad), "info", str(bare)]) == 2
    assert str(bad) in capsys.readouterr().err
