"""Evaluation figures on hand-made reconstructions whose answers are known."""

from __future__ import annotations

import math

import pytest

from prunevis.evaluate.match import BranchFeature, match_by_geometry
from prunevis.evaluate.metrics import _jaccard, evaluate
from prunevis.pruning.algorithms import ltr_algorithm
from prunevis.pruning.measure import ltr, measure_tree

from ..conftest import simple_tree
from .helpers import renumbered, with_diameter_offsets, with_spurious, with_truth, without


def test_identical_reconstruction_has_zero_errors_and_full_recall():
    truth = simple_tree(6)
    s = evaluate(truth, truth).summary
    assert s["branches_true"] == s["branches_recon"] == s["branches_matched"] == 6
    assert s["recall"] == s["precision"] == s["within_5mm_fraction"] == 1.0
    assert s["diameter_abs_err_mm_median"] == s["angle_abs_err_deg_median"] == 0.0
    assert s["trunk_diameter_err_mm"] == 0.0 and s["ltr_err"] == 0.0
    assert s["cut_agreement_ltr"] == s["cut_agreement_mld"] == 1.0
    assert all(b["status"] == "matched" and b["truth_id"] == b["recon_id"] for b in s["branches"])


def test_missing_branch_lowers_recall_and_within_5mm():
    truth = simple_tree(6)  # diameters 8, 12, ..., 28 mm: five of 1 cm or more
    s = evaluate(without(truth, {5}), truth).summary
    assert s["branches_matched"] == 5 and s["branches_missed"] == 1
    assert s["recall"] == pytest.approx(5 / 6) and s["precision"] == 1.0
    assert s["within_5mm_fraction"] == pytest.approx(4 / 5)
    assert s["by_class"]["2-3cm"]["branches_missed"] == 1 and s["by_class"]["1-2cm"]["recall"] == 1.0
    missed = [b for b in s["branches"] if b["status"] == "missed"]
    assert [b["truth_id"] for b in missed] == [5]


def test_spurious_branch_lowers_precision_only():
    truth = simple_tree(6)
    s = evaluate(with_spurious(truth), truth).summary
    assert s["branches_recon"] == 7 and s["branches_spurious"] == 1
    assert s["precision"] == pytest.approx(6 / 7) and s["recall"] == 1.0 and s["within_5mm_fraction"] == 1.0
    assert s["by_class"]["1-2cm"]["branches_spurious"] == 1


def test_permuted_ids_still_match():
    truth = simple_tree(6)
    mapping = {i: 100 + (5 - i) * 7 for i in range(6)}
    result = evaluate(renumbered(truth, mapping), truth)
    assert sorted(result.pairs) == sorted((mapping[i], i) for i in range(6))
    assert result.summary["diameter_abs_err_mm_median"] == 0.0


def test_diameter_off_by_3mm_is_within_5mm_and_7mm_is_not():
    truth = simple_tree(6)
    s = evaluate(with_diameter_offsets(truth, {2: 0.003, 3: -0.007}), truth).summary
    rows = {b["truth_id"]: b for b in s["branches"]}
    assert rows[2]["diameter_err_mm"] == pytest.approx(3.0) and rows[2]["within_5mm"]
    assert rows[3]["diameter_err_mm"] == pytest.approx(-7.0) and not rows[3]["within_5mm"]
    assert s["within_5mm_fraction"] == pytest.approx(4 / 5)
    assert s["diameter_abs_err_mm_median"] == 0.0


def test_truth_values_from_ground_truth_win_over_geometry():
    geometry = simple_tree(4)
    truth = with_truth(geometry, {0: 0.010, 1: 0.020}, 0.05)
    s = evaluate(geometry, truth).summary
    rows = {b["truth_id"]: b for b in s["branches"]}
    assert rows[0]["diameter_true_mm"] == pytest.approx(10.0) and rows[0]["diameter_err_mm"] == pytest.approx(-2.0)
    assert rows[2]["diameter_err_mm"] == 0.0  # no truth entry: measured geometry
    assert s["trunk_diameter_true_mm"] == pytest.approx(50.0)
    expected_ltr = (0.010**2 + 0.020**2 + 0.016**2 + 0.020**2) / 0.05**2
    assert s["ltr_true"] == pytest.approx(expected_ltr, abs=1e-4)


def test_cut_agreement_is_the_jaccard_of_the_cut_sets():
    assert _jaccard({1, 2, 3}, {2, 3, 4}) == pytest.approx(0.5)
    assert _jaccard(set(), set()) == 1.0 and _jaccard({1}, set()) == 0.0
    truth = simple_tree(6)
    # thicken branch 0 (8 mm) to 40 mm: on the reconstruction the LTR algorithm cuts it first
    recon = with_diameter_offsets(truth, {0: 0.032})
    target = 0.5
    s = evaluate(recon, truth, target_ltr=target).summary
    true_cuts = set(ltr_algorithm(measure_tree(truth), target))
    recon_cuts = set(ltr_algorithm(measure_tree(recon), target))
    assert 0 in recon_cuts and 0 not in true_cuts
    assert s["cuts_ltr_true"] == sorted(true_cuts) and s["cuts_ltr_recon"] == sorted(recon_cuts)
    expected = len(true_cuts & recon_cuts) / len(true_cuts | recon_cuts)
    assert s["cut_agreement_ltr"] == pytest.approx(expected) and s["cut_agreement_ltr"] < 1.0


def test_cut_of_a_spurious_branch_never_agrees():
    truth = simple_tree(6)
    recon = with_spurious(truth, diameter_m=0.06)  # the thickest of all: cut first on the reconstruction
    s = evaluate(recon, truth, target_ltr=0.5).summary
    assert 99 in s["cuts_ltr_recon"] and s["cut_agreement_ltr"] < 1.0
    # the true tree after the reconstruction's cuts of real branches only
    real_cuts = [c for c in s["cuts_ltr_recon"] if c != 99]
    assert s["ltr_true_after_recon_cuts_ltr"] == pytest.approx(ltr(measure_tree(truth), real_cuts), abs=1e-6)


def test_matching_gates_far_and_misdirected_branches():
    t = [BranchFeature(1, 0.01, [0, 0, 1.0], [1, 0, 0])]
    near = [BranchFeature(7, 0.01, [0.05, 0, 1.0], [1, 0, 0])]
    far = [BranchFeature(7, 0.01, [0.2, 0, 1.0], [1, 0, 0])]
    turned = [BranchFeature(7, 0.01, [0.0, 0, 1.0], [-1, 0, 0])]
    assert match_by_geometry(near, t) == [(7, 1)]
    assert match_by_geometry(far, t) == [] and match_by_geometry(far, t, gate_m=0.3) == [(7, 1)]
    assert match_by_geometry(turned, t) == [] and match_by_geometry(turned, t, max_angle_rad=math.pi) == [(7, 1)]


def test_rows_by_recon_id_for_the_window():
    from prunevis.evaluate.metrics import rows_by_recon_id

    truth = simple_tree(4)
    result = evaluate(with_spurious(with_diameter_offsets(truth, {1: 0.004})), truth)
    rows = rows_by_recon_id(result)
    assert sorted(rows) == [0, 1, 2, 3, 99]
    assert rows[1].diameter_err == pytest.approx(0.004) and rows[99].status == "spurious"


def test_within_5mm_by_class_counts_the_whole_class():
    truth = simple_tree(6)  # 8 mm (<1cm), 12 and 16 mm (1-2cm), 20, 24, 28 mm (2-3cm)
    s = evaluate(with_diameter_offsets(truth, {0: 0.006, 3: 0.006}), truth).summary
    assert s["by_class"]["<1cm"]["within_5mm_fraction"] == 0.0
    assert s["by_class"]["2-3cm"]["within_5mm_fraction"] == pytest.approx(2 / 3)
    assert s["within_5mm_fraction"] == pytest.approx(4 / 5)  # the 8 mm branch does not count overall
