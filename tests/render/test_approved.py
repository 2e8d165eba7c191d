"""Screenshots compared with approved images (regenerate with ``python -m tests.render.approve``)."""

from __future__ import annotations

import warnings

import pytest

from tests.render.image_match import assert_image_match, image_difference
from tests.render.scenes import NEEDS_REAL, SCENES


@pytest.mark.parametrize("name", sorted(SCENES))
def test_matches_approved(gl_context, renderer, name, request):
    if name in NEEDS_REAL:
        request.getfixturevalue("tree4")  # skips with a reason when the real data is absent
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # data repairs of the real tree are the reader's business here
        tree, camera, state = SCENES[name]()
    renderer.set_tree(tree)
    renderer.draw(gl_context.width, gl_context.height, camera, state, gl_context.fbo)
    assert_image_match(gl_context.read(), name)


def test_image_difference_sees_a_changed_branch(gl_context, renderer):
    tree, camera, state = SCENES["simple_selected"]()
    renderer.set_tree(tree)
    renderer.draw(gl_context.width, gl_context.height, camera, state, gl_context.fbo)
    a = gl_context.read()
    renderer.draw(gl_context.width, gl_context.height, camera, type(state)(), gl_context.fbo)
    b = gl_context.read()
    with pytest.raises(AssertionError):
        assert_image_match(b, "simple_selected", mean_tol=0.05, fraction_tol=0.0005)
    assert image_difference(a, a) == (0.0, 0.0)
