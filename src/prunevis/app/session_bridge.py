"""One pruning mode's session, seen from Qt: forwards the engine's session events as a Qt signal.

Each mode (manual, automatic) owns a bridge; panels connect to the bridge once and read the session it
holds. When a new tree opens the bridge gets a new session; events from the previous one are ignored.
"""

from __future__ import annotations

from typing import Any

from PySide6.QtCore import QObject, Signal


class SessionBridge(QObject):
    """Holds ``session`` (a PruningSession or None) and emits ``changed(kind)`` on its events.

    ``kind`` is the engine's event kind ("selection", "cuts", "reset") or "session" when a new session
    (new tree, new settings) is installed.
    """

    changed = Signal(str)

    def __init__(self, name: str, parent: QObject | None = None) -> None:
        super().__init__(parent)
        self.name = name
        self.session: Any = None

    def set_session(self, session: Any) -> None:
        self.session = session
        if session is not None:
            session.events.connect(lambda event, s=session: self._forward(s, event))
        self.changed.emit("session")

    def _forward(self, source: Any, event: Any) -> None:
        if source is self.session:
            self.changed.emit(str(getattr(event, "kind", event)))

    @property
    def tree(self) -> Any:
        return None if self.session is None else self.session.tree

    def measure(self, branch_id: int) -> Any:
        """The engine's BranchMeasures of ``branch_id`` (diameter m, angle rad, ratio, ...)."""
        return self.session.measures.branches[branch_id]
