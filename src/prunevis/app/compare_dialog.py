"""The chooser of File > Compare with Ground Truth...: one dialog that takes one or several references,
each a tree directory (any layout) or a file (a TreeQSM .txt or .mat, a SimpleForest or aRchi CSV, an
AppleQSM JSON, a caliper CSV), and whether to align the trunk bases first (for trees made in different
frames, as ``prunevis evaluate --align trunk``).

Qt's directory mode shows files but accepts only folders, one at a time; this dialog lets its views select
several entries (Ctrl/Shift-click) and accepts chosen files too.
"""

from __future__ import annotations

from pathlib import Path

from PySide6.QtWidgets import (
    QAbstractItemView,
    QCheckBox,
    QDialog,
    QDialogButtonBox,
    QFileDialog,
    QGridLayout,
    QLineEdit,
    QWidget,
)

NAME_FILTERS = ("References: tree directories, QSMs, caliper sheets (*.csv *.txt *.mat *.json)", "All files (*)")


class TruthDialog(QFileDialog):
    """A folders-or-files chooser (Qt's own dialog: native ones cannot show files while choosing folders)."""

    def __init__(self, parent: QWidget | None = None, start: str = "") -> None:
        super().__init__(parent, "Compare with ground truth: one or several tree directories or files", start)
        self.setOption(QFileDialog.Option.DontUseNativeDialog, True)
        self.setOption(QFileDialog.Option.ShowDirsOnly, False)
        self.setFileMode(QFileDialog.FileMode.Directory)
        self.setNameFilters(list(NAME_FILTERS))
        self.setLabelText(QFileDialog.DialogLabel.Accept, "Compare")
        for view in self.findChildren(QAbstractItemView):  # the list and detail views: several at once
            if view.objectName() in ("listView", "treeView"):
                view.setSelectionMode(QAbstractItemView.SelectionMode.ExtendedSelection)
                view.selectionModel().selectionChanged.connect(self._update_compare_button)
        edit = self.findChild(QLineEdit, "fileNameEdit")
        if edit is not None:
            edit.textChanged.connect(self._update_compare_button)
        self.align = QCheckBox("Align trunk bases (the trees were made in different frames)")
        self.align.setObjectName("alignTrunk")
        layout = self.layout()
        if isinstance(layout, QGridLayout):  # Qt's own dialog: a grid; the box goes in a row of its own
            layout.addWidget(self.align, layout.rowCount(), 0, 1, layout.columnCount())

    def _update_compare_button(self, *_: object) -> None:
        """Qt enables Compare for one folder only; here for any existing entries (runs after Qt's own)."""
        box = self.findChild(QDialogButtonBox)
        paths = self.chosen()
        if box is not None and (len(paths) > 1 or any(p.is_file() for p in paths)):
            button = box.button(QDialogButtonBox.StandardButton.Open)
            if button is not None:
                button.setEnabled(all(p.exists() for p in paths))

    def chosen(self) -> list[Path]:
        """The selected references, in the order selected (the first one leads the comparison)."""
        return [Path(f) for f in self.selectedFiles()]

    def accept(self) -> None:
        paths = self.chosen()
        if len(paths) > 1 or any(p.is_file() for p in paths):  # directory mode would take one folder only
            if all(p.exists() for p in paths):
                QDialog.accept(self)
                return
        super().accept()


def ask_truth_path(parent: QWidget, start: str = "") -> tuple[list[Path], bool] | None:
    """Ask for the references (directories or files) and whether to align the trunk bases; None when
    cancelled or nothing is chosen."""
    dialog = TruthDialog(parent, start)
    try:
        if dialog.exec() != QDialog.DialogCode.Accepted:
            return None
        paths = dialog.chosen()
        return (paths, dialog.align.isChecked()) if paths else None
    finally:
        dialog.deleteLater()
