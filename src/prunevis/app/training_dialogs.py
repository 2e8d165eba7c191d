"""Training dialogs: start an exercise (or train on the open tree) and the class summary of a records folder."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from PySide6.QtWidgets import (
    QComboBox,
    QDialog,
    QDialogButtonBox,
    QDoubleSpinBox,
    QFileDialog,
    QFormLayout,
    QHBoxLayout,
    QLabel,
    QLineEdit,
    QMessageBox,
    QPlainTextEdit,
    QPushButton,
    QVBoxLayout,
    QWidget,
)

from ..errors import PrunevisError

if TYPE_CHECKING:
    from ..training.exercise import Exercise
    from .main_window import MainWindow
    from .training_controller import TrainingController

SOURCES = ("Exercise folder", "The open tree")
REFERENCES = (("LTR algorithm", "ltr"), ("MLD rule", "mld"), ("Expert plan file", "plan"))


def default_records_dir() -> Path:
    """``<user data folder>/training-records``, where records go unless the trainer picks a folder."""
    import platformdirs

    return Path(platformdirs.user_data_dir("prunevis")) / "training-records"


def _path_row(parent: QWidget, edit: QLineEdit, pick: Callable[[], None]) -> QHBoxLayout:
    row = QHBoxLayout()
    row.addWidget(edit, 1)
    button = QPushButton("Browse...", parent)
    button.clicked.connect(pick)
    row.addWidget(button)
    return row


class StartTrainingDialog(QDialog):
    """Trainee name, what to prune (an exercise folder, or the open tree with a reference), records folder."""

    def __init__(self, window: MainWindow, records_dir: Path | None = None) -> None:
        super().__init__(window)
        self.setWindowTitle("Start training")
        self.window_ = window
        self.trainee_edit = QLineEdit(self)
        self.trainee_edit.setPlaceholderText("trainee's name")
        self.source_box = QComboBox(self)
        self.source_box.addItems(SOURCES)
        self.source_box.setCurrentIndex(0 if window.tree is None else 1)
        self.exercise_edit = QLineEdit(self)
        self.reference_box = QComboBox(self)
        for text, _ in REFERENCES:
            self.reference_box.addItem(text)
        self.plan_edit = QLineEdit(self)
        self.target_box = QDoubleSpinBox(self)
        self.target_box.setRange(0.05, 10.0)
        self.target_box.setSingleStep(0.05)
        self.target_box.setDecimals(2)
        self.target_box.setValue(float(window.settings.target_ltr))
        self.records_edit = QLineEdit(str(records_dir or default_records_dir()), self)
        form = QFormLayout()
        form.addRow("Trainee", self.trainee_edit)
        form.addRow("Prune", self.source_box)
        form.addRow("Exercise (folder or exercise.json)", _path_row(self, self.exercise_edit, self._pick_exercise))
        form.addRow("Reference (open tree)", self.reference_box)
        form.addRow("Expert plan (JSON)", _path_row(self, self.plan_edit, self._pick_plan))
        form.addRow("Target LTR", self.target_box)
        form.addRow("Records folder", _path_row(self, self.records_edit, self._pick_records))
        self.buttons = QDialogButtonBox(QDialogButtonBox.StandardButton.Ok | QDialogButtonBox.StandardButton.Cancel,
                                        self)
        self.buttons.accepted.connect(self.accept)
        self.buttons.rejected.connect(self.reject)
        layout = QVBoxLayout(self)
        layout.addLayout(form)
        layout.addWidget(self.buttons)
        self.source_box.currentIndexChanged.connect(self._sync)
        self.reference_box.currentIndexChanged.connect(self._sync)
        self._sync()

    def _sync(self, *_: object) -> None:
        exercise = self.source_box.currentIndex() == 0
        self.exercise_edit.setEnabled(exercise)
        self.reference_box.setEnabled(not exercise)
        self.target_box.setEnabled(not exercise)
        self.plan_edit.setEnabled(not exercise and REFERENCES[self.reference_box.currentIndex()][1] == "plan")

    def _pick_exercise(self) -> None:
        path = QFileDialog.getExistingDirectory(self, "Exercise folder", self.exercise_edit.text())
        if path:
            self.exercise_edit.setText(path)

    def _pick_plan(self) -> None:
        path, _ = QFileDialog.getOpenFileName(self, "Expert plan", self.plan_edit.text(), "Pruning plan (*.json)")
        if path:
            self.plan_edit.setText(path)

    def _pick_records(self) -> None:
        path = QFileDialog.getExistingDirectory(self, "Records folder", self.records_edit.text())
        if path:
            self.records_edit.setText(path)

    def choice(self) -> tuple[str, Exercise, Path | None]:
        """(trainee, Exercise, records folder or None); PrunevisError when something is missing or wrong."""
        from ..training.exercise import Exercise, ExerciseItem, read_exercise
        from ..training.score import ReferenceSpec

        trainee = self.trainee_edit.text().strip()
        if not trainee:
            raise PrunevisError("enter the trainee's name")
        if self.source_box.currentIndex() == 0:
            if not self.exercise_edit.text().strip():
                raise PrunevisError("choose an exercise folder")
            exercise = read_exercise(self.exercise_edit.text().strip())
        else:
            tree = self.window_.tree
            if tree is None or tree.path is None:
                raise PrunevisError("open a tree first (File > Open Directory)")
            kind = REFERENCES[self.reference_box.currentIndex()][1]
            plan = self.plan_edit.text().strip() or None
            if kind == "plan" and (plan is None or not Path(plan).is_file()):
                raise PrunevisError(f"choose the expert's plan file{'' if plan is None else f' ({plan} is missing)'}")
            spec = ReferenceSpec(kind, float(self.target_box.value()), plan if kind == "plan" else None)
            exercise = Exercise(tree.name, (ExerciseItem(Path(tree.path), spec),))
        records = self.records_edit.text().strip()
        return trainee, exercise, Path(records) if records else None


def start_training(window: MainWindow, controller: TrainingController) -> bool:
    """Ask who trains on what, then start; errors are shown and nothing starts."""
    dialog = StartTrainingDialog(window, controller.records_dir)
    try:
        while dialog.exec() == QDialog.DialogCode.Accepted:
            try:
                trainee, exercise, records = dialog.choice()
            except PrunevisError as exc:
                QMessageBox.warning(window, "Start training", str(exc))
                continue
            controller.start(exercise, trainee, records)
            return True
        return False
    finally:
        dialog.deleteLater()


class ClassSummaryDialog(QDialog):
    """The summary per trainee of the records under ``folder``, with buttons to save the CSV and the plot."""

    def __init__(self, folder: Path, parent: QWidget | None = None) -> None:
        import warnings

        from ..training.summary import find_records, record_row, summarize, summary_text

        super().__init__(parent)
        self.setWindowTitle(f"Class summary - {folder}")
        self.folder = Path(folder)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # other JSON files in the folder are simply not records
            found = find_records(self.folder)
        self.records = [r for _, r in found]
        self.rows = [record_row(r, p) for p, r in found]
        self.text = QPlainTextEdit(self)
        self.text.setReadOnly(True)
        body = summary_text(summarize(self.records)) if self.records else "No training records in this folder."
        self.text.setPlainText(f"{len(self.records)} session(s) in {self.folder}\n\n{body}")
        font = self.text.font()
        font.setFamily("monospace")
        self.text.setFont(font)
        self.csv_button = QPushButton("Save CSV...", self)
        self.plot_button = QPushButton("Save Plot...", self)
        self.csv_button.clicked.connect(lambda: self._save("csv"))
        self.plot_button.clicked.connect(lambda: self._save("png"))
        for b in (self.csv_button, self.plot_button):
            b.setEnabled(bool(self.records))
        close = QDialogButtonBox(QDialogButtonBox.StandardButton.Close, self)
        close.rejected.connect(self.reject)
        row = QHBoxLayout()
        row.addWidget(self.csv_button)
        row.addWidget(self.plot_button)
        row.addStretch(1)
        row.addWidget(close)
        layout = QVBoxLayout(self)
        layout.addWidget(QLabel("Scores are 0-100; 'well' counts sessions ending Well Pruned.", self))
        layout.addWidget(self.text, 1)
        layout.addLayout(row)
        self.resize(640, 360)

    def save_csv(self, path: Path) -> Path:
        from ..training.summary import write_summary_csv

        return write_summary_csv(self.rows, path)

    def save_plot(self, path: Path) -> Path:
        from ..training.summary import plot_summary

        return plot_summary(self.records, path)

    def _save(self, kind: str) -> None:
        name = "class-summary.csv" if kind == "csv" else "class-summary.png"
        filt = "CSV (*.csv)" if kind == "csv" else "Images (*.png *.svg *.pdf)"
        path, _ = QFileDialog.getSaveFileName(self, "Save class summary", str(self.folder / name), filt)
        if not path:
            return
        try:
            (self.save_csv if kind == "csv" else self.save_plot)(Path(path))
        except PrunevisError as exc:
            QMessageBox.critical(self, "Class summary", str(exc))


def show_class_summary(window: MainWindow, controller: TrainingController) -> None:
    """Pick a records folder (the training's, by default) and show its class summary."""
    start = str(controller.records_dir or default_records_dir())
    folder = QFileDialog.getExistingDirectory(window, "Folder of training records", start)
    if not folder:
        return
    try:
        dialog = ClassSummaryDialog(Path(folder), window)
    except PrunevisError as exc:
        QMessageBox.critical(window, "Class summary", str(exc))
        return
    dialog.exec()
    dialog.deleteLater()
