"""File > Compare with Ground Truth... with several references at once: a tree directory, the same tree as a
TreeQSM table and a caliper sheet, chosen together; the status bar, Current Branch Info and the ghost."""

from __future__ import annotations

from pathlib import Path

import pytest
from PySide6.QtCore import Qt
from PySide6.QtWidgets import QDialog, QDialogButtonBox, QListView

from prunevis.app import compare_dialog

from .conftest import click_view, open_and_wait
from .test_compare import TILTED, TURNED, compare_from_menu, expected_texts, shown_texts, write_pair
from .test_manual import clear_points


def write_references(tmp_path: Path) -> tuple[Path, list[Path]]:
    """(recon dir, [truth dir, the truth as a TreeQSM table, a caliper sheet of it])."""
    from prunevis.model import load_tree
    from prunevis.model.qsm_write import tree_cylinders, treeqsm_text

    recon_path, truth_path = write_pair(tmp_path)
    tree = load_tree(truth_path)
    qsm = tmp_path / "truth-qsm.txt"
    qsm.write_text(treeqsm_text(tree_cylinders(tree)[0]))
    truth = tree.truth
    order = sorted(truth.branches, key=lambda b: truth.branches[b].union_height)
    sheet = tmp_path / "caliper.csv"
    lines = ["part,diameter_mm,union_height_cm", f"trunk,{truth.trunk_diameter_30cm * 1e3:.1f},"]
    lines += [f"branch,{truth.branches[b].diameter * 1e3:.1f},{truth.branches[b].union_height * 100:.1f}"
              for b in order]
    sheet.write_text("\n".join(lines) + "\n")
    return recon_path, [truth_path, qsm, sheet]


def test_compare_with_several_references(qtbot, make_window, dialogs, tmp_path, monkeypatch) -> None:  # noqa: ANN001
    from prunevis.app.comparison import summary_line
    from prunevis.evaluate.multi import evaluate_many, read_reference, spread_line
    from prunevis.model import load_tree

    recon_path, refs = write_references(tmp_path)
    window = make_window()
    open_and_wait(qtbot, window, recon_path)
    width = window.width()
    compare_from_menu(qtbot, window, monkeypatch, refs)  # type: ignore[arg-type]
    assert window.width() == width  # the longer summary does not widen the window
    assert not dialogs.calls
    expected = evaluate_many(load_tree(recon_path), [read_reference(p) for p in refs], window.settings.target_ltr,
                             window.settings.mld)
    first = expected.evaluations[0]
    assert window.compare.result.summary == first.summary  # the first reference leads
    text = window.compare.label.text()
    assert summary_line(first.summary) in text and spread_line(expected.spread) in text, text
    assert "3 references" in text
    comparison = window.model.comparison
    assert comparison.labels == ("truth", "truth-qsm.txt", "caliper.csv")
    # the ghost is the first reference, the tree directory
    ghost = window.view.state.overlay
    assert ghost is window.compare.truth_tree and len(ghost.branches) == len(load_tree(refs[0]).branches)

    # Current Branch Info: one line per reference, in the order chosen
    rows = [{r.recon_id: r for r in e.rows if r.recon_id is not None} for e in expected.evaluations]
    points = clear_points(window, [TILTED, TURNED, 0, 2], margin_px=1)
    assert points, "no branch clear to click from the home view"
    for bid, pos in points.items():
        click_view(qtbot, window, pos)
        assert window.manual.session.current == bid
        want = [expected_texts(r.get(bid)) for r in rows]
        lines = [t.split("\n") for t in shown_texts(window)]
        for k, field in enumerate(lines):
            assert field == [f"{name}: {want[j][k]}" for j, name in enumerate(comparison.labels)], (bid, field)
    # the table and the directory are the same tree: they agree branch by branch
    assert all(rows[0].get(b) is not None and rows[0][b].truth_id == rows[1][b].truth_id for b in points)

    # one bad file among several: one dialog naming it and its line; the comparison shown stays
    broken = tmp_path / "broken.csv"
    broken.write_text("diameter_mm,union_height_cm\n12,40\nabc,50\n")
    compare_from_menu(qtbot, window, monkeypatch, [refs[0], broken], signal="failed")  # type: ignore[arg-type]
    assert len(dialogs.calls) == 1 and dialogs.calls[0][0] == "critical"
    assert "broken.csv:3:" in dialogs.calls[0][2]
    assert window.model.comparison is comparison and window.compare.label.text() == text
    assert window.tree is not None and window.view.state.overlay is ghost

    # one reference again: no spread, the rows without names
    compare_from_menu(qtbot, window, monkeypatch, refs[1:2])  # type: ignore[arg-type]
    assert "references" not in window.compare.label.text()
    assert "\n" not in "".join(shown_texts(window))


@pytest.mark.parametrize("clicks", [("qsm.mat", "tree"), ("tree", "apple.json", "qsm.mat")])
def test_the_chooser_takes_several_entries_clicked_with_ctrl(qtbot, tmp_path, clicks) -> None:  # noqa: ANN001
    folder = tmp_path / "tree"
    folder.mkdir()
    (tmp_path / "qsm.mat").write_bytes(b"")
    (tmp_path / "apple.json").write_text("{}")
    (tmp_path / "notes.doc").write_text("")  # not a reference: the filter hides it
    dialog = compare_dialog.TruthDialog(None, str(tmp_path))
    qtbot.addWidget(dialog)
    dialog.show()
    qtbot.waitExposed(dialog)
    view = dialog.findChild(QListView, "listView")
    qtbot.waitUntil(lambda: view.model().rowCount(view.rootIndex()) == 3, timeout=5000)
    index = {view.model().index(r, 0, view.rootIndex()).data(): view.model().index(r, 0, view.rootIndex())
             for r in range(3)}
    assert set(index) == {"tree", "qsm.mat", "apple.json"}
    for k, name in enumerate(clicks):  # a click, then Ctrl-clicks
        modifier = Qt.KeyboardModifier.ControlModifier if k else Qt.KeyboardModifier.NoModifier
        view.scrollTo(index[name])
        qtbot.mouseClick(view.viewport(), Qt.MouseButton.LeftButton, modifier, view.visualRect(index[name]).center())
    assert all(view.selectionModel().isSelected(index[name]) for name in clicks)
    assert dialog.chosen() == [tmp_path / name for name in clicks]  # in the order clicked: the first leads
    qtbot.mouseClick(dialog.align, Qt.MouseButton.LeftButton)
    button = dialog.findChild(QDialogButtonBox).button(QDialogButtonBox.StandardButton.Open)
    assert button.text() == "Compare" and button.isEnabled()
    qtbot.mouseClick(button, Qt.MouseButton.LeftButton)
    assert dialog.result() == QDialog.DialogCode.Accepted and dialog.align.isChecked()


def test_compare_a_real_qsm_with_the_other_tools(qtbot, make_window, dialogs, monkeypatch) -> None:  # noqa: ANN001
    """The real tree of shared/real/qsm-formats: the TreeQSM model open, SimpleForest's and aRchi's chosen."""
    from prunevis.evaluate.multi import evaluate_many, read_reference, spread_line
    from tests.conftest import real_path

    mat = real_path("qsm-formats", "treeqsm_QSM.mat")
    refs = [real_path("qsm-formats", "simpleforest_QSM.csv"), real_path("qsm-formats", "archi_QSM2.csv")]
    window = make_window()
    open_and_wait(qtbot, window, mat)
    compare_from_menu(qtbot, window, monkeypatch, refs, align=True)  # type: ignore[arg-type]
    assert not dialogs.calls
    expected = evaluate_many(window.tree, [read_reference(p) for p in refs], window.settings.target_ltr,
                             window.settings.mld, align=True)
    assert [e.summary for e in window.model.comparison.multi.evaluations] == [e.summary for e in expected.evaluations]
    assert expected.spread["branches"]["values"] == [18, 19]  # SimpleForest 18 primaries, aRchi 19
    assert spread_line(expected.spread) in window.compare.label.text()
    ghost = window.view.state.overlay
    assert ghost is not None and len(ghost.branches) == 18  # the first reference, SimpleForest's
