from __future__ import annotations

import numpy as np

from prunevis.model import StackedCircles
from prunevis.model.frustum import circles_to_mesh, frustum_modules


def test_chain_mesh_rings_lie_on_their_circles() -> None:
    centers = np.array([[0, 0, 0], [0, 0.1, 0.5], [0.2, 0.2, 1.0]], float)
    radii = np.array([0.05, 0.04, 0.02])
    mesh = circles_to_mesh(StackedCircles(centers, radii), sides=10)
    rings = mesh.vertices[:30].reshape(3, 10, 3)
    dist = np.linalg.norm(rings - centers[:, None], axis=2)
    np.testing.assert_allclose(dist, np.repeat(radii[:, None], 10, axis=1), rtol=1e-9)
    assert mesh.faces.max() < len(mesh.vertices)
    assert len(mesh.faces) == 2 * 10 * 2 + 2 * 10
    assert mesh.uvs is not None and mesh.normals is not None


def test_modules_put_end_circles_on_their_points() -> None:
    rng = np.random.default_rng(0)
    p0, p1 = rng.normal(size=(50, 3)), rng.normal(size=(50, 3))
    r0, r1 = rng.uniform(0.01, 0.1, 50), rng.uniform(0.01, 0.1, 50)
    verts, faces = frustum_modules(p0, r0, p1, r1, sides=12)
    rings = verts.reshape(50, 2, 12, 3)
    np.testing.assert_allclose(rings[:, 0].mean(axis=1), p0, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(rings[:, 1] - p1[:, None], axis=2), np.repeat(r1[:, None], 12, 1))
    axis = (p1 - p0) / np.linalg.norm(p1 - p0, axis=1, keepdims=True)
    # each ring is perpendicular to its module's axis
    np.testing.assert_allclose(np.einsum("mkj,mj->mk", rings[:, 0] - p0[:, None], axis), 0, atol=1e-12)
    assert faces.shape == (50 * 24, 3) and faces.max() == len(verts) - 1
