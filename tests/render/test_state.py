"""The part table the shaders read: visibility and outline priority per part (no GL)."""

from __future__ import annotations

import numpy as np

from prunevis.render import colors
from prunevis.render.state import PRIORITY_CURRENT, PRIORITY_HOVER, PRIORITY_SELECTED, ViewState, part_table

IDS = np.array([-1, 4, 7, 9])  # trunk, then branches 4, 7, 9
DIAM = np.array([0.05, 0.01, 0.03, 0.02])


def test_cut_hides_and_analyze_keeps_only_the_selected():
    t = part_table(IDS, DIAM, ViewState(cut=frozenset([7])))
    assert t[0, :, 0].tolist() == [1, 1, 0, 1]
    t = part_table(IDS, DIAM, ViewState(selected=(4, 7), current=7, analyze=True, cut=frozenset([7])))
    assert t[0, :, 0].tolist() == [0, 1, 0, 0]


def test_outline_priorities_and_colours():
    t = part_table(IDS, DIAM, ViewState(selected=(4, 7), current=7, hover=9))
    assert t[1, :, 3].tolist() == [0, PRIORITY_SELECTED, PRIORITY_CURRENT, PRIORITY_HOVER]
    assert np.allclose(t[1, 1, :3], colors.SELECTED)
    assert np.allclose(t[1, 2, :3], colors.CURRENT)
    assert np.allclose(t[1, 3, :3], colors.HOVER)


def test_rank_colours_thickest_red_thinnest_green():
    t = part_table(IDS, DIAM, ViewState(highlight_rank=True))
    assert t[1, 0, 3] == 0  # the trunk has no contour
    assert np.allclose(t[1, 2, :3], colors.RANK_THICKEST)
    assert np.allclose(t[1, 1, :3], colors.RANK_THINNEST)
    rc = colors.rank_colors(np.array([3.0, 1.0, 2.0]))
    assert rc[0, 0] == 1.0 and rc[1, 1] > rc[2, 1] > rc[0, 1]
