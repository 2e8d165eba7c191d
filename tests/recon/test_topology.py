"""Segmentation by topology on real scans: the branch count against TreeQSM's model of the same cloud,
the saved segmentation, and the same tree from a moved or turned cloud."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from prunevis.cli import main
from prunevis.model import load_tree
from prunevis.recon.clouds import read_cloud
from prunevis.recon.orient import guess_units, guess_up
from prunevis.recon.pipeline import reconstruct
from tests.conftest import real_path


def qsm_primaries(path) -> int:
    table = np.loadtxt(path)
    return len(np.unique(table[table[:, 13] == 1, 12]))  # TreeQSM: branch ids of BranchOrder 1


def qsm_matched(tree, path) -> int:
    """TreeQSM's primaries (BranchOrder 1) with a branch of ``tree`` whose first circle is within 10 % of the
    tree's height of the QSM branch's first cylinder (one-to-one)."""
    from scipy.optimize import linear_sum_assignment

    table = np.loadtxt(path)
    first = [table[table[:, 12] == b][np.argmin(table[table[:, 12] == b][:, 14]), 2:5]
             for b in np.unique(table[table[:, 13] == 1, 12])]
    ours = np.array([b.circles.centers[0] for b in tree.branches]).reshape(-1, 3)
    every = np.concatenate([tree.trunk.circles.centers] + [b.circles.centers for b in tree.branches])
    cost = np.linalg.norm(np.array(first)[:, None] - ours[None], axis=2)
    rows, cols = linear_sum_assignment(cost)
    return int((cost[rows, cols] < 0.1 * np.ptp(every[:, 2])).sum())


def test_archi_tree1_has_treeqsms_trunk_and_saves_its_segmentation(tmp_path) -> None:
    """The leader is TreeQSM's stem: it ends where TreeQSM's does (the 22 m tree forks into a trunk
    and two limbs as thick as half of it at 6 m; the limbs reach higher, the trunk goes straighter),
    its diameter 1.3 m up is TreeQSM's within 10 %, and TreeQSM's two limbs are branches, whole."""
    cloud = real_path("clouds", "archi-tree1", "Tree_1_point_cloud.las")
    table = np.loadtxt(real_path("qsm", "Tree_1_TreeQSM.txt"))
    out = tmp_path / "recon"
    args = ["reconstruct", str(cloud), "--out", str(out), "--save-intermediate", "--units", "m", "--up", "+z"]
    assert main(args) == 0
    tree = load_tree(out)
    stem = table[table[:, 13] == 0]
    stem_top = float((stem[:, 4] + stem[:, 1] * stem[:, 7]).max())
    c = tree.trunk.circles
    assert abs(float(c.centers[-1, 2]) - stem_top) < 0.1 * (stem_top - float(stem[:, 4].min()))
    z = stem[:, 4] - stem[:, 4].min()
    qsm_d = 2 * stem[np.argmin(np.abs(z - 1.3)), 0]
    ours_d = 2 * float(np.interp(1.3, c.centers[:, 2] - c.centers[0, 2], c.radii))
    assert abs(ours_d / qsm_d - 1) < 0.10
    seg = np.load(out / "intermediate" / "segmentation.npz")
    labels, points = seg["labels"], seg["points"]
    base = float(points[labels == 1, 2].min())
    pieces = [points[labels == k] for k in range(2, int(labels.max()) + 1)]
    limbs = [p for p in pieces if 3.5 < float(p[:, 2].min()) - base < 6.5 and np.ptp(p[:, 2]) > 8.0]
    assert len(limbs) == 2  # each whole, from beside the trunk to its crown: not a base piece and a continuation
    assert qsm_matched(tree, real_path("qsm", "Tree_1_TreeQSM.txt")) >= 5  # of TreeQSM's 9; the limbs' fits on the
    # 5 cm-spaced cloud are what is short of 9 (see docs/reconstruction.md, Figures)
    assert len(labels) == len(seg["points"]) == len(seg["voxel_of_point"])
    assert set(np.unique(labels)) >= {1, 2}  # trunk and branches
    assert labels.max() - 1 >= len(tree.branches)
    assert np.isfinite(seg["geodesic_distance"]).mean() > 0.5


def test_units_and_up_come_from_the_cloud() -> None:
    pts = read_cloud(real_path("clouds", "adtree", "tree7.xyz"))
    assert guess_units(pts) == "m" and guess_units(100 * pts) == "cm" and guess_units(1000 * pts) == "mm"
    turn = Rotation.from_euler("xyz", [70, -20, 30], degrees=True).as_matrix()
    up = guess_up(pts)
    assert up[2] > np.cos(np.radians(10))  # the scan is levelled: up is near +z
    assert np.allclose(guess_up(pts @ turn.T), turn @ up, atol=1e-9)  # and turns with the cloud


@pytest.mark.parametrize("seed", [1, 2])
def test_a_moved_or_turned_cloud_gives_the_same_tree(tmp_path, seed) -> None:
    pts = read_cloud(real_path("clouds", "adtree", "tree7.xyz"))[::3]
    rng = np.random.default_rng(seed)
    turn = Rotation.random(random_state=seed).as_matrix()
    moved = pts @ turn.T + rng.uniform(-1e6, 1e6, 3)
    trees = []
    for name, p in (("base", pts), ("moved", moved)):
        path = tmp_path / f"{name}.xyz"
        np.savetxt(path, p, fmt="%.9f")  # a UTM-sized cloud, written as precisely as float64 holds it
        trees.append(reconstruct(path).tree)
    a, b = trees
    assert len(a.branches) == len(b.branches) >= 1
    assert abs(a.trunk.circles.radii[0] - b.trunk.circles.radii[0]) < 0.00025
    for x, y in zip(a.branches, b.branches):
        assert abs(x.diameter - y.diameter) < 0.0005
        # the angle with the trunk's base axis does not depend on the pose
        ta = a.trunk.circles.centers[-1] - a.trunk.circles.centers[0]
        tb = b.trunk.circles.centers[-1] - b.trunk.circles.centers[0]
        angle = [np.degrees(np.arccos(abs(t @ c.cylinder.axis) / np.linalg.norm(t)))
                 for t, c in ((ta, x), (tb, y))]
        assert abs(angle[0] - angle[1]) < 1.0


def _tube(rng, start, axis, length, radius, spacing=0.003) -> np.ndarray:
    """Points on the surface of a cylinder (about one per ``spacing`` squared) from ``start`` along ``axis``."""
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    u = np.cross(axis, [0.0, 0.0, 1.0] if abs(axis[2]) < 0.9 else [1.0, 0.0, 0.0])
    u /= np.linalg.norm(u)
    v = np.cross(axis, u)
    n = int(2 * np.pi * radius * length / spacing**2)
    t, a = rng.uniform(0, length, n), rng.uniform(0, 2 * np.pi, n)
    return np.asarray(start) + t[:, None] * axis + radius * (np.cos(a)[:, None] * u + np.sin(a)[:, None] * v)


def test_a_short_stub_on_the_trunk_is_a_primary_when_the_length_gate_allows() -> None:
    """With ``primary_length_factor`` 2, a pruned stub reaching 2.7 trunk radii past the bark (an apple
    tree's heading cut) is a branch and a 5 mm wart is not: the reach is measured from the trunk surface."""
    from prunevis.recon.config import ReconConfig
    from prunevis.recon.topology import segment_by_topology

    rng = np.random.default_rng(3)
    r = 0.03
    cloud = np.concatenate([
        _tube(rng, [0, 0, 0.0], [0, 0, 1], 1.2, r),
        _tube(rng, [r - 0.004, 0, 0.5], [1, 0, 0.2], 0.5, 0.012),  # a long branch
        _tube(rng, [-r + 0.004, 0, 0.8], [-1, 0.3, 0.1], 0.004 + 0.08, 0.01),  # a stub, 8 cm past the bark
        _tube(rng, [0, r - 0.002, 0.3], [0, 1, 0], 0.007, 0.006),  # a wart, 5 mm past it
    ])
    seg, _, _ = segment_by_topology(cloud, 0.0, ReconConfig(primary_length_factor=2.0))
    assert len(seg.branch_points) == 2
    heights = sorted(float(np.median(p[:, 2])) for p in seg.branch_points)
    assert abs(heights[0] - 0.55) < 0.1 and abs(heights[1] - 0.81) < 0.05


def test_the_seed_and_the_point_order_do_not_change_the_trunk_or_the_branches(tmp_path) -> None:
    """The trunk's circles decide what is bark: they are drawn with a fixed seed on points in one order,
    so another ``ReconConfig.seed`` or the same points read in another order give the same trunk."""
    from prunevis.recon.config import ReconConfig

    pts = read_cloud(real_path("clouds", "adtree", "tree7.xyz"))[::3]
    shuffled = pts[np.random.default_rng(5).permutation(len(pts))]
    runs = []
    for name, p, seed in (("read", pts, 0), ("shuffled", shuffled, 3)):
        path = tmp_path / f"{name}.xyz"
        np.savetxt(path, p, fmt="%.6f")
        runs.append(reconstruct(path, ReconConfig(seed=seed), units="m", up="+z"))
    a, b = runs
    bark = [np.unique(r.intermediates["trunk_points"].round(6), axis=0) for r in runs]
    np.testing.assert_array_equal(bark[0], bark[1])  # the same points are bark
    np.testing.assert_allclose(a.tree.trunk.circles.radii, b.tree.trunk.circles.radii, atol=1e-9)
    np.testing.assert_allclose(a.tree.trunk.circles.centers, b.tree.trunk.circles.centers, atol=1e-9)
    assert len(a.tree.branches) >= 1 and len(b.tree.branches) >= 1


@pytest.mark.parametrize("turn", [0.0, 1.0, 2.5])
def test_a_bending_leader_keeps_its_top_over_a_straighter_shoot(turn) -> None:
    """A leader that bends 17 cm off the vertical above 1.2 m, and a thin shoot from the bend that grows
    straighter up to 1.7 m: the leader (the heaviest way up) ends at the top, not at the shoot's tip; the
    same for the tree turned about the vertical."""
    from prunevis.recon.topology import leader_path

    up = np.column_stack([np.zeros(25), np.zeros(25), np.linspace(0.0, 1.2, 25)])
    bend = up[-1] + np.linspace(0, 1, 17)[1:, None] * (np.array([0.35, 0.0, 2.0]) - up[-1])
    leader = np.vstack([up, bend])
    shoot = leader[24] + np.linspace(0, 1, 11)[1:, None] * np.array([-0.05, 0.0, 0.5])
    turned = Rotation.from_rotvec([0.0, 0.0, turn]).as_matrix()
    tree, graph = _polyline_tree([(leader @ turned.T, -1, 50.0), (shoot @ turned.T, 24, 2.0)])
    assert leader_path(tree, graph)[-1] == len(leader) - 1


def _polyline_tree(parts: list[tuple[np.ndarray, int, float]]):
    """A segment tree of one voxel per segment from polylines: each part is its nodes (k, 3), the index
    (in all nodes so far) of the node its first node hangs on (-1 for the base) and its points per node."""
    from prunevis.recon.graph import CloudGraph, SegmentTree

    centres = np.vstack([nodes for nodes, _, _ in parts])
    parent, counts = [], []
    for nodes, hang, points in parts:
        first = len(parent)
        parent += [hang] + list(range(first, first + len(nodes) - 1))
        counts += [points] * len(nodes)
    parent_a, counts_a = np.array(parent), np.array(counts, float)
    n = len(centres)
    step = np.linalg.norm(centres - centres[np.maximum(parent_a, 0)], axis=1)
    start = np.zeros(n)
    for s in range(1, n):
        start[s] = start[parent_a[s]] + step[s]
    weight, reach = counts_a.copy(), start.copy()
    for s in np.argsort(-start, kind="stable"):
        if parent_a[s] >= 0:
            weight[parent_a[s]] += weight[s]
            reach[parent_a[s]] = max(reach[parent_a[s]], reach[s])
    ids = np.arange(n)
    graph = CloudGraph(ids, centres, counts_a, np.zeros((0, 2), np.int64), start, parent_a, 0.01, 0.05, 0.04)
    return SegmentTree(ids, parent_a, start, reach, weight), graph


@pytest.mark.parametrize("axis", ["x", "y"])
@pytest.mark.parametrize("tilt", [-3.0, -1.5, 0.0, 1.5, 3.0])
def test_a_thinner_limb_as_straight_as_the_stem_does_not_take_its_place_when_tilted(axis, tilt) -> None:
    """A stem straight up to 2 m, a limb from 0.5 m as straight as the stem that reaches 2.3 m (its tip 8.7 %
    of the height off the point above the base at the top's height, the stem's 13 %: a tilt of a degree
    or two takes the limb's tip in and out of 10 %, where the straightest tip within 10 % took the stem's
    place), and a heavy side branch at 1.5 m (so the heaviest way up ends far from the top): the leader
    is the stem however it is tilted, the heavier of the two at their fork."""
    from prunevis.recon.topology import leader_path

    stem = np.column_stack([np.zeros(41), np.zeros(41), np.linspace(0.0, 2.0, 41)])
    limb = stem[10] + np.linspace(0, 1, 37)[1:, None] * np.array([0.2, 0.0, 1.8])
    side = stem[30] + np.linspace(0, 1, 21)[1:, None] * np.array([0.0, 1.0, 0.0])
    turn = Rotation.from_euler(axis, tilt, degrees=True).as_matrix()
    tree, graph = _polyline_tree([(stem @ turn.T, -1, 50.0), (limb @ turn.T, 10, 20.0), (side @ turn.T, 30, 80.0)])
    assert leader_path(tree, graph) == list(range(41))


@pytest.mark.parametrize("turn", [0.0, 4.0])
def test_a_short_thin_branch_is_a_primary_by_its_own_shape_and_a_thick_bump_is_not(turn) -> None:
    """A 6 mm branch reaching 11 cm past the bark of a 4.5 cm trunk is short for the trunk's length rule
    (4 trunk radii: 18 cm) but long for its own radius: a primary; a 2.5 cm limb stump as long is
    not (under ``primary_shape_factor`` own radii); neither without the own-shape rule. The same
    turned about the vertical."""
    from prunevis.recon.config import ReconConfig
    from prunevis.recon.topology import segment_by_topology

    rng = np.random.default_rng(5)
    r = 0.045
    cloud = np.concatenate([
        _tube(rng, [0, 0, 0.0], [0, 0, 1], 1.4, r),
        _tube(rng, [r - 0.004, 0, 0.5], [1, 0, 0.3], 0.6, 0.015),  # a long branch
        _tube(rng, [-r + 0.004, 0, 0.8], [-1, 0.3, 0.2], 0.004 + 0.11, 0.006),  # thin, 11 cm past the bark
        _tube(rng, [0, r - 0.01, 0.25], [0.2, 1, 0.1], 0.01 + 0.11, 0.025),  # thick, 11 cm past the bark
    ]) @ Rotation.from_euler("z", turn).as_matrix().T
    found = {}
    for factor in (8.0, 0.0):
        seg, _, _ = segment_by_topology(cloud, 0.0, ReconConfig(primary_shape_factor=factor))
        found[factor] = sorted(round(float(np.median(p[:, 2])), 1) for p in seg.branch_points)
    assert found[8.0] == [0.6, 0.8]
    assert found[0.0] == [0.6]


@pytest.mark.parametrize("axis", ["x", "y"])
@pytest.mark.parametrize("tilt", [-2.0, -1.0, 0.0, 1.0, 2.0])
def test_a_heavier_limb_whose_tip_sits_on_the_search_bound_does_not_take_the_stem_when_tilted(axis, tilt) -> None:
    """A straight stem up to 2 m, and from 0.5 m a straight limb heavier than the stem above their fork whose
    tip (at 1.8 m, 35 cm out) lies 20.2 % of the height off the point above the base at the top's height,
    on the stem search's first bound (a degree's tilt takes it in or out), with a heavy side branch (so the
    heaviest way up ends far from the top): the leader is the stem however the tree is tilted."""
    from prunevis.recon.topology import leader_path

    stem = np.column_stack([np.zeros(41), np.zeros(41), np.linspace(0.0, 2.0, 41)])
    limb = stem[10] + np.linspace(0, 1, 27)[1:, None] * np.array([0.35, 0.0, 1.3])
    side = limb[5] + np.linspace(0, 1, 21)[1:, None] * np.array([0.0, 1.0, 0.0])
    turn = Rotation.from_euler(axis, tilt, degrees=True).as_matrix()
    tree, graph = _polyline_tree([(stem @ turn.T, -1, 20.0), (limb @ turn.T, 10, 40.0), (side @ turn.T, 46, 80.0)])
    assert leader_path(tree, graph) == list(range(41))
