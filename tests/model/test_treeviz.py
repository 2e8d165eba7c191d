"""The TreeViz reader on the real trees (read in place from shared/real)."""

from __future__ import annotations

import numpy as np
import pytest

from prunevis.errors import PrunevisWarning
from prunevis.model import load_tree
from prunevis.model.treeviz import detect, read


def test_tree4_loads_with_its_repairs(tree4):
    assert detect(tree4)
    with pytest.warns(PrunevisWarning) as record:
        tree = read(tree4)
    messages = [str(w.message) for w in record]
    assert tree.branch_ids == list(range(12))
    assert any("layers10/paralayer_3.txt" in m and "non-finite" in m for m in messages)
    assert any("layers9/paralayer_3.txt" in m and "6.39 m" in m for m in messages)
    assert any("TrunkCircles/paralayer_39.txt" in m for m in messages)
    assert set(tree.warnings) == set(messages)
    for b in tree.branches:
        assert np.isfinite(b.diameter) and 0 < b.diameter < 0.1
        assert np.isfinite(b.circles.centers).all() and (b.circles.radii > 0).all()
    assert len(tree.branch(9).circles) == 3 and len(tree.branch(10).circles) == 3
    assert tree.photos == ()  # Pictures/empty.png is a placeholder


def test_tree1_loads_with_photos(tree1):
    with pytest.warns(PrunevisWarning):
        tree = load_tree(tree1)
    assert tree.branch_ids == list(range(15))
    assert len(tree.photos) == 257
    assert tree.photos[0].azimuth_deg == 0.0
    assert tree.photos[-1].path.name == "new288.png"
    assert tree.photos[-1].azimuth_deg == pytest.approx(287 * 360 / 288)
    assert all(b.mesh is not None and len(b.mesh.faces) for b in tree.branches)
    assert tree.trunk.mesh is not None and len(tree.trunk.mesh.faces)
    assert any("no mesh for the trunk" in w for w in tree.warnings)
