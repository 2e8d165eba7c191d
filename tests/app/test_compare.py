"""File > Compare with Ground Truth... as a person uses it: open a perturbed copy of a synthetic tree, compare
it with the original (or a caliper sheet), click branches and read their errors, toggle the ghost."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from PySide6.QtWidgets import QMenu

from prunevis.app import compare_dialog

from .conftest import LOAD_TIMEOUT_MS, click_view, open_and_wait, wait_frame
from .reference import EMPTY, ReferencePicker
from .test_manual import clear_points, frame_array

REMOVED = (3, 8)
SCALED = {1: 1.3, 5: 0.8}
TILTED = 4  # tilted 8 deg and raised 2 cm: angle and union height errors
TURNED = 7  # turned 100 deg about the vertical: too far off to match (spurious; its true branch missed)


def _moved(branch, rotation: np.ndarray, dz: float = 0.0):  # noqa: ANN001, ANN202
    """``branch`` rotated about its first circle's centre by the (3, 3) ``rotation`` and raised ``dz`` m."""
    c = branch.circles
    origin = c.centers[0]
    centers = (c.centers - origin) @ rotation.T + origin + np.array([0.0, 0.0, dz])
    normals = None if c.normals is None else c.normals @ rotation.T
    circles = dataclasses.replace(c, centers=centers, normals=normals)
    return dataclasses.replace(branch, circles=circles, cylinder=None, mesh=None)


def _axis_rotation(axis: np.ndarray, deg: float) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    return Rotation.from_rotvec(axis / np.linalg.norm(axis) * math.radians(deg)).as_matrix()


def write_pair(folder: Path) -> tuple[Path, Path]:
    """(recon dir, truth dir): a synthetic tree and a 'reconstruction' of it with branches missed,
    thickened, thinned, tilted and turned."""
    from prunevis.model import write_tree_dir
    from prunevis.synth.tree import generate_tree

    truth = generate_tree(5, n_branches=12)
    branches = []
    for b in truth.branches:
        if b.id in REMOVED:
            continue
        if b.id in SCALED:
            b = dataclasses.replace(b, circles=dataclasses.replace(b.circles, radii=b.circles.radii * SCALED[b.id]),
                                    mesh=None)
        if b.id == TILTED:
            along = b.circles.centers[-1] - b.circles.centers[0]
            b = _moved(b, _axis_rotation(np.cross(along, [0.0, 0.0, 1.0]), 8.0), 0.02)
        if b.id == TURNED:
            b = _moved(b, _axis_rotation(np.array([0.0, 0.0, 1.0]), 100.0))
        branches.append(b)
    recon = dataclasses.replace(truth, name="recon", branches=tuple(branches), truth=None, photos=())
    write_tree_dir(truth, folder / "truth")
    write_tree_dir(recon, folder / "recon")
    return folder / "recon", folder / "truth"


def menu_action(window, menu_title: str, text: str):  # noqa: ANN001, ANN201
    """The action named ``text`` in the menu bar's ``menu_title`` menu (as a person finds it)."""
    for top in window.menuBar().actions():
        menu = top.menu()
        if isinstance(menu, QMenu) and top.text().replace("&", "") == menu_title:
            for action in menu.actions():
                if action.text().replace("&", "") == text:
                    return action
    raise AssertionError(f"no {menu_title} > {text}")


def compare_from_menu(qtbot, window, monkeypatch, path: Path, signal: str = "changed",  # noqa: ANN001
                      align: bool = False) -> None:
    """File > Compare with Ground Truth..., choosing ``path`` (and ``align``) in the chooser; waits for
    ``signal``."""
    monkeypatch.setattr(compare_dialog, "ask_truth_path", lambda parent, start="": (path, align))
    action = menu_action(window, "File", "Compare with Ground Truth...")
    assert action.isEnabled()
    with qtbot.waitSignal(getattr(window.compare, signal), timeout=LOAD_TIMEOUT_MS):
        action.trigger()
    window.activateWindow()
    qtbot.waitUntil(window.isActiveWindow, timeout=5000)


def expected_texts(row) -> tuple[str, ...]:  # noqa: ANN001
    """What Current Branch Info must show for an evaluation row (signed mm and deg)."""
    if row is None or row.truth_id is None:
        return ("no match", "-", "-", "-")

    def signed(v: float, digits: int) -> str:
        return "n/a" if not math.isfinite(v) else f"{round(v, digits) + 0.0:+.{digits}f}"

    return (str(row.truth_id), signed(row.diameter_err * 1e3, 2), signed(math.degrees(row.angle_err), 1),
            signed(row.union_height_err * 1e3, 1))


def shown_texts(window) -> tuple[str, ...]:  # noqa: ANN001
    return tuple(label.text() for label in window.compare_rows.labels)


def rows_visible(window) -> bool:  # noqa: ANN001
    form = window.manual_panel.info.form
    return all(form.isRowVisible(label) for label in window.compare_rows.labels)


def test_compare_with_the_true_tree(qtbot, make_window, dialogs, tmp_path, monkeypatch) -> None:  # noqa: ANN001
    from prunevis.evaluate.metrics import evaluate
    from prunevis.model import load_tree

    recon_path, truth_path = write_pair(tmp_path)
    window = make_window()
    open_and_wait(qtbot, window, recon_path)
    show = menu_action(window, "View", "Show Ground Truth")
    assert not show.isEnabled() and not rows_visible(window) and not window.compare.label.isVisible()

    compare_from_menu(qtbot, window, monkeypatch, truth_path)
    expected = evaluate(load_tree(recon_path), load_tree(truth_path), window.settings.target_ltr,
                        window.settings.mld)
    rows = {r.recon_id: r for r in expected.rows if r.recon_id is not None}
    assert rows[TURNED].truth_id is None, "the turned branch should be spurious"
    assert rows[TILTED].truth_id == TILTED and abs(math.degrees(rows[TILTED].angle_err)) > 5
    s = expected.summary
    assert (s["branches_true"], s["branches_recon"], s["branches_matched"]) == (12, 10, 9)
    summary = window.compare.label.text()
    assert window.compare.label.isVisible()
    for piece in (f"recall {s['recall']:.2f}", f"precision {s['precision']:.2f}",
                  f"median |diameter error| {s['diameter_abs_err_mm_median']:.1f} mm",
                  f"within 5 mm {s['within_5mm_fraction']:.0%}"):
        assert piece in summary, (piece, summary)
    assert show.isEnabled() and show.isChecked()
    assert window.view.state.overlay is window.compare.truth_tree
    assert rows_visible(window) and shown_texts(window) == ("-",) * 4  # nothing current yet

    # click branches in the view: the thickened, thinned, tilted and turned ones, and one left alone
    wanted = [*SCALED, TILTED, TURNED, 0, 2]
    for turn in (0.0, 20.0, -40.0, 60.0, -80.0):  # turn the view, as a person would, until they all show
        window.view.camera.orbit(turn, 0.0)
        wait_frame(qtbot, window)
        points = clear_points(window, wanted, margin_px=1)
        if {TURNED, TILTED} <= set(points) and len(set(points) & set(SCALED)) >= 1:
            break
    assert {TURNED, TILTED} <= set(points) and len(set(points) & set(SCALED)) >= 1, sorted(points)
    for bid, pos in points.items():
        click_view(qtbot, window, pos)
        assert window.manual.session.current == bid
        assert window.manual_panel.info.id_label.text() == str(bid)
        assert shown_texts(window) == expected_texts(rows[bid]), bid
    scaled = next(b for b in SCALED if b in points)
    click_view(qtbot, window, points[scaled])
    true_d = load_tree(truth_path).truth.branches[scaled].diameter
    assert float(shown_texts(window)[1]) == pytest.approx((SCALED[scaled] - 1) * true_d * 1e3, abs=0.01)
    click_view(qtbot, window, points[TURNED])
    assert shown_texts(window) == ("no match", "-", "-", "-")

    # the ghost: where a missed branch is in front and the reconstruction shows nothing, the frame changes
    wait_frame(qtbot, window)
    with_ghost = frame_array(window)
    show.trigger()  # View > Show Ground Truth off
    assert not show.isChecked() and window.view.state.overlay is None
    wait_frame(qtbot, window)
    without = frame_array(window)
    w, h = window.view.pixel_size()
    truth_ref = ReferencePicker(window.compare.truth_tree, window.view.camera, w, h)
    recon_ref = ReferencePicker(window.tree, window.view.camera, w, h)
    checked = 0
    for missed in REMOVED:  # pixels on the missed branch's axis where the truth shows it and the recon nothing
        xy = np.floor(window.view.project(window.compare.truth_tree.branch(missed).circles.centers)).astype(int)
        inside = (xy[:, 0] >= 0) & (xy[:, 0] < w) & (xy[:, 1] >= 0) & (xy[:, 1] < h)
        xy = xy[inside]
        free = (truth_ref.part_at(xy + 0.5) == missed) & (recon_ref.part_at(xy + 0.5) == EMPTY)
        for x, y in xy[free][:5]:
            assert np.abs(with_ghost[y, x].astype(int) - without[y, x].astype(int)).sum() > 30, (missed, x, y)
            checked += 1
    assert checked >= 1, "no missed branch in front of empty space from the home view"
    assert (np.abs(with_ghost.astype(int) - without.astype(int)).sum(axis=2) > 30).sum() > 200
    show.trigger()
    assert window.view.state.overlay is window.compare.truth_tree

    # a broken truth: one dialog, the comparison shown stays
    result, label_text = window.compare.result, window.compare.label.text()
    broken = tmp_path / "broken.csv"
    broken.write_text("diameter_mm,union_height_cm\n12,40\nabc,50\n")
    compare_from_menu(qtbot, window, monkeypatch, broken, signal="failed")
    assert len(dialogs.calls) == 1 and dialogs.calls[0][0] == "critical"
    assert "broken.csv" in dialogs.calls[0][2] and "broken.csv:3:" in dialogs.calls[0][2]
    assert window.compare.result is result and window.compare.label.text() == label_text
    assert window.view.state.overlay is window.compare.truth_tree and window.manual.session.current == TURNED
    not_a_tree = tmp_path / "empty-folder"
    not_a_tree.mkdir()
    compare_from_menu(qtbot, window, monkeypatch, not_a_tree, signal="failed")
    assert len(dialogs.calls) == 2 and window.compare.result is result

    # opening another tree clears the comparison
    open_and_wait(qtbot, window, truth_path)
    assert window.compare.result is None and window.view.state.overlay is None
    assert not show.isEnabled() and not show.isChecked()
    assert not rows_visible(window) and not window.compare.label.isVisible()


def test_compare_with_a_caliper_sheet(qtbot, make_window, dialogs, tmp_path, monkeypatch) -> None:  # noqa: ANN001
    from prunevis.evaluate.caliper import read_caliper_csv
    from prunevis.evaluate.metrics import evaluate
    from prunevis.model import load_tree

    recon_path, truth_path = write_pair(tmp_path)
    truth = load_tree(truth_path).truth
    order = sorted(truth.branches, key=lambda b: truth.branches[b].union_height)
    sheet = tmp_path / "caliper.csv"
    lines = ["# caliper sheet of the synthetic tree", "part,diameter_mm,union_height_cm",
             f"trunk,{truth.trunk_diameter_30cm * 1e3:.1f},"]
    lines += [f"branch,{truth.branches[b].diameter * 1e3:.1f},{truth.branches[b].union_height * 100:.1f}"
              for b in order]
    sheet.write_text("\n".join(lines) + "\n")
    window = make_window()
    open_and_wait(qtbot, window, recon_path)
    compare_from_menu(qtbot, window, monkeypatch, sheet)
    assert not dialogs.calls
    expected = evaluate(load_tree(recon_path), read_caliper_csv(sheet), window.settings.target_ltr,
                        window.settings.mld)
    rows = {r.recon_id: r for r in expected.rows if r.recon_id is not None}
    show = menu_action(window, "View", "Show Ground Truth")
    assert not show.isEnabled() and window.view.state.overlay is None  # a sheet has no geometry to draw
    assert f"recall {expected.summary['recall']:.2f}" in window.compare.label.text()
    points = clear_points(window, [b for b in rows if rows[b].truth_id is not None], margin_px=1)
    assert len(points) >= 2
    for bid, pos in list(points.items())[:3]:
        click_view(qtbot, window, pos)
        texts = shown_texts(window)
        assert texts == expected_texts(rows[bid])
        if bid not in (TILTED, TURNED):  # union heights as true: matched to its place in the sheet
            assert texts[0] == str(order.index(bid) + 1)
        assert texts[2] == "n/a"  # a caliper sheet has no angles


def test_the_chooser_takes_a_directory_or_a_file(qtbot, tmp_path) -> None:  # noqa: ANN001
    from PySide6.QtWidgets import QDialog

    sheet = tmp_path / "caliper.csv"
    sheet.write_text("diameter_mm\n12\n")
    folder = tmp_path / "tree"
    folder.mkdir()
    for chosen in (sheet, folder):
        dialog = compare_dialog.TruthDialog(None, str(tmp_path))
        qtbot.addWidget(dialog)
        dialog.selectFile(str(chosen))
        assert dialog.chosen() == [chosen]
        assert dialog.align.isVisibleTo(dialog) and not dialog.align.isChecked()
        dialog.accept()
        assert dialog.result() == QDialog.DialogCode.Accepted, chosen


def test_a_comparison_finishing_after_another_tree_opened_is_dropped(qtbot, make_window, dialogs, tmp_path,
                                                                     monkeypatch) -> None:  # noqa: ANN001
    import threading

    import prunevis.evaluate.multi as multi

    recon_path, truth_path = write_pair(tmp_path)
    window = make_window()
    open_and_wait(qtbot, window, recon_path)
    release = threading.Event()
    real_evaluate = multi.evaluate

    def held_evaluate(*args, **kw):  # noqa: ANN002, ANN003, ANN202 - waits until the test lets it finish
        assert release.wait(30)
        return real_evaluate(*args, **kw)

    monkeypatch.setattr(multi, "evaluate", held_evaluate)  # what evaluate_many calls
    monkeypatch.setattr(compare_dialog, "ask_truth_path", lambda parent, start="": (truth_path, False))
    window.action["compare"].trigger()
    assert window.compare.busy
    # another tree while the comparison still runs; its window-modal busy dialog keeps the main window from
    # becoming active, so wait for the tree only
    with qtbot.waitSignal(window.treeLoaded, timeout=LOAD_TIMEOUT_MS):
        assert window.open_tree(truth_path)
    release.set()
    qtbot.waitUntil(lambda: not window.compare.busy, timeout=LOAD_TIMEOUT_MS)
    assert window.compare.result is None and window.view.state.overlay is None and not rows_visible(window)
    assert "dropped" in window.statusBar().currentMessage() and not dialogs.calls


def test_compare_with_a_truth_made_in_another_frame_after_aligning_trunks(qtbot, make_window, dialogs, tmp_path,
                                                                         monkeypatch) -> None:  # noqa: ANN001
    from prunevis.evaluate.align import translate_tree, trunk_base
    from prunevis.model import load_tree, write_tree_dir

    recon_path, truth_path = write_pair(tmp_path)
    shifted = tmp_path / "shifted-truth"
    write_tree_dir(translate_tree(load_tree(truth_path), np.array([1.5, -0.7, 0.3])), shifted)
    window = make_window()
    open_and_wait(qtbot, window, recon_path)
    compare_from_menu(qtbot, window, monkeypatch, shifted)
    assert window.compare.result.summary["branches_matched"] == 0  # 1.7 m off: nothing matches
    compare_from_menu(qtbot, window, monkeypatch, shifted, align=True)
    assert window.compare.result.summary["branches_matched"] == 9  # as in the same frame
    assert np.allclose(trunk_base(window.compare.truth_tree), trunk_base(window.tree))  # the ghost sits on it
    assert window.view.state.overlay is not None
