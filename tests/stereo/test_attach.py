"""Pieces join the part they grow from in the image, through each other, or are reported detached."""

from __future__ import annotations

import numpy as np

from prunevis.stereo.attach import attach


def _line(r0: int, c0: int, r1: int, c1: int, radius: float = 3.0) -> tuple[np.ndarray, np.ndarray]:
    n = max(abs(r1 - r0), abs(c1 - c0)) + 1
    px = np.column_stack([np.linspace(r0, r1, n).round(), np.linspace(c0, c1, n).round()]).astype(int)
    return px, np.full(n, radius)


def test_shoots_join_their_parent_through_each_other_and_apart_ones_are_detached() -> None:
    trunk = _line(0, 100, 300, 100, 8.0)
    branch = _line(150, 112, 150, 250)  # a primary starting at the trunk's surface
    pieces = {
        10: _line(150, 258, 150, 300),  # the primary's continuation past a junction gap of 8 px
        11: _line(140, 270, 60, 270),  # a shoot off piece 10 (joins the primary through it)
        12: _line(200, 120, 260, 160),  # a shoot off the trunk
        13: _line(20, 400, 80, 400),  # far from everything
    }
    owner, detached = attach([trunk, branch], pieces)
    assert owner == {10: 1, 11: 1, 12: 0} and detached == [13]


def test_a_piece_the_mask_links_to_the_trunk_joins_the_nearest_part_at_any_distance() -> None:
    trunk = _line(0, 100, 300, 100, 8.0)
    far = {20: _line(100, 160, 100, 200), 21: _line(20, 400, 80, 400)}
    owner, detached = attach([trunk], far, linked={20})
    assert owner == {20: 0} and detached == [21]
    assert attach([trunk], far) == ({}, [20, 21])
