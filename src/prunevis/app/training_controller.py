"""Training mode in the window: plays an exercise tree by tree on its own session, checks, records.

The controller plays the window model's "training" mode: while training runs it is the active mode, so
clicks on the view, the cut shortcuts and buttons act on the trainee's session, and the window hides the
manual and automatic tabs so the rules' choices stay out of sight. "Check my pruning" scores the cuts
(``prunevis.training.score``), writes the record, and installs a CheckedSession with the score as the
model's review: the tree whole with the trainee's cuts outlined cyan-blue, the reference's magenta, the
shared ones green.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from PySide6.QtCore import QObject, Signal
from PySide6.QtWidgets import QDockWidget

from ..errors import PrunevisError

if TYPE_CHECKING:
    from ..model import Tree
    from ..pruning.session import PruningSession
    from ..training.exercise import Exercise, ExerciseItem
    from ..training.records import CutLog
    from ..training.score import Reference, TrainingScore
    from .main_window import MainWindow
    from .training_panel import TrainingPanel


class TrainingController(QObject):
    """Runs one exercise for one trainee. ``progressChanged(index, total)``; ``checked(result)`` after each
    check; ``finished(records)`` at the end (or ``stopped``); ``failed(message)`` when a tree cannot be
    played (the trainee may skip it)."""

    progressChanged = Signal(int, int)
    treeReady = Signal(object)
    checked = Signal(object)
    failed = Signal(str)
    finished = Signal(list)
    stopped = Signal()
    panel: TrainingPanel  # its dock's widgets, set by install_training
    dock: QDockWidget

    def __init__(self, window: MainWindow) -> None:
        super().__init__(window)
        self.window = window
        self.model = window.model
        self.bridge = window.bridges["training"]
        self.exercise: Exercise | None = None
        self.trainee = ""
        self.records_dir: Path | None = None
        self.index = -1
        self.reference: Reference | None = None
        self.result: TrainingScore | None = None
        self.log: CutLog | None = None
        self.session: PruningSession | None = None
        self.records: list[dict] = []
        self.record_paths: list[Path] = []
        self.results: list[TrainingScore] = []
        self._waiting: Path | None = None
        window.treeLoaded.connect(self._on_tree_loaded)
        window.loadFailed.connect(self._on_load_failed)

    # ---- state -----------------------------------------------------------------------------------
    @property
    def active(self) -> bool:
        return self.exercise is not None

    @property
    def total(self) -> int:
        return 0 if self.exercise is None else len(self.exercise)

    @property
    def item(self) -> ExerciseItem:
        """The exercise's tree being played; LookupError when none is."""
        if self.exercise is None or not 0 <= self.index < self.total:
            raise LookupError("no exercise tree is being played")
        return self.exercise.items[self.index]

    @property
    def is_checked(self) -> bool:
        return self.result is not None

    # ---- start and stop --------------------------------------------------------------------------
    def start(self, exercise: Exercise, trainee: str, records_dir: Path | None) -> None:
        """Play ``exercise`` (a training.exercise.Exercise) for ``trainee``; records go to
        ``records_dir`` (None: kept in memory only)."""
        if not trainee.strip():
            raise PrunevisError("training needs the trainee's name")
        if self.active:
            self.stop()
        self.exercise, self.trainee = exercise, trainee.strip()
        self.records_dir = None if records_dir is None else Path(records_dir)
        self.records, self.record_paths, self.results = [], [], []
        self.model.set_mode("training")
        self.load(0)

    def stop(self) -> None:
        """Leave training: back to the manual or automatic tab as it was."""
        if not self.active:
            return
        self._detach_log()
        self.exercise, self.index, self._waiting = None, -1, None
        self.reference = self.result = self.session = None
        self.model.leave_training()
        self.stopped.emit()

    def _detach_log(self) -> None:
        if self.log is not None:
            self.log.detach()
            self.log = None

    # ---- trees -----------------------------------------------------------------------------------
    def load(self, index: int) -> None:
        """Open tree ``index`` of the exercise (in the background)."""
        self._detach_log()
        self.index = index
        self.reference = self.result = self.session = None
        self.model.set_session("training", None)
        self.progressChanged.emit(index, self.total)
        item = self.item
        self._waiting = Path(item.tree)
        if not self.window.open_tree(item.tree):
            self._waiting = None
            self.failed.emit("another tree is still loading; try again")

    def _on_tree_loaded(self, tree: Tree) -> None:
        if not self.active:
            return
        if self._waiting is None:  # the trainee opened another tree: that ends the exercise
            self.stop()
            self.model.show_message(f"Training stopped: {tree.name} was opened")
            return
        self._waiting = None
        from ..pruning.session import PruningSession
        from ..training.records import CutLog
        from ..training.score import reference_cuts

        settings, item = self.window.settings, self.item
        session = PruningSession(tree, settings=settings)
        try:
            reference = reference_cuts(tree, item.reference, settings, session.measures)
        except PrunevisError as exc:
            self.failed.emit(f"{item.tree}: {exc}")
            return
        self.reference = reference
        session.set_settings(settings.with_target(reference.target))
        self.session = session
        self.log = CutLog(session)
        self.model.set_session("training", session)
        self.treeReady.emit(tree)

    def _on_load_failed(self, message: str) -> None:
        if self._waiting is not None and self.active:
            self._waiting = None
            self.failed.emit(message)

    # ---- check, next -----------------------------------------------------------------------------
    def check(self) -> TrainingScore | None:
        """Score the cuts, write the record, show the review; returns the TrainingScore (None when not ready)."""
        session, log, reference, exercise = self.session, self.log, self.reference, self.exercise
        if session is None or log is None or reference is None or exercise is None or self.result is not None:
            return self.result
        from ..training.records import make_record, write_record
        from ..training.review import CheckedSession
        from ..training.score import score_cuts

        result = score_cuts(session.measures, log.order, reference, session.settings)
        about = {"title": exercise.title, "index": self.index + 1, "total": self.total,
                 "path": None if exercise.path is None else str(exercise.path)}
        record = make_record(self.trainee, session.tree, reference, result, log, exercise=about)
        self._detach_log()
        if self.records_dir is not None:
            try:
                self.record_paths.append(write_record(record, self.records_dir))
            except PrunevisError as exc:
                self.failed.emit(f"the record was not saved: {exc}")
        self.records.append(record)
        self.results.append(result)
        self.result = result
        self.model.set_session("training", CheckedSession(session, result), review=result)
        self.checked.emit(result)
        return result

    @property
    def has_next(self) -> bool:
        return self.active and self.index + 1 < self.total

    def next_tree(self) -> None:
        """The next tree of the exercise; after the last one ``finished(records)`` and training stops."""
        if not self.active:
            return
        if self.has_next:
            self.load(self.index + 1)
            return
        records = list(self.records)
        self.stop()
        self.finished.emit(records)
