"""Manual mode as a person uses it: clicks on the 3D view, the panel's buttons and switches, Ctrl+Z."""

from __future__ import annotations

import math

import numpy as np
import pytest
from PySide6.QtCore import QPoint, Qt

from .conftest import click_view, open_and_wait, wait_frame
from .reference import EMPTY, ReferencePicker


def picker(window, hidden=frozenset()):  # noqa: ANN001, ANN201
    w, h = window.view.pixel_size()
    return ReferencePicker(window.tree, window.view.camera, w, h, hidden)


def clear_points(window, ids, ref=None, margin_px: int = 3):  # noqa: ANN001, ANN201
    """{id: QPoint} for branches of ``ids`` that have a pixel where they are frontmost (CPU reference)."""
    ref = ref or picker(window)
    found = {}
    for bid in ids:
        p = ref.clear_point(bid, margin_px)
        if p is not None:
            found[bid] = QPoint(*p)
    return found


def frame_array(window) -> np.ndarray:  # noqa: ANN001
    """(h, w, 3) uint8 of the view's current frame."""
    image = window.view.grab_frame().convertToFormat(window.view.grab_frame().Format.Format_RGB888)
    ptr = image.constBits()
    arr = np.frombuffer(ptr, dtype=np.uint8, count=image.sizeInBytes())
    return arr.reshape(image.height(), image.bytesPerLine())[:, : image.width() * 3].reshape(
        image.height(), image.width(), 3).copy()


def click_check(qtbot, box) -> None:  # noqa: ANN001
    """Click a check box on its indicator, as a person would."""
    qtbot.mouseClick(box, Qt.MouseButton.LeftButton, pos=QPoint(8, box.height() // 2))


def label_background(label) -> tuple[int, int, int]:  # noqa: ANN001
    image = label.grab().toImage()
    c = image.pixelColor(image.width() // 2, 2)
    return c.red(), c.green(), c.blue()


def test_click_ctrl_click_cut_undo_on_a_treeviz_tree(qtbot, make_window, treeviz_small) -> None:  # noqa: ANN001
    window = make_window()
    open_and_wait(qtbot, window, treeviz_small)
    session = window.manual.session
    measures = session.measures.branches
    thick_first = sorted(measures, key=lambda b: -measures[b].diameter)
    points = clear_points(window, thick_first)
    assert len(points) >= 2, "need two branches visible from the home view"
    first, second = list(points)[:2]

    click_view(qtbot, window, points[first])
    assert session.selected == (first,) and session.current == first
    info = window.manual_panel.info
    assert info.id_label.text() == str(first)
    assert info.diameter_label.text() == f"{measures[first].diameter * 100:.2f}"
    assert info.angle_label.text() == f"{math.degrees(measures[first].angle):.1f}"
    assert info.ratio_label.text() == f"{measures[first].ratio:.3f}"
    table = window.manual_table
    assert [table.source.ids[table.proxy.mapToSource(i).row()] for i in table.selectionModel().selectedRows()] \
        == [first]

    click_view(qtbot, window, points[second], ctrl=True)
    assert session.selected == (first, second) and session.current == second
    assert window.manual_panel.info.id_label.text() == str(second)
    click_view(qtbot, window, points[second], ctrl=True)  # toggles out again
    assert session.selected == (first,)
    click_view(qtbot, window, points[second], ctrl=True)

    label = window.manual_panel.severity.ltr_label
    text_before, colour_before = label.text(), label_background(label)
    ltr_before = session.ltr()
    qtbot.mouseClick(window.manual_panel.cut_selected_button, Qt.MouseButton.LeftButton)
    assert session.cut == {first, second} and session.selected == ()
    assert session.ltr() < ltr_before
    assert label.text() == f"LTR {session.ltr():.2f} - {session.band().name}" != text_before
    # keep cutting the thickest remaining branch with the panel until the band (and the colour) changes
    band_before = window.settings.band(ltr_before).name
    for bid in thick_first:
        if session.band().name != band_before:
            break
        if bid in session.cut:
            continue
        window.manual_table.selectRow(window.manual_table.row_of(bid))
        assert session.current == bid
        qtbot.mouseClick(window.manual_panel.cut_current_button, Qt.MouseButton.LeftButton)
    band = session.band()
    assert band.name != band_before and band.name in label.text()
    assert label_background(label) != colour_before
    assert np.allclose(label_background(label), np.array(band.color_rgb) * 255, atol=3)

    cuts = set(session.cut)
    window.view.setFocus()
    qtbot.keyClick(window, Qt.Key.Key_Z, Qt.KeyboardModifier.ControlModifier)
    assert set(session.cut) < cuts
    while session.can_undo:
        qtbot.mouseClick(window.manual_panel.undo_button, Qt.MouseButton.LeftButton)
    assert session.cut == frozenset()
    assert label.text() == text_before and label_background(label) == colour_before
    qtbot.keyClick(window, Qt.Key.Key_Z, Qt.KeyboardModifier.ControlModifier | Qt.KeyboardModifier.ShiftModifier)
    assert session.cut == {first, second}
    assert window.auto.session.cut == frozenset(), "the automatic mode keeps its own cuts"

    # a click on empty space clears the selection
    click_view(qtbot, window, points[first])
    corner = QPoint(5, 5)
    assert picker(window).part_at(np.array([[5.5, 5.5]]))[0] == EMPTY
    click_view(qtbot, window, corner)
    assert session.selected == ()


def test_analyze_and_highlight_rank_change_the_frame(qtbot, make_window, tree4) -> None:  # noqa: ANN001
    window = make_window()
    open_and_wait(qtbot, window, tree4)
    session = window.manual.session
    ref = picker(window)
    points = clear_points(window, session.measures.branches, ref)
    keep, *others = list(points)
    click_view(qtbot, window, points[keep])
    wait_frame(qtbot, window)
    before = frame_array(window)

    click_check(qtbot, window.manual_panel.analyze_box)
    assert window.view.state.analyze
    wait_frame(qtbot, window)
    after = frame_array(window)
    hidden = picker(window, hidden=frozenset(others))
    for bid in others:
        x, y = points[bid].x(), points[bid].y()
        assert hidden.part_at(np.array([[x + 0.5, y + 0.5]]))[0] != bid
        assert np.abs(after[y, x].astype(int) - before[y, x].astype(int)).sum() > 30, f"branch {bid} still drawn"
    assert window.view.pick(points[bid]) != bid

    click_check(qtbot, window.manual_panel.analyze_box)
    click_view(qtbot, window, QPoint(5, 5))
    wait_frame(qtbot, window)
    plain = frame_array(window)
    click_check(qtbot, window.manual_panel.highlight_box)
    assert window.view.state.highlight_rank
    wait_frame(qtbot, window)
    ranked = frame_array(window)

    def red(frame: np.ndarray) -> np.ndarray:
        f = frame.astype(int)
        return (f[..., 0] > 190) & (f[..., 1] < 70) & (f[..., 2] < 70)

    measures = session.measures.branches
    thickest = max(measures, key=lambda b: measures[b].diameter)
    corners = ref.by_part[thickest][:, :, :2].reshape(-1, 2)
    lo = np.floor(corners.min(axis=0)).astype(int) - 6
    hi = np.ceil(corners.max(axis=0)).astype(int) + 6
    box = (slice(max(lo[1], 0), hi[1]), slice(max(lo[0], 0), hi[0]))
    assert red(ranked)[box].sum() >= 20, "no red contour round the thickest branch"
    assert red(plain)[box].sum() < red(ranked)[box].sum() / 4


@pytest.mark.parametrize("seed", [5])
def test_synthetic_tree_click_hover_and_table(qtbot, make_window, tmp_path, seed) -> None:  # noqa: ANN001
    from prunevis.model import write_tree_dir
    from prunevis.synth.tree import generate_tree

    path = tmp_path / "synthetic"
    write_tree_dir(generate_tree(seed, n_branches=12), path)
    window = make_window()
    tree = open_and_wait(qtbot, window, path)
    assert len(tree.branches) == 12 and not window.photo.isVisible()
    session = window.manual.session
    points = clear_points(window, tree.branch_ids, margin_px=1)
    bid, pos = next(iter(points.items()))
    m = session.measures.branches[bid]

    qtbot.mouseMove(window.view, pos)
    qtbot.waitUntil(lambda: window.hover_id == bid, timeout=5000)
    assert window.statusBar().currentMessage().startswith(f"branch {bid}: diameter {m.diameter * 100:.2f} cm")
    assert window.view.state.hover == bid

    click_view(qtbot, window, pos)
    assert session.current == bid
    assert window.manual_panel.info.diameter_label.text() == f"{m.diameter * 100:.2f}"
    table = window.manual_table
    table.sortByColumn(1, Qt.SortOrder.DescendingOrder)
    diam = [float(table.model().index(r, 1).data()) for r in range(table.model().rowCount())]
    assert diam == sorted(diam, reverse=True)
    row = table.row_of(bid)
    assert table.model().index(row, 4).data() == "yes"
    other = tree.branch_ids[-1] if tree.branch_ids[-1] != bid else tree.branch_ids[0]
    rect = table.visualRect(table.model().index(table.row_of(other), 0))
    qtbot.mouseClick(table.viewport(), Qt.MouseButton.LeftButton, pos=rect.center())
    assert session.selected == (other,)
    rect = table.visualRect(table.model().index(table.row_of(bid), 0))
    qtbot.mouseClick(table.viewport(), Qt.MouseButton.LeftButton, Qt.KeyboardModifier.ControlModifier, rect.center())
    assert session.selected == (other, bid) and session.current == bid
    assert window.view.state.selected == (other, bid) and window.view.state.current == bid
    # a cut branch's row cannot be selected: the selection stays on branches that are left
    session.cut_branches([other])
    assert session.selected == (bid,)
    rect = table.visualRect(table.model().index(table.row_of(other), 0))
    qtbot.mouseClick(table.viewport(), Qt.MouseButton.LeftButton, Qt.KeyboardModifier.ControlModifier, rect.center())
    assert session.selected == (bid,)
    assert table.model().index(table.row_of(other), 5).data() == "yes"
    assert {table.proxy.mapToSource(i).row() for i in table.selectionModel().selectedRows()} == {
        table.source.ids.index(bid)}


def test_show_ids_labels_the_drawn_branches(qtbot, make_window, treeviz_small) -> None:  # noqa: ANN001
    window = make_window()
    open_and_wait(qtbot, window, treeviz_small)
    wait_frame(qtbot, window)
    plain = frame_array(window)
    click_check(qtbot, window.manual_panel.ids_box)
    assert window.action["show_ids"].isChecked() and window.view.state.show_ids
    wait_frame(qtbot, window)
    labelled = frame_array(window)
    points = window.view.label_points()
    assert set(points) == set(window.tree.branch_ids)
    for bid, (x, y) in points.items():
        x, y = round(x), round(y)
        if 4 <= x < labelled.shape[1] - 4 and 4 <= y < labelled.shape[0] - 4:
            patch_new = labelled[y - 4:y + 5, x - 4:x + 5].astype(int)
            patch_old = plain[y - 4:y + 5, x - 4:x + 5].astype(int)
            assert (patch_new.min(axis=2) > 200).any(), f"no white label text at branch {bid}"
            assert np.abs(patch_new - patch_old).sum() > 0
    session = window.manual.session
    session.cut_branches([window.tree.branch_ids[0]])
    assert window.tree.branch_ids[0] not in window.view.label_points()


def test_cutting_the_hovered_branch_clears_its_status_line(qtbot, make_window, tmp_path) -> None:  # noqa: ANN001
    from prunevis.model import write_tree_dir
    from prunevis.synth.tree import generate_tree

    path = write_tree_dir(generate_tree(5, n_branches=12), tmp_path / "synthetic")
    window = make_window()
    tree = open_and_wait(qtbot, window, path)
    bid, pos = next(iter(clear_points(window, tree.branch_ids, margin_px=1).items()))
    qtbot.mouseMove(window.view, QPoint(2, 2))  # the pointer may already rest on ``pos`` from an earlier test
    qtbot.mouseMove(window.view, pos)
    qtbot.waitUntil(lambda: window.hover_id == bid, timeout=5000)
    assert window.statusBar().currentMessage().startswith(f"branch {bid}:")
    click_view(qtbot, window, pos)
    qtbot.keyClick(window.view, Qt.Key.Key_Delete)  # Cut Current Branch, the mouse still over it
    assert window.manual.session.cut == frozenset({bid})
    assert window.hover_id is None and window.view.state.hover is None
    assert not window.statusBar().currentMessage().startswith(f"branch {bid}:")
