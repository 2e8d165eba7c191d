"""What the view shows besides the tree: selection, hover, cuts and switches (no GL, no Qt)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from . import colors

if TYPE_CHECKING:
    from ..model import Tree


@dataclass
class ViewState:
    """Per-frame view switches.

    selected : branch ids in order of selection; current : the current branch (drawn yellow-orange);
    hover : branch under the mouse (white outline); cut : ids not drawn; analyze : draw only selected
    branches; highlight_rank : contour every visible branch by diameter rank; shadow : ground shadow;
    show_ids : label branches with their ids (text, not GL: the window draws it with Qt,
    headless pictures with Pillow via render/labels.py);
    overlay : a second tree drawn as a translucent ghost over the first (e.g. ground truth), or None;
    reference : a reference's cuts (training review), outlined magenta, or green where also selected.
    """

    selected: tuple[int, ...] = ()
    current: int | None = None
    hover: int | None = None
    cut: frozenset[int] = field(default_factory=frozenset)
    analyze: bool = False
    highlight_rank: bool = False
    shadow: bool = True
    show_ids: bool = False
    overlay: Tree | None = None
    reference: frozenset[int] = field(default_factory=frozenset)


PRIORITY_RANK, PRIORITY_SELECTED, PRIORITY_CURRENT, PRIORITY_HOVER = 1.0, 2.0, 3.0, 4.0
PRIORITY_REFERENCE = 2.5  # above the other selected branches, below current and hover


def part_table(part_ids: np.ndarray, diameters: np.ndarray, state: ViewState) -> np.ndarray:
    """(2, p, 4) float32 table the shaders read per part (part 0 = trunk, id -1).

    Row 0: (visible, 0, 0, 0). Row 1: outline (r, g, b, priority), priority 0 = no outline; hover beats
    current beats reference beats other selected beats diameter rank. part_ids : (p,) branch ids;
    diameters : (p,) metres (the trunk's is ignored). Cut branches are hidden; with ``analyze`` only selected
    branches are drawn.
    """
    ids = np.asarray(part_ids, dtype=np.int64)
    p = len(ids)
    table = np.zeros((2, p, 4), dtype=np.float32)
    branch = ids >= 0
    cut = np.isin(ids, np.fromiter(state.cut, dtype=np.int64, count=len(state.cut)))
    selected_ids = list(state.selected) + ([state.current] if state.current is not None else [])
    selected = branch & np.isin(ids, np.array(selected_ids, dtype=np.int64))
    visible = ~cut & (selected if state.analyze else np.ones(p, bool))
    table[0, :, 0] = visible
    if state.highlight_rank and branch.any():
        live = branch & visible
        if live.any():
            table[1, live, :3] = colors.rank_colors(np.asarray(diameters, np.float64)[live])
            table[1, live, 3] = PRIORITY_RANK
    reference = branch & np.isin(ids, np.fromiter(state.reference, dtype=np.int64, count=len(state.reference)))
    for wanted, rgb, priority in ((selected, colors.SELECTED, PRIORITY_SELECTED),
                                  (reference & ~selected, colors.REFERENCE, PRIORITY_REFERENCE),
                                  (reference & selected, colors.REFERENCE_AGREED, PRIORITY_REFERENCE),
                                  (branch & (ids == (state.current if state.current is not None else -2)),
                                   colors.CURRENT, PRIORITY_CURRENT),
                                  (branch & (ids == (state.hover if state.hover is not None else -2)),
                                   colors.HOVER, PRIORITY_HOVER)):
        rows = wanted & visible
        table[1, rows, :3] = rgb
        table[1, rows, 3] = priority
    return table
