"""The comparison's rows in Current Branch Info: matched true branch, diameter error (mm), angle error
(deg) and union height error (mm) of the current branch, or "no match"; hidden when nothing is compared.

With several references each row holds one line per reference ("name: value"), in the order chosen: the
point of comparing against several QSMs is to see, branch by branch, whether the tools agree with each
other, which a first-reference-plus-count summary would hide.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

from PySide6.QtCore import QObject
from PySide6.QtWidgets import QLabel

if TYPE_CHECKING:
    from .compare_controller import CompareController

NO_MATCH = "no match"
TITLES = ("Matched true branch", "Diameter error (mm)", "Angle error (deg)", "Union height error (mm)")


def _signed(value: float, scale: float, digits: int) -> str:
    if not math.isfinite(value):
        return "n/a"
    return f"{round(value * scale, digits) + 0.0:+.{digits}f}"  # + 0.0: no "-0.00" for a rounding dust error


def error_texts(row: Any) -> tuple[str, str, str, str]:
    """The four texts for an evaluation BranchRow (metres and radians inside; mm and deg shown, signed
    reconstructed minus true): a spurious branch reads "no match" and "-"."""
    if row.truth_id is None:
        return NO_MATCH, "-", "-", "-"
    return (str(row.truth_id), _signed(row.diameter_err, 1e3, 2), _signed(math.degrees(row.angle_err), 1.0, 1),
            _signed(row.union_height_err, 1e3, 1))


class CompareRows(QObject):
    """Adds the four rows to ``box`` (a BranchInfoBox) and keeps them on the current branch of its bridge
    and on ``controller``'s comparison."""

    def __init__(self, box: Any, controller: CompareController) -> None:
        super().__init__(box)
        self.box = box
        self.controller = controller
        self.labels = tuple(QLabel(box) for _ in TITLES)
        self.match_label, self.diameter_err_label, self.angle_err_label, self.union_err_label = self.labels
        for title, label in zip(TITLES, self.labels):
            box.form.addRow(title, label)
        box.bridge.changed.connect(self.refresh)
        controller.changed.connect(self.refresh)
        self.refresh()

    def refresh(self, *_: object) -> None:
        comparison = self.controller.comparison
        for label in self.labels:
            self.box.form.setRowVisible(label, comparison is not None)
        if comparison is None:
            return
        session = self.box.bridge.session
        current = None if session is None else session.current
        rows = None if current is None else self.controller.rows(current)
        for label, text in zip(self.labels, branch_texts(comparison.labels, rows)):
            label.setText(text)


def branch_texts(names: Sequence[str], rows: Sequence[Any] | None) -> tuple[str, ...]:
    """The four rows' texts for the current branch's ``rows`` (one evaluation BranchRow or None per
    reference named in ``names``; None: no current branch). One reference: its texts; several: one
    "name: text" line per reference."""
    if rows is None:
        return ("-",) * len(TITLES)
    per_ref = [error_texts(row) if row is not None else (NO_MATCH,) + ("-",) * 3 for row in rows]
    if len(per_ref) == 1:
        return per_ref[0]
    return tuple("\n".join(f"{name}: {texts[k]}" for name, texts in zip(names, per_ref))
                 for k in range(len(TITLES)))
