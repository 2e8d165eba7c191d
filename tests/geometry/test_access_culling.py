"""The access table works bounds out only where a query needs them (the trunk's first pass at once, then,
per query, the pairs that can decide it): every query must get the same answer as from the full
refinement of every pair."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from prunevis.access import access_table
from prunevis.geometry.access import HORIZON_M, Tool
from prunevis.geometry.paths import segment_lower_bounds

from .access_trees import crowded_tree, shield_tree

TOOL = Tool(0.015, 0.30)


def fully_refined(table) -> np.ndarray:
    """(c, n, parts) metres: the same paths' bounds with no culling (every pair refined)."""
    start = table.points[:, None] - TOOL.standoff_m * table.directions
    tip = table.points[:, None] - TOOL.radius_m * table.directions
    full = segment_lower_bounds(start.reshape(-1, 3), tip.reshape(-1, 3), table.obstacles, HORIZON_M)
    return full.reshape(table.bounds.shape)


@pytest.mark.parametrize("tree", [crowded_tree(0, 6), crowded_tree(1, 6), crowded_tree(2, 6),
                                  dataclasses.replace(crowded_tree(3, 6), ground_z=0.55), shield_tree()],
                         ids=["crowded0", "crowded1", "crowded2", "crowded3-ground", "shield"])
def test_every_query_gets_the_answer_of_the_full_refinement(tree) -> None:
    table = access_table(tree, tree.branch_ids, TOOL, n_directions=48)
    reference = access_table(tree, tree.branch_ids, TOOL, n_directions=48)
    reference.bounds = fully_refined(reference)
    assert (table.bounds != reference.bounds).any()  # some pairs were left unrefined
    rng = np.random.default_rng(0)
    for b in tree.branch_ids:
        others = [o for o in tree.branch_ids if o != b]
        for _ in range(12):
            removed = [int(x) for x in rng.choice(others, rng.integers(0, len(others) + 1), replace=False)]
            assert table.check(b, removed) == reference.check(b, removed), (b, removed)
    for got, want in zip(table.cutting_order(tree.branch_ids), reference.cutting_order(tree.branch_ids), strict=True):
        assert (got.branch, got.order, got.reachable, got.clearance_m, got.blocked_by) == \
            (want.branch, want.order, want.reachable, want.clearance_m, want.blocked_by)
        assert np.array_equal(got.direction, want.direction)
