"""``prunevis training``: score, summary, make-exercise, show-exercise (through the CLI entry)."""

from __future__ import annotations

import csv
import json

import pytest

from prunevis.cli import main
from prunevis.model import write_tree_dir
from prunevis.pruning.plan import make_plan, write_plan
from tests.training.test_score import area_tree


@pytest.fixture
def tree_dir(tmp_path):
    return write_tree_dir(area_tree(), tmp_path / "areas")


def test_score_prints_the_explanation_and_writes_json_and_a_record(capsys, tree_dir, tmp_path):
    assert main(["training", "score", str(tree_dir), "--cuts", "4, 0", "--json", str(tmp_path / "s.json"),
                 "--trainee", "Ana", "--record", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert out.startswith("areas: score 91/100") and "Extra (you cut them, the reference does not): 1" in out
    doc = json.loads((tmp_path / "s.json").read_text())
    assert doc["score"] == 91 and doc["common"] == [0] and doc["extra"] == [4] and doc["reference"]["cuts"] == [0]
    records = list(tmp_path.glob("Ana_areas_*.json"))
    assert len(records) == 1 and f"record: {records[0]}" in out
    assert [c["branch"] for c in json.loads(records[0].read_text())["cuts"]] == [4, 0]


def test_score_against_mld_and_a_plan(capsys, tree_dir, tmp_path):
    assert main(["training", "score", str(tree_dir), "--cuts", "", "--reference", "mld", "--json", "-"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["reference"]["kind"] == "mld" and doc["trainee_cuts"] == []
    plan = write_plan(make_plan(area_tree(), [1]), tmp_path / "expert.json")
    assert main(["training", "score", str(tree_dir), "--cuts", "1", "--reference", str(plan), "--json", "-"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["score"] == 100 and doc["reference"]["label"] == "expert plan expert.json"


@pytest.mark.parametrize(("argv", "message"), [
    (["--cuts", "1,x"], "whole numbers"),
    (["--cuts", "9"], "unknown branch id"),
    (["--cuts", "1", "--record", "."], "needs --trainee"),
    (["--cuts", "1", "--target", "0"], "positive"),
])
def test_score_errors_are_one_line(capsys, tree_dir, argv, message):
    assert main(["training", "score", str(tree_dir), *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("prunevis training: error:") and message in err and "\n" not in err


def test_summary_over_records_writes_csv_and_plot(capsys, tree_dir, tmp_path):
    records = tmp_path / "class"
    for name, cuts in (("Ana", "0"), ("Ben", ""), ("Ana", "1,2")):
        assert main(["training", "score", str(tree_dir), "--cuts", cuts, "--trainee", name,
                     "--record", str(records)]) == 0
    capsys.readouterr()
    assert main(["training", "summary", str(records), "--csv", str(tmp_path / "c.csv"),
                 "--plot", str(tmp_path / "c.png")]) == 0
    out = capsys.readouterr().out
    assert out.startswith("3 training record(s)")
    ana = next(line for line in out.splitlines() if line.startswith("Ana"))
    assert ana.split()[1:4] == ["2", "75.0", "100"]
    rows = list(csv.DictReader((tmp_path / "c.csv").open()))
    assert sorted(int(r["score"]) for r in rows) == [20, 50, 100]
    assert (tmp_path / "c.png").read_bytes()[:4] == b"\x89PNG"
    assert main(["training", "summary", str(records), "--csv", "-"]) == 0
    assert capsys.readouterr().out.splitlines()[0].startswith("trainee,tree,reference")


def test_make_and_show_exercise(capsys, tmp_path):
    a = write_tree_dir(area_tree(name="a"), tmp_path / "trees" / "a")
    b = write_tree_dir(area_tree((0.5, 0.4, 0.3), name="b"), tmp_path / "trees" / "b")
    assert main(["training", "make-exercise", str(tmp_path / "ex"), str(a), str(b), "--target", "1.1",
                 "--title", "Week 1"]) == 0
    data = json.loads((tmp_path / "ex" / "exercise.json").read_text())
    assert data["title"] == "Week 1" and [t["reference"] for t in data["trees"]] == [{"kind": "ltr", "target": 1.1}] * 2
    capsys.readouterr()
    assert main(["training", "show-exercise", str(tmp_path / "ex")]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("Week 1: 2 tree(s)")
    assert lines[1].startswith("  1. a (5 branches): LTR algorithm at target 1.10, 2 cut(s), LTR after 0.70")
    assert lines[2].startswith("  2. b (3 branches)")
    assert main(["training", "make-exercise", str(tmp_path / "ex2"), str(tmp_path / "nope")]) == 2


def test_score_on_a_real_treeviz_tree_agrees_with_prune(capsys, treeviz_small):
    assert main(["prune", str(treeviz_small), "--json", "-"]) == 0
    plan = json.loads(capsys.readouterr().out)
    rule_cuts = [c["branch"] for c in plan["cuts"]]
    assert rule_cuts, "tree1 needs pruning at the default target"
    assert main(["training", "score", str(treeviz_small), "--cuts", ",".join(map(str, rule_cuts)), "--json", "-"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["reference"]["cuts"] == rule_cuts and doc["score"] == 100 and doc["band"] == "Well Pruned"
    assert doc["ltr_after"] == pytest.approx(plan["ltr_after"], abs=1e-6)
    most = rule_cuts[:-1] or rule_cuts  # one short of the rule: the LTR just above the band
    assert main(["training", "score", str(treeviz_small), "--cuts", ",".join(map(str, most)), "--json", "-"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["missed"] and 0 < doc["score"] < 100
