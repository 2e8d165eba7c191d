"""The chooser of File > Compare with Ground Truth...: one dialog that takes a tree directory (any layout)
or a file (a caliper CSV, a QSM table), and whether to align the trunk bases first (for trees made in
different frames, as ``prunevis evaluate --align trunk``).

Qt's directory mode shows files but accepts only folders; this dialog accepts a chosen file too.
"""

from __future__ import annotations

from pathlib import Path

from PySide6.QtWidgets import QCheckBox, QDialog, QFileDialog, QGridLayout, QWidget

NAME_FILTERS = ("Tree directories, caliper sheets, QSM tables (*.csv *.txt)", "All files (*)")


class TruthDialog(QFileDialog):
    """A folder-or-file chooser (Qt's own dialog: native ones cannot show files while choosing folders)."""

    def __init__(self, parent: QWidget | None = None, start: str = "") -> None:
        super().__init__(parent, "Compare with ground truth: a tree directory or a caliper CSV", start)
        self.setOption(QFileDialog.Option.DontUseNativeDialog, True)
        self.setOption(QFileDialog.Option.ShowDirsOnly, False)
        self.setFileMode(QFileDialog.FileMode.Directory)
        self.setNameFilters(list(NAME_FILTERS))
        self.setLabelText(QFileDialog.DialogLabel.Accept, "Compare")
        self.align = QCheckBox("Align trunk bases (the trees were made in different frames)")
        self.align.setObjectName("alignTrunk")
        layout = self.layout()
        if isinstance(layout, QGridLayout):  # Qt's own dialog: a grid; the box goes in a row of its own
            layout.addWidget(self.align, layout.rowCount(), 0, 1, layout.columnCount())

    def chosen(self) -> Path | None:
        files = self.selectedFiles()
        return Path(files[0]) if files else None

    def accept(self) -> None:
        path = self.chosen()
        if path is not None and path.is_file():  # directory mode would ignore it
            QDialog.accept(self)
            return
        super().accept()


def ask_truth_path(parent: QWidget, start: str = "") -> tuple[Path, bool] | None:
    """Ask for the truth (a directory or a file) and whether to align the trunk bases; None when cancelled."""
    dialog = TruthDialog(parent, start)
    try:
        if dialog.exec() != QDialog.DialogCode.Accepted:
            return None
        path = dialog.chosen()
        return None if path is None else (path, dialog.align.isChecked())
    finally:
        dialog.deleteLater()
