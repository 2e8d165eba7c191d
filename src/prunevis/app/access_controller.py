"""Tool access in the window: View > Tool Access marks every selected (else cut) branch by its access and
draws the current cut's tool; the Automatic tab's Only reachable switch; Export with the access check.

The access table of the open tree (every branch, 256 directions) is computed once per tree, tool and cut
distance, on a worker thread (no dialog: the window stays usable), with the bounds the cutting order of
every branch needs worked out there too (later queries refine little on the main thread), while the
window model's ``access`` reads "checking"; the marks follow when it is ready. The marks are the engine's plan
(``prunevis.access.plan_with_access``), never a second rule here.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial
from typing import TYPE_CHECKING

from PySide6.QtCore import QObject, Qt
from PySide6.QtWidgets import QApplication

from ..errors import PrunevisError
from .worker import Worker

if TYPE_CHECKING:
    from ..geometry.access import AccessTable
    from ..pruning.plan import Plan
    from .main_window import MainWindow
    from .window_model import Session

Key = tuple[int, float, float, float | None]  # id of the tree, tool radius, standoff (m), cut distance (m)


class AccessController(QObject):
    """Holds the open tree's access table, builds it on a worker and pushes marks to the view while the
    action is checked."""

    def __init__(self, window: MainWindow, delay_ms: int = 400) -> None:
        super().__init__(window)
        self.window = window
        self.worker = Worker(window, delay_ms)
        self.worker.done.connect(self._finish)
        self.worker.failed.connect(self._failed)
        self._key: Key | None = None
        self._table: AccessTable | None = None
        self._waiting: list[tuple[Key, Callable[[AccessTable], None]]] = []

    @property
    def on(self) -> bool:
        return bool(self.window.action["show_access"].isChecked())

    @property
    def busy(self) -> bool:
        return self.worker.busy

    def _key_of(self, session: Session) -> Key:
        from ..access import settings_tool

        settings = self.window.settings
        tool = settings_tool(settings)
        return id(session.tree), tool.radius_m, tool.standoff_m, settings.cut_distance_m

    def ready_table(self, session: Session) -> AccessTable | None:
        """The table of ``session``'s tree with the current settings, if it is built (else None)."""
        return self._table if self._key == self._key_of(session) else None

    def _job(self, session: Session) -> Callable[[], AccessTable]:
        from ..access import settings_tool, settled_access_table

        settings = self.window.settings
        return partial(settled_access_table, session.tree, session.tree.branch_ids, settings_tool(settings),
                       measures=session.measures, cut_distance_m=settings.cut_distance_m)

    def when_ready(self, session: Session, then: Callable[[AccessTable], None]) -> None:
        """Call ``then(table)`` now if the table is built, else once the worker has built it."""
        table = self.ready_table(session)
        if table is not None:
            then(table)
            return
        self._waiting.append((self._key_of(session), then))
        self._start(session)

    def _start(self, session: Session) -> None:
        if self.worker.busy:  # the running job ends in _finish, which starts what is still wanted
            return
        key = self._key_of(session)
        self.worker.start(self._job(session), "Checking tool access ...", "Tool Access", key,
                          bug=lambda exc: f"cannot check tool access: {type(exc).__name__}: {exc}", dialog=False)
        self.window.model.set_access("checking", f"Checking tool access of {session.tree.name} ...")

    def _finish(self, table: AccessTable, key: Key) -> None:
        session = self.window.session
        current = None if session is None else self._key_of(session)
        if key == current:
            self._key, self._table = key, table
            self.window.model.set_access("ready", "Tool access checked")
        else:
            self.window.model.set_access("none")
        waiting, self._waiting = self._waiting, []
        for want, then in waiting:
            if want == key == current:
                then(table)
            elif session is not None and want == current:
                self._waiting.append((want, then))  # asked for the open tree after this job began
        if self._waiting and session is not None:
            self._start(session)
        self.refresh()

    def _failed(self, message: str, key: Key) -> None:
        self._waiting = []
        self.window.model.set_access("failed", message)

    def table(self, session: Session) -> AccessTable:
        """The table, now: the built one, else the running job's (waited for), else built here."""
        if self.ready_table(session) is None and self.worker.busy:
            self.worker.wait()
            QApplication.processEvents()  # delivers the job's result (_finish)
        table = self.ready_table(session)
        if table is None:
            QApplication.setOverrideCursor(Qt.CursorShape.WaitCursor)
            try:
                table = self._job(session)()
            finally:
                QApplication.restoreOverrideCursor()
            self._key, self._table = self._key_of(session), table
            self.window.model.set_access("ready")
        return table

    def plan(self, session: Session, order: list[int], rule: dict | None, table: AccessTable | None = None) -> Plan:
        """The plan of ``order`` with every cut checked and in cutting order (the session's other cuts gone)."""
        from ..access import plan_with_access, settings_tool

        base = sorted(set(session.cut) - set(order))
        return plan_with_access(session.tree, order, settings_tool(self.window.settings), measures=session.measures,
                                table=table or self.table(session), base_cut_ids=base, rule=rule,
                                settings=self.window.settings)

    def refresh(self) -> None:
        """Marks for the active session's selection (else its cuts), or none when the action is off; while
        the table is being built, none (they follow when it is ready)."""
        view, session = self.window.view, self.window.session
        marks = None
        if self.on and session is not None:
            ids = list(session.selected) or sorted(session.cut)
            try:
                table = self.ready_table(session)
                if table is None:
                    self._start(session)
                elif ids:
                    plan = self.plan(session, ids, None, table)
                    marks = (plan.cuts, plan.tool, session.current)
            except PrunevisError as exc:
                self.window.statusBar().showMessage(str(exc))
        view.access_marks = marks
        view.update()

    def wait(self) -> None:
        self.worker.wait()
