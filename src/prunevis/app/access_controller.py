"""Tool access in the window: View > Tool Access marks every selected (else cut) branch by its access and
draws the current cut's tool; the Automatic tab's Only reachable switch; Export with the access check.

The access table of a tree (every branch, 256 directions) is computed once per tree and kept; the marks
are the engine's plan (``prunevis.access.plan_with_access``), never a second rule here.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from PySide6.QtCore import QObject, Qt
from PySide6.QtWidgets import QApplication

from ..errors import PrunevisError

if TYPE_CHECKING:
    from ..geometry.access import AccessTable
    from ..pruning.algorithms import Reachable
    from ..pruning.plan import Plan
    from .main_window import MainWindow
    from .window_model import Session


class AccessController(QObject):
    """Holds the access tables by tree and pushes marks to the view while the action is checked."""

    def __init__(self, window: MainWindow) -> None:
        super().__init__(window)
        self.window = window
        self._tables: dict[int, AccessTable] = {}

    @property
    def on(self) -> bool:
        return bool(self.window.action["show_access"].isChecked())

    def table(self, session: Session) -> AccessTable:
        """The access table over every branch of ``session``'s tree (computed on first use)."""
        from ..access import access_table, settings_tool

        key = id(session.tree)
        if key not in self._tables:
            QApplication.setOverrideCursor(Qt.CursorShape.WaitCursor)
            try:
                settings = self.window.settings
                self._tables = {key: access_table(session.tree, session.tree.branch_ids, settings_tool(settings),
                                                  measures=session.measures,
                                                  cut_distance_m=settings.cut_distance_m)}
            finally:
                QApplication.restoreOverrideCursor()
        return self._tables[key]

    def reachable(self, session: Session) -> Reachable:
        """The engine's reachability rule for the LTR / MLD criteria of ``session``."""
        return self.table(session).reachable

    def plan(self, session: Session, order: list[int], rule: dict | None) -> Plan:
        """The plan of ``order`` with every cut checked and in cutting order (the session's other cuts gone)."""
        from ..access import plan_with_access, settings_tool

        base = sorted(set(session.cut) - set(order))
        return plan_with_access(session.tree, order, settings_tool(self.window.settings), measures=session.measures,
                                table=self.table(session), base_cut_ids=base, rule=rule,
                                settings=self.window.settings)

    def refresh(self) -> None:
        """Marks for the active session's selection (else its cuts), or none when the action is off."""
        view, session = self.window.view, self.window.session
        marks = None
        if self.on and session is not None:
            ids = list(session.selected) or sorted(session.cut)
            if ids:
                try:
                    plan = self.plan(session, ids, None)
                    marks = (plan.cuts, plan.tool, session.current)
                except PrunevisError as exc:
                    self.window.statusBar().showMessage(str(exc))
        view.access_marks = marks
        view.update()
