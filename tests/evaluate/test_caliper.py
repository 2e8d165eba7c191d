"""Caliper sheets as truth: reading, defects, and matching by union-height order."""

from __future__ import annotations

import pytest

from prunevis.errors import TreeFormatError
from prunevis.evaluate.caliper import read_caliper_csv
from prunevis.evaluate.match import BranchFeature, match_by_order
from prunevis.evaluate.metrics import evaluate

from ..conftest import simple_tree
from .helpers import without


def _sheet(tmp_path, text):
    path = tmp_path / "caliper.csv"
    path.write_text(text)
    return path


def test_sheet_with_heights_and_trunk(tmp_path):
    c = read_caliper_csv(_sheet(tmp_path, "# tree 7\nPart,diameter_mm,union_height_cm,note\n"
                                          "trunk,54,,\nbranch,8,41.6,low\n\nbranch,12,61.6,\n"))
    assert c.diameters == pytest.approx((0.008, 0.012)) and c.union_heights == pytest.approx((0.416, 0.616))
    assert c.trunk_diameter_30cm == pytest.approx(0.054)


@pytest.mark.parametrize("text, line, reason", [
    ("", None, "empty caliper sheet"),
    ("width_mm\n3\n", 1, "diameter_mm"),
    ("diameter_mm,union_height_cm\n12,40\nabc,50\n", 3, "not a number"),
    ("diameter_mm\n12\n-3\n", 3, "must be positive"),
    ("diameter_mm,union_height_cm\n12,40\n10,30\n", 3, "bottom to top"),
    ("diameter_mm,union_height_cm\n12\n", 2, "expected 2 columns"),
    ("part,diameter_cm\nleaf,1\n", 2, "part must be"),
    ("part,diameter_cm\ntrunk,5\n", None, "no branch rows"),
])
def test_bad_sheets_name_file_and_line(tmp_path, text, line, reason):
    with pytest.raises(TreeFormatError) as err:
        read_caliper_csv(_sheet(tmp_path, text))
    assert reason in err.value.reason and err.value.line == line and "caliper.csv" in str(err.value)


def test_order_alignment_skips_a_missing_branch_in_the_middle():
    recon = [BranchFeature(10 + k, d, union_height=h) for k, (d, h) in
             enumerate([(0.030, 0.4), (0.020, 0.6), (0.010, 1.0)])]  # the 15 mm one was not found
    truth = [BranchFeature(k + 1, d) for k, d in enumerate([0.030, 0.020, 0.015, 0.010])]
    assert match_by_order(recon, truth) == [(10, 1), (11, 2), (12, 4)]


def test_order_by_union_height_when_the_sheet_has_heights():
    recon = [BranchFeature(5, 0.02, union_height=0.61), BranchFeature(6, 0.02, union_height=0.40)]
    truth = [BranchFeature(1, 0.02, union_height=0.42), BranchFeature(2, 0.02, union_height=0.60),
             BranchFeature(3, 0.02, union_height=0.90)]
    assert match_by_order(recon, truth) == [(6, 1), (5, 2)]


def test_evaluate_against_a_caliper_sheet(tmp_path):
    truth_tree = simple_tree(6)  # diameters 8..28 mm, unions 41.6..141.6 cm, trunk 54 mm at 30 cm
    rows = "\n".join(f"{8 + 4 * k},{41.6 + 20 * k:.1f}" for k in range(6))
    sheet = read_caliper_csv(_sheet(tmp_path, f"diameter_mm,union_height_cm\n{rows}\n"))
    s = evaluate(without(truth_tree, {2}), sheet).summary
    assert s["matching"] == "order" and s["branches_true"] == 6 and s["branches_matched"] == 5
    assert [b["truth_id"] for b in s["branches"] if b["status"] == "missed"] == [3]  # ids 1..n bottom to top
    assert s["diameter_abs_err_mm_median"] == pytest.approx(0.0, abs=1e-6)
    assert s["ltr_true"] is None and s["cut_agreement_ltr"] is None  # no trunk row: LTR unknown
    with_trunk = read_caliper_csv(_sheet(tmp_path, "diameter_mm,union_height_cm,part\n54,,trunk\n"
                                         + "\n".join(r + ",branch" for r in rows.splitlines()) + "\n"))
    s = evaluate(truth_tree, with_trunk).summary
    assert s["ltr_true"] == pytest.approx(s["ltr_recon"], rel=1e-3) and s["cut_agreement_ltr"] == 1.0
