"""The main window: the 3D view and photo pane, the branch table, the manual and automatic tabs, menus.

The window's state lives in a Qt-free ``WindowModel`` (app/window_model.py): each mode's PruningSession, the
mode, the hover, the View switches, the overlay and the applied criteria. The widgets show the model and
change it; the view, the tables and the panels redraw on its events (through one SessionBridge per mode).
"""

from __future__ import annotations

from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING

from PySide6.QtCore import QSettings, QSignalBlocker, Qt, Signal
from PySide6.QtGui import QAction, QCloseEvent
from PySide6.QtWidgets import (
    QFileDialog,
    QMainWindow,
    QMenu,
    QMessageBox,
    QSplitter,
    QStackedWidget,
    QTabWidget,
    QWidget,
)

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
from .window_model import MODES, PRUNING_MODES, SWITCHES, Session, WindowEvent, WindowModel

if TYPE_CHECKING:
    from ..model import Tree
    from ..pruning.algorithms import Reachable
    from ..pruning.criteria import Criteria
    from ..pruning.settings import Settings
    from ..pruning.severity import Band
    from ..render.renderer import TreeRenderer

MAX_RECENT = 8


class MainWindow(QMainWindow):
    """The pruning window. ``settings_path``: the engine's settings file (None: the user's config folder);
    the recent-directory list sits in ``window.ini`` beside it."""

    treeLoaded = Signal(object)
    loadFailed = Signal(str)
    recent_menu: QMenu  # File > Open Recent, made by build_menus

    def __init__(self, settings_path: Path | None = None, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        from ..pruning.settings import default_settings_path

        self.setWindowTitle("prunevis")
        self.settings_path = Path(settings_path) if settings_path is not None else None
        store = (self.settings_path or default_settings_path()).with_name("window.ini")
        self.qsettings = QSettings(str(store), QSettings.Format.IniFormat)
        self.settings = self._load_settings()
        self.tree: Tree | None = None
        self.model = WindowModel()
        self.bridges = {mode: SessionBridge(self.model, mode, self) for mode in MODES}
        self.manual, self.auto = self.bridges["manual"], self.bridges["automatic"]
        self.loader = TreeLoader(self, prepare=TreeGLView.prepare_renderer)
        self.loader.loaded.connect(self._on_loaded)
        self.loader.failed.connect(self._on_load_failed)

        self.action: dict[str, QAction] = build_actions(self)  # by name: "open", "undo", "show_ids", ...
        self.compare = CompareController(self)  # File > Compare with Ground Truth (app/compare_*.py)
        self.view = TreeGLView(self)
        self.photo = PhotoPane(self)
        self.tables = QStackedWidget(self)  # one page per mode, in MODES order
        self.manual_table, self.auto_table, self.training_table = (BranchTable(self.bridges[m], self) for m in MODES)
        for table in (self.manual_table, self.auto_table, self.training_table):
            self.tables.addWidget(table)
        bands = self.settings_bands
        self.manual_panel = ManualPanel(self.manual, bands, self.action, self)
        self.auto_panel = AutoPanel(self.auto, bands, self.action, lambda: self.settings, self)
        self.tabs = QTabWidget(self)  # one tab per pruning mode, in PRUNING_MODES order
        self.tabs.addTab(self.manual_panel, "Manual")
        self.tabs.addTab(self.auto_panel, "Automatic")
        self.tabs.currentChanged.connect(lambda index: self.model.set_mode(PRUNING_MODES[index]))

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

        for name in SWITCHES:  # the model holds the switches; the actions (and check boxes) show them
            self.action[name].toggled.connect(partial(self.model.set_switch, name))
        self.model.events.connect(self._on_model_event)
        self.view.clicked.connect(self._on_view_clicked)
        self.view.hovered.connect(self.model.set_hover)
        self.view.cameraChanged.connect(self.photo.set_azimuth)
        self.auto_panel.applyRequested.connect(self.apply_criteria)
        self.access = AccessController(self)  # View > Tool Access, Only reachable (app/access_controller.py)
        self.action["show_access"].toggled.connect(lambda *_: self.access.refresh())
        self._update_actions()
        self.statusBar().showMessage("Open a tree directory (File > Open Directory)")

    # ---- settings --------------------------------------------------------------------------------
    def _load_settings(self) -> Settings:
        from ..pruning.settings import Settings, load_settings

        if self.settings_path is not None and not self.settings_path.exists():
            return Settings()
        try:
            return load_settings(self.settings_path)
        except PrunevisError as exc:
            QMessageBox.warning(self, "Settings", f"{exc}\nUsing the default settings.")
            return Settings()

    def settings_bands(self) -> tuple[Band, Band, Band]:
        return self.settings.bands()

    def set_settings(self, settings: Settings) -> None:
        """Use and save ``settings`` (engine Settings); both sessions and their panels follow."""
        from ..pruning.settings import save_settings

        self.settings = settings
        try:
            save_settings(settings, self.settings_path)
        except PrunevisError as exc:
            QMessageBox.warning(self, "Settings", str(exc))
        for mode in PRUNING_MODES:
            session = self.model.session_of(mode)
            if session is not None:
                session.set_settings(settings)  # the session's "settings" event redraws the panels

    # ---- opening trees ---------------------------------------------------------------------------
    def open_tree(self, path: Path | str) -> bool:
        """Start loading ``path`` in the background; ``treeLoaded`` or ``loadFailed`` follows."""
        started = self.loader.start(Path(path))
        self.statusBar().showMessage(f"Loading {path} ..." if started else "Still loading the previous tree")
        return started

    def _on_loaded(self, tree: Tree, path: Path, renderer: TreeRenderer | None) -> None:
        self.set_tree(tree, renderer)
        self.add_recent(path)
        self.treeLoaded.emit(tree)

    def _on_load_failed(self, message: str, path: Path) -> None:
        self.statusBar().showMessage(f"Could not open {path}")
        QMessageBox.critical(self, "Cannot open tree", message)
        self.loadFailed.emit(message)

    def set_tree(self, tree: Tree, renderer: TreeRenderer | None = None) -> None:
        """Show ``tree`` with a fresh session per pruning mode (``renderer``: one prepared for it, or None)."""
        from ..pruning.session import PruningSession

        self.tree = tree
        for mode in PRUNING_MODES:
            self.model.set_session(mode, PruningSession(tree, settings=self.settings))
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
        items = [value] if isinstance(value, str) else list(value) if isinstance(value, (list, tuple)) else []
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

    # ---- the model's state, shown ---------------------------------------------------------------
    @property
    def session(self) -> Session | None:
        return self.model.session

    @property
    def active(self) -> SessionBridge:
        """The bridge of the active mode."""
        return self.bridges[self.model.mode]

    @property
    def hover_id(self) -> int | None:
        return self.model.hover

    @property
    def applied_criteria(self) -> Criteria | None:
        return self.model.applied_criteria

    def _on_model_event(self, event: WindowEvent) -> None:
        kind, model = event.kind, self.model
        if kind == "mode":
            training = model.mode == "training"
            self.tables.setCurrentIndex(MODES.index(model.mode))
            self.tabs.setVisible(not training)
            if not training:
                with QSignalBlocker(self.tabs):
                    self.tabs.setCurrentIndex(PRUNING_MODES.index(model.mode))
            for name in ("manual_mode", "auto_mode"):
                self.action[name].setEnabled(not training)
        elif kind == "switch":
            self.action[event.detail].setChecked(model.switch(event.detail))
        elif kind == "hover":
            if model.hover is not None:
                self.statusBar().showMessage(branch_summary(self.active, model.hover))
            else:
                self.statusBar().clearMessage()
        elif kind == "message":
            self.statusBar().showMessage(event.detail)
        elif kind == "session" and event.mode != model.mode:
            return
        if kind in ("mode", "session", "review"):
            self._update_actions()
            self.access.refresh()
        self._update_view()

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

    def view_state(self) -> ViewState:
        """What the view shows: the model's view state."""
        return self.model.view_state()

    def _update_view(self, *_: object) -> None:
        self.view.set_state(self.model.view_state())

    def _update_actions(self) -> None:
        session = self.session
        a = self.action
        a["cut_current"].setEnabled(session is not None and session.current is not None)
        a["cut_selected"].setEnabled(session is not None and bool(session.selected))
        a["reset"].setEnabled(session is not None and bool(session.cut or session.selected))
        a["undo"].setEnabled(session is not None and session.can_undo)
        a["redo"].setEnabled(session is not None and session.can_redo)
        for name in ("export_plan", "open_plan", "screenshot", "compare"):
            a[name].setEnabled(session is not None)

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
        session = self.model.session_of("automatic")
        if session is None:
            return
        criteria = self.auto_panel.criteria()
        if self.auto_panel.only_reachable.isChecked():  # once the access table is built (on the worker)
            try:
                self.access.when_ready(session, lambda table: self._apply_criteria(criteria, table.reachable))
            except PrunevisError as exc:  # the settings' tool
                self.statusBar().showMessage(str(exc))
        else:
            self._apply_criteria(criteria, None)

    def _apply_criteria(self, criteria: Criteria, reachable: Reachable | None) -> None:
        try:
            ids = self.model.apply_criteria(criteria, reachable)
        except PrunevisError as exc:
            self.statusBar().showMessage(str(exc))
            QMessageBox.information(self, "Apply Criteria", str(exc))
            return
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
        rule = self.model.plan_rule(chosen)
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
        from ..pruning.session import PruningSession

        session = self.session
        if session is None:
            return False
        if not isinstance(session, PruningSession):  # a checked training tree: nothing changes it
            self.statusBar().showMessage("The checked training tree keeps its cuts; no plan is applied")
            return False
        try:
            apply_plan(session, read_plan(Path(path)))
        except (PrunevisError, OSError) as exc:
            report_error(self, "Open pruning plan", exc)
            return False
        self.statusBar().showMessage(f"Applied {path}")
        return True

    def closeEvent(self, event: QCloseEvent) -> None:
        self.loader.wait()
        self.compare.wait()
        self.access.wait()
        super().closeEvent(event)
