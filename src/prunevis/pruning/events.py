"""A tiny event emitter (napari-style): views connect callbacks; ``blocker()`` silences echoes."""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Generic, TypeVar


@dataclass(frozen=True)
class SessionEvent:
    """What changed in a session: ``kind`` is "selection", "cuts", "reset" or "settings";
    ``ids`` the branch ids concerned (cut or uncut ones for "cuts", the new selection for "selection")."""

    kind: str
    ids: frozenset[int] = field(default_factory=frozenset)


E = TypeVar("E")


class EventEmitter(Generic[E]):
    """Calls each connected callback with the event (of type ``E``), in connection order, unless blocked."""

    def __init__(self) -> None:
        self._callbacks: list[Callable[[E], object]] = []
        self._blocked = 0

    def connect(self, callback: Callable[[E], object]) -> Callable[[E], object]:
        """Add ``callback`` (once); returns it so that it can be used as a decorator."""
        if callback not in self._callbacks:
            self._callbacks.append(callback)
        return callback

    def disconnect(self, callback: Callable[[E], object] | None = None) -> None:
        """Remove ``callback`` (all callbacks when None); unknown callbacks are ignored."""
        if callback is None:
            self._callbacks.clear()
        elif callback in self._callbacks:
            self._callbacks.remove(callback)

    @property
    def blocked(self) -> bool:
        return self._blocked > 0

    def emit(self, event: E) -> None:
        if self._blocked:
            return
        for callback in list(self._callbacks):
            callback(event)

    @contextlib.contextmanager
    def blocker(self) -> Iterator[None]:
        """Within the block no event is delivered (nestable)."""
        self._blocked += 1
        try:
            yield
        finally:
            self._blocked -= 1


class Emitter(EventEmitter[SessionEvent]):
    """A session's emitter: its events are ``SessionEvent``s."""
