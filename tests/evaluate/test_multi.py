"""``prunevis evaluate RECON REF1 REF2 ...``: one evaluation per reference, the references' spread, the
one-reference JSON kept as it was, the overview report."""

from __future__ import annotations

import json
from dataclasses import replace

import pytest

from prunevis.cli import main
from prunevis.model import write_tree_dir

from ..conftest import real_path, simple_tree
from .helpers import low_branch, with_diameter_offsets, without

ONE_REFERENCE_KEYS = [  # the one-reference document that batch and the window read: pinned, order included
    "recon", "truth", "matching", "gate_cm", "max_angle_deg", "branches_true", "branches_recon",
    "branches_matched", "branches_missed", "branches_spurious", "recall", "precision", "recall_1cm",
    "diameter_abs_err_mm_median", "diameter_err_mm_mean", "within_5mm_fraction", "angle_abs_err_deg_median",
    "union_height_abs_err_mm_median", "trunk_diameter_true_mm", "trunk_diameter_recon_mm", "trunk_diameter_err_mm",
    "target_ltr", "ltr_true", "ltr_recon", "ltr_err", "ltr_rel_err", "cut_agreement_ltr", "cuts_ltr_true",
    "cuts_ltr_recon", "ltr_true_after_recon_cuts_ltr", "cut_agreement_mld", "cuts_mld_true", "cuts_mld_recon",
    "ltr_true_after_recon_cuts_mld", "by_class", "branches"]
CLASS_KEYS = ["branches_true", "branches_recon", "branches_matched", "branches_missed", "branches_spurious",
              "recall", "precision", "recall_1cm", "diameter_abs_err_mm_median", "diameter_err_mm_mean",
              "within_5mm_fraction", "angle_abs_err_deg_median", "union_height_abs_err_mm_median"]
BRANCH_KEYS = ["truth_id", "recon_id", "status", "diameter_true_mm", "diameter_recon_mm", "diameter_err_mm",
               "within_5mm", "angle_true_deg", "angle_recon_deg", "angle_err_deg", "union_height_true_mm",
               "union_height_recon_mm", "union_height_err_mm"]


@pytest.fixture
def trees(tmp_path):
    """The tree, a copy of it as truth, and a perturbed copy: branch 1 4 mm thicker, 3 2 mm thinner,
    2 missing, a low branch 99 added."""
    truth = simple_tree(6)
    perturbed = replace(low_branch(without(with_diameter_offsets(truth, {1: 0.004, 3: -0.002}), {2})),
                        name="perturbed")
    return (write_tree_dir(truth, tmp_path / "recon"), write_tree_dir(truth, tmp_path / "truth"),
            write_tree_dir(perturbed, tmp_path / "perturbed"))


def _json(capsys, *argv) -> dict:
    assert main(["evaluate", *map(str, argv), "--json", "-"]) == 0
    return json.loads(capsys.readouterr().out)


def test_one_reference_keeps_its_document(trees, capsys):
    data = _json(capsys, trees[0], trees[2])
    assert list(data) == ONE_REFERENCE_KEYS
    assert list(data["by_class"]) == ["<1cm", "1-2cm", "2-3cm", ">=3cm"]
    assert all(list(c) == CLASS_KEYS for c in data["by_class"].values())
    assert all(list(b) == BRANCH_KEYS for b in data["branches"])
    assert main(["evaluate", str(trees[0]), str(trees[2])]) == 0
    text = capsys.readouterr().out
    assert text.startswith("simple vs perturbed (matched by geometry)") and "references" not in text


def test_several_references_each_as_alone_and_their_spread(trees, capsys):
    recon, truth, perturbed = trees
    data = _json(capsys, recon, truth, perturbed)
    assert list(data) == ["references", "spread"]
    assert data["references"] == [_json(capsys, recon, truth), _json(capsys, recon, perturbed)]
    first, second = data["references"]
    assert first["recall"] == 1.0 and first["diameter_abs_err_mm_median"] == 0.0
    assert second["branches_true"] == 6 and second["branches_matched"] == 5 and second["branches_spurious"] == 1
    s = data["spread"]
    assert s["labels"] == ["simple", "perturbed"] and s["anchor"] == "simple" and s["matching"] == "geometry"
    assert s["branches"] == {"values": [6, 6], "n": 2, "mean": 6.0, "min": 6.0, "max": 6.0, "std": 0.0}
    assert s["trunk_diameter_30cm_mm"]["std"] == pytest.approx(0.0, abs=1e-9)
    assert s["groups_total"] == 7 and s["groups_shared"] == s["groups_in_all"] == 5
    assert s["shared_by_pair"] == [[6, 5], [5, 6]]
    ids = [g["ids"] for g in s["groups"]]
    assert ids == [[None, 99], [0, 0], [1, 1], [2, None], [3, 3], [4, 4], [5, 5]]  # bottom to top
    ranges = {g["ids"][0]: g["diameter_mm"]["max"] - g["diameter_mm"]["min"] for g in s["groups"]
              if g["references"] == 2}
    assert ranges == pytest.approx({0: 0.0, 1: 4.0, 3: 2.0, 4: 0.0, 5: 0.0})
    assert s["diameter_range_mm_max"] == pytest.approx(4.0) and s["diameter_range_mm_median"] == 0.0
    assert s["groups"][2]["diameter_mm"]["std"] == pytest.approx(2.0)
    assert s["figures"]["recall"]["values"] == [1.0, pytest.approx(5 / 6, abs=1e-6)]
    assert s["ltr"]["values"][0] == pytest.approx(first["ltr_true"], abs=1e-5)


def test_several_references_text_table_and_spread(trees, capsys):
    assert main(["evaluate", *map(str, trees)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == "simple against 2 references:"
    assert lines[1].split()[:4] == ["reference", "true", "recon", "match"]
    assert lines[2].split()[:6] == ["1.", "simple", "6", "6", "6", "1.00"]
    assert lines[3].split()[:6] == ["2.", "perturbed", "6", "6", "5", "0.83"]
    text = "\n".join(lines)
    assert "primary branches: 6, 6" in text and "7 distinct primaries, 5 in two or more references, 5 in all" in text
    assert "widest range 4.0 mm" in text and "shared primaries by pair: 1-2 5" in text


def test_several_references_report(trees, tmp_path, capsys):
    out = tmp_path / "report"
    assert main(["evaluate", *map(str, trees), "--report", str(out), "--json", str(tmp_path / "e.json")]) == 0
    assert f"report: {out / 'report.md'}" in capsys.readouterr().out
    document = json.loads((tmp_path / "e.json").read_text())
    assert json.loads((out / "evaluation.json").read_text()) == document
    report = (out / "report.md").read_text()
    from prunevis.evaluate.spread import FIGURE_KEYS

    for key in FIGURE_KEYS:
        assert (out / f"figure-{key}.png").stat().st_size > 1000 and f"(figure-{key}.png)" in report
    assert (out / "spread-diameters.png").stat().st_size > 1000 and "(spread-diameters.png)" in report
    for k, name in ((1, "simple"), (2, "perturbed")):  # each reference's own report, linked
        assert f"[{k}. {name}](ref{k}/report.md)" in report
        sub = json.loads((out / f"ref{k}" / "evaluation.json").read_text())
        assert sub == document["references"][k - 1]
        assert (out / f"ref{k}" / "diameters.png").is_file()
        assert (f"(ref{k}/overlay.png)" in report) == (out / f"ref{k}" / "overlay.png").is_file()
    assert "| recall (matched / true) | 1.000 | 0.833 | 0.917 | 0.833 | 1.000 | 0.083 |" in report
    assert "| primary branches | 6 | 6 | 6 | 6 | 6 | 0 |" in report
    assert "| 2. perturbed | 5 | 6 |" in report
    assert "| 3 | 1: 12.0 | 1: 16.0 | 14.0 | 4.0 | 2.00 |" in report  # branch 1: 12 mm against 16 mm
    assert "| 4 | 2: 16.0 | - | 16.0 | n/a | n/a |" in report


def test_a_caliper_sheet_beside_a_tree_is_grouped_in_order(trees, tmp_path, capsys):
    sheet = tmp_path / "caliper.csv"
    sheet.write_text("diameter_mm,union_height_cm\n8,38\n12,58\n16,78\n20,98\n24,118\n28,138\n")
    data = _json(capsys, trees[0], trees[1], sheet)
    assert data["references"][1]["matching"] == "order" and data["references"][1]["branches_matched"] == 6
    s = data["spread"]
    assert s["matching"] == "order" and s["gate_cm"] is None
    assert s["groups_in_all"] == 6 and [g["ids"] for g in s["groups"]] == [[k, k + 1] for k in range(6)]
    assert s["trunk_diameter_30cm_mm"]["values"][1] is None and s["trunk_diameter_30cm_mm"]["n"] == 1


def test_align_moves_each_reference_onto_the_first(trees, tmp_path, capsys):
    from prunevis.evaluate.align import translate_tree
    from prunevis.model import load_tree

    moved = write_tree_dir(translate_tree(load_tree(trees[2]), [3.0, -2.0, 0.4]), tmp_path / "moved")
    apart = _json(capsys, trees[0], trees[1], moved)["spread"]
    assert apart["groups_in_all"] == 0
    aligned = _json(capsys, trees[0], trees[1], moved, "--align", "trunk")
    assert aligned["spread"]["groups_in_all"] == 5
    assert aligned["references"][1]["branches_matched"] == 5


def test_a_qsm_table_against_itself_twice_has_no_spread(tmp_path, capsys):
    qsm = real_path("qsm", "Tree_1_TreeQSM.txt")
    data = _json(capsys, qsm, qsm, qsm)
    assert all(r["branches_matched"] == r["branches_true"] == 9 for r in data["references"])
    s = data["spread"]
    assert s["groups_total"] == s["groups_in_all"] == 9
    assert s["diameter_range_mm_max"] == 0.0 and s["trunk_diameter_30cm_mm"]["std"] == 0.0


def test_a_bad_reference_among_several_names_its_file(trees, tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    bad.write_text("diameter_mm\n12\nthick\n")
    assert main(["evaluate", str(trees[0]), str(trees[1]), str(bad)]) == 2
    assert "bad.csv:3" in capsys.readouterr().err
    assert main(["evaluate", str(trees[0]), str(trees[1]), str(tmp_path / "absent")]) == 2
    assert "absent" in capsys.readouterr().err


def test_python_api_for_a_window_that_takes_several_files(trees):
    from prunevis.evaluate.metrics import evaluate
    from prunevis.evaluate.multi import evaluate_many, read_reference, spread_line
    from prunevis.model import load_tree

    recon = load_tree(trees[0])
    references = [read_reference(p) for p in trees[1:]]
    multi = evaluate_many(recon, references)
    assert multi.evaluations[0].summary == evaluate(recon, references[0]).summary  # the first reference's figures
    assert multi.document == {"references": [e.summary for e in multi.evaluations], "spread": multi.spread}
    assert spread_line(multi.spread) == ("2 references: 6/6 primaries, 5 in all; trunk 54.0-54.0 mm; shared "
                                         "diameters differ by 0.0 mm (median range)")
