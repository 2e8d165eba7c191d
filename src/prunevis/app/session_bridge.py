"""One mode's session, seen from Qt: forwards the window model's events for that mode as a Qt signal.

Each mode (manual, automatic, training) has a bridge over its slot in the ``WindowModel``; panels connect to
the bridge once and read the session it shows. When a new tree opens the model gets a new session and the
bridge says so with ``changed("session")``; events from the previous session are ignored.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from PySide6.QtCore import QObject, Signal

from ..pruning.measure import BranchMeasures
from .window_model import Session, WindowEvent, WindowModel

if TYPE_CHECKING:
    from ..model import Tree


class SessionBridge(QObject):
    """Shows ``model``'s session of mode ``name`` and emits ``changed(kind)`` on its events.

    ``kind`` is the engine's event kind ("selection", "cuts", "reset", "settings") or "session" when a new
    session (new tree, a checked training tree) is installed.
    """

    changed = Signal(str)

    def __init__(self, model: WindowModel, name: str, parent: QObject | None = None) -> None:
        super().__init__(parent)
        self.model = model
        self.name = name
        model.session_of(name)  # an unknown mode fails here
        model.events.connect(self._forward)

    @property
    def session(self) -> Session | None:
        return self.model.session_of(self.name)

    def set_session(self, session: Session | None) -> None:
        self.model.set_session(self.name, session)

    def _forward(self, event: WindowEvent) -> None:
        if event.kind == "session" and event.mode == self.name:
            self.changed.emit(event.detail)

    @property
    def tree(self) -> Tree | None:
        session = self.session
        return None if session is None else session.tree

    def measure(self, branch_id: int) -> BranchMeasures:
        """The engine's BranchMeasures of ``branch_id`` (diameter m, angle rad, ratio, ...)."""
        session = self.session
        if session is None:
            raise LookupError(f"no tree is open in {self.name} mode")
        return session.measures.branches[branch_id]
