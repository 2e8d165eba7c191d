"""Golden values: TreeViz tree4 (real data, read in place) and a synthetic tree with known ground truth.

Every expected number is computed here independently of the engine: from the raw files (branch radii are
line 3 of BranchCircles/layersN/paralayer_0.txt) or with plain numpy on the tree's stored geometry (the
union: where the branch axis meets the trunk centre line, segment by segment; the trunk direction: the
least-squares line of the trunk circle centres within 10 cm of the union's height).
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from prunevis.errors import PrunevisWarning
from prunevis.pruning.algorithms import ltr_algorithm
from prunevis.pruning.measure import ltr, measure_tree

# radius of the first circle of layers0..layers11 of tree4, as the files hold them (metres)
TREE4_FIRST_RADII_M = [0.01, 0.012, 0.0162, 0.0128, 0.0116, 0.0188, 0.013, 0.0078, 0.0118, 0.019, 0.0174, 0.0128]


def _load(path):
    from prunevis.model import load_tree

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PrunevisWarning)
        return load_tree(path)


def _axis_meets_centreline(centers, c0, n):
    """Union worked out on its own: for each centre-line segment a + t e solve the 2x2 normal equations of
    |c0 + s n - a - t e|^2 for (s, t), clamp t to [0, 1] (s free: the axis is a line), and keep the nearest
    segment (the lower where two are as near). Returns (u (3,), segment direction (3,), sin of the angle
    between the axis and that segment)."""
    n = n / np.linalg.norm(n)
    found = []
    for a, b in zip(centers[:-1], centers[1:]):
        e = b - a
        w = c0 - a
        lhs = np.array([[n @ n, -(n @ e)], [n @ e, -(e @ e)]])
        s, t = np.linalg.solve(lhs, [-(n @ w), -(e @ w)])
        t = min(max(t, 0.0), 1.0)
        s = n @ (a + t * e - c0)
        gap = c0 + s * n - (a + t * e)
        found.append((gap @ gap, a + t * e, e))
    best = min(g for g, _, _ in found)
    _, u, e = next(f for f in found if f[0] <= best + 1e-14)
    return u, e / np.linalg.norm(e), float(np.linalg.norm(np.cross(n, e / np.linalg.norm(e))))


def _trunk_direction(centers, height):
    """Trunk direction worked out on its own: the first right-singular vector of the centred circle centres
    within 10 cm in height (at least the 3 nearest in height), pointing up."""
    dz = np.abs(centers[:, 2] - height)
    near = centers[dz <= max(0.10, sorted(dz)[2])]
    d = np.linalg.svd(near - near.mean(axis=0))[2][0]
    return d if d[2] > 0 else -d


def test_tree4_golden(tree4):
    raw = [float((tree4 / "BranchCircles" / f"layers{i}" / "paralayer_0.txt").read_text().split()[2])
           for i in range(12)]
    assert raw == TREE4_FIRST_RADII_M
    tree = _load(tree4)
    m = measure_tree(tree)
    assert m.ids == list(range(12))
    for i, r in enumerate(TREE4_FIRST_RADII_M):
        assert m.branches[i].diameter == pytest.approx(2 * r, abs=1e-12)
        assert m.branches[i].lcsa == pytest.approx(math.pi * r * r)
    trunk = tree.trunk.circles
    order = np.argsort(trunk.centers[:, 2])
    d30 = float(np.interp(tree.ground_z + 0.30, trunk.centers[order, 2], 2 * trunk.radii[order]))
    assert m.trunk_diameter_30cm == pytest.approx(d30, rel=1e-12)
    assert 0.05 < d30 < 0.07  # about 6 cm: not the 10th circle's value the original tool took
    expected_ltr = sum(math.pi * r * r for r in TREE4_FIRST_RADII_M) / (math.pi * d30**2 / 4)
    assert ltr(m) == pytest.approx(expected_ltr, rel=1e-12)
    # LTR algorithm at 1.25: the thickest first, by the raw radii (ties by id), until at or below 1.25
    by_thickness = sorted(range(12), key=lambda i: (-TREE4_FIRST_RADII_M[i], i))
    total, tcsa, expected = expected_ltr * math.pi * d30**2 / 4, math.pi * d30**2 / 4, []
    for i in by_thickness:
        if total / tcsa <= 1.25:
            break
        expected.append(i)
        total -= math.pi * TREE4_FIRST_RADII_M[i] ** 2
    assert ltr_algorithm(m, 1.25) == expected
    # ratio: branch diameter over the trunk diameter at the union height (never branch radius / trunk d)
    for i, b in m.branches.items():
        d_union = float(np.interp(b.union_point[2], trunk.centers[order, 2], 2 * trunk.radii[order]))
        assert b.ratio == pytest.approx(2 * TREE4_FIRST_RADII_M[i] / d_union, rel=1e-9)
    # union: where each branch's cylinder axis (through its first circle centre) meets the trunk centre line
    for br in tree.branches:
        u, e, sin = _axis_meets_centreline(trunk.centers[order], br.circles.centers[0], br.cylinder.axis)
        assert sin > math.sin(math.radians(10))  # no axis runs along the trunk: no nearest-point fallback
        b = m.branches[br.id]
        np.testing.assert_allclose(b.union_point, u, atol=1e-9)
        assert b.union_height == pytest.approx(u[2] - tree.ground_z, abs=1e-9)
        n = br.cylinder.axis if br.cylinder.axis @ (br.far_end - u) > 0 else -br.cylinder.axis
        up = _trunk_direction(trunk.centers[order], u[2])
        assert b.angle == pytest.approx(math.acos(np.clip(up @ n / np.linalg.norm(n), -1, 1)), abs=1e-9)


def test_synthetic_tree_matches_its_ground_truth():
    import prunevis.synth.tree as synth
    tree = synth.generate_tree(7)
    truth = tree.truth
    m = measure_tree(tree)
    assert m.trunk_diameter_30cm == pytest.approx(truth.trunk_diameter_30cm, rel=1e-9)
    assert set(truth.branches) == set(m.branches)
    for i, t in truth.branches.items():
        b = m.branches[i]
        assert b.diameter == pytest.approx(t.diameter, rel=1e-12)
        if t.union_height is not None:
            assert b.union_height == pytest.approx(t.union_height, abs=1e-9)
        if t.angle is not None:
            assert b.angle == pytest.approx(t.angle, abs=1e-9)
    # the generator grows each branch straight from a point of the trunk centre line: the union is that point,
    # so the branch's axis passes through it
    for br in tree.branches:
        n = br.cylinder.axis
        w = m.branches[br.id].union_point - br.circles.centers[0]
        assert np.linalg.norm(w - (w @ n) * n) < 1e-9
    # the generator spans 30-120 degrees: the engine sees branches on both sides of horizontal
    degrees = np.degrees(m.arrays.angle)
    assert degrees.min() < 60 and degrees.max() > 90
