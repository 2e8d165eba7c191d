"""The home view of tall and one-sided trees: a headless render holds the whole tree, top and base."""

from __future__ import annotations

import numpy as np
import pytest

from prunevis.model import Tree
from prunevis.render.camera import default_camera
from prunevis.render.state import ViewState

from .frames import draw


def tall_tree() -> Tree:
    from prunevis.synth.tree import generate_tree

    return generate_tree(11, n_branches=24, height_m=3.7, name="tall")


def one_sided_tree() -> Tree:
    """An orchard tree trained to one side: only the branches that reach towards +x."""
    from prunevis.synth.tree import generate_tree

    tree = generate_tree(4, n_branches=20, height_m=2.6, name="one-sided")
    kept = [b for b in tree.branches if b.circles.centers[-1, 0] > tree.trunk.circles.centers[0, 0]]
    return Tree(tree.name, tree.trunk, kept, ground_z=tree.ground_z)


@pytest.mark.parametrize("make, view", [(tall_tree, (-90.0, 15.0)), (tall_tree, (-30.0, 5.0)),
                                        (one_sided_tree, (-90.0, 15.0)), (one_sided_tree, (0.0, 30.0))])
def test_home_view_shows_the_top_and_the_base(gl_context, renderer, make, view) -> None:  # noqa: ANN001
    tree = make()
    camera = default_camera(tree, *view, aspect=gl_context.width / gl_context.height)
    renderer.set_tree(tree)
    draw(gl_context, renderer, camera, ViewState(shadow=False))
    ids = renderer.branch_id_image()
    drawn = np.argwhere(ids != -2)  # (k, 2) rows and columns of tree pixels
    h, w = ids.shape
    assert len(drawn), "nothing drawn"
    top, bottom = drawn[:, 0].min(), drawn[:, 0].max()
    assert top > 0 and bottom < h - 1, f"the tree touches the frame's edge (rows {top}..{bottom} of {h})"
    assert drawn[:, 1].min() > 0 and drawn[:, 1].max() < w - 1
    base = tree.trunk.circles.centers[0]
    bx, by = np.floor(camera.project(base[None], w, h)[0]).astype(int)
    assert 0 <= bx < w and 0 <= by < h
    near = ids[max(by - 4, 0):by + 1, max(bx - 4, 0):bx + 5]
    assert (near == -1).any(), "the trunk's base is not drawn"
    assert bottom - top > 0.6 * h  # and the tree fills the picture
