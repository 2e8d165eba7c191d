"""Training review: a reference's cuts outlined magenta, green where the trainee (the selection) agrees."""

from __future__ import annotations

import numpy as np

from prunevis.render import colors
from prunevis.render.camera import default_camera
from prunevis.render.state import PRIORITY_CURRENT, PRIORITY_REFERENCE, PRIORITY_SELECTED, ViewState, part_table
from tests.conftest import simple_tree
from tests.render.frames import branch_pixels
from tests.render.frames import near_color as near


def test_part_table_reference_rows():
    ids = np.array([-1, 0, 1, 2, 3])
    table = part_table(ids, np.ones(5), ViewState(selected=(0, 1), reference=frozenset({1, 2, 3}), current=3))
    outline = table[1]
    assert tuple(outline[1, :3]) == tuple(np.float32(colors.SELECTED)) and outline[1, 3] == PRIORITY_SELECTED
    assert np.allclose(outline[2, :3], colors.REFERENCE_AGREED) and outline[2, 3] == PRIORITY_REFERENCE
    assert np.allclose(outline[3, :3], colors.REFERENCE) and outline[3, 3] == PRIORITY_REFERENCE
    assert np.allclose(outline[4, :3], colors.CURRENT) and outline[4, 3] == PRIORITY_CURRENT  # current wins
    assert outline[0, 3] == 0  # never the trunk
    hidden = part_table(ids, np.ones(5), ViewState(reference=frozenset({2}), cut=frozenset({2})))
    assert hidden[1, 3, 3] == 0 and hidden[0, 3, 0] == 0  # a cut branch has no outline
    assert (part_table(ids, np.ones(5), ViewState())[1, :, 3] == 0).all()


def test_reference_outlines_in_the_frame(gl_context, renderer):
    tree = simple_tree()
    camera = default_camera(tree, -90.0, 10.0)
    renderer.set_tree(tree)
    renderer.draw(gl_context.width, gl_context.height, camera, ViewState(), gl_context.fbo)
    plain = gl_context.read()
    state = ViewState(selected=(0,), reference=frozenset({0, 2}))
    renderer.draw(gl_context.width, gl_context.height, camera, state, gl_context.fbo)
    image = gl_context.read()
    agreed, missed = branch_pixels(tree, 0, camera, gl_context), branch_pixels(tree, 2, camera, gl_context)
    assert near(image, agreed, colors.REFERENCE_AGREED) >= 6 and near(plain, agreed, colors.REFERENCE_AGREED) == 0
    assert near(image, missed, colors.REFERENCE) >= 6 and near(plain, missed, colors.REFERENCE) == 0
    assert near(image, agreed, colors.REFERENCE) == 0 and near(image, missed, colors.REFERENCE_AGREED) == 0
    assert near(image, agreed, colors.SELECTED) == 0  # the agreed colour replaces the selection's
