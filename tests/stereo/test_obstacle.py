"""The obstacle model's clearance queries agree with brute force; its files round-trip."""

from __future__ import annotations

import numpy as np
import pytest

from prunevis.errors import TreeFormatError
from prunevis.stereo.obstacle import ObstacleModel
from prunevis.stereo.obstacle_io import obstacle_files, read_obstacles


def _model(m: int = 12, seed: int = 0) -> ObstacleModel:
    rng = np.random.default_rng(seed)
    p0 = rng.uniform(-0.5, 0.5, (m, 3))
    p1 = p0 + rng.normal(size=(m, 3)) * 0.3
    return ObstacleModel(p0, rng.uniform(0.01, 0.06, m), p1, rng.uniform(0.005, 0.06, m), np.arange(m))


def _surface_samples(model: ObstacleModel, n: int = 80) -> np.ndarray:
    """(m, s, 3) dense points on each frustum's side wall and both caps."""
    out = []
    for a, r0, b, r1 in zip(model.p0, model.r0, model.p1, model.r1):
        axis = (b - a) / np.linalg.norm(b - a)
        u = np.cross(axis, [0.3, 0.5, 0.8])
        u /= np.linalg.norm(u)
        v = np.cross(axis, u)
        t, ang = np.meshgrid(np.linspace(0, 1, n), np.linspace(0, 2 * np.pi, n, endpoint=False))
        t, ang = t.ravel(), ang.ravel()
        radial = np.cos(ang)[:, None] * u + np.sin(ang)[:, None] * v
        side = a + t[:, None] * (b - a) + (r0 + t * (r1 - r0))[:, None] * radial
        caps = [centre + (s * r)[:, None] * radial for centre, r in ((a, r0), (b, r1)) for s in [t]]
        out.append(np.concatenate([side, *caps]))
    return np.stack(out)


def test_point_clearance_agrees_with_dense_surface_sampling() -> None:
    model = _model()
    rng = np.random.default_rng(5)
    points = rng.uniform(-0.8, 0.8, (150, 3))
    dist, nearest = model.point_clearance(points)
    surface = _surface_samples(model)
    brute = np.stack([np.sqrt(((points[:, None] - s[None]) ** 2).sum(axis=2)).min(axis=1) for s in surface], 1)
    d = model.distance_matrix(points)
    outside = d > 0
    # sampling spacing bounds the brute-force error: ~2 pi r / n and |P'P''| / n
    np.testing.assert_allclose(d[outside], brute[outside], atol=3e-3)
    np.testing.assert_allclose(dist, d.min(axis=1))
    assert (d[np.arange(len(d)), nearest] == dist).all()


def test_points_inside_a_module_have_zero_clearance() -> None:
    model = _model(5, 1)
    rng = np.random.default_rng(2)
    t, s, ang = rng.uniform(0.01, 0.99, 200), rng.uniform(0, 0.98, 200), rng.uniform(0, 2 * np.pi, 200)
    a, b = model.p0[0], model.p1[0]
    axis = (b - a) / np.linalg.norm(b - a)
    u = np.cross(axis, [1.0, 0, 0])
    u /= np.linalg.norm(u)
    v = np.cross(axis, u)
    r = model.r0[0] + t * (model.r1[0] - model.r0[0])
    inside = a + t[:, None] * (b - a) + (s * r)[:, None] * (np.cos(ang)[:, None] * u + np.sin(ang)[:, None] * v)
    assert (model.distance_matrix(inside)[:, 0] == 0).all()


def test_segment_clearance_agrees_with_brute_force() -> None:
    model = _model(20, 3)
    rng = np.random.default_rng(4)
    a, b = rng.uniform(-0.9, 0.9, (40, 3)), rng.uniform(-0.9, 0.9, (40, 3))
    dist, module, t = model.segment_clearance(a, b)
    ts = np.linspace(0, 1, 3001)
    pts = a[:, None] + ts[None, :, None] * (b - a)[:, None]
    brute = model.distance_matrix(pts.reshape(-1, 3)).reshape(40, len(ts), len(model)).min(axis=(1, 2))
    assert (dist <= brute + 1e-9).all()  # never worse than sampling
    np.testing.assert_allclose(dist, brute, atol=2e-3)
    # the reported module and parameter reproduce the reported distance
    at = model.distance_matrix(a + t[:, None] * (b - a))[np.arange(40), module]
    np.testing.assert_allclose(at, dist, atol=1e-9)


def test_path_clearance_exact_cylinder() -> None:
    model = ObstacleModel([[0, 0, 0]], [0.05], [[0, 0, 1.0]], [0.05], [0])
    clear = model.path_clearance(np.array([[0.2, -1, 0.5], [0.2, 1, 0.5], [0.2, 1, 2.0]]))
    assert clear.clearance_m == pytest.approx(0.15, abs=1e-9) and not clear.hit and clear.segment == 0
    assert model.path_clearance(np.array([[0.2, -1, 0.5], [0.2, 1, 0.5]]), arm_radius_m=0.16).hit
    through = model.path_clearance(np.array([[-1, 0, 0.5], [1, 0, 0.5]]))
    assert through.hit and through.clearance_m == 0.0
    above = model.path_clearance(np.array([[0, 0, 1.3], [1, 0, 1.3]]))  # over the top cap
    assert above.clearance_m == pytest.approx(0.3, abs=1e-9)


def test_obstacle_files_round_trip_and_bad_files(tmp_path) -> None:
    model = _model(7, 6)
    files = obstacle_files(model, 8)
    for name, data in files.items():
        (tmp_path / name).write_bytes(data)
    back = read_obstacles(tmp_path)
    np.testing.assert_allclose(back.p0, model.p0, atol=1e-6)
    np.testing.assert_allclose(back.r1, model.r1, atol=1e-6)
    assert (back.piece == model.piece).all()
    assert files["obstacles.obj"].count(b"\nv ") + files["obstacles.obj"].startswith(b"v ") >= 7 * 16
    bad = tmp_path / "bad.json"
    bad.write_text('{"format": "prunevis-obstacles", "version": 1, "modules": {"p0": [[0, 0]], "r0": [1],'
                   ' "p1": [[0, 0, 1]], "r1": [1], "piece": [0]}}')
    with pytest.raises(TreeFormatError, match="bad.json"):
        read_obstacles(bad)
    bad.write_text("{not json")
    with pytest.raises(TreeFormatError, match=":1"):
        read_obstacles(bad)


def test_kd_tree_point_query_equals_the_full_matrix() -> None:
    model = _model(600, 8)
    points = np.random.default_rng(9).uniform(-1.0, 1.0, (400, 3))
    dist, nearest = model.point_clearance(points)
    full = model.distance_matrix(points)
    np.testing.assert_allclose(dist, full.min(axis=1), atol=1e-12)
    np.testing.assert_allclose(full[np.arange(400), nearest], dist, atol=1e-12)
