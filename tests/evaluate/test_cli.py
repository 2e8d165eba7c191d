"""The ``prunevis evaluate`` verb: JSON for scripts, the report, a QSM reconstruction, errors."""

from __future__ import annotations

import json

import pytest

from prunevis.cli import main
from prunevis.model import write_tree_dir

from ..conftest import real_path, simple_tree
from .helpers import with_diameter_offsets, without

REQUIRED_KEYS = ("branches_true", "branches_recon", "branches_matched", "recall", "precision",
                 "diameter_abs_err_mm_median", "within_5mm_fraction", "angle_abs_err_deg_median",
                 "trunk_diameter_err_mm", "ltr_true", "ltr_recon", "cut_agreement_ltr", "cut_agreement_mld")


@pytest.fixture
def pair(tmp_path):
    truth = simple_tree(6)
    recon = without(with_diameter_offsets(truth, {1: 0.002}), {4})
    return write_tree_dir(recon, tmp_path / "recon"), write_tree_dir(truth, tmp_path / "truth")


def test_json_to_stdout_has_the_issue_keys_overall_and_by_class(pair, capsys):
    assert main(["evaluate", str(pair[0]), str(pair[1]), "--json", "-"]) == 0
    data = json.loads(capsys.readouterr().out)
    for key in REQUIRED_KEYS:
        assert key in data
    for cls in data["by_class"].values():
        for key in ("branches_true", "branches_recon", "branches_matched", "recall", "precision",
                    "diameter_abs_err_mm_median", "within_5mm_fraction", "angle_abs_err_deg_median"):
            assert key in cls
    assert data["branches_matched"] == 5 and data["recall"] == pytest.approx(5 / 6)


def test_report_and_json_file(pair, tmp_path, capsys):
    out = tmp_path / "report"
    assert main(["evaluate", str(pair[0]), str(pair[1]), "--report", str(out), "--json",
                 str(tmp_path / "e.json")]) == 0
    text = capsys.readouterr().out
    assert "recall 0.83" in text and "report:" in text
    report = (out / "report.md").read_text()
    for name in ("diameters.png", "errors.png"):
        assert (out / name).stat().st_size > 1000 and f"({name})" in report
    assert ("![overlay](overlay.png)" in report) == (out / "overlay.png").is_file()
    assert "No overlay picture" in report or (out / "overlay.png").is_file()
    assert "| 4 | n/a | missed |" in report
    assert json.loads((tmp_path / "e.json").read_text())["branches_missed"] == 1


def test_bad_arguments_and_inputs_exit_2(pair, tmp_path, capsys):
    assert main(["evaluate", str(pair[0]), str(tmp_path / "nope")]) == 2
    assert "nope" in capsys.readouterr().err
    assert main(["evaluate", str(pair[0]), str(pair[1]), "--gate-cm", "0"]) == 2
    bad = tmp_path / "bad.csv"
    bad.write_text("diameter_mm\nx\n")
    assert main(["evaluate", str(pair[0]), str(bad)]) == 2
    assert "bad.csv:2" in capsys.readouterr().err


def test_qsm_table_evaluated_against_itself_as_truth_directory(tmp_path, capsys):
    from prunevis.model import load_tree

    qsm = real_path("qsm", "Tree_1_TreeQSM.txt")
    truth_dir = write_tree_dir(load_tree(qsm), tmp_path / "truth")
    assert main(["evaluate", str(qsm), str(truth_dir), "--json", "-"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["branches_true"] == data["branches_matched"] == 9
    assert data["diameter_abs_err_mm_median"] == pytest.approx(0.0, abs=1e-3)


def test_align_by_trunk_base_brings_a_shifted_tree_back(tmp_path, capsys):
    from prunevis.evaluate.align import translate_tree

    truth = simple_tree(6)
    moved = write_tree_dir(translate_tree(truth, [4.0, 19.0, 0.6]), tmp_path / "moved")
    truth_dir = write_tree_dir(truth, tmp_path / "truth")
    assert main(["evaluate", str(moved), str(truth_dir), "--json", "-"]) == 0
    assert json.loads(capsys.readouterr().out)["branches_matched"] == 0
    assert main(["evaluate", str(moved), str(truth_dir), "--align", "trunk", "--json", "-"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["branches_matched"] == 6 and data["diameter_abs_err_mm_median"] == pytest.approx(0, abs=1e-6)
    assert data["union_height_abs_err_mm_median"] == pytest.approx(0, abs=1e-3)
