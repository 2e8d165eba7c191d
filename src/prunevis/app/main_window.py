"""The main window: the 3D view and photo pane, the branch table, the manual and automatic tabs, menus.

Each mode has its own PruningSession (own selection and cuts) behind a SessionBridge; the view, the table
and the panels redraw on the active session's events.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from PySide6.QtCore import QSettings, Qt, Signal
from PySide6.QtGui import QCloseEvent
from PySide6.QtWidgets import QFileDialog, QMainWindow, QMessageBox, QSplitter, QStackedWidget, QTabWidget, QWidget

from ..errors import PrunevisError
from ..render.state import ViewState
from .access_controller import AccessController
from .auto_panel import AutoPanel
from .branch_info import branch_summary
from .branch_table import BranchTable
from .compare_controller import CompareController
from .compare_info import CompareRows
from .gl_view import TreeGLView
from .loader import TreeLoader
from .manual_panel import ManualPanel
from .menus import build_actions, build_menus, report_error
from .photo_pane import PhotoPane
from .session_bridge import SessionBridge
from .training_panel import install_training

MAX_RECENT = 8


class MainWindow(QMainWindow):
    """The pruning window. ``settings_path``: the engine's settings file (None: the user's config folder);
    the recent-directory list sits in ``window.ini`` beside it."""

    treeLoaded = Signal(object)
    loadFailed = Signal(str)

    def __init__(self, settings_path: Path | None = None, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        from ..pruning.settings import default_settings_path

        self.setWindowTitle("prunevis")
        self.settings_path = Path(settings_path) if settings_path is not None else None
        store = (self.settings_path or default_settings_path()).with_name("window.ini")
        self.qsettings = QSettings(str(store), QSettings.Format.IniFormat)
        self.settings = self._load_settings()
        self.tree: Any = None
        self.hover_id: int | None = None
        self.applied_criteria: Any = None
        self.applied_only_reachable = False
        self.manual = SessionBridge("manual", self)
        self.auto = SessionBridge("automatic", self)
        self.active = self.manual
        self.loader = TreeLoader(self, prepare=TreeGLView.prepare_renderer)
        self.loader.loaded.connect(self._on_loaded)
        self.loader.failed.connect(self._on_load_failed)

        self.actions = build_actions(self)
        self.compare = CompareController(self)  # File > Compare with Ground Truth (app/compare_*.py)
        self.view = TreeGLView(self)
        self.photo = PhotoPane(self)
        self.manual_table = BranchTable(self.manual, self)
        self.auto_table = BranchTable(self.auto, self)
        self.tables = QStackedWidget(self)
        self.tables.addWidget(self.manual_table)
        self.tables.addWidget(self.auto_table)
        bands = self.settings_bands
        self.manual_panel = ManualPanel(self.manual, bands, self.actions, self)
        self.auto_panel = AutoPanel(self.auto, bands, self.actions, lambda: self.settings, self)
        self.tabs = QTabWidget(self)
        self.tabs.addTab(self.manual_panel, "Manual")
        self.tabs.addTab(self.auto_panel, "Automatic")
        self.tabs.currentChanged.connect(self._on_mode_changed)

        top = QSplitter(Qt.Orientation.Horizontal)
        top.addWidget(self.view)
        top.addWidget(self.photo)
        top.setStretchFactor(0, 3)
        top.setStretchFactor(1, 1)
        left = QSplitter(Qt.Orientation.Vertical)
        left.addWidget(top)
        left.addWidget(self.tables)
        left.setStretchFactor(0, 4)
        left.setStretchFactor(1, 1)
        left.setSizes([700, 220])
        main = QSplitter(Qt.Orientation.Horizontal)
        main.addWidget(left)
        main.addWidget(self.tabs)
        main.setStretchFactor(0, 4)
        main.setStretchFactor(1, 1)
        main.setSizes([1000, 400])
        self.setCentralWidget(main)
        build_menus(self)
        self.training = install_training(self)  # Training menu and dock (app/training_*.py)
        self.compare_rows = CompareRows(self.manual_panel.info, self.compare)
        self.compare.changed.connect(self._update_view)
        self.actions["show_truth"].toggled.connect(self._update_view)

        self.view.clicked.connect(self._on_view_clicked)
        self.view.hovered.connect(self._on_hover)
        self.view.cameraChanged.connect(self.photo.set_azimuth)
        for bridge in (self.manual, self.auto):
            bridge.changed.connect(lambda kind, b=bridge: self._on_session_changed(b, kind))
        self.auto_panel.applyRequested.connect(self.apply_criteria)
        self.access = AccessController(self)
        self.actions["show_access"].toggled.connect(lambda *_: self.access.refresh())
        for name in ("analyze", "highlight_rank", "show_ids"):
            self.actions[name].toggled.connect(self._update_view)
        self._update_actions()
        self.statusBar().showMessage("Open a tree directory (File > Open Directory)")

    # ---- settings --------------------------------------------------------------------------------
    def _load_settings(self) -> Any:
        from ..pruning.settings import Settings, load_settings

        if self.settings_path is not None and not self.settings_path.exists():
            return Settings()
        try:
            return load_settings(self.settings_path)
        except PrunevisError as exc:
            QMessageBox.warning(self, "Settings", f"{exc}\nUsing the default settings.")
            return Settings()

    def settings_bands(self) -> Any:
        return self.settings.bands()

    def set_settings(self, settings: Any) -> None:
        """Use and save ``settings`` (engine Settings); both sessions and their panels follow."""
        from ..pruning.settings import save_settings

        self.settings = settings
        try:
            save_settings(settings, self.settings_path)
        except PrunevisError as exc:
            QMessageBox.warning(self, "Settings", str(exc))
        for bridge in (self.manual, self.auto):
            if bridge.session is not None:
                bridge.session.set_settings(settings)  # the session's "settings" event redraws the panels

    # ---- opening trees ---------------------------------------------------------------------------
    def open_tree(self, path: Path | str) -> bool:
        """Start loading ``path`` in the background; ``treeLoaded`` or ``loadFailed`` follows."""
        started = self.loader.start(Path(path))
        self.statusBar().showMessage(f"Loading {path} ..." if started else "Still loading the previous tree")
        return started

    def _on_loaded(self, tree: Any, path: Path, renderer: Any) -> None:
        self.set_tree(tree, renderer)
        self.add_recent(path)
        self.treeLoaded.emit(tree)

    def _on_load_failed(self, message: str, path: Path) -> None:
        self.statusBar().showMessage(f"Could not open {path}")
        QMessageBox.critical(self, "Cannot open tree", message)
        self.loadFailed.emit(message)

    def set_tree(self, tree: Any, renderer: Any = None) -> None:
        """Show ``tree`` with a fresh session per mode (``renderer``: one prepared for it, or None)."""
        from ..pruning.session import PruningSession

        self.tree = tree
        self.hover_id = None
        self.manual.set_session(PruningSession(tree, settings=self.settings))
        self.auto.set_session(PruningSession(tree, settings=self.settings))
        self.view.set_tree(tree, renderer)
        self.photo.set_photos(tree.photos)
        self.photo.set_azimuth(self.view.camera.azimuth_deg)
        self.setWindowTitle(f"prunevis - {tree.name}")
        warn = f" ({len(tree.warnings)} repair(s) on load: {tree.warnings[0]})" if tree.warnings else ""
        self.statusBar().showMessage(f"{tree.name}: {len(tree.branches)} primary branches{warn}")
        self.compare.clear()
        self._update_view()

    def recent(self) -> list[str]:
        value = self.qsettings.value("recent", [])
        items = [value] if isinstance(value, str) else list(value or [])
        return [str(v) for v in items if v]

    def add_recent(self, path: Path) -> None:
        entry = str(Path(path).resolve())
        items = [entry] + [p for p in self.recent() if p != entry]
        self.qsettings.setValue("recent", items[:MAX_RECENT])
        self.qsettings.sync()

    def choose_directory(self) -> None:
        start = self.recent()[0] if self.recent() else str(Path.home())
        path = QFileDialog.getExistingDirectory(self, "Open tree directory", start)
        if path:
            self.open_tree(path)

    # ---- selection, view -------------------------------------------------------------------------
    @property
    def session(self) -> Any:
        return self.active.session

    def _on_mode_changed(self, index: int) -> None:
        self.active = self.manual if index == 0 else self.auto
        self.tables.setCurrentIndex(index)
        self._update_view()
        self._update_actions()
        self.access.refresh()

    def _on_view_clicked(self, branch_id: int | None, toggle: bool) -> None:
        session = self.session
        if session is None:
            return
        if branch_id is None:
            if not toggle:
                session.clear_selection()
        elif toggle:
            session.toggle(branch_id)
        else:
            session.select(branch_id)

    def _on_hover(self, branch_id: int | None) -> None:
        if branch_id == self.hover_id:
            return
        self.hover_id = branch_id
        if branch_id is not None and self.session is not None:
            self.statusBar().showMessage(branch_summary(self.active, branch_id))
        else:
            self.statusBar().clearMessage()
        self._update_view()

    def _on_session_changed(self, bridge: SessionBridge, kind: str) -> None:
        if bridge is self.active:
            self._update_view()
            self._update_actions()
            self.access.refresh()

    def view_state(self) -> ViewState:
        """What the view shows for the active session and the View switches."""
        session = self.session
        switches: dict[str, Any] = {name: self.actions[name].isChecked()
                                    for name in ("analyze", "highlight_rank", "show_ids")}
        switches["overlay"] = self.compare.overlay()
        if session is None:
            return ViewState(**switches)
        if hasattr(self.active, "view_state"):  # the training bridge draws its own review
            return self.active.view_state(hover=self.hover_id, **switches)
        return ViewState(selected=tuple(session.selected), current=session.current, hover=self.hover_id,
                         cut=frozenset(session.cut), **switches)

    def _update_view(self, *_: Any) -> None:
        self.view.set_state(self.view_state())

    def _update_actions(self) -> None:
        session = self.session
        has = session is not None
        a = self.actions
        a["cut_current"].setEnabled(has and session.current is not None)
        a["cut_selected"].setEnabled(has and bool(session.selected))
        a["reset"].setEnabled(has and bool(session.cut or session.selected))
        a["undo"].setEnabled(has and session.can_undo)
        a["redo"].setEnabled(has and session.can_redo)
        for name in ("export_plan", "open_plan", "screenshot", "compare"):
            a[name].setEnabled(has)

    # ---- pruning ---------------------------------------------------------------------------------
    def run_session(self, name: str) -> None:
        """Call the active session's ``name`` (cut_current, cut_selected, reset, undo, redo)."""
        if self.session is None:
            return
        try:
            getattr(self.session, name)()
        except PrunevisError as exc:
            self.statusBar().showMessage(str(exc))

    def apply_criteria(self) -> None:
        """Select on the automatic session what the engine selects for the panel's criteria."""
        session = self.auto.session
        if session is None:
            return
        try:
            criteria = self.auto_panel.criteria()
            only = self.auto_panel.only_reachable.isChecked()
            ids = session.apply_criteria(criteria, self.access.reachable(session) if only else None)
        except PrunevisError as exc:
            self.statusBar().showMessage(str(exc))
            QMessageBox.information(self, "Apply Criteria", str(exc))
            return
        self.applied_criteria = criteria
        self.applied_only_reachable = only
        self.statusBar().showMessage(f"{len(ids)} branch(es) meet the criteria")

    # ---- files -----------------------------------------------------------------------------------
    def view_reset(self) -> None:
        self.view.reset_view()

    def save_screenshot(self, path: Path) -> bool:
        """Write the 3D view's current frame to ``path`` (PNG or JPEG by extension)."""
        ok = self.view.grab_frame().save(str(path))
        if not ok:
            report_error(self, "Save screenshot", PrunevisError(f"{path}: cannot write the image"))
        else:
            self.statusBar().showMessage(f"Saved {path}")
        return ok

    def export_plan(self, path: Path) -> bool:
        """Write the active session's cuts (with none: its selection) as the engine's plan (JSON or CSV)."""
        from ..pruning.plan import make_plan, write_plan

        session = self.session
        if session is None:
            return False
        chosen = set(session.cut) or set(session.selected)
        order = sorted(chosen, key=lambda b: (-session.measures.branches[b].diameter, b))
        rule = None
        if self.active is self.auto and self.applied_criteria is not None:
            rule = {"kind": "criteria", **self.applied_criteria.to_dict()}
            if self.applied_only_reachable:
                rule["only_reachable"] = True
        try:
            if self.access.on or (rule or {}).get("only_reachable"):
                plan = self.access.plan(session, order, rule)
            else:
                plan = make_plan(session.tree, order, measures=session.measures, rule=rule, settings=self.settings)
            write_plan(plan, Path(path))
        except (PrunevisError, OSError) as exc:
            report_error(self, "Export pruning plan", exc)
            return False
        self.statusBar().showMessage(f"Wrote {path}: {len(order)} cut(s), LTR after {plan.ltr_after:.2f}")
        return True

    def open_plan(self, path: Path) -> bool:
        """Apply the cuts of a plan file to the active session."""
        from ..pruning.plan import apply_plan, read_plan

        if self.session is None:
            return False
        try:
            apply_plan(self.session, read_plan(Path(path)))
        except (PrunevisError, OSError) as exc:
            report_error(self, "Open pruning plan", exc)
            return False
        self.statusBar().showMessage(f"Applied {path}")
        return True

    def closeEvent(self, event: QCloseEvent) -> None:
        self.loader.wait()
        self.compare.wait()
        super().closeEvent(event)
