"""The window's state without Qt (as napari's ViewerModel): mode, sessions, hover, View switches, the ground
truth overlay, the applied criteria and the training review; ``view_state()`` is what the renderer draws.

The widgets only show this model and change it: ``MainWindow``, the panels and the training controller call
its setters and redraw on its ``events`` (``WindowEvent``). It subscribes to each session's own events and
passes them on as ``WindowEvent("session", mode, kind)``, so one connection sees everything.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from functools import partial
from typing import TYPE_CHECKING, Protocol

from ..pruning.events import EventEmitter, SessionEvent
from ..render.state import ViewState

if TYPE_CHECKING:
    from ..model import Tree
    from ..pruning.algorithms import Reachable
    from ..pruning.criteria import Criteria
    from ..pruning.events import Emitter
    from ..pruning.measure import TreeMeasures
    from ..pruning.settings import Settings
    from ..pruning.severity import Band
    from .comparison import Comparison

MODES = ("manual", "automatic", "training")
PRUNING_MODES = MODES[:2]
SWITCHES = ("analyze", "highlight_rank", "show_ids", "show_truth")
ACCESS_STATES = ("none", "checking", "ready", "failed")


class Session(Protocol):
    """What the window asks of a session: the engine's ``PruningSession`` and the scored, read-only
    ``CheckedSession`` of training both are one."""

    @property
    def tree(self) -> Tree: ...
    @property
    def measures(self) -> TreeMeasures: ...
    @property
    def settings(self) -> Settings: ...
    @property
    def events(self) -> Emitter: ...
    @property
    def selected(self) -> tuple[int, ...]: ...
    @property
    def current(self) -> int | None: ...
    @property
    def cut(self) -> frozenset[int]: ...
    @property
    def can_undo(self) -> bool: ...
    @property
    def can_redo(self) -> bool: ...

    def ltr(self) -> float: ...
    def band(self) -> Band: ...
    def select(self, branch_id: int) -> None: ...
    def toggle(self, branch_id: int) -> None: ...
    def clear_selection(self) -> None: ...
    def set_selection(self, branch_ids: Iterable[int]) -> None: ...
    def set_settings(self, settings: Settings) -> None: ...
    def cut_current(self) -> frozenset[int]: ...
    def cut_selected(self) -> frozenset[int]: ...
    def undo(self) -> frozenset[int]: ...
    def redo(self) -> frozenset[int]: ...
    def reset(self) -> None: ...


class Review(Protocol):
    """A scored training tree as the view shows it: the trainee's cuts and the reference's (branch ids)."""

    @property
    def trainee(self) -> Iterable[int]: ...
    @property
    def reference(self) -> Iterable[int]: ...


@dataclass(frozen=True)
class WindowEvent:
    """What changed: ``kind`` is "mode", "session" (``mode``'s session, or one of its events: ``detail`` is
    the engine's kind, "session" for a new session), "hover", "switch" (``detail``: the switch's name),
    "overlay", "comparison", "criteria", "review", "access" (``detail``: the new state) or "message"
    (``detail``: the text for the status bar)."""

    kind: str
    mode: str = ""
    detail: str = ""


@dataclass(frozen=True)
class AppliedCriteria:
    """The criteria last applied on the automatic session and the branch ids they selected."""

    criteria: Criteria
    ids: frozenset[int]
    only_reachable: bool = False


class WindowModel:
    """The pruning window's state; see the module docstring. Modes: "manual", "automatic", "training"."""

    def __init__(self) -> None:
        self.events: EventEmitter[WindowEvent] = EventEmitter()
        self._sessions: dict[str, Session | None] = dict.fromkeys(MODES)
        self._mode = "manual"
        self._pruning_mode = "manual"  # the mode to go back to when training ends
        self._hover: int | None = None
        self._switches = dict.fromkeys(SWITCHES, False)
        self._truth: Tree | None = None
        self._comparison: Comparison | None = None
        self._applied: AppliedCriteria | None = None
        self._review: Review | None = None
        self._frame_fit: tuple[Tree, dict | None] | None = None
        self._access = "none"

    # ---- mode and sessions ------------------------------------------------------------------------
    @property
    def mode(self) -> str:
        return self._mode

    @property
    def session(self) -> Session | None:
        """The active mode's session (None before a tree is open)."""
        return self._sessions[self._mode]

    def session_of(self, mode: str) -> Session | None:
        return self._sessions[_known(mode)]

    @property
    def tree(self) -> Tree | None:
        session = self.session
        return None if session is None else session.tree

    def set_mode(self, mode: str) -> None:
        """Make ``mode`` active; a pruning mode also becomes the one training returns to."""
        mode = _known(mode)
        if mode in PRUNING_MODES:
            self._pruning_mode = mode
        if mode != self._mode:
            self._mode = mode
            self._hover = None
            self.events.emit(WindowEvent("mode", mode))

    def leave_training(self) -> None:
        """Back to the pruning mode that was active before training; the training session goes."""
        self.set_session("training", None)
        self.set_mode(self._pruning_mode)

    @property
    def pruning_mode(self) -> str:
        """The manual or automatic mode (the active one, or the one training returns to)."""
        return self._pruning_mode

    def set_session(self, mode: str, session: Session | None, review: Review | None = None) -> None:
        """Install ``session`` (None: none) for ``mode``; events of the one it replaces are ignored from now.
        ``review``: the scored result the training view outlines (training only)."""
        mode = _known(mode)
        self._sessions[mode] = session
        if session is not None:
            session.events.connect(partial(self._forward, mode, session))
        if mode == self._mode:
            self._hover = None
        if mode == "automatic":
            self._set_applied(None)
        if mode == "training" or review is not None:
            self._review = review
        self.events.emit(WindowEvent("session", mode, "session"))

    def _forward(self, mode: str, source: Session, event: SessionEvent) -> None:
        if self._sessions[mode] is not source:
            return
        if self._hover is not None and mode == self._mode and self._hover in self._hidden():
            self._hover = None  # a cut branch is no longer drawn, so nothing is under the mouse
            self.events.emit(WindowEvent("hover", mode))
        if mode == "automatic":
            self._check_applied(source, event)
        self.events.emit(WindowEvent("session", mode, event.kind))

    # ---- hover, switches, overlay ----------------------------------------------------------------
    @property
    def hover(self) -> int | None:
        return self._hover

    def set_hover(self, branch_id: int | None) -> None:
        """The branch under the mouse (None: none); a cut branch counts as none."""
        if branch_id is not None and (self.session is None or branch_id in self._hidden()):
            branch_id = None
        if branch_id != self._hover:
            self._hover = branch_id
            self.events.emit(WindowEvent("hover", self._mode))

    def switch(self, name: str) -> bool:
        return self._switches[name]

    def set_switch(self, name: str, on: bool) -> None:
        """A View switch: "analyze", "highlight_rank", "show_ids" or "show_truth"."""
        if name not in self._switches:
            raise KeyError(f"unknown view switch {name!r} (known: {', '.join(SWITCHES)})")
        if self._switches[name] != bool(on):
            self._switches[name] = bool(on)
            self.events.emit(WindowEvent("switch", self._mode, name))

    def frame_fit_of(self, tree: Tree | None) -> dict | None:
        """How well ``tree`` explains the RGB-D frame it was made from: silhouette IoU, mask covered, median
        depth error (``recon.frame_fit.recorded_frame_fit``, from the reconstruction.json or stereo_report.json
        beside it); None for a tree from no frame. Read once per tree."""
        from ..recon.frame_fit import recorded_frame_fit

        if tree is None:
            return None
        if self._frame_fit is None or self._frame_fit[0] is not tree:
            folder = tree.path if tree.path is not None and tree.path.is_dir() else None
            self._frame_fit = (tree, recorded_frame_fit(folder))
        return self._frame_fit[1]

    @property
    def truth(self) -> Tree | None:
        """The compared ground-truth tree the overlay draws (None: none, or a caliper sheet)."""
        return self._truth

    def set_truth(self, tree: Tree | None) -> None:
        """Install the truth tree to draw; "Show Ground Truth" follows (on when there is one)."""
        self._truth = tree
        self.events.emit(WindowEvent("overlay", self._mode))
        self.set_switch("show_truth", tree is not None)

    @property
    def comparison(self) -> Comparison | None:
        """The open tree against its references (File > Compare with Ground Truth...), or None."""
        return self._comparison

    def set_comparison(self, comparison: Comparison | None) -> None:
        """Install a comparison (None: forget it); the ghost becomes its first reference tree."""
        self._comparison = comparison
        self.events.emit(WindowEvent("comparison", self._mode))
        self.set_truth(None if comparison is None else comparison.ghost)

    @property
    def overlay(self) -> Tree | None:
        """The tree drawn as a ghost over the open one: the truth while "show_truth" is on."""
        return self._truth if self._switches["show_truth"] else None

    # ---- applied criteria -------------------------------------------------------------------------
    @property
    def applied_criteria(self) -> Criteria | None:
        """The criteria whose selection the automatic session still shows (or cut), else None."""
        return None if self._applied is None else self._applied.criteria

    def apply_criteria(self, criteria: Criteria, reachable: Reachable | None = None) -> list[int]:
        """Select on the automatic session what ``criteria`` pick; returns the ids (PrunevisError passes).
        ``reachable``: the tool-access rule; the LTR / MLD rule then skips what the tool cannot reach."""
        session = self._sessions["automatic"]
        if session is None:
            return []
        from ..pruning.session import PruningSession

        if not isinstance(session, PruningSession):
            raise TypeError("the automatic mode holds a pruning session")
        self._set_applied(None)
        ids = session.apply_criteria(criteria, reachable)
        self._set_applied(AppliedCriteria(criteria, frozenset(ids), reachable is not None))
        return ids

    def plan_rule(self, chosen: Iterable[int]) -> dict | None:
        """The plan's ``rule`` for exporting ``chosen`` from the active session: the applied criteria when
        they made exactly that choice on the automatic session, else None (chosen by hand)."""
        applied = self._applied
        if self._mode != "automatic" or applied is None or frozenset(chosen) != applied.ids:
            return None
        return {"kind": "criteria", **applied.criteria.to_dict()} | (
            {"only_reachable": True} if applied.only_reachable else {})

    def _set_applied(self, applied: AppliedCriteria | None) -> None:
        if applied is not self._applied:
            self._applied = applied
            self.events.emit(WindowEvent("criteria", "automatic"))

    def _check_applied(self, session: Session, event: SessionEvent) -> None:
        """Forget the criteria once the user's own hand shows: a reset, or a branch outside their choice
        selected or cut."""
        applied = self._applied
        if applied is None:
            return
        if event.kind == "reset" or not (set(session.selected) | session.cut) <= applied.ids:
            self._set_applied(None)

    # ---- tool access ------------------------------------------------------------------------------
    @property
    def access(self) -> str:
        """The tool-access check of the open tree: "none" (not asked for), "checking" (running off the GUI
        thread), "ready" (its table is there) or "failed"."""
        return self._access

    def set_access(self, state: str, text: str = "") -> None:
        """Change the access check's state (``ACCESS_STATES``); ``text``, if any, goes to the status bar."""
        if state not in ACCESS_STATES:
            raise KeyError(f"unknown access state {state!r} (known: {', '.join(ACCESS_STATES)})")
        if state != self._access:
            self._access = state
            self.events.emit(WindowEvent("access", self._mode, state))
        if text:
            self.show_message(text)

    # ---- training review, messages ---------------------------------------------------------------
    @property
    def review(self) -> Review | None:
        return self._review

    def show_message(self, text: str) -> None:
        """A line for the status bar."""
        self.events.emit(WindowEvent("message", self._mode, text))

    # ---- what the renderer draws ------------------------------------------------------------------
    def _hidden(self) -> frozenset[int]:
        """The active session's branches not drawn: its cuts (none while a training review shows)."""
        session = self.session
        if session is None or (self._mode == "training" and self._review is not None):
            return frozenset()
        return frozenset(session.cut)

    def view_state(self) -> ViewState:
        """The active session's selection, current branch, cuts, the hover and the View switches."""
        on = self._switches
        session, overlay = self.session, self.overlay
        if session is None:
            return ViewState(analyze=on["analyze"], highlight_rank=on["highlight_rank"], show_ids=on["show_ids"],
                             overlay=overlay)
        if self._mode == "training" and self._review is not None:  # the scored tree, whole, review colours
            # no analyze or rank colours: they would read as review colours
            return ViewState(selected=tuple(self._review.trainee), hover=self._hover, show_ids=on["show_ids"],
                             overlay=overlay, reference=frozenset(self._review.reference))
        return ViewState(selected=tuple(session.selected), current=session.current, hover=self._hover,
                         cut=frozenset(session.cut), analyze=on["analyze"], highlight_rank=on["highlight_rank"],
                         show_ids=on["show_ids"], overlay=overlay)


def _known(mode: str) -> str:
    if mode not in MODES:
        raise KeyError(f"unknown window mode {mode!r} (known: {', '.join(MODES)})")
    return mode
