"""Pose invariance on a real scan (AdTree's tree7): random rigid motions (a turn about a random axis, any
angle, and an offset of up to 10^6 m, as UTM coordinates are) give the same tree, with units and up
chosen automatically: at most one branch's difference in the count, and for the branches matched by
their union point (mapped back by the motion) diameters within 0.5 mm and axes within 1 degree."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from prunevis.recon.clouds import read_cloud
from prunevis.recon.pipeline import reconstruct
from tests.conftest import real_path

MOTIONS = 3


def _tree(path, points):
    np.savetxt(path, points, fmt="%.9f")  # as precisely as float64 holds a UTM-sized coordinate
    return reconstruct(path).tree


def _branches(tree) -> np.ndarray:
    """(b, 5) per branch, in terms no pose changes (the tree comes back levelled, up chosen from the cloud):
    union height above the trunk's first circle, its horizontal distance from that circle's centre and
    from the previous branch's union (m), diameter (m), angle of its axis with up (degrees)."""
    base = tree.trunk.circles.centers[0]
    rows, last = [], base
    for b in tree.branches:
        start = b.circles.centers[0]
        assert b.cylinder is not None
        rows.append([start[2] - base[2], np.hypot(*(start - base)[:2]), np.linalg.norm(start - last), b.diameter,
                     np.degrees(np.arccos(np.clip(b.cylinder.axis[2], -1.0, 1.0)))])
        last = start
    return np.array(rows).reshape(-1, 5)


def test_random_rigid_motions_of_a_real_cloud_give_the_same_tree(tmp_path) -> None:
    pts = read_cloud(real_path("clouds", "adtree", "tree7.xyz"))[::3]
    base = _branches(_tree(tmp_path / "base.xyz", pts))
    assert len(base) >= 3
    rng = np.random.default_rng(17)
    for k in range(MOTIONS):
        turn = Rotation.from_rotvec(rng.normal(size=3)).as_matrix() if k else \
            Rotation.from_euler("x", 90, degrees=True).as_matrix()  # one motion lays the tree on its side
        moved = _branches(_tree(tmp_path / f"moved{k}.xyz", pts @ turn.T + rng.uniform(-1e6, 1e6, 3)))
        assert abs(len(moved) - len(base)) <= 1, k
        gap = np.linalg.norm(moved[:, None, :2] - base[None, :, :2], axis=2)
        pairs = [(i, int(np.argmin(gap[i]))) for i in range(len(moved)) if gap[i].min() < 0.005]
        assert len(pairs) >= min(len(base), len(moved)) - 1, k
        for i, j in pairs:
            assert abs(moved[i, 3] - base[j, 3]) < 0.0005, (k, i)  # diameter
            assert abs(moved[i, 4] - base[j, 4]) < 1.0, (k, i)  # angle with up
