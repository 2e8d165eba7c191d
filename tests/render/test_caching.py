"""What the renderer keeps between frames (sky image, shadow map) is redrawn exactly when it must be, and
keeping it does not change the picture."""

from __future__ import annotations

import numpy as np

from prunevis.render.camera import default_camera
from prunevis.render.renderer import TreeRenderer
from prunevis.render.state import ViewState
from tests.render.frames import draw
from tests.render.image_match import image_difference


def test_sky_image_is_kept_while_turning_and_redrawn_when_the_elevation_changes(gl_context, renderer, tree):
    renderer.set_tree(tree)
    camera = default_camera(tree, 0.0, 15.0)
    draw(gl_context, renderer, camera)
    assert renderer.redraws["sky"] == 1
    for _ in range(5):
        camera.orbit(7.0, 0.0)
        camera.zoom(1.1)
        draw(gl_context, renderer, camera)
    assert renderer.redraws["sky"] == 1
    camera.orbit(0.0, 5.0)
    draw(gl_context, renderer, camera)
    assert renderer.redraws["sky"] == 2


def test_a_turned_view_with_the_kept_sky_matches_a_fresh_renderer(gl_context, renderer, tree):
    renderer.set_tree(tree)
    camera = default_camera(tree, 0.0, 15.0)
    draw(gl_context, renderer, camera, ViewState(selected=(1,), current=1))
    camera.orbit(50.0, 0.0)
    kept = draw(gl_context, renderer, camera, ViewState(selected=(1,), current=1))
    assert renderer.redraws["sky"] == 1
    fresh_renderer = TreeRenderer()
    try:
        fresh_renderer.set_tree(tree)
        fresh = draw(gl_context, fresh_renderer, camera, ViewState(selected=(1,), current=1))
    finally:
        fresh_renderer.release()
    mean, fraction = image_difference(kept, fresh)
    assert mean < 0.5 and fraction == 0.0  # the cube map's texels sit elsewhere under a turned view: < 1 level


def test_shadow_map_is_redrawn_for_cuts_and_light_only(gl_context, renderer, tree):
    renderer.set_tree(tree)
    camera = default_camera(tree)
    draw(gl_context, renderer, camera)
    assert renderer.redraws["shadow"] == 1
    camera.orbit(20.0, 10.0)
    draw(gl_context, renderer, camera, ViewState(selected=(0, 2), current=2, hover=1, highlight_rank=True))
    assert renderer.redraws["shadow"] == 1  # camera and contours do not touch the shadow
    draw(gl_context, renderer, camera, ViewState(cut=frozenset([1])))
    assert renderer.redraws["shadow"] == 2
    renderer.set_light_direction(np.array([-0.3, 0.4, 0.8]))
    draw(gl_context, renderer, camera, ViewState(cut=frozenset([1])))
    assert renderer.redraws["shadow"] == 3


def test_shadow_lookups_limited_to_the_shadow_rectangle_change_nothing(gl_context, renderer, tree, monkeypatch):
    renderer.set_tree(tree)
    camera = default_camera(tree, -70.0, 40.0)
    for light in ([0.6, -0.3, 0.75], [-0.2, 0.5, 0.3]):  # a steep and a low light (long shadow)
        renderer.set_light_direction(np.array(light))
        limited = draw(gl_context, renderer, camera)
        with monkeypatch.context() as m:
            m.setattr(renderer, "_shadow_rect", lambda square: square)  # the lookups everywhere
            everywhere = draw(gl_context, renderer, camera)
        mean, fraction = image_difference(limited, everywhere)
        assert mean < 1e-3 and fraction == 0.0  # a level here and there along the rectangle's edge
