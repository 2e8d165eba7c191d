"""OrbitCamera: orbit, zoom, pan, reset, fit, projection (no GL)."""

from __future__ import annotations

import numpy as np
import pytest

from prunevis.render.camera import OrbitCamera, default_camera, tree_bounds
from tests.conftest import simple_tree


def test_target_projects_to_the_centre_and_up_is_up():
    cam = OrbitCamera(azimuth_deg=30.0, elevation_deg=20.0, distance=4.0, target=np.array([1.0, 2.0, 0.5]))
    px = cam.project(np.array([[1.0, 2.0, 0.5], [1.0, 2.0, 0.9]]), 640, 400)
    assert px[0] == pytest.approx([320.0, 200.0])
    assert px[1, 1] < px[0, 1]  # higher in the world, higher on the screen (y grows downwards)


def test_azimuth_is_the_eye_direction_counter_clockwise_from_x():
    cam = OrbitCamera(azimuth_deg=90.0, elevation_deg=0.0, distance=2.0, target=np.zeros(3))
    assert cam.eye() == pytest.approx([0.0, 2.0, 0.0], abs=1e-12)
    cam.orbit(100.0, 0.0)
    assert cam.azimuth_deg == pytest.approx(-170.0)
    cam.orbit(0.0, 200.0)
    assert cam.elevation_deg == 89.0


def test_zoom_pan_reset_and_fit():
    tree = simple_tree()
    cam = default_camera(tree, -90.0, 15.0)
    home = (cam.azimuth_deg, cam.elevation_deg, cam.distance, cam.target.copy())
    lo, hi = tree_bounds(tree)
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    px = cam.project(corners, 320, 200)
    assert (px[:, 1] >= 0).all() and (px[:, 1] <= 200).all()  # the fitted tree is in view
    cam.zoom(2.0)
    assert cam.distance == pytest.approx(home[2] / 2.0)
    before = cam.project(cam.target[None], 320, 200)[0]
    moved = cam.target.copy()
    cam.pan(0.25, -0.1)
    # the scene follows the pointer: the old target moves right by a quarter of the view's height, and down
    after = cam.project(moved[None], 320, 200)[0]
    assert after == pytest.approx(before + np.array([0.25 * 200, 0.1 * 200]), rel=1e-6)
    cam.orbit(45.0, 10.0)
    cam.reset()
    assert (cam.azimuth_deg, cam.elevation_deg, cam.distance) == pytest.approx(home[:3])
    assert cam.target == pytest.approx(home[3])
    with pytest.raises(ValueError):
        cam.zoom(0.0)


def box_corners(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    return np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])


@pytest.mark.parametrize("size", [(320, 200), (200, 320), (1280, 800)])
@pytest.mark.parametrize("view", [(-90.0, 15.0), (30.0, 40.0), (120.0, -10.0)])
def test_fit_puts_every_corner_of_a_tall_box_in_the_picture_and_fills_it(size, view):
    lo, hi = np.array([-0.4, -0.3, 0.0]), np.array([0.5, 0.2, 3.7])  # a 3.7 m spindle
    w, h = size
    cam = OrbitCamera(azimuth_deg=view[0], elevation_deg=view[1])
    cam.fit(lo, hi, aspect=w / h)
    px = cam.project(box_corners(lo, hi), w, h)
    assert (px >= 0).all() and (px[:, 0] <= w).all() and (px[:, 1] <= h).all()
    span = (px.max(axis=0) - px.min(axis=0)) / np.array([w, h])
    assert span.max() > 0.8  # tight: the box fills the picture along one side (less the margin and perspective)


def test_fit_of_a_one_sided_box_keeps_its_far_base_in_view():
    lo, hi = np.array([0.0, -0.1, 0.0]), np.array([1.6, 0.1, 2.4])  # all branches to +x of the trunk
    cam = OrbitCamera(azimuth_deg=-60.0, elevation_deg=25.0)
    cam.fit(lo, hi, aspect=1.6)
    px = cam.project(box_corners(lo, hi), 1280, 800)
    assert (px >= 0).all() and (px[:, 0] <= 1280).all() and (px[:, 1] <= 800).all()
