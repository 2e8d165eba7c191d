"""Scoring a trainee's cuts against a reference, on hand-made trees whose LTR arithmetic is exact."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from prunevis.errors import PrunevisError, PruningError
from prunevis.model import Branch, Cylinder, StackedCircles, Tree, Trunk
from prunevis.pruning.measure import measure_tree
from prunevis.pruning.plan import make_plan, write_plan
from prunevis.pruning.settings import Settings
from prunevis.training.score import (
    Reference,
    ReferenceSpec,
    ltr_factor,
    reference_cuts,
    score_cuts,
)

TRUNK_D = 0.04  # m, constant up the trunk: TCSA = pi 0.02^2
AREAS = (0.8, 0.5, 0.3, 0.22, 0.18)  # LCSA of branches 0..4 as fractions of the TCSA: LTR 2.0 untouched


def area_tree(areas: tuple[float, ...] = AREAS, name: str = "areas") -> Tree:
    """A vertical trunk 4 cm across with horizontal branches whose LCSA / TCSA are ``areas`` (exactly)."""
    z = np.linspace(0.0, 1.6, 17)
    trunk = Trunk(StackedCircles(np.column_stack([np.zeros_like(z), np.zeros_like(z), z]),
                                 np.full(len(z), TRUNK_D / 2)))
    branches = []
    for i, f in enumerate(areas):
        az = 2 * math.pi * i / len(areas)
        d = np.array([math.cos(az), math.sin(az), 0.0])
        r = math.sqrt(f) * TRUNK_D / 2
        start = np.array([0.0, 0.0, 0.5 + 0.2 * i]) + d * (TRUNK_D / 2 + 0.025)
        t = np.linspace(0, 0.5, 6)[:, None]
        branches.append(Branch(i, StackedCircles(start + t * d, np.linspace(r, r * 0.4, 6)),
                               Cylinder(start, d, r, 0.3)))
    return Tree(name, trunk, branches)


@pytest.fixture(scope="module")
def measures():
    return measure_tree(area_tree())


@pytest.fixture(scope="module")
def ltr_ref(measures):
    return reference_cuts(area_tree(), ReferenceSpec("ltr"), Settings(), measures)


def test_the_hand_made_tree_measures_as_designed(measures, ltr_ref):
    from prunevis.pruning.measure import ltr

    assert ltr(measures) == pytest.approx(2.0)
    assert ltr_ref.cuts == (0,) and ltr_ref.ltr_after == pytest.approx(1.2) and ltr_ref.target == 1.25
    assert ltr_ref.label == "LTR algorithm at target 1.25"


@pytest.mark.parametrize(("cuts", "common", "missed", "extra", "ltr_after", "band", "agreement", "score"), [
    ((0,), (0,), (), (), 1.2, "Well Pruned", 1.0, 100),          # the reference's own cut
    ((), (), (0,), (), 2.0, "Not Pruned Enough", 0.0, 20),       # B = 1 - 0.75 / 1.25 = 0.4
    ((2, 1), (), (0,), (1, 2), 1.2, "Well Pruned", 0.0, 50),     # in the band with other branches
    ((4, 0), (0,), (), (4,), 1.02, "Well Pruned", 0.8 / 0.98, 91),
    ((0, 1, 2), (0,), (), (1, 2), 0.4, "Severely Pruned", 0.5, 5),  # B = 1 - 2 x 0.35 / 0.75
    ((1,), (), (0,), (1,), 1.5, "Not Pruned Enough", 0.0, 40),   # B = 1 - 0.25 / 1.25 = 0.8
])
def test_hand_made_cases(measures, ltr_ref, cuts, common, missed, extra, ltr_after, band, agreement, score):
    s = score_cuts(measures, cuts, ltr_ref)
    assert (s.common, s.missed, s.extra) == (common, missed, extra)  # each thickest first
    assert s.ltr_before == pytest.approx(2.0) and s.ltr_after == pytest.approx(ltr_after)
    assert s.band == band and s.agreement == pytest.approx(agreement)
    assert s.score == score
    assert s.trainee == tuple(cuts) and s.reference == (0,)  # the trainee's order is kept
    assert s.explanation[-1].startswith(f"Score {score}/100")
    assert band in s.explanation[4]


def test_explanation_says_too_much_and_not_enough(measures, ltr_ref):
    over = score_cuts(measures, (0, 1, 2), ltr_ref)
    assert any(line.startswith("Too much was cut") and "Severely Pruned" in line for line in over.explanation)
    under = score_cuts(measures, (), ltr_ref)
    assert any(line.startswith("Not enough was cut") and "0 (" in line for line in under.explanation)
    exact = score_cuts(measures, (0,), ltr_ref)
    assert not any(line.startswith(("Too much", "Not enough")) for line in exact.explanation)
    assert "Missed (the reference cuts them, you did not): none." in exact.explanation


def test_nothing_to_cut_and_nothing_cut_is_full_marks():
    m = measure_tree(area_tree())
    ref = reference_cuts(area_tree(), ReferenceSpec("ltr", target=3.0), Settings(), m)
    assert ref.cuts == ()
    assert score_cuts(m, (), ref).score == 100
    s = score_cuts(m, (4,), ref)  # LTR 1.82 is still above 0.6 x 3.0 = 1.8: in the band, nothing shared
    assert s.ltr_factor == 1.0 and s.agreement == 0.0 and s.score == 50


def test_a_reference_outside_the_band_widens_the_accepted_range(tmp_path, measures):
    tree = area_tree()
    plan = write_plan(make_plan(tree, [1], measures=measures), tmp_path / "expert.json")
    ref = reference_cuts(tree, ReferenceSpec.parse(str(plan)), Settings(), measures)
    assert ref.spec.kind == "plan" and ref.cuts == (1,) and ref.label == "expert plan expert.json"
    s = score_cuts(measures, [1], ref)
    assert s.band == "Not Pruned Enough" and s.accepted == pytest.approx((0.75, 1.5)) and s.score == 100


def test_mld_reference_uses_the_settings_coefficients(measures):
    from prunevis.pruning.algorithms import mld_algorithm

    settings = Settings()
    ref = reference_cuts(area_tree(), ReferenceSpec("mld", 1.25), settings, measures)
    assert list(ref.cuts) == mld_algorithm(measures, 1.25, settings.mld) and ref.label.startswith("MLD rule")


def test_a_plan_for_another_tree_is_refused(tmp_path):
    other = area_tree((0.6, 0.5, 0.3, 0.22, 0.18), "other")
    plan = write_plan(make_plan(other, [0]), tmp_path / "other.json")
    with pytest.raises(PruningError, match=r"other\.json: .*does not fit this tree"):
        reference_cuts(area_tree(), ReferenceSpec("plan", plan_path=str(plan)))
    with pytest.raises(PrunevisError, match="missing.json"):
        reference_cuts(area_tree(), ReferenceSpec("plan", plan_path=str(tmp_path / "missing.json")))


def test_bad_requests(measures, ltr_ref):
    with pytest.raises(PruningError, match="unknown branch id"):
        score_cuts(measures, [0, 99], ltr_ref)
    with pytest.raises(PruningError, match="reference must be one of"):
        ReferenceSpec("rule-of-thumb")
    with pytest.raises(PruningError, match="positive"):
        ReferenceSpec("ltr", target=-1.0)
    with pytest.raises(PruningError, match="plan file"):
        ReferenceSpec("plan")


def test_ltr_factor_shape():
    assert ltr_factor(1.0, 0.75, 1.25) == 1.0
    assert ltr_factor(2.5, 0.75, 1.25) == 0.0 and ltr_factor(3.0, 0.75, 1.25) == 0.0
    assert ltr_factor(0.375, 0.75, 1.25) == 0.0
    # cutting too much costs twice what leaving as much costs
    assert 1 - ltr_factor(0.75 - 0.1, 0.75, 1.25) == pytest.approx(2 * 0.1 / 0.75)
    assert 1 - ltr_factor(1.25 + 0.1, 0.75, 1.25) == pytest.approx(0.1 / 1.25)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.integers(0, 4), unique=True), st.lists(st.integers(0, 4), unique=True),
       st.floats(0.3, 2.5))
def test_properties(trainee, ref_cuts, target):
    m = measure_tree(area_tree())
    from prunevis.pruning.measure import ltr

    ref = Reference(ReferenceSpec("ltr", target), tuple(ref_cuts), target, "test", ltr(m, ref_cuts))
    s = score_cuts(m, trainee, ref)
    assert 0 <= s.score <= 100 and 0.0 <= s.agreement <= 1.0 and 0.0 <= s.ltr_factor <= 1.0
    assert set(s.common) | set(s.missed) == set(ref_cuts) and set(s.common) | set(s.extra) == set(trainee)
    assert not set(s.missed) & set(s.extra)
    assert s.jaccard <= 1.0 and (s.jaccard == 1.0) == (set(trainee) == set(ref_cuts))
    same = score_cuts(m, ref_cuts, ref)
    assert same.score == 100 and same.agreement == 1.0  # copying the reference is always full marks
    assert s.score <= same.score
