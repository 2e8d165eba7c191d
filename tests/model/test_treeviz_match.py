"""Mesh registration and cylinder-to-part matching: exact recovery on made-up trees, the real trees."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from prunevis.errors import PrunevisWarning
from prunevis.model.frustum import circles_to_mesh
from prunevis.model.meshmatch import min_cost_assignment, register_parts, to_z_up, yaw
from prunevis.model.obj import obj_text, read_obj
from prunevis.model.tree import Mesh, StackedCircles
from prunevis.model.treeviz import read
from prunevis.model.treeviz_meshes import read_mesh_parts
from tests.model.test_treeviz_bad import make_treeviz

# Cylinders of tree1 with a part of their own within 3.5 cm and 30 degrees (checked by eye as well).
TREE1_CLEAR = (0, 1, 2, 3, 4, 7, 12, 13)


@settings(max_examples=200, deadline=None)
@given(arrays(np.float64, st.tuples(st.integers(1, 7), st.integers(1, 7)),
              elements=st.floats(-100, 100, allow_nan=False) | st.integers(0, 3).map(float)))
def test_assignment_is_as_cheap_as_scipys(cost: np.ndarray) -> None:
    from scipy.optimize import linear_sum_assignment

    rows, cols = min_cost_assignment(cost)
    ref_rows, ref_cols = linear_sum_assignment(cost)
    assert len(rows) == len(ref_rows) == min(cost.shape)
    assert len(set(rows.tolist())) == len(rows) and len(set(cols.tolist())) == len(cols)
    assert (np.diff(rows) > 0).all()
    assert cost[rows, cols].sum() == pytest.approx(cost[ref_rows, ref_cols].sum(), abs=1e-9)


def _tube(base: np.ndarray, axis: np.ndarray, length: float, radius: float, bend: float = 0.0) -> Mesh:
    t = np.linspace(0, length, 12)[:, None]
    side = np.cross(axis, [0.0, 0.0, 1.0])
    side = side / np.linalg.norm(side) if np.linalg.norm(side) > 1e-6 else np.array([1.0, 0, 0])
    centers = base + t * axis + bend * t**2 * side
    return circles_to_mesh(StackedCircles(centers, np.full(len(t), radius)), 10)


def _made_up(seed: int) -> tuple[list[Mesh], Mesh, np.ndarray, np.ndarray, np.ndarray]:
    """Nine bent tubes leaving a 1.4 m vertical trunk at random heights and directions, with cylinders."""
    rng = np.random.default_rng(seed)
    m = 9
    z = np.sort(rng.uniform(0.15, 1.2, m))
    az = rng.uniform(0, 2 * np.pi, m)
    axes = np.column_stack([np.cos(az), np.sin(az), rng.uniform(-0.3, 0.8, m)])
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    bases = np.column_stack([0.26 + 0.03 * np.cos(az), -1.79 + 0.03 * np.sin(az), z])
    parts = [_tube(b, a, rng.uniform(0.3, 0.6), 0.01, rng.uniform(-0.3, 0.3)) for b, a in zip(bases, axes)]
    trunk = _tube(np.array([0.26, -1.79, 0.0]), np.array([0.0, 0.0, 1.0]), 1.4, 0.03)
    return parts, trunk, bases, axes, np.full(m, 0.1)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_registration_recovers_a_known_transform_and_shuffle(seed: int) -> None:
    meshes, trunk_mesh, bases, axes, heights = _made_up(seed)
    parts, trunk = [m.vertices for m in meshes], trunk_mesh.vertices
    rng = np.random.default_rng(10 + seed)
    to_mesh = to_z_up(1).T @ yaw(rng.uniform(0, 2 * np.pi))  # circle frame -> a y-up, turned, offset frame
    offset = rng.uniform(-1, 1, 3)
    perm = rng.permutation(len(parts))
    moved = [parts[k] @ to_mesh.T + offset for k in perm]
    reg = register_parts(moved, trunk @ to_mesh.T + offset, bases, axes, heights, np.array([0.26, -1.79, 0.0]))
    assert reg.matched, reg.reason
    assert {i: int(perm[j]) for i, j in reg.assignment.items()} == {i: i for i in range(len(parts))}
    angle = np.degrees(np.arccos(np.clip((np.trace(reg.rotation @ to_mesh) - 1) / 2, -1, 1)))
    assert angle < 1.0
    for i, j in reg.assignment.items():
        np.testing.assert_allclose(reg.apply_points(moved[j]), parts[i], atol=0.01)  # 1 deg over 0.6 m


def test_made_up_directory_meshes_land_on_their_cylinders(tmp_path: Path) -> None:
    root = make_treeviz(tmp_path / "t", branches={i: 3 for i in range(9)})
    parts, trunk, bases, axes, heights = _made_up(5)
    for i in range(9):
        (root / "Cylinder" / f"cylinderpara_{i}.txt").write_text(
            "\n".join(str(v) for v in [*bases[i], *axes[i], 0.01, heights[i]]))
    to_mesh = to_z_up(1).T @ yaw(0.7)

    def moved(m: Mesh) -> Mesh:
        return Mesh(m.vertices @ to_mesh.T + [0.1, 0.4, -0.2], m.faces)
    order = [4, 0, 8, 2, 6, 1, 7, 3, 5]  # the file lists the parts shuffled
    objects = {"trunk": moved(trunk), **{f"b{k}t{n}": moved(parts[k]) for n, k in enumerate(order)}}
    (root / "tree.obj").write_text(obj_text(objects))
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        tree = read(root)
    assert not [str(w.message) for w in record]  # matched: nothing to repair or report
    for b in tree.branches:
        np.testing.assert_allclose(b.mesh.vertices, parts[b.id].vertices, atol=0.01)  # its own part, in place
    np.testing.assert_allclose(tree.trunk.mesh.vertices, trunk.vertices, atol=0.01)


@pytest.fixture(scope="module", params=["trimmed", "full"])
def tree1_parts(request) -> tuple[list[np.ndarray], np.ndarray]:  # noqa: ANN001
    """tree1's mesh parts and cylinders: the trimmed copy in the repository, and the full one in shared/real."""
    from tests.conftest import TREEVIZ_SMALL, real_path

    root = TREEVIZ_SMALL if request.param == "trimmed" else real_path("treeviz", "tree1")
    parts = read_mesh_parts(root)
    assert parts is not None and parts.trunk is None
    assert parts.branch_names == tuple(f"cluster_{i}_mesh" for i in range(15))
    cyl = np.array([np.loadtxt(root / "Cylinder" / f"cylinderpara_{i}.txt") for i in range(15)])
    return [m.vertices for m in parts.branches], cyl


def test_tree1_parts_match_their_cylinders(tree1_parts) -> None:
    parts, cyl = tree1_parts
    axes = cyl[:, 3:6] / np.linalg.norm(cyl[:, 3:6], axis=1, keepdims=True)
    reg = register_parts(parts, None, cyl[:, :3], axes, cyl[:, 7], np.array([0.26, -1.79, 0.0]))
    assert reg.matched, reg.reason
    assert sorted(reg.assignment.values()) == list(range(15))  # a permutation
    for i in TREE1_CLEAR:
        assert reg.assignment[i] == i
        k = list(reg.assignment).index(i)
        assert reg.base_error_m[k] < 0.04 and reg.angle_error_deg[k] < 30
    # the PLY parts are written in the circle frame already: the fit stays close to the identity
    assert np.degrees(np.arccos((np.trace(reg.rotation) - 1) / 2)) < 8
    # and the same parts moved into a y-up, turned, offset frame give the same matching
    to_mesh = to_z_up(1).T @ yaw(2.0)
    moved = [p @ to_mesh.T + [0.3, -0.2, 1.1] for p in parts[::-1]]
    again = register_parts(moved, None, cyl[:, :3], axes, cyl[:, 7], np.array([0.26, -1.79, 0.0]))
    assert again.matched, again.reason
    assert {i: 14 - again.assignment[i] for i in TREE1_CLEAR} == {i: i for i in TREE1_CLEAR}


@pytest.mark.parametrize("root", ["treeviz_small", "tree1"])
def test_tree1_meshes_sit_on_their_cylinders(root, request) -> None:  # noqa: ANN001
    with pytest.warns(PrunevisWarning) as record:
        tree = read(request.getfixturevalue(root))
    messages = [str(w.message) for w in record]
    assert not any("could not be matched" in m for m in messages)
    assert sum("no mesh for the trunk" in m for m in messages) == 1
    for bid in TREE1_CLEAR:
        b = tree.branch(bid)
        assert np.linalg.norm(b.mesh.vertices - b.cylinder.base, axis=1).min() < 0.04


def test_tree4_meshes_cannot_be_matched_and_say_so(tree4) -> None:
    """tree4's mesh is another tree than its circles and cylinders (branch heights 0.23..0.90 m spread
    evenly against cylinder bases clustered at 0.14-0.19, 0.43-0.53 and 0.85-1.13 m), so the reader
    must fall back to the file order, say so, and still put the trunk mesh on the trunk circles."""
    with pytest.warns(PrunevisWarning) as record:
        tree = read(tree4)
    warned = [str(w.message) for w in record if "could not be matched" in str(w.message)]
    assert len(warned) == 1 and "tree.obj" in warned[0] and "file order" in warned[0]
    raw = read_obj(tree4 / "tree.obj")
    names = [n for n in raw if n != "trunk"]
    for b, name in zip(tree.branches, names):  # file order, each part moved rigidly
        assert len(b.mesh.faces) == len(raw[name].faces)
        np.testing.assert_allclose(np.linalg.norm(np.diff(b.mesh.vertices[:2], axis=0)),
                                   np.linalg.norm(np.diff(raw[name].vertices[:2], axis=0)), rtol=1e-9)
    trunk_v, circles = tree.trunk.mesh.vertices, tree.trunk.circles.centers

    def up(p: np.ndarray) -> np.ndarray:
        d = np.linalg.svd(p - p.mean(axis=0), full_matrices=False)[2][0]
        return d if d[2] > 0 else -d
    assert np.degrees(np.arccos(up(trunk_v) @ up(circles))) < 1.0
    foot = trunk_v[trunk_v[:, 2] < trunk_v[:, 2].min() + 0.03].mean(axis=0)
    np.testing.assert_allclose(foot[:2], circles[0, :2], atol=1e-6)
    assert tree.ground_z == pytest.approx(trunk_v[:, 2].min()) and circles[0, 2] == tree.ground_z
    height = circles[-1, 2] - circles[0, 2]
    assert height == pytest.approx((trunk_v[:, 2].max() - trunk_v[:, 2].min()) * 38 / 39, rel=1e-6)
