"""A checked training session: reads like the PruningSession it froze, and nothing changes it any more.

After "Check my pruning" the window shows this stand-in instead of the live session, so clicks, cut
shortcuts, undo and reset leave the scored cuts as they were while the review is on screen.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

from ..pruning.events import Emitter
from ..pruning.severity import Band
from .score import TrainingScore


class CheckedSession:
    """Read-only view of ``session`` after it was scored as ``result``: no selection, no undo or redo;
    ``select``/``toggle``/``cut_*``/``undo``/``redo``/``reset`` do nothing (cut operations return no ids)."""

    def __init__(self, session: Any, result: TrainingScore) -> None:
        self._session = session
        self.result = result
        self.tree = session.tree
        self.measures = session.measures
        self.settings = session.settings
        self.cut = frozenset(session.cut)
        self.events = Emitter()  # never emits: nothing changes
        self._ltr = float(session.ltr())
        self._band = session.band()

    selected: tuple[int, ...] = ()
    current = None
    can_undo = False
    can_redo = False
    checked = True

    @property
    def visible_ids(self) -> tuple[int, ...]:
        return tuple(i for i in self._session.visible_ids)

    def ltr(self) -> float:
        return self._ltr

    def band(self) -> Band:
        return self._band

    def ltr_after(self, branch_ids: Iterable[int]) -> float:
        return float(self._session.ltr_after(branch_ids))

    def branch_measures(self, branch_id: int) -> Any:
        return self._session.branch_measures(branch_id)

    def diameter_ranks(self) -> dict[int, int]:
        return self._session.diameter_ranks()

    def set_settings(self, settings: Any) -> None:
        """The scored session keeps the settings it was scored with."""

    def select(self, branch_id: int) -> None:
        """Nothing to select on a checked tree."""

    toggle = select

    def clear_selection(self) -> None:
        """Nothing is selected on a checked tree."""

    def set_selection(self, branch_ids: Iterable[int]) -> None:
        """Nothing to select on a checked tree."""

    def cut_branches(self, branch_ids: Iterable[int]) -> frozenset[int]:
        return frozenset()

    def cut_current(self) -> frozenset[int]:
        return frozenset()

    def cut_selected(self) -> frozenset[int]:
        return frozenset()

    def undo(self) -> frozenset[int]:
        return frozenset()

    def redo(self) -> frozenset[int]:
        return frozenset()

    def reset(self) -> None:
        """The scored cuts stay."""
