"""The distance engine against brute force: frusta per part, segment lower bounds, capsule distances."""

from __future__ import annotations

import numpy as np

from prunevis.geometry.frustum import (
    FrustumParts,
    capsule_frustum_distance,
    frustum_axes,
    point_frustum_distance,
    segment_frustum_distance,
)
from prunevis.geometry.mesh import MeshParts
from prunevis.geometry.paths import FINAL, PathBounds, capsule_mesh_distance, segment_lower_bounds
from prunevis.model.frustum import circles_to_mesh

from .access_trees import straight


def random_frusta(rng, m):
    p0 = rng.uniform(-0.3, 0.3, (m, 3))
    p1 = p0 + rng.normal(0, 0.05, (m, 3))
    return p0, rng.uniform(0.002, 0.02, m), p1, rng.uniform(0.002, 0.02, m)


def test_frustum_parts_bound_the_exact_distances_from_below():
    rng = np.random.default_rng(1)
    p0, r0, p1, r1 = random_frusta(rng, 3000)
    part = rng.integers(0, 5, 3000)
    fp = FrustumParts(p0, r0, p1, r1, part, 5)
    pts = rng.uniform(-0.3, 0.3, (400, 3))
    e, length = frustum_axes(p0, p1)
    dense = point_frustum_distance(pts[:, None], p0[None], e[None], length[None], r0[None], r1[None])
    want = np.stack([np.minimum(dense[:, part == p].min(axis=1), 0.05) for p in range(5)], axis=1)
    inside = np.stack([(dense[:, part == p] == 0).any(axis=1) for p in range(5)], axis=1)
    slack = 0.036 * max(r0.max(), r1.max()) + 1e-5  # the 12-gon circumscribes the circle
    got = fp.distances(pts, 0.05)
    outside = ~inside
    assert np.all(np.abs(got - want)[outside] <= slack)
    clear = want >= slack  # outside the circumscribing prisms: a lower bound
    assert np.all(got[clear] <= want[clear] + 1e-5)
    assert (fp.inside(pts) == inside).all() and inside.any()
    parts = rng.integers(0, 5, 400)
    assert np.allclose(fp.pair_distances(pts, parts, 0.05), got[np.arange(400), parts], atol=1e-6)


def test_capsule_frustum_distance_is_the_segment_distance_less_the_radius():
    rng = np.random.default_rng(2)
    p0, r0, p1, r1 = random_frusta(rng, 50)
    a, b = rng.uniform(-0.3, 0.3, (30, 3)), rng.uniform(-0.3, 0.3, (30, 3))
    seg, _, _ = segment_frustum_distance(a, b, p0, r0, p1, r1)
    ts = np.linspace(0, 1, 2001)
    e, length = frustum_axes(p0, p1)
    pts = a[:, None] + ts[None, :, None] * (b - a)[:, None]
    dense = point_frustum_distance(pts[..., None, :], p0, e, length, r0, r1).min(axis=(1, 2))
    assert np.all(seg <= dense + 1e-9) and np.all(seg >= dense - 2e-4)
    assert np.allclose(capsule_frustum_distance(a, b, 0.01, p0, r0, p1, r1), seg - 0.01)


def test_segment_bounds_are_below_and_near_the_sampled_distance():
    import open3d as o3d

    rng = np.random.default_rng(3)
    meshes = [circles_to_mesh(straight(rng.uniform(-0.1, 0.1, 3), rng.normal(size=3), 0.3, 0.02)) for _ in range(4)]
    parts = MeshParts([(m.vertices, m.faces) for m in meshes])
    a, b = rng.uniform(-0.25, 0.25, (200, 3)), rng.uniform(-0.25, 0.25, (200, 3))
    got = segment_lower_bounds(a, b, parts, horizon_m=0.06)
    ts = np.linspace(0, 1, 1200)
    pts = (a[:, None] + ts[None, :, None] * (b - a)[:, None]).reshape(-1, 3)
    for p, m in enumerate(meshes):
        scene = o3d.t.geometry.RaycastingScene()
        scene.add_triangles(o3d.core.Tensor(m.vertices.astype(np.float32)), o3d.core.Tensor(m.faces.astype(np.uint32)))
        d = scene.compute_distance(o3d.core.Tensor(pts.astype(np.float32))).numpy().reshape(200, -1)
        inside = scene.compute_occupancy(o3d.core.Tensor(pts.astype(np.float32))).numpy().reshape(200, -1) > 0.5
        true = np.where(inside.any(axis=1), 0.0, d.min(axis=1))
        assert np.all(got[:, p] <= np.minimum(true, 0.06) + 1e-5)
        near = true < 0.04
        assert np.all(got[near, p] >= true[near] - 0.0015)


def test_bounds_worked_out_pair_by_pair_stay_between_value_and_high_and_end_as_all_at_once():
    rng = np.random.default_rng(4)
    p0, r0, p1, r1 = random_frusta(rng, 300)
    parts = FrustumParts(p0, r0, p1, r1, rng.integers(0, 4, 300), 4)
    a, b = rng.uniform(-0.3, 0.3, (120, 3)), rng.uniform(-0.3, 0.3, (120, 3))
    skip = rng.random((120, 4)) < 0.2
    want = segment_lower_bounds(a, b, parts, horizon_m=0.06, skip=skip)
    lazy = PathBounds(a, b, parts, horizon_m=0.06, skip=skip, measured=[0])
    assert (lazy.stage[:, 1:] != FINAL).any()  # not worked out yet
    while (lazy.stage != FINAL).any():
        assert np.all(lazy.values <= want + 1e-12) and np.all(want <= lazy.high + 1e-12)
        rows = rng.choice(120, 30, replace=False)
        lazy.advance(rows, rng.random((30, 4)) < 0.5)
    assert np.array_equal(lazy.values, want)


def test_capsule_mesh_distance_of_a_tool_beside_a_cylinder():
    mesh = circles_to_mesh(straight([0, 0, 0], [0, 0, 1], 1.0, 0.05, 4), sides=64)
    a, b = np.array([[0.2, -0.3, 0.5]]), np.array([[0.2, 0.3, 0.5]])
    got = capsule_mesh_distance(a, b, 0.015, mesh.vertices, mesh.faces)[0]
    assert 0.2 - 0.05 - 0.015 - 0.0015 <= got <= 0.2 - 0.05 - 0.015 + 1e-3
