"""The sortable table of all branches (id, diameter, angle, ratio, selected, cut, point support), in step
with the view. Support is the cloud points in a branch's first 10 cm (``Tree.fit``, model/fit.py), "low"
when under the fit's threshold; "-" for a tree that carries no fit.

The model reads the session's measures; selecting rows selects branches in the session (the current
branch is the row clicked last) and the session's selection events select the rows back, without echo.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

from PySide6.QtCore import (
    QAbstractTableModel,
    QItemSelection,
    QItemSelectionModel,
    QModelIndex,
    QObject,
    QPersistentModelIndex,
    QSortFilterProxyModel,
    Qt,
)
from PySide6.QtWidgets import QAbstractItemView, QHeaderView, QTableView, QWidget

from .session_bridge import SessionBridge

if TYPE_CHECKING:
    from ..model import Tree
    from ..model.fit import BranchSupport

COLUMNS = ("id", "diameter (cm)", "angle (deg)", "ratio", "selected", "cut", "support (pts)")
SUPPORT_COLUMN = 6
SORT_ROLE = Qt.ItemDataRole.UserRole + 1
_Index = QModelIndex | QPersistentModelIndex


class BranchTableModel(QAbstractTableModel):
    """One row per branch of the bridge's tree; values from the engine's measures."""

    def __init__(self, bridge: SessionBridge, parent: QObject | None = None) -> None:
        super().__init__(parent)
        self.bridge = bridge
        self.ids: list[int] = []
        bridge.changed.connect(self._on_changed)
        self._on_changed("session")

    def _on_changed(self, kind: str) -> None:
        if kind == "session":
            self.beginResetModel()
            tree = self.bridge.tree
            self.ids = [] if tree is None else list(tree.branch_ids)
            self.endResetModel()
        elif self.ids:
            self.dataChanged.emit(self.index(0, 4), self.index(len(self.ids) - 1, 5))

    def rowCount(self, parent: _Index = QModelIndex()) -> int:  # noqa: B008
        return 0 if parent.isValid() else len(self.ids)

    def columnCount(self, parent: _Index = QModelIndex()) -> int:  # noqa: B008
        return 0 if parent.isValid() else len(COLUMNS)

    def headerData(self, section: int, orientation: Qt.Orientation, role: int = Qt.ItemDataRole.DisplayRole) -> Any:
        if role == Qt.ItemDataRole.DisplayRole and orientation == Qt.Orientation.Horizontal:
            return COLUMNS[section]
        return None

    def value(self, row: int, column: int) -> bool | int | float:
        """The raw value of a cell of columns 0..5: id, cm, degrees, ratio, bool, bool."""
        bid = self.ids[row]
        session = self.bridge.session
        if session is None:
            raise LookupError(f"no tree is open in {self.bridge.name} mode")
        if column == 0:
            return bid
        if column == 4:
            return bid in session.selected
        if column == 5:
            return bid in session.cut
        m = session.measures.branches[bid]
        return (m.diameter * 100.0, math.degrees(m.angle), m.ratio)[column - 1]

    def data(self, index: _Index, role: int = Qt.ItemDataRole.DisplayRole) -> Any:
        if not index.isValid():
            return None
        if index.column() == SUPPORT_COLUMN:
            return _support_data(support_of(self.bridge.tree, self.ids[index.row()]), role)
        value = self.value(index.row(), index.column())
        if role == SORT_ROLE:
            return float(value)
        if role == Qt.ItemDataRole.DisplayRole:
            if isinstance(value, bool):
                return "yes" if value else ""
            if isinstance(value, float):
                return "-" if not math.isfinite(value) else f"{value:.{1 if index.column() == 2 else 2}f}"
            return str(value)
        if role == Qt.ItemDataRole.TextAlignmentRole:
            return int(Qt.AlignmentFlag.AlignRight | Qt.AlignmentFlag.AlignVCenter)
        return None


def support_of(tree: Tree | None, branch_id: int) -> BranchSupport | None:
    """The branch's BranchSupport from the tree's fit, or None."""
    fit = None if tree is None else tree.fit
    return None if fit is None else fit.branches.get(branch_id)


def _support_data(support: BranchSupport | None, role: int) -> object:
    if role == SORT_ROLE:
        return -1.0 if support is None else float(support.first_points)
    if role == Qt.ItemDataRole.DisplayRole:
        return "-" if support is None else f"{support.first_points}{' low' if support.low else ''}"
    if role == Qt.ItemDataRole.ToolTipRole and support is not None:
        return (f"{support.first_points} cloud points in the first 10 cm, {support.points} in all"
                + ("; low support: the diameter rests on few points" if support.low else ""))
    if role == Qt.ItemDataRole.ForegroundRole and support is not None and support.low:
        from PySide6.QtGui import QColor

        return QColor(200, 90, 0)
    if role == Qt.ItemDataRole.TextAlignmentRole:
        return int(Qt.AlignmentFlag.AlignRight | Qt.AlignmentFlag.AlignVCenter)
    return None


class BranchTable(QTableView):
    """Sortable view of BranchTableModel whose row selection is the session's branch selection."""

    def __init__(self, bridge: SessionBridge, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.bridge = bridge
        self.source = BranchTableModel(bridge, self)
        self.proxy = QSortFilterProxyModel(self)
        self.proxy.setSourceModel(self.source)
        self.proxy.setSortRole(SORT_ROLE)
        self.setModel(self.proxy)
        self.setSortingEnabled(True)
        self.sortByColumn(0, Qt.SortOrder.AscendingOrder)
        self.setSelectionBehavior(QAbstractItemView.SelectionBehavior.SelectRows)
        self.setSelectionMode(QAbstractItemView.SelectionMode.ExtendedSelection)
        self.setEditTriggers(QAbstractItemView.EditTrigger.NoEditTriggers)
        self.verticalHeader().setVisible(False)
        self.horizontalHeader().setSectionResizeMode(QHeaderView.ResizeMode.Stretch)
        self._applying = False
        self.selectionModel().selectionChanged.connect(self._on_rows_selected)
        bridge.changed.connect(self._on_changed)

    def row_of(self, branch_id: int) -> int:
        """The view row (after sorting) showing ``branch_id``."""
        return self.proxy.mapFromSource(self.source.index(self.source.ids.index(branch_id), 0)).row()

    def _on_changed(self, kind: str) -> None:
        session = self.bridge.session
        if session is None:
            return
        self._applying = True
        try:
            selection = QItemSelection()
            for bid in session.selected:
                if bid in self.source.ids:
                    row = self.source.ids.index(bid)
                    selection.select(self.source.index(row, 0), self.source.index(row, len(COLUMNS) - 1))
            flags = QItemSelectionModel.SelectionFlag.ClearAndSelect
            self.selectionModel().select(self.proxy.mapSelectionFromSource(selection), flags)
            if session.current is not None and session.current in self.source.ids:
                current = self.proxy.mapFromSource(self.source.index(self.source.ids.index(session.current), 0))
                self.selectionModel().setCurrentIndex(current, QItemSelectionModel.SelectionFlag.NoUpdate)
                self.scrollTo(current)
        finally:
            self._applying = False

    def _on_rows_selected(self, *_: object) -> None:
        session = self.bridge.session
        if self._applying or session is None:
            return
        rows = sorted({self.proxy.mapToSource(i).row() for i in self.selectionModel().selectedRows()})
        ids = [self.source.ids[r] for r in rows if self.source.ids[r] not in session.cut]  # cut: not selectable
        current = self.selectionModel().currentIndex()
        if current.isValid():
            cid = self.source.ids[self.proxy.mapToSource(current).row()]
            if cid in ids:
                ids.remove(cid)
                ids.append(cid)
        if tuple(ids) != tuple(session.selected):
            session.set_selection(ids)
        if len(ids) != len(rows):
            self._on_changed("selection")  # show the rows of cut branches unselected again
