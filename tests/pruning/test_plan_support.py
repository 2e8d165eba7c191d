"""Cuts of branches that rest on few cloud points carry "low_support": true in JSON and CSV plans."""

from __future__ import annotations

import json
from dataclasses import replace

from prunevis.cli import main
from prunevis.model import write_tree_dir
from prunevis.model.fit import BranchSupport, TreeFit
from prunevis.pruning.plan import make_plan, plan_to_csv, read_plan, validate_plan_dict
from tests.conftest import simple_tree


def _fitted():  # noqa: ANN202
    fit = TreeFit(500, 0.01, 0.7, 0.005, 0.02, 0.1, 30, {i: BranchSupport(100, 40 if i % 2 else 5, i % 2 == 0)
                                                         for i in range(4)})
    return replace(simple_tree(), fit=fit)


def test_low_support_cuts_are_marked() -> None:
    plan = make_plan(_fitted(), [0, 1, 2])
    flags = {c["branch"]: c.get("low_support") for c in plan.cuts}
    assert flags == {0: True, 1: None, 2: True}
    validate_plan_dict(plan.to_dict())
    rows = plan_to_csv(plan).splitlines()
    assert rows[0].endswith(",low_support")
    assert [r.rsplit(",", 1)[1] for r in rows[1:]] == ["true", "", "true"]
    assert all("low_support" not in c for c in make_plan(simple_tree(), [0, 1]).cuts)  # no fit, no flag


def test_prune_cli_writes_the_flag_from_the_tree_directory(tmp_path) -> None:
    tree = write_tree_dir(_fitted(), tmp_path / "t")
    out = tmp_path / "plan.json"
    assert main(["prune", str(tree), "--diameter", "0", "100", "--json", str(out)]) == 0
    cuts = json.loads(out.read_text())["cuts"]
    assert {c["branch"] for c in cuts if c.get("low_support")} == {0, 2}
    assert [c.get("low_support") for c in read_plan(out).cuts] == [c.get("low_support") for c in cuts]
