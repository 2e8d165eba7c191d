"""The window's comparison without Qt: several references read and evaluated at once, held by the window
model (its ghost is the first reference tree), and a bad file named with its line."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from prunevis.app.comparison import compare_references
from prunevis.app.window_model import WindowEvent, WindowModel
from prunevis.errors import PrunevisError
from prunevis.pruning.settings import Settings


@pytest.fixture
def pair(tmp_path: Path) -> tuple[Path, Path, Path]:
    """(recon dir, truth dir, truth dir moved 1 m sideways): the truth is its own reconstruction."""
    from prunevis.evaluate.align import translate_tree
    from prunevis.model import write_tree_dir
    from prunevis.synth.tree import generate_tree

    tree = generate_tree(3, n_branches=8)
    write_tree_dir(tree, tmp_path / "recon")
    write_tree_dir(tree, tmp_path / "truth")
    write_tree_dir(translate_tree(tree, np.array([1.0, 0.0, 0.0])), tmp_path / "moved")
    return tmp_path / "recon", tmp_path / "truth", tmp_path / "moved"


def test_several_references_in_the_model(pair: tuple[Path, Path, Path]) -> None:
    from prunevis.evaluate.align import trunk_base
    from prunevis.evaluate.multi import evaluate_many, read_reference
    from prunevis.model import load_tree

    recon_path, truth, moved = pair
    recon = load_tree(recon_path)
    settings = Settings()
    comparison = compare_references(recon, [truth, moved], settings, align=True)
    expected = evaluate_many(recon, [read_reference(truth), read_reference(moved)], settings.target_ltr,
                             settings.mld, align=True)
    assert [e.summary for e in comparison.multi.evaluations] == [e.summary for e in expected.evaluations]
    assert comparison.first.summary["recall"] == 1.0 and comparison.labels == ("truth", "moved")
    assert comparison.several and "2 references" in comparison.status_line()
    bid = recon.branches[0].id
    assert [r.truth_id for r in comparison.rows(bid)] == [bid, bid]  # aligned: the moved one matches too
    assert comparison.rows(10_000) == (None, None)

    model = WindowModel()
    events: list[WindowEvent] = []
    model.events.connect(events.append)
    model.set_comparison(comparison)
    assert model.comparison is comparison and model.overlay is comparison.ghost and model.switch("show_truth")
    assert WindowEvent("comparison", "manual") in events
    assert np.allclose(trunk_base(model.truth), trunk_base(recon))
    model.set_comparison(None)
    assert model.comparison is None and model.overlay is None and not model.switch("show_truth")

    alone = compare_references(recon, [moved], settings)  # not aligned: 1 m off, nothing matches
    assert not alone.several and "references" not in alone.status_line()
    assert alone.first.summary["branches_matched"] == 0 and alone.ghost is not None


def test_a_bad_reference_is_named_with_its_line(pair: tuple[Path, Path, Path], tmp_path: Path) -> None:
    from prunevis.model import load_tree

    recon_path, truth, _ = pair
    broken = tmp_path / "broken.csv"
    broken.write_text("diameter_mm,union_height_cm\n12,40\nabc,50\n")
    with pytest.raises(PrunevisError, match=r"broken\.csv:3:"):
        compare_references(load_tree(recon_path), [truth, broken], Settings())
    with pytest.raises(PrunevisError, match="no reference"):
        compare_references(load_tree(recon_path), [], Settings())


def test_the_comparison_imports_no_qt() -> None:
    code = "import sys, prunevis.app.comparison; assert 'PySide6' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True)
