"""Pixel assertions on the simple tree (exact geometry): sky, shadow, contours, cuts, Analyze, picking."""

from __future__ import annotations

import numpy as np
import pytest

from prunevis.render import colors
from prunevis.render.camera import OrbitCamera, default_camera
from prunevis.render.state import ViewState
from tests.conftest import simple_tree
from tests.render.frames import branch_pixels, draw, near_color


def test_background_is_a_vertical_gradient(gl_context, renderer):
    renderer.set_tree(None)
    camera = OrbitCamera(azimuth_deg=-90, elevation_deg=0.0, distance=3.0, target=np.array([0, 0, 1.0]))
    image = draw(gl_context, renderer, camera).astype(int)
    column = image[: gl_context.height // 2, 4].sum(axis=1)  # sky half: brighter towards the horizon
    assert column[-1] - column[0] > 60
    assert (np.diff(column) >= -3).all()
    assert abs(image[2, 4] - image[2, -5]).max() < 12  # the same sky colour across the top row


def test_shadow_is_darker_than_lit_ground_and_follows_the_light(gl_context, renderer, tree):
    camera = OrbitCamera(azimuth_deg=-90, elevation_deg=55.0, distance=3.2, target=np.array([0, 0, 0.2]))
    renderer.set_tree(tree)

    def shadow_pixels(light):
        light = np.asarray(light, float) / np.linalg.norm(light)
        z = np.linspace(0.3, 0.9, 5)
        trunk = np.column_stack([np.zeros_like(z), np.zeros_like(z), z])
        ground = trunk - light[None, :] * (z / light[2])[:, None]
        return np.round(camera.project(ground, gl_context.width, gl_context.height)).astype(int)

    def brightness(image, xy):
        return np.array([image[y, x].astype(float).sum() for x, y in xy])

    light_a, light_b = np.array([0.6, -0.3, 0.75]), np.array([-0.6, -0.3, 0.75])
    renderer.set_light_direction(light_a)
    lit = draw(gl_context, renderer, camera, ViewState(shadow=False))
    shaded = draw(gl_context, renderer, camera, ViewState(shadow=True))
    at_a = shadow_pixels(light_a)
    assert (brightness(shaded, at_a) < 0.8 * brightness(lit, at_a)).all()
    renderer.set_light_direction(light_b)
    moved = draw(gl_context, renderer, camera, ViewState(shadow=True))
    assert (np.abs(brightness(moved, at_a) - brightness(lit, at_a)) < 20).all()  # the old place is lit now
    at_b = shadow_pixels(light_b)
    lit_b = draw(gl_context, renderer, camera, ViewState(shadow=False))
    assert (brightness(moved, at_b) < 0.8 * brightness(lit_b, at_b)).all()


@pytest.mark.parametrize("which", ["selected", "current", "hover"])
def test_outline_colour_around_the_branch(gl_context, renderer, tree, which):
    camera = default_camera(tree, -90.0, 10.0)
    renderer.set_tree(tree)
    plain = draw(gl_context, renderer, camera)
    state = {"selected": ViewState(selected=(0,), current=2),
             "current": ViewState(selected=(0, 2), current=2),
             "hover": ViewState(hover=2)}[which]
    image = draw(gl_context, renderer, camera, state)
    rgb = {"selected": colors.SELECTED, "current": colors.CURRENT, "hover": colors.HOVER}[which]
    branch = 0 if which == "selected" else 2
    xy = branch_pixels(tree, branch, camera, gl_context)
    assert near_color(image, xy, rgb) >= 6
    assert near_color(plain, xy, rgb) == 0
    other = branch_pixels(tree, 2 if branch == 0 else 0, camera, gl_context)
    assert near_color(image, other, rgb) == 0  # only that branch has it


def test_diameter_rank_colours_red_to_green(gl_context, renderer, tree):
    camera = default_camera(tree, -90.0, 10.0)
    renderer.set_tree(tree)
    image = draw(gl_context, renderer, camera, ViewState(highlight_rank=True))
    # branch 0 is the thinnest of the four (green), branch 2 the second thickest (red-orange)
    thin, thick = branch_pixels(tree, 0, camera, gl_context), branch_pixels(tree, 2, camera, gl_context)
    assert near_color(image, thin, colors.RANK_THINNEST) >= 6
    assert near_color(image, thick, colors.rank_colors(np.array([4, 6, 8, 10.0]))[2]) >= 6
    assert near_color(image, thin, colors.RANK_THICKEST) == 0


def test_cut_branch_pixels_are_gone(gl_context, renderer, tree):
    camera = default_camera(tree, -90.0, 10.0)
    renderer.set_tree(tree)
    draw(gl_context, renderer, camera)
    before = renderer.branch_id_image()
    draw(gl_context, renderer, camera, ViewState(cut=frozenset([0])))
    after = renderer.branch_id_image()
    assert (before == 0).sum() > 20
    assert (after == 0).sum() == 0
    assert ((after == 2).sum()) == (before == 2).sum()  # the others stay
    x, y = branch_pixels(tree, 0, camera, gl_context)[1]
    assert renderer.pick(x, y, gl_context.width, gl_context.height, camera, ViewState(cut=frozenset([0]))) != 0


def test_analyze_draws_only_the_selected(gl_context, renderer, tree):
    camera = default_camera(tree, -90.0, 10.0)
    renderer.set_tree(tree)
    draw(gl_context, renderer, camera, ViewState(selected=(0, 2), current=2, analyze=True))
    seen = set(np.unique(renderer.branch_id_image()).tolist())
    assert seen == {-2, 0, 2}


def test_pick_returns_the_branch_drawn_at_the_pixel(gl_context, renderer, tree):
    camera = default_camera(tree, -60.0, 20.0)
    renderer.set_tree(tree)
    w, h = gl_context.width, gl_context.height
    draw(gl_context, renderer, camera)
    ids = renderer.branch_id_image()
    ys, xs = np.nonzero(ids >= 0)
    assert len(xs) > 50
    rng = np.random.default_rng(0)
    for k in rng.choice(len(xs), 40, replace=False):
        assert renderer.pick(xs[k] + 0.5, ys[k] + 0.5, w, h, camera) == ids[ys[k], xs[k]]
    trunk_y, trunk_x = np.argwhere(ids == -1)[0]
    assert renderer.pick(trunk_x, trunk_y, w, h, camera) is None
    assert renderer.pick(2, 2, w, h, camera) is None  # sky
    assert renderer.pick(-1, 5, w, h, camera) is None  # outside
    for branch in (0, 2):  # at the branch's projected position (the nearest pixel it covers: it is thin)
        found = 0
        for x, y in branch_pixels(tree, branch, camera, gl_context):
            near = np.argwhere(ids[y - 2:y + 3, x - 2:x + 3] == branch)
            if len(near):
                dy, dx = near[0] - 2
                assert renderer.pick(x + dx, y + dy, w, h, camera) == branch
                found += 1
        assert found >= 2


def test_overlay_is_drawn_without_taking_picks(gl_context, renderer, tree):
    camera = default_camera(tree, -90.0, 10.0)
    renderer.set_tree(tree)
    plain = draw(gl_context, renderer, camera)
    ghost = simple_tree(n_branches=3, trunk_radius=0.06)
    image = draw(gl_context, renderer, camera, ViewState(overlay=ghost))
    assert np.abs(image.astype(int) - plain.astype(int)).max() > 30
    assert set(np.unique(renderer.branch_id_image()).tolist()) <= {-2, -1, 0, 1, 2, 3}


def test_pick_with_another_camera_or_cut_than_the_last_frame(gl_context, renderer, tree):
    w, h = gl_context.width, gl_context.height
    cam_a, cam_b = default_camera(tree, -60.0, 20.0), default_camera(tree, 30.0, 20.0)
    renderer.set_tree(tree)
    draw(gl_context, renderer, cam_b)
    ids_b = renderer.branch_id_image()
    draw(gl_context, renderer, cam_a)  # the ID buffer now shows camera A
    ys, xs = np.nonzero(ids_b >= 0)
    for k in np.random.default_rng(2).choice(len(xs), 15, replace=False):
        assert renderer.pick(xs[k], ys[k], w, h, cam_b) == ids_b[ys[k], xs[k]]
    draw(gl_context, renderer, cam_b)
    y, x = np.argwhere(ids_b == 2)[0]
    assert renderer.pick(x, y, w, h, cam_b) == 2
    assert renderer.pick(x, y, w, h, cam_b, ViewState(cut=frozenset([2]))) != 2


def test_pick_after_set_tree_before_any_draw_sees_the_new_tree(gl_context, renderer, tree):
    w, h = gl_context.width, gl_context.height
    camera = default_camera(tree, -60.0, 20.0)
    other = simple_tree(n_branches=3, trunk_radius=0.05)
    renderer.set_tree(other)
    draw(gl_context, renderer, camera)
    ids_other = renderer.branch_id_image()
    renderer.set_tree(tree)
    draw(gl_context, renderer, camera)
    renderer.set_tree(other)  # no draw in between, as when the window loads a tree and the mouse moves
    ys, xs = np.nonzero(ids_other >= 0)
    for k in np.random.default_rng(3).choice(len(xs), 10, replace=False):
        assert renderer.pick(xs[k], ys[k], w, h, camera) == ids_other[ys[k], xs[k]]


def test_contour_width_follows_outline_px(gl_context, renderer, tree):
    camera = default_camera(tree, -90.0, 10.0)
    renderer.set_tree(tree)
    counts = []
    for px in (1, 2, 3):
        renderer.outline_px = px
        image = draw(gl_context, renderer, camera, ViewState(selected=(2,), current=2))
        counts.append(int((np.linalg.norm(image - np.array(colors.CURRENT) * 255, axis=-1) < 40).sum()))
    assert 0 < counts[0] < counts[1] < counts[2]
