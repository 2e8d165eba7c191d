"""The pruning session: selection, current branch, cuts with undo/redo, reset, LTR and its band, events.

A session never holds a view: views call its methods and redraw on its events. The window keeps one
session per mode (manual, automatic).
"""

from __future__ import annotations

from collections.abc import Iterable

from ..errors import PruningError
from ..model.tree import Tree
from . import measure as _measure
from .algorithms import Reachable
from .criteria import Criteria, select_by_criteria
from .events import Emitter, SessionEvent
from .settings import Settings
from .severity import Band


class PruningSession:
    """Pruning state of one tree.

    ``selected`` is in the order of adding; the last one added is ``current``. Cut branches leave the
    selection, LTR and the criteria. Each cut operation (one branch or many) is one undo step.
    """

    def __init__(self, tree: Tree, settings: Settings | None = None) -> None:
        self.tree = tree
        self.measures = _measure.measure_tree(tree)
        self._settings = settings or Settings()
        self._ids = tuple(int(i) for i in self.measures.arrays.ids)
        self._known = frozenset(self._ids)
        self._selected: list[int] = []
        self._cut: frozenset[int] = frozenset()
        self._undo: list[frozenset[int]] = []
        self._redo: list[frozenset[int]] = []
        self.events = Emitter()

    # --- state -------------------------------------------------------------------------------------
    @property
    def settings(self) -> Settings:
        return self._settings

    def set_settings(self, settings: Settings) -> None:
        self._settings = settings
        self.events.emit(SessionEvent("settings"))

    @property
    def selected(self) -> tuple[int, ...]:
        return tuple(self._selected)

    @property
    def current(self) -> int | None:
        return self._selected[-1] if self._selected else None

    @property
    def cut(self) -> frozenset[int]:
        return self._cut

    @property
    def visible_ids(self) -> tuple[int, ...]:
        """Ids of the branches not cut, in tree order."""
        return tuple(i for i in self._ids if i not in self._cut)

    @property
    def can_undo(self) -> bool:
        return bool(self._undo)

    @property
    def can_redo(self) -> bool:
        return bool(self._redo)

    def ltr(self) -> float:
        """LTR of the remaining branches (unitless)."""
        return _measure.ltr(self.measures, self._cut)

    def ltr_after(self, branch_ids: Iterable[int]) -> float:
        """LTR if ``branch_ids`` were cut too (nothing changes)."""
        return _measure.ltr(self.measures, self._cut | self._check(branch_ids, allow_cut=True))

    def band(self) -> Band:
        return self._settings.band(self.ltr())

    def branch_measures(self, branch_id: int) -> _measure.BranchMeasures:
        self._check([branch_id], allow_cut=True)
        return self.measures.branches[int(branch_id)]

    def diameter_ranks(self) -> dict[int, int]:
        """Rank of each remaining branch by diameter, 0 for the thickest (ties: smaller id first)."""
        from .algorithms import thickness_order

        return {b: r for r, b in enumerate(thickness_order(self.measures, self._cut))}

    # --- selection ---------------------------------------------------------------------------------
    def _check(self, branch_ids: Iterable[int], allow_cut: bool = False) -> frozenset[int]:
        ids = [int(b) for b in branch_ids]
        unknown = [b for b in ids if b not in self._known]
        if unknown:
            raise PruningError(f"tree {self.tree.name!r} has no branch {', '.join(map(str, unknown))} "
                               f"(known: {', '.join(map(str, self._ids)) or 'none'})")
        if not allow_cut:
            gone = [b for b in ids if b in self._cut]
            if gone:
                raise PruningError(f"branch {', '.join(map(str, gone))} is already cut")
        return frozenset(ids)

    def _set_selected(self, ids: list[int]) -> None:
        if ids != self._selected:
            self._selected = ids
            self.events.emit(SessionEvent("selection", frozenset(ids)))

    def select(self, branch_id: int) -> None:
        """Make ``branch_id`` the only selected (and current) branch."""
        self._check([branch_id])
        self._set_selected([int(branch_id)])

    def toggle(self, branch_id: int) -> None:
        """Add ``branch_id`` to the selection (it becomes current) or take it out."""
        self._check([branch_id])
        b = int(branch_id)
        self._set_selected([s for s in self._selected if s != b] if b in self._selected else self._selected + [b])

    def clear_selection(self) -> None:
        self._set_selected([])

    def set_selection(self, branch_ids: Iterable[int]) -> None:
        """Replace the selection by ``branch_ids`` (in order, duplicates dropped; the last is current)."""
        ids = [int(b) for b in branch_ids]
        self._check(ids)
        self._set_selected(list(dict.fromkeys(ids)))

    def apply_criteria(self, criteria: Criteria, reachable: Reachable | None = None) -> list[int]:
        """Select the remaining branches the criteria pick (thickest first); returns their ids
        (``reachable``: the LTR / MLD rule skips branches the tool cannot reach)."""
        ids = select_by_criteria(self.measures, criteria, self._cut, reachable)
        self.set_selection(ids)
        return ids

    # --- cuts --------------------------------------------------------------------------------------
    def cut_branches(self, branch_ids: Iterable[int]) -> frozenset[int]:
        """Cut ``branch_ids`` as one undo step (already cut ones are skipped); returns the ids cut."""
        ids = self._check(branch_ids, allow_cut=True) - self._cut
        if not ids:
            return frozenset()
        self._cut = self._cut | ids
        self._undo.append(ids)
        self._redo.clear()
        self.events.emit(SessionEvent("cuts", ids))
        self._set_selected([s for s in self._selected if s not in ids])
        return ids

    def cut_current(self) -> frozenset[int]:
        """Cut the current branch (nothing when there is none)."""
        return self.cut_branches([] if self.current is None else [self.current])

    def cut_selected(self) -> frozenset[int]:
        """Cut every selected branch as one step."""
        return self.cut_branches(self._selected)

    def undo(self) -> frozenset[int]:
        """Undo the last cut step; returns the ids restored (empty when there is nothing to undo)."""
        if not self._undo:
            return frozenset()
        ids = self._undo.pop()
        self._redo.append(ids)
        self._cut = self._cut - ids
        self.events.emit(SessionEvent("cuts", ids))
        return ids

    def redo(self) -> frozenset[int]:
        """Redo the last undone cut step; returns the ids cut again."""
        if not self._redo:
            return frozenset()
        ids = self._redo.pop()
        self._undo.append(ids)
        self._cut = self._cut | ids
        self.events.emit(SessionEvent("cuts", ids))
        self._set_selected([s for s in self._selected if s not in ids])
        return ids

    def reset(self) -> None:
        """Back to the tree as loaded: no cuts, no selection, empty undo and redo."""
        self._cut = frozenset()
        self._selected = []
        self._undo.clear()
        self._redo.clear()
        self.events.emit(SessionEvent("reset"))
