"""The paper's transformation (eqs. 1-7) puts each module's end circles exactly on P', P'' with R', R''."""

from __future__ import annotations

import numpy as np
import pytest

from prunevis.model.frustum import frustum_modules
from prunevis.stereo.modules import paper_frustum_modules, paper_module, paper_transforms


def _random(m: int, seed: int = 0) -> tuple[np.ndarray, ...]:
    rng = np.random.default_rng(seed)
    p0, p1 = rng.normal(size=(m, 3)), rng.normal(size=(m, 3))
    p1[0] = p0[0] + [0, 0.7, 0]  # along +y: theta undefined
    p1[1] = p0[1] - [0, 0.5, 0]  # along -y: phi = 180 degrees
    p1[2] = p0[2] + [0, 0, 0.3]  # along +z
    return p0, rng.uniform(0.01, 0.1, m), p1, rng.uniform(0.01, 0.1, m)


@pytest.mark.parametrize("sides", [3, 6, 12, 50])
def test_end_circles_sit_on_their_points_with_their_radii(sides: int) -> None:
    p0, r0, p1, r1 = _random(40)
    verts, faces = paper_frustum_modules(p0, r0, p1, r1, sides)
    rings = verts.reshape(40, 2, sides, 3)
    np.testing.assert_allclose(rings[:, 0].mean(axis=1), p0, atol=1e-12)
    np.testing.assert_allclose(rings[:, 1].mean(axis=1), p1, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(rings[:, 0] - p0[:, None], axis=2), np.repeat(r0[:, None], sides, 1))
    np.testing.assert_allclose(np.linalg.norm(rings[:, 1] - p1[:, None], axis=2), np.repeat(r1[:, None], sides, 1))
    axis = (p1 - p0) / np.linalg.norm(p1 - p0, axis=1, keepdims=True)
    for j, centre in ((0, p0), (1, p1)):  # rings perpendicular to the axis
        np.testing.assert_allclose(np.einsum("mkd,md->mk", rings[:, j] - centre[:, None], axis), 0, atol=1e-12)
    assert faces.shape == (40 * 2 * sides, 3) and faces.max() == len(verts) - 1


def test_transform_is_a_rotation_then_translation() -> None:
    p0, _, p1, _ = _random(30, 1)
    y, height = paper_transforms(p0, p1)
    rot = y[:, :3, :3]
    np.testing.assert_allclose(np.matmul(rot, rot.transpose(0, 2, 1)), np.broadcast_to(np.eye(3), rot.shape),
                               atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(rot), 1.0)
    np.testing.assert_allclose(height, np.linalg.norm(p1 - p0, axis=1))  # eq. 1
    # the base module's axis (0, 1, 0) goes to the direction P' -> P'' (row vectors)
    np.testing.assert_allclose(rot[:, 1, :], (p1 - p0) / height[:, None], atol=1e-12)
    np.testing.assert_allclose(y[:, 3, :3], p0)


def test_per_module_form_equals_the_batched_one() -> None:
    p0, r0, p1, r1 = _random(25, 2)
    verts, _ = paper_frustum_modules(p0, r0, p1, r1, 12)
    one = np.concatenate([paper_module(p0[i], r0[i], p1[i], r1[i], 12) for i in range(25)])
    np.testing.assert_allclose(one, verts, atol=1e-12)


def test_paper_form_and_shared_builder_build_the_same_frusta() -> None:
    p0, r0, p1, r1 = _random(30, 3)
    ours = paper_frustum_modules(p0, r0, p1, r1, 16)[0].reshape(30, 2, 16, 3)
    shared = frustum_modules(p0, r0, p1, r1, 16)[0].reshape(30, 2, 16, 3)
    # same ring circles (centre, radius, plane); the rings may start at different angles
    np.testing.assert_allclose(ours.mean(axis=2), shared.mean(axis=2), atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(ours - ours.mean(axis=2, keepdims=True), axis=3),
                               np.linalg.norm(shared - shared.mean(axis=2, keepdims=True), axis=3), atol=1e-12)
    # each paper vertex lies on the shared builder's ring: radius about that ring's centre in its plane
    axis = (p1 - p0) / np.linalg.norm(p1 - p0, axis=1, keepdims=True)
    for j in range(2):
        rel = ours[:, j] - shared[:, j].mean(axis=1, keepdims=True)
        np.testing.assert_allclose(np.einsum("mkd,md->mk", rel, axis), 0, atol=1e-12)


def test_faces_wind_outward() -> None:
    p0, r0, p1, r1 = _random(10, 4)
    verts, faces = paper_frustum_modules(p0, r0, p1, r1, 12)
    tri = verts[faces]
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    module = np.arange(len(faces)) // 24
    a, d = p0[module], (p1 - p0)[module]
    c = tri.mean(axis=1)
    t = np.sum((c - a) * d, axis=1) / np.sum(d * d, axis=1)
    radial = c - (a + t[:, None] * d)
    assert (np.sum(normal * radial, axis=1) > 0).all()
