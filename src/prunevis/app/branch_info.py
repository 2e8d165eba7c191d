"""Current Branch Info: id, diameter (cm), branch-to-trunk angle (deg), diameter ratio and point support of
the current branch, and how well the tree explains the RGB-D frame it was made from."""

from __future__ import annotations

import math

from PySide6.QtWidgets import QFormLayout, QGroupBox, QLabel, QWidget

from .branch_table import support_of
from .session_bridge import SessionBridge


def branch_summary(bridge: SessionBridge, branch_id: int) -> str:
    """One line for the status bar: id, diameter (cm), angle (deg), ratio, from the engine's measures."""
    m = bridge.measure(branch_id)
    return (f"branch {branch_id}: diameter {m.diameter * 100:.2f} cm, angle {math.degrees(m.angle):.1f} deg, "
            f"ratio {m.ratio:.3f}")


class BranchInfoBox(QGroupBox):
    """Shows the session's current branch; updated on the session's events."""

    def __init__(self, bridge: SessionBridge, parent: QWidget | None = None) -> None:
        super().__init__("Current Branch Info", parent)
        self.bridge = bridge
        self.id_label = QLabel()
        self.diameter_label = QLabel()
        self.angle_label = QLabel()
        self.ratio_label = QLabel()
        self.support_label = QLabel()
        self.form = form = QFormLayout(self)  # more rows may follow (app/compare_info.py)
        form.addRow("Branch id", self.id_label)
        form.addRow("Diameter (cm)", self.diameter_label)
        form.addRow("Branch to trunk angle (deg)", self.angle_label)
        form.addRow("Branch to trunk diameter ratio", self.ratio_label)
        form.addRow("Point support", self.support_label)
        self.frame_label = QLabel()
        self.frame_label.setToolTip("The tree ray-cast into the camera of the RGB-D frame it was made from: "
                                    "silhouette IoU against the tree mask, share of the mask covered, median "
                                    "|model depth - measured depth| (prunevis info shows the same)")
        form.addRow("Frame fit (tree)", self.frame_label)
        bridge.changed.connect(self.refresh)
        self.refresh()

    def refresh(self, *_: object) -> None:
        session = self.bridge.session
        self.frame_label.setText(frame_fit_text(self.bridge.model.frame_fit_of(self.bridge.tree)))
        current = None if session is None else session.current
        if current is None:
            for label in (self.id_label, self.diameter_label, self.angle_label, self.ratio_label,
                          self.support_label):
                label.setText("-")
            return
        m = self.bridge.measure(current)
        self.id_label.setText(str(current))
        self.diameter_label.setText(f"{m.diameter * 100:.2f}")
        self.angle_label.setText(f"{math.degrees(m.angle):.1f}")
        self.ratio_label.setText(f"{m.ratio:.3f}")
        self.support_label.setText(support_text(support_of(self.bridge.tree, current)))


def support_text(support: object) -> str:
    """"N points (M in the first 10 cm)", with "low support" when under the fit's threshold; "-" without."""
    if support is None:
        return "-"
    first, total, low = (getattr(support, k) for k in ("first_points", "points", "low"))
    return f"{total} points ({first} in the first 10 cm){': low support' if low else ''}"


def frame_fit_text(fit: dict | None) -> str:
    """"IoU 0.73, 83% of the mask, depth error 5.5 mm" of recorded frame figures; "-" without."""
    if fit is None:
        return "-"
    err = fit.get("median_depth_error_m")
    return (f"IoU {fit['silhouette_iou']:.2f}, {100 * fit['mask_covered']:.0f}% of the mask, depth error "
            f"{'-' if err is None else f'{1000 * err:.1f} mm'}")
