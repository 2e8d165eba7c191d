"""The TreeViz reader on the real trees: the trimmed tree1 inside the repository (tests/fixtures), and the full
tree1 and tree4 read in place from shared/real."""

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


def _one_frame(tree) -> None:
    """Circles, cylinders and meshes share one z-up frame: every cylinder base lies near the trunk's
    centre line, every branch's first circle sits on its cylinder base, meshes overlap the circle model."""
    trunk = tree.trunk.circles.centers
    off_trunk = []
    for b in tree.branches:
        np.testing.assert_allclose(b.circles.centers[0], b.cylinder.base)
        nearest = trunk[np.argmin(np.abs(trunk[:, 2] - b.cylinder.base[2]))]
        off_trunk.append(np.linalg.norm((b.cylinder.base - nearest)[:2]))
        assert tree.ground_z - 0.05 < b.cylinder.base[2] < trunk[-1, 2] + 0.3
    assert np.median(off_trunk) < 0.06 and max(off_trunk) < 0.6  # cylinder 9 starts 0.5 m out
    lo, hi = trunk.min(axis=0) - 1.0, trunk.max(axis=0) + 1.0
    for mesh in [tree.trunk.mesh] + [b.mesh for b in tree.branches]:
        assert ((mesh.vertices > lo) & (mesh.vertices < hi)).all()
        assert mesh.normals is not None and np.isfinite(mesh.normals).all()


def test_the_trimmed_tree1_in_the_repository_loads_with_its_repairs_meshes_and_photos(treeviz_small):
    assert detect(treeviz_small)
    with pytest.warns(PrunevisWarning) as record:
        tree = load_tree(treeviz_small)
    messages = [str(w.message) for w in record]
    assert any("layers10/paralayer_3.txt" in m and "non-finite" in m for m in messages)
    assert any("layers9/paralayer_3.txt" in m and "6.39 m" in m for m in messages)
    assert any("TrunkCircles/paralayer_39.txt" in m and "2.83 m" in m for m in messages)
    assert any("no mesh for the trunk" in m for m in messages)
    assert not any("file order" in m for m in messages), "tree1's meshes are matched by geometry"
    assert tree.branch_ids == list(range(15))
    assert [p.path.name for p in tree.photos] == ["new001.png", "new073.png", "new145.png"]
    assert [p.azimuth_deg for p in tree.photos] == [0.0, 90.0, 180.0]
    faces = [len(b.mesh.faces) for b in tree.branches if b.mesh is not None]
    assert len(faces) == 15 and min(faces) > 100 and sum(faces) < 10_000  # decimated: about 400 a part
    _one_frame(tree)


def test_the_trimmed_tree1_has_the_circles_and_cylinders_of_the_full_one(treeviz_small, tree1):
    with pytest.warns(PrunevisWarning):
        small, full = read(treeviz_small), read(tree1)
    np.testing.assert_array_equal(small.trunk.circles.centers, full.trunk.circles.centers)
    for a, b in zip(small.branches, full.branches, strict=True):
        np.testing.assert_array_equal(a.circles.centers, b.circles.centers)
        np.testing.assert_array_equal(a.cylinder.axis, b.cylinder.axis)
        assert np.linalg.norm(a.mesh.vertices.mean(0) - b.mesh.vertices.mean(0)) < 0.06  # the same part, decimated


def test_tree4_trunk_layers_follow_the_trunk_mesh(tree4):
    with pytest.warns(PrunevisWarning):
        tree = read(tree4)
    z = tree.trunk.circles.centers[:, 2]
    mesh_z = tree.trunk.mesh.vertices[:, 2]
    height = mesh_z.max() - mesh_z.min()
    assert 1.3 < height < 1.5
    np.testing.assert_allclose(z, tree.ground_z + np.arange(39) * height / 39)  # 40 layers, the last dropped
    assert tree.ground_z == pytest.approx(mesh_z.min())
    _one_frame(tree)


def test_tree1_trunk_layers_follow_the_cylinder_bases(tree1):
    with pytest.warns(PrunevisWarning):
        tree = read(tree1)
    highest = max(b.cylinder.base[2] for b in tree.branches)
    np.testing.assert_allclose(tree.trunk.circles.centers[:, 2], np.arange(39) * highest / 39)
    assert tree.ground_z == 0.0
    _one_frame(tree)
    steps = np.diff([p.azimuth_deg for p in tree.photos])
    assert (steps > 0).all() and np.allclose(steps / 1.25, np.round(steps / 1.25))
    assert np.isclose(steps.max(), 32 * 1.25)  # new008 -> new040
