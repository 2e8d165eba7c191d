"""The window's actions and menus (File, Edit, View, Help) and the handlers that open dialogs."""

from __future__ import annotations

from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING

from PySide6.QtGui import QAction, QKeySequence
from PySide6.QtWidgets import QDialog, QFileDialog, QMessageBox, QWidget

from ..errors import PrunevisError

if TYPE_CHECKING:
    from .main_window import MainWindow

Key = QKeySequence.StandardKey


def make_action(window: QWidget, text: str, slot: Callable[[], object] | None = None,
                shortcut: str | QKeySequence.StandardKey | None = None, checkable: bool = False,
                tip: str = "") -> QAction:
    """The one way the window makes an action: a QAction on ``window`` (so its shortcut works everywhere in
    it) calling ``slot()`` when triggered, with an optional shortcut, check state and tip."""
    action = QAction(text, window)
    if shortcut is not None:
        action.setShortcut(QKeySequence(shortcut))
    action.setCheckable(checkable)
    if tip:
        action.setToolTip(tip)
        action.setStatusTip(tip)
    if slot is not None:
        action.triggered.connect(lambda *_: slot())
    window.addAction(action)
    return action


def build_actions(window: MainWindow) -> dict[str, QAction]:
    """Every action of the window by name; the panels' buttons and check boxes trigger these."""
    run = window.run_session
    return {
        "open": make_action(window, "&Open Directory...", window.choose_directory, Key.Open),
        "open_plan": make_action(window, "Open &Pruning Plan...", partial(choose_plan, window)),
        "export_plan": make_action(window, "&Export Pruning Plan...", partial(choose_export, window), "Ctrl+E"),
        "screenshot": make_action(window, "Save &Screenshot...", partial(choose_screenshot, window), "Ctrl+Shift+S"),
        "compare": make_action(window, "&Compare with Ground Truth...", partial(choose_truth, window),
                           tip="Measure the open tree against a true tree or a caliper CSV"),
        "quit": make_action(window, "&Quit", window.close, Key.Quit),
        "undo": make_action(window, "Undo", partial(run, "undo"), "Ctrl+Z"),
        "redo": make_action(window, "Redo", partial(run, "redo"), "Ctrl+Shift+Z"),
        "severity": make_action(window, "Severity ranges...", partial(edit_severity, window)),
        "mld": make_action(window, "MLD coefficients...", partial(edit_mld, window)),
        "cut_current": make_action(window, "Cut Current Branch", partial(run, "cut_current"), "Delete"),
        "cut_selected": make_action(window, "Cut All Selected Branch(es)", partial(run, "cut_selected"),
                                "Shift+Delete"),
        "reset": make_action(window, "Reset", partial(run, "reset"), "Ctrl+R", tip="Restore every cut branch"),
        "reset_view": make_action(window, "Reset View", window.view_reset, "Home"),
        "analyze": make_action(window, "Analyze", shortcut="A", checkable=True, tip="Show only the selected branches"),
        "highlight_rank": make_action(window, "Highlight Diameter Rank", shortcut="H", checkable=True,
                                  tip="Contours from red (thickest) to green (thinnest)"),
        "show_ids": make_action(window, "Show Branch IDs", shortcut="I", checkable=True),
        "show_access": make_action(window, "Tool Access", shortcut="T", checkable=True,
                                   tip="Mark each selected (else cut) branch: reachable, or blocked and by what"),
        "show_truth": make_action(window, "Show Ground Truth", shortcut="G", checkable=True,
                              tip="Draw the compared true tree over this one as a translucent ghost"),
        "manual_mode": make_action(window, "Manual Mode", partial(window.model.set_mode, "manual"), "Ctrl+1"),
        "auto_mode": make_action(window, "Automatic Mode", partial(window.model.set_mode, "automatic"),
                             "Ctrl+2"),
        "shortcuts": make_action(window, "&Keyboard Shortcuts", partial(show_shortcuts, window), "F1"),
    }


def build_menus(window: MainWindow) -> None:
    a = window.action
    bar = window.menuBar()
    file_menu = bar.addMenu("&File")
    file_menu.addAction(a["open"])
    window.recent_menu = file_menu.addMenu("Open &Recent")
    window.recent_menu.aboutToShow.connect(lambda: fill_recent(window))
    fill_recent(window)
    file_menu.addSeparator()
    file_menu.addAction(a["open_plan"])
    file_menu.addAction(a["export_plan"])
    file_menu.addAction(a["screenshot"])
    file_menu.addAction(a["compare"])
    file_menu.addSeparator()
    file_menu.addAction(a["quit"])
    edit = bar.addMenu("&Edit")
    for name in ("undo", "redo", None, "cut_current", "cut_selected", "reset", None, "severity", "mld"):
        edit.addSeparator() if name is None else edit.addAction(a[name])
    view = bar.addMenu("&View")
    for name in ("reset_view", None, "analyze", "highlight_rank", "show_ids", "show_access", "show_truth", None,
                 "manual_mode", "auto_mode"):
        view.addSeparator() if name is None else view.addAction(a[name])
    bar.addMenu("&Help").addAction(a["shortcuts"])


def fill_recent(window: MainWindow) -> None:
    menu = window.recent_menu
    menu.clear()
    recent = window.recent()
    for path in recent:
        menu.addAction(path, partial(window.open_tree, path))
    menu.setEnabled(bool(recent))


def edit_severity(window: MainWindow) -> None:
    from .severity_dialog import SeverityDialog

    dialog = SeverityDialog(window.settings, window)
    if dialog.exec() == QDialog.DialogCode.Accepted:
        window.set_settings(dialog.result_settings())
    dialog.deleteLater()


def edit_mld(window: MainWindow) -> None:
    from .mld_dialog import MldDialog

    dialog = MldDialog(window.settings, window)
    if dialog.exec() == QDialog.DialogCode.Accepted:
        window.set_settings(dialog.result_settings())
    dialog.deleteLater()


def show_shortcuts(window: MainWindow) -> None:
    from .shortcuts_dialog import ShortcutsDialog

    dialog = ShortcutsDialog(window.action.values(), window)
    dialog.exec()
    dialog.deleteLater()


def choose_screenshot(window: MainWindow) -> None:
    path, _ = QFileDialog.getSaveFileName(window, "Save screenshot", "prunevis.png", "Images (*.png *.jpg)")
    if path:
        window.save_screenshot(Path(path))


def choose_export(window: MainWindow) -> None:
    path, _ = QFileDialog.getSaveFileName(window, "Export pruning plan", "pruning-plan.json",
                                          "Pruning plan (*.json *.csv)")
    if path:
        window.export_plan(Path(path))


def choose_truth(window: MainWindow) -> None:
    from . import compare_dialog

    start = window.recent()[0] if window.recent() else str(Path.home())
    choice = compare_dialog.ask_truth_path(window, start)
    if choice is not None:
        window.compare.start(*choice)


def choose_plan(window: MainWindow) -> None:
    path, _ = QFileDialog.getOpenFileName(window, "Open pruning plan", "", "Pruning plan (*.json)")
    if path:
        window.open_plan(Path(path))


def report_error(window: MainWindow, title: str, exc: Exception) -> None:
    message = str(exc) if isinstance(exc, PrunevisError) else f"{type(exc).__name__}: {exc}"
    QMessageBox.critical(window, title, message)
