"""The window shows each branch's point support and flags low-support branches (a tree with fit.json)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from PySide6.QtCore import Qt

from prunevis.model import write_tree_dir
from prunevis.model.fit import BranchSupport, TreeFit
from tests.conftest import simple_tree

from .conftest import open_and_wait


def _tree_with_fit(tmp_path):  # noqa: ANN001, ANN202
    tree = simple_tree(n_branches=3)
    fit = TreeFit(1000, 0.01, 0.8, 0.004, 0.02, 0.1, 30, {0: BranchSupport(400, 120, False),
                                                          1: BranchSupport(45, 12, True),
                                                          2: BranchSupport(0, 0, True)})
    return write_tree_dir(replace(tree, fit=fit), tmp_path / "fitted")


def test_table_and_info_show_support(qtbot, make_window, tmp_path) -> None:  # noqa: ANN001
    window = make_window()
    open_and_wait(qtbot, window, _tree_with_fit(tmp_path))
    table = window.manual_table
    model = table.source
    column = model.columnCount() - 1
    assert model.headerData(column, Qt.Orientation.Horizontal) == "support (pts)"
    shown = {model.ids[r]: model.data(model.index(r, column)) for r in range(model.rowCount())}
    assert shown == {0: "120", 1: "12 low", 2: "0 low"}
    tip = model.data(model.index(model.ids.index(1), column), Qt.ItemDataRole.ToolTipRole)
    assert "low support" in tip and "45 in all" in tip
    table.sortByColumn(column, Qt.SortOrder.AscendingOrder)
    assert [model.ids[table.proxy.mapToSource(table.proxy.index(r, 0)).row()] for r in range(3)] == [2, 1, 0]
    window.manual.session.set_selection([1])
    assert window.manual_panel.info.support_label.text() == "45 points (12 in the first 10 cm): low support"
    window.manual.session.set_selection([0])
    assert window.manual_panel.info.support_label.text() == "400 points (120 in the first 10 cm)"


def test_a_tree_without_fit_shows_dashes(qtbot, make_window, tmp_path) -> None:  # noqa: ANN001
    window = make_window()
    open_and_wait(qtbot, window, write_tree_dir(simple_tree(), tmp_path / "plain"))
    model = window.manual_table.source
    assert {model.data(model.index(r, model.columnCount() - 1)) for r in range(model.rowCount())} == {"-"}
    window.manual.session.set_selection([0])
    assert window.manual_panel.info.support_label.text() == "-"
    assert np.isfinite(window.manual.session.measures.branches[0].diameter)


def test_info_shows_how_well_the_tree_explains_its_rgbd_frame(qtbot, make_window, tmp_path) -> None:  # noqa: ANN001
    import json

    figures = {"silhouette_iou": 0.7341, "mask_covered": 0.8339, "median_depth_error_m": 0.00548}
    framed = write_tree_dir(simple_tree(3), tmp_path / "framed",
                            extra={"stereo_report.json": json.dumps({"frame_fit": figures}).encode()})
    window = make_window()
    open_and_wait(qtbot, window, framed)
    label = window.manual_panel.info.frame_label
    assert label.text() == "IoU 0.73, 83% of the mask, depth error 5.5 mm"  # before any branch is current
    window.manual.session.set_selection([1])
    assert label.text() == "IoU 0.73, 83% of the mask, depth error 5.5 mm"
    open_and_wait(qtbot, window, _tree_with_fit(tmp_path))
    assert label.text() == "-"  # a tree from no frame
